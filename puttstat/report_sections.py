"""The sections of a study report (:func:`puttstat.report.build_report`), one function
each, from a :class:`puttstat.report.SavedStudy`; every figure and table says in its
caption what it shows and from what data, and a part the study folder does not hold is
a note saying why and how to get it.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from reports import Note, Paragraph, Section, Table
from swarmfit.errors import UserInputError
from swarmfit.io import with_time_key

from . import report_figures as rf
from .signature import average_curve, ellipse_pairs, model_curve, player_ellipses
from .trials import POSTERIOR_DRAWS, POSTERIOR_MAX_STEPS

__all__ = ["data_section", "fits_section", "optimisers_section", "models_section", "outliers_section",
           "average_section", "signature_section", "posterior_section", "attribution_section",
           "metadata_section", "appendix_section", "TABLE2"]

#: Table 2's quantities and their column headings
TABLE2 = {"backswing_frames": "backswing", "neg_amplitude": "neg. amp.", "downswing_frames": "downswing",
          "impact_frame": "impact", "follow_through_frames": "follow-thr.", "pos_amplitude": "pos. amp.",
          "impact_speed": "speed"}
_NO_TRIALS = ("this study folder has no trials.npz (the fitted points and posterior draws, saved by "
              "puttstat study from this version on); rerun puttstat study to draw the fits")


def _missing_frames(frames: np.ndarray) -> tuple[int, int]:
    f = np.unique(np.round(np.asarray(frames, dtype=float)).astype(int))
    span = int(f[-1] - f[0] + 1) if len(f) else 0
    return span - len(f), span


def _source(study) -> str:
    return f"the saved study {study.folder.name}"


def data_section(study) -> Section:
    """Players, usable and excluded trials, points and missing frames per player.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    fits = study.fits
    excluded = pd.DataFrame(study.evaluation.get("excluded") or [], columns=["player", "trial", "reason"])
    info = study.model.get("info", {})
    fit = info.get("fit", {})
    rows = []
    for p, g in fits.groupby("player", sort=False):
        row = {"player": p, "usable trials": len(g), "excluded": int((excluded["player"] == p).sum()),
               "points (median)": float(g["n_points"].median()), "median MSE (cm²)": float(g["mse"].median())}
        if study.trials is not None:
            gaps = [_missing_frames(study.trials[i]["frames"]) for i in g.index]
            row["missing frames"] = sum(m for m, _ in gaps)
            row["missing (%)"] = 100.0 * sum(m for m, _ in gaps) / max(sum(s for _, s in gaps), 1)
        for col, name in (("mirrored", "mirrored"), ("frame_shift", "start shifted")):
            if col in g:
                row[name] = int((g[col].astype(float) != 0).sum())
        rows.append(row)
    sec = Section("Data", [Paragraph(
        f"{len(rows)} players and {len(fits)} usable trials from {info.get('study', {}).get('data_dir', '?')} "
        f"({len(excluded)} excluded); {fit.get('components', study.components)} sinusoids fitted by "
        f"{fit.get('method', '?')} at {study.fps:g} fps, uncertainty from "
        f"{_UNCERTAINTY.get(fit.get('uncertainty'), fit.get('uncertainty', '?'))}."),
        Table(pd.DataFrame(rows), f"Trials per player in {_source(study)} (fits.csv): usable trials, "
              "excluded ones, median points per trial, median MSE of the fit; missing frames are the frames "
              "between a trial's first and last point with no detection (from trials.npz).", digits=3)])
    if study.trials is None:
        sec.add(Note(f"Missing frames are not shown: {_NO_TRIALS}."))
    if len(excluded):
        sec.add(Table(excluded, "Excluded trials and why (evaluation.json): a trial whose file cannot be "
                                "read or whose stroke cannot be fitted is left out of the study."))
    return sec


def _trial_record(study, i: int, label: str | None = None) -> dict:
    row = study.fits.loc[i]
    tr = study.trials[i]
    return {"label": label or f"{row['player']} {row['trial']} (MSE {row['mse']:.3g})",
            "frames": tr["frames"], "x_cm": tr["x_cm"], "params": study.params()[i], "draws": tr["draws"]}


def _has_draws(study) -> bool:
    return study.trials is not None and any(t["draws"] is not None for t in study.trials)


def _band_text(study) -> str:
    if _has_draws(study):
        return (f"the shaded band is the central {rf.BAND_PROB:.0%} band of the curves of the saved posterior "
                "draws (trials.npz)")
    return "no band: the study saved no posterior draws (run without --no-posterior for bands)"


def fits_section(study, n_worst: int = 3) -> Section:
    """A typical trial per player (median MSE) and the worst fits, Figs. 5-8 style.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).
    n_worst : int
        How many of the worst fits to draw besides each player's typical one.

    Returns
    -------
    reports.Section
    """
    sec = Section("Trial fits")
    if study.trials is None:
        return sec.add(Note(f"No fits drawn: {_NO_TRIALS}."))
    fits = study.fits
    typical = [int((g["mse"] - g["mse"].median()).abs().idxmin()) for _, g in fits.groupby("player", sort=False)]
    worst = [int(i) for i in fits["mse"].nlargest(min(n_worst, len(fits))).index]
    sec.add(Paragraph("Frame against putter position (cm) as in the golf paper's Figs. 5-8: the detected points, "
                      "the fitted sum of sinusoids and its posterior band. Every trial is drawn in the appendix."),
            rf.trial_panels([_trial_record(study, i) for i in typical],
                            f"The trial of median MSE of each player in {_source(study)}: points (blue), fitted "
                            f"curve (red); {_band_text(study)}."),
            rf.trial_panels([_trial_record(study, i) for i in worst],
                            f"The {len(worst)} trials with the largest MSE in {_source(study)}: points, fitted curve; "
                            f"{_band_text(study)}."))
    return sec


def _runs_by(runs: pd.DataFrame, column: str) -> list[tuple[str, dict]]:
    return [(s, {m: gm[column].to_numpy(dtype=float) for m, gm in g.groupby("method", sort=False)})
            for s, g in runs.groupby("stroke", sort=False)]


def _time_to_target(runs: pd.DataFrame, column: str) -> tuple[dict, dict]:
    curves, n = {}, {}
    for m, g in runs.groupby("method", sort=False):
        curves[m] = pd.to_numeric(g[column], errors="coerce").to_numpy(dtype=float)
        n[m] = len(g)
    return curves, n


#: how ``model.json`` names the trials' uncertainty, in words
_UNCERTAINTY = {"posterior": "each trial's posterior (emcee)",
                "laplace": "the Laplace approximation at each fit (no posteriors)"}


#: readable headings of the optimiser tables (the JSON's names have no break opportunities: in
#: the PDF's narrow columns they ran into each other)
_HEADINGS = {"running_time_s": "running time (s)", "mse": "MSE", "target_rate": "reached target",
             "median_nfev_to_target": "evaluations to target", "median_time_to_target": "s to target",
             "median_mse": "median MSE", "iqr": "IQR", "success_rate": "success",
             "median_nfev_to_best": "evaluations to best", "median_time_to_best": "s to best"}


def _cap_text(cap) -> str:
    """An evaluation cap: one number, or per method when they differ."""
    if isinstance(cap, dict):
        return ", ".join(f"{v} ({k})" for k, v in cap.items())
    return str(cap)


def _paper_protocol(opt: dict) -> list:
    paper = opt["paper"]
    out = []
    table1 = pd.DataFrame(paper["table1"])
    cap = f" or {_cap_text(paper['max_evals'])} evaluations" if paper.get("max_evals") else ""
    table1 = table1.rename(columns=_HEADINGS)
    out.append(Table(table1, f"Table 1 columns (golf paper Sect. 6.1) from the median run of each method and "
                             f"stroke, stopping at MSE <= {paper['target']:g} or after {paper['max_time']:g} s{cap} "
                             f"(compare_optimisers.json, seed {opt['seed']}): iterations are each method's own "
                             f"unit, running time in seconds, MSE in cm².", digits=4))
    summary = pd.DataFrame(paper["summary"])
    cols = [c for c in ("stroke", "method", "runs", "target_rate", "median_nfev_to_target",
                        "median_time_to_target") if c in summary]
    out.append(Table(summary[cols].rename(columns=_HEADINGS), "Reaching the target under the paper's stop rule: "
                                    "share of runs reaching it and the median evaluations and seconds to it "
                                    "over those that do "
                                    "(compare_optimisers.json).", digits=3))
    runs = with_time_key(pd.DataFrame(paper["runs"]))   # saved before schema version 3: time_s
    out.extend(rf.distribution_figure(_runs_by(runs, "fit_time_s"), "running time (s)",
                                      "Running time of every run under the paper's stop rule, per stroke and "
                                      "method (box: quartiles; points: the runs; compare_optimisers.json)."))
    for column, label in (("time_to_target", "seconds"), ("nfev_to_target", "objective evaluations")):
        curves, n = _time_to_target(runs, column)
        out.append(rf.time_to_target_figure(curves, n, label,
                   f"Time-to-target curves: share of all runs (all strokes) that reached MSE <= {paper['target']:g} "
                   f"within the given {label} (from the best-so-far traces, compare_optimisers.json); a curve "
                   "ending below 1 has runs that never reached it."))
    return out


def _fair_protocol(opt: dict) -> list:
    fair = opt["fair"]
    summary = pd.DataFrame(fair["summary"])
    cols = [c for c in ("stroke", "method", "runs", "median_mse", "iqr", "success_rate", "median_nfev_to_best",
                        "median_time_to_best") if c in summary]
    runs = pd.DataFrame(fair["runs"])
    summary = summary[cols].rename(columns=_HEADINGS)
    return [Table(summary, f"Fair comparison: the same budget of {fair['max_evals']} evaluations and "
                                 f"{fair['max_time']:g} s for every method, no target: median final MSE and its "
                                 "interquartile range, share of runs reaching the best optimum any run found "
                                 "(success) and the evaluations and seconds to it (compare_optimisers.json).",
                  digits=4),
            *rf.distribution_figure(_runs_by(runs, "mse"), "final MSE (cm²)",
                                    "Final MSE of every run of the fair comparison, per stroke and method (box: "
                                    "quartiles; points: the runs; log scale; compare_optimisers.json).")]


def optimisers_section(study) -> Section:
    """Table 1 and the distributions across repeated runs, when saved.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    sec = Section("Optimiser comparison")
    opt = study.optimisers
    if opt is None:
        return sec.add(Note("No optimiser comparison in this study folder. To include one, run for example "
                            f"'puttstat compare-optimisers TRIAL1.csv TRIAL2.csv TRIAL3.csv --runs 10 --json > "
                            f"{study.folder}/compare_optimisers.json' (the golf paper's Table 1 used three "
                            "strokes) and build the report again."))
    if opt.get("paper"):
        sec.add(*_paper_protocol(opt))
    if opt.get("fair"):
        sec.add(*_fair_protocol(opt))
    it = opt.get("iterations") or {}
    if it:
        sec.add(Table(pd.DataFrame({"method": list(it), "one iteration is": list(it.values())}),
                      "What one iteration of each method is (compare_optimisers.json): iterations compare "
                      "within a method, evaluations across methods."))
    return sec


def models_section(study) -> Section:
    """The compare-models table per stroke, when saved.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    sec = Section("Model comparison")
    if study.models is None:
        return sec.add(Note("No model comparison in this study folder. To include one, run "
                            f"'puttstat compare-models TRIAL.csv --json >> {study.folder}/compare_models.json' "
                            "for each stroke to compare (one JSON object per line) and build the report again."))
    rows = []
    for r in study.models:
        for m in r["models"]:
            rows.append({"stroke": str(r.get("file", "?")).rsplit("/", 1)[-1], "K": m.get("components"),
                         **{k: m.get(k) for k in ("mse", "loglik", "aic", "aicc", "bic", "elpd_loo", "weight")},
                         "best": "yes" if m.get("components") == r.get("best") else ""})
    crit = sorted({str(r.get("criterion", "?")) for r in study.models})
    return sec.add(Table(pd.DataFrame(rows), "Sums of K sinusoids compared on each stroke under one Gaussian "
                         "likelihood (compare_models.json): MSE (cm²), log-likelihood, AIC, AICc, BIC, PSIS-LOO "
                         f"elpd and stacking weight; best by {', '.join(crit)}.", digits=4))


def _player_params(study) -> dict[str, tuple[np.ndarray, pd.DataFrame]]:
    P = study.params().reshape(len(study.fits), -1, 3)
    return {p: (P[g.index.to_numpy()], g) for p, g in study.fits.groupby("player", sort=False)}


def outliers_section(study) -> Section:
    """Figs. 11-13 per sinusoid with both rules' outliers, and the counts.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    by_player = _player_params(study)
    players = list(by_player)
    pairs = ellipse_pairs(study.components)
    ells = {p: player_ellipses(P) for p, (P, _) in by_player.items()}
    applied = study.evaluation.get("outlier_rule", {}).get("applied", "?")
    sec = Section("Outliers", [Paragraph(
        "The golf paper's ellipses (Sect. 6.2, Figs. 11-13): per player and pair of a sinusoid's parameters, the "
        "axis-aligned ellipse centred on the mean with one standard deviation as semi-axes. The paper's rule "
        "flags a trial outside at least half of the ellipses; the calibrated rule flags a robust Mahalanobis "
        "distance of the Table 2 phase quantities above a cutoff simulated for a stated false-flag rate. "
        f"The signatures use the {applied} rule.")])
    for k in range(study.components):
        panels = []
        for j in (2 * k, 2 * k + 1):
            (xn, yn), (kk, ix, iy) = pairs[j]
            panels.append({"names": (xn, yn),
                           "points": {p: P[:, kk, [ix, iy]] for p, (P, _) in by_player.items()},
                           "centre": {p: ells[p][j].centre for p in players},
                           "semi_axes": {p: ells[p][j].semi_axes for p in players},
                           "outliers": {rule: {p: g[f"outlier_{rule}"].astype(bool).to_numpy()
                                               for p, (_, g) in by_player.items()}
                                        for rule in ("paper", "calibrated")}})
        sec.add(rf.ellipse_figure(k + 1, panels, players,
                                  f"Sinusoid {k + 1}: every trial's fitted (a{k + 1}, b{k + 1}) and "
                                  f"(a{k + 1}, c{k + 1}) "
                                  f"with each player's 1-sd ellipse (fits.csv, {_source(study)}); crosses are the "
                                  "outliers of the paper's rule (top row) and of the calibrated rule (bottom row)."))
    counts = pd.DataFrame([{"player": p, **{k: v for k, v in d.items() if k != "calibrated_cutoff"},
                            "calibrated cutoff (d²)": d.get("calibrated_cutoff")}
                           for p, d in (study.evaluation.get("players") or {}).items()])
    if len(counts):
        rate = study.evaluation.get("outlier_rule", {}).get("calibrated_rate")
        sec.add(Table(counts, f"Outliers per player by both rules (evaluation.json); the calibrated rule's "
                              f"false-flag rate is {rate}; n_outliers counts the applied ({applied}) rule.", digits=3))
    return sec


def _t_end(study, idx: np.ndarray) -> float:
    if study.trials is not None:
        return float(np.median([study.trials[i]["frames"][-1] for i in idx]))
    return 260.0


def average_section(study) -> Section:
    """Fig. 14: average trajectories of the inliers with their spread.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    curves = []
    for p, (P, g) in _player_params(study).items():
        inl = ~g["outlier"].astype(bool).to_numpy()
        if not inl.any():
            inl[:] = True
        t = np.linspace(0.0, _t_end(study, g.index.to_numpy()[inl]), 300)
        many = model_curve(P[inl], t)
        sd = many.std(axis=0, ddof=1) if inl.sum() > 1 else np.zeros_like(t)
        curves.append({"player": p, "t": t, "mean": average_curve(P[inl], t), "sd": sd, "n": int(inl.sum())})
    applied = study.evaluation.get("outlier_rule", {}).get("applied", "?")
    return Section("Average trajectories", [rf.average_figure(
        curves, f"Average putter trajectory of each player (golf paper Fig. 14): the mean of the fitted curves of "
                f"the inlier trials by the {applied} rule, with a band of one standard deviation of those curves, "
                f"up to the median last frame of the inliers (fits.csv, {_source(study)}).")])


def _pm(mean, sd, digits: int = 3) -> str:
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "–"
    m = f"{float(mean):.{digits}g}"
    return m if sd is None or not np.isfinite(sd) else f"{m} ± {float(sd):.2g}"


def signature_section(study) -> Section:
    """Table 2 with its spread.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    sig = study.signatures
    rows = []
    for _, r in sig.iterrows():
        row = {"player": r["player"], "trials": int(r["n_trials"]), "inliers": int(r["n_inliers"])}
        for k, head in TABLE2.items():
            if k in sig:
                row[head] = _pm(r[k], r.get(f"{k}_sd"))
        rows.append(row)
    rule = sig["outlier_rule"].iloc[0] if "outlier_rule" in sig else "?"
    return Section("Signatures", [Table(pd.DataFrame(rows),
        f"Signatures (golf paper Table 2): each quantity measured on the average curve of the player's inlier "
        f"trials by the {rule} rule, ± the standard deviation across those trials (signatures.csv, "
        f"{_source(study)}): backswing, downswing and follow-through in frames at {study.fps:g} fps, impact "
        "frame, negative and positive amplitude in cm, impact speed in m/s.")])


def _choose_trial(study, trial: str | None) -> int | None:
    if not _has_draws(study):
        return None
    fits = study.fits
    if trial:
        p, _, t = trial.partition("/")
        hit = fits.index[(fits["player"] == p) & (fits["trial"] == t)]
        if not len(hit):
            raise UserInputError(f"trial: {trial!r} is not a PLAYER/TRIAL of {study.folder / 'fits.csv'}",
                                 parameter="trial")
        return int(hit[0])
    ok = [i for i, t in enumerate(study.trials) if t["draws"] is not None]
    if "tau" in fits:
        return int(fits.loc[ok, "tau"].astype(float).idxmax())
    return ok[0]


def _diagnostics_table(fits: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for p, g in fits.groupby("player", sort=False):
        row = {"player": p, "trials": len(g), "median tau": g["tau"].median(), "max tau": g["tau"].max()}
        if "acceptance" in g:
            row["median acceptance"] = g["acceptance"].median()
        if "ess" in g:
            row["min ESS"] = g["ess"].min()
        row["converged (%)"] = 100.0 * g["converged"].astype(str).str.lower().eq("true").mean()
        rows.append(row)
    return pd.DataFrame(rows)


def posterior_section(study, trial: str | None = None) -> Section:
    """Tau, acceptance, ESS and convergence per player; a corner plot of one trial.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).
    trial : str, optional
        The trial of the corner plot, ``PLAYER/TRIAL`` (``puttstat report --trial``); default: the section chooses.

    Returns
    -------
    reports.Section
    """
    fits = study.fits
    sec = Section("Posterior diagnostics")
    if "tau" not in fits:
        return sec.add(Note("This study has no posteriors (run with --no-posterior: Laplace approximation), "
                            "so there are no chain diagnostics."))
    sec.add(Paragraph(f"Each trial's posterior is sampled with emcee walkers seeded from the swarm, within "
                      f"{POSTERIOR_MAX_STEPS} steps and {POSTERIOR_DRAWS} kept draws; a chain counts as converged "
                      "when it is longer than 50 times its largest integrated autocorrelation time (tau)."),
            Table(_diagnostics_table(fits), f"Chain diagnostics per player (fits.csv, {_source(study)}): "
                                            "autocorrelation time tau (steps), acceptance fraction, smallest "
                                            "effective sample size, share of converged chains.", digits=3))
    if "acceptance" in fits and "ess" in fits:
        sec.add(rf.diagnostics_figure(fits["tau"], fits["acceptance"], fits["ess"],
                                      f"Distribution over all {len(fits)} trials of tau, the acceptance fraction "
                                      f"and the smallest ESS (fits.csv)."))
    i = _choose_trial(study, trial)
    if i is None:
        return sec.add(Note(f"No corner plot: no posterior draws saved ({_NO_TRIALS})."))
    row = fits.loc[i]
    why = "chosen" if trial else "the trial with the largest tau"
    sec.add(rf.corner_figure(np.asarray(study.trials[i]["draws"], dtype=float), study.param_names(),
                             study.params()[i],
                             f"Corner plot of {row['player']} {row['trial']} ({why}; tau {float(row['tau']):.3g}): "
                             f"the {len(study.trials[i]['draws'])} posterior draws saved in trials.npz, histograms "
                             "on the diagonal, pairs below; red lines mark the point fit."))
    return sec


def _pooled_reliability(per_class: dict) -> list[dict]:
    acc: dict[tuple, list] = {}
    for bins in per_class.values():
        for b in bins:
            a = acc.setdefault(tuple(b["bin"]), [0.0, 0.0, 0])
            a[0] += b["mean_predicted"] * b["count"]
            a[1] += b["observed"] * b["count"]
            a[2] += b["count"]
    return [{"mean_predicted": s / n, "observed": o / n, "count": n} for _, (s, o, n) in sorted(acc.items()) if n]


def _unknown_block(study) -> list:
    ev, unknown = study.evaluation, study.model.get("unknown", {})
    rates = {k: v for k, v in ev.items() if k.startswith("unknown") and isinstance(v, (int, float))}
    text = (f"Unknown player: {unknown.get('rule', 'a stroke far from every player')} "
            f"(threshold {unknown.get('threshold', float('nan')):.3g}, model.json).")
    chosen = (ev.get("unknown_players") or {}).get("chosen")
    if chosen:
        text += (f" That is the signature model's rule; attribute applies the rule chosen by leave-one-player-out: "
                 f"{chosen} (section Unknown players).")
    out = [Paragraph(text)]
    if rates:
        out.append(Table(pd.DataFrame({"rate": list(rates), "value": list(rates.values())}),
                         "Unknown-player rates from the cross-validation (evaluation.json): "
                         "unknown_rate_known is the share of held-out strokes of known players flagged unknown."))
    return out


def _rate(v) -> str:
    return "n/a" if v is None else f"{100 * v:.1f}%"


def _lopo_tables(u: dict) -> list:
    """Leave-one-player-out per rule (overall) and per held-out player (the chosen rule and Mahalanobis)."""
    lopo = u["leave_one_player_out"]
    overall = pd.DataFrame([{"rule": f"{n} (chosen)" if n == u["chosen"] else n,
                             "flagged (held-out player)": _rate(m["flagged_rate"]),
                             "false flags (other players)": _rate(m["false_flag_rate"])}
                            for n, m in lopo["overall"].items()])
    out = [Table(overall, "Unknown players by leave-one-player-out (evaluation.json, unknown_players): each known "
                          f"player in turn held out as the unknown one, every rule's threshold set at "
                          f"{100 * u['rate']:g}% false flags on the other players; the rule with the best flagged "
                          f"rate ({u['chosen']}) is the one attribute applies.")]
    shown = [n for n in dict.fromkeys([u["chosen"], "mahalanobis"]) if lopo["per_player"].get(n)]
    if shown:
        players = list(lopo["per_player"][shown[0]])
        rows = [{"held-out player": p, **{f"{n} flagged": _rate(lopo["per_player"][n][p]["flagged_rate"])
                                          for n in shown},
                 **{f"{n} false flags": _rate(lopo["per_player"][n][p]["false_flag_rate"]) for n in shown}}
                for p in players]
        out.append(Table(pd.DataFrame(rows), "Per held-out player: ours (the chosen rule) against the plain "
                                             "Mahalanobis rule (evaluation.json)."))
    return out


def unknown_players_section(study) -> Section:
    """The unknown-player rules: ours (the chosen rule) against the Mahalanobis rule, by
    leave-one-player-out on the study's players, and on the ``--unknown`` strokes when the study had them.

    Parameters
    ----------
    study : puttstat.report.SavedStudy

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` for a study saved before the rules were chosen.
    """
    u = study.evaluation.get("unknown_players")
    if not u or "leave_one_player_out" not in u:
        return Section("Unknown players", [Note("This study was saved before the unknown-player rule was chosen "
                                                "by leave-one-player-out; rerun puttstat study to see it.")])
    sec = Section("Unknown players", _lopo_tables(u))
    if u.get("folder") is not None:
        rows = [{"rule": f"{n} (chosen)" if n == u["chosen"] else n, "flagged": _rate(m["flagged_rate"]),
                 "false flags (held-out known)": _rate(m["false_flag_rate"])} for n, m in u["models"].items()]
        sec.add(Table(pd.DataFrame(rows), f"On the {u['n_unknown']} strokes of players the study never trained on "
                                          f"({', '.join(u['players'])}; {u['folder']}): the share flagged unknown by "
                                          "each rule, and its false flags on held-out known strokes."))
    return sec


def _choice_margin(choice: dict) -> str:
    """How the chosen model compares with the runner-up, in words (empty with one candidate)."""
    m = choice.get("margin")
    if not m:
        return ""
    d, se = m["log_loss_difference"], m["standard_error"]
    se_text = f"standard error {se:.2g} over {m['n_folds']} folds" if se is not None else f"{m['n_folds']} folds"
    if d <= 0:
        return f", ahead of {choice['runner_up']} by {-d:.3g} in log loss ({se_text})"
    return (f", behind {choice['runner_up']} by {d:.3g} in log loss ({se_text}): within one standard "
            f"error or 0.005, so the signature model is kept")


def attribution_section(study) -> Section:
    """Metrics against the baselines, confusion matrix, reliability diagram, unknown rates.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    ev = study.evaluation
    models = ev["models"]
    cv = ev.get("cv", {})
    metrics = pd.DataFrame([{"model": ("signature (ours)" if n == "signature" else n),
                             **{k: m.get(k) for k in ("n", "accuracy", "log_loss", "brier", "ece")}}
                            for n, m in models.items()])
    sec = Section("Attribution", [Table(metrics, f"Who putted? Held-out metrics of our signature model, the "
                  f"scikit-learn baselines and the other candidates on the same {cv.get('n_splits', '?')}-fold "
                  f"stratified folds (seed {cv.get('seed', '?')}) and features ({', '.join(ev.get('features', []))}): "
                  "accuracy, log loss, Brier score, expected calibration error (evaluation.json).", digits=3)])
    choice = ev.get("model_choice")
    if choice:
        by = _choice_margin(choice)
        sec.add(Paragraph(f"Chosen by nested cross-validation, the model attribute uses: {choice['chosen']} "
                          f"(log loss {choice['log_loss']:.3g}{by})."))
    vs = ev.get("vs_best_baseline")
    if vs:
        sec.add(Paragraph(f"Against the best baseline ({vs['baseline']}): log-loss difference "
                          f"{vs['log_loss_difference']:.3g} ± {vs['standard_error']:.2g} "
                          f"(standard error; {vs['note']})."))
    shown = ["signature"] + ([ev["best_baseline"]] if ev.get("best_baseline") in models else [])
    classes = models["signature"]["classes"]
    sec.add(rf.confusion_figure([(n, models[n]["confusion_matrix"]) for n in shown], classes,
                                "Confusion matrices of the held-out predictions (evaluation.json): counts of true "
                                "player (row) by predicted player (column), shaded by row share; ours "
                                + ("and the best baseline." if len(shown) > 1 else "only.")),
            rf.reliability_figure([(n, _pooled_reliability(models[n]["reliability"])) for n in shown],
                                  "Reliability diagram of the held-out probabilities (evaluation.json): per "
                                  "probability bin, pooled over players, the mean predicted probability against "
                                  "the observed frequency; marker area by count; dashed: perfect calibration."))
    sec.add(*_unknown_block(study))
    return sec


def _flat(prefix: str, obj, out: dict) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flat(f"{prefix}.{k}" if prefix else str(k), v, out)
    else:
        out[prefix] = obj if obj is None or isinstance(obj, (int, float, str, bool)) else json_text(obj)


def json_text(obj) -> str:
    """Compact JSON text of ``obj`` (for table cells).

    Parameters
    ----------
    obj : object
        JSON-able value (others are written with ``str``).

    Returns
    -------
    str
    """
    import json

    return json.dumps(obj, separators=(",", ":"), default=str)


def metadata_section(study, report: dict | None = None) -> Section:
    """Versions, seeds, settings, date, machine and timings of the study run (an appendix).

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).
    report : dict, optional
        How the report itself was made (its folder, version, date), listed first.

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    sec = Section("Appendix: run metadata")
    flat: dict = {f"report.{k}": v for k, v in (report or {}).items()}
    if study.run:
        _flat("", {k: study.run[k] for k in ("versions", "settings", "date", "machine", "command", "timings")
                   if k in study.run}, flat)
    else:
        sec.add(Note("This study folder has no run.json (versions, settings, date and machine are saved by "
                     "puttstat study from this version on); the seed and settings below are from model.json."))
    info = study.model.get("info", {})
    _flat("model", {"schema_version": study.model.get("schema_version"), "fit": info.get("fit"),
                    "study": info.get("study"), "selection": info.get("selection"),
                    "trained_on": info.get("trained_on")}, flat)
    frame = pd.DataFrame({"field": list(flat), "value": [json_text(v) if isinstance(v, (list, dict)) else v
                                                          for v in flat.values()]})
    return sec.add(Table(frame, f"How the study was run (run.json and model.json of {_source(study)}): package "
                                "versions, settings and seeds, date, machine, timings in seconds.", digits=6))


def appendix_section(study) -> Section:
    """Every trial's fit, small multiples per player.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
        The saved study folder (:func:`puttstat.report.load_study`).

    Returns
    -------
    reports.Section
        With a :class:`reports.Note` where the folder lacks what the section shows.
    """
    sec = Section("Appendix: every trial")
    if study.trials is None:
        return sec.add(Note(f"No fits drawn: {_NO_TRIALS}."))
    for p, g in study.fits.groupby("player", sort=False):
        recs = [_trial_record(study, int(i), f"{row['trial']} ({row['mse']:.2g})") for i, row in g.iterrows()]
        sec.add(rf.trial_panels(recs, f"Every trial of {p} ({len(recs)}; MSE in cm² in the titles; {_source(study)}): "
                                      f"points, fitted curve; {_band_text(study)}.", ncols=5, panel_height=1.3,
                                marker_size=1.2, shared=True))
    return sec
