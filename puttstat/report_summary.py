"""The summary a study report opens with (:func:`puttstat.report.build_report`): who putted
(attribution), strokes of unknown players, the trial fits, the posteriors, the optimisers and
the models, each with its uncertainty, its comparison (ours against the best baseline, the
Mahalanobis rule, the golf paper's methods) and a verdict against a tolerance
(:data:`CRITERIA`; ``puttstat report --tolerance PART=VALUE``).

Examples
--------
>>> sorted(CRITERIA)
['attribution', 'fits', 'models', 'optimisers', 'posterior', 'unknown']
>>> CRITERIA["attribution"].text(CRITERIA["attribution"].default)
'held-out accuracy ≥ 0.9'
"""
from __future__ import annotations

import math

import numpy as np

from reports import Section
from reports.summary import Check, Criterion, summary_section

__all__ = ["CRITERIA", "summary_checks", "study_summary"]

#: what each part's verdict judges, and its default tolerance
CRITERIA = {
    "attribution": Criterion("attribution", "held-out accuracy", "min", 0.9, 0.0, 1.0),
    "unknown": Criterion("unknown", "flagged rate of held-out players", "min", 0.5, 0.0, 1.0),
    "fits": Criterion("fits", "median MSE (cm²)", "max", 1.0),
    "posterior": Criterion("posterior", "share of converged chains", "min", 0.9, 0.0, 1.0),
    "optimisers": Criterion("optimisers", "success rate of the study's method", "min", 0.9, 0.0, 1.0),
    "models": Criterion("models", "share of strokes choosing the study's K", "min", 0.5, 0.0, 1.0),
}


def _wilson(p: float, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a proportion ``p`` of ``n``.

    Examples
    --------
    >>> [round(v, 3) for v in _wilson(1.0, 48)]
    [0.926, 1.0]
    """
    if n <= 0:
        return math.nan, math.nan
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _attribution(study) -> Check:
    ev = study.evaluation
    models = ev["models"]
    chosen = ev.get("chosen") or (ev.get("model_choice") or {}).get("chosen") or "signature"
    m = models.get(chosen) or models["signature"]
    acc, n = float(m["accuracy"]), int(m.get("n") or len(study.fits))
    lo, hi = _wilson(acc, n)
    folds = ev.get("cv", {}).get("n_splits", "?")
    best = ev.get("best_baseline")
    comparison = "no baseline saved"
    if best in models:
        comparison = f"best baseline {best}: accuracy {float(models[best]['accuracy']):.3f}"
        vs = ev.get("vs_best_baseline")
        if vs:
            comparison += (f"; log loss ours minus its {vs['log_loss_difference']:+.2g} ± "
                           f"{vs['standard_error']:.2g}")
    return Check("attribution", "who putted",
                 f"{chosen} model: held-out accuracy {acc:.3f}, log loss {float(m['log_loss']):.2g} "
                 f"({n} strokes, {folds}-fold cross-validation)",
                 f"accuracy 95% interval {lo:.3f}-{hi:.3f} (Wilson)", comparison, acc)


def _unknown(study) -> Check:
    u = study.evaluation.get("unknown_players") or {}
    lopo = (u.get("leave_one_player_out") or {}).get("overall")
    if not lopo:
        return Check("unknown", "unknown players", "not evaluated (a study saved before the rules were chosen)",
                     "–", "–", None, "rerun puttstat study")
    chosen = u["chosen"]
    ours, n = lopo[chosen], int(u.get("n_known") or len(study.fits))
    p = ours.get("flagged_rate")
    se = math.sqrt(p * (1 - p) / n) if n and p is not None else math.nan
    result = (f"{chosen} rule: {_pct(p)} of a held-out player's strokes flagged, "
              f"{_pct(ours.get('false_flag_rate'))} false flags (leave-one-player-out)")
    if u.get("folder") is not None and chosen in u.get("models", {}):
        result += (f"; {_pct(u['models'][chosen].get('flagged_rate'), 0)} of {u['n_unknown']} strokes of "
                   f"players never trained on")
    maha = lopo.get("mahalanobis")
    comparison = (f"Mahalanobis rule: {_pct(maha.get('flagged_rate'))} flagged, "
                  f"{_pct(maha.get('false_flag_rate'))} false flags" if maha and chosen != "mahalanobis"
                  else "the Mahalanobis rule is the chosen one")
    sure = f"± {100 * se:.1f} points (binomial standard error, {n} strokes)" if math.isfinite(se) else "–"
    return Check("unknown", "unknown players", result, sure, comparison, p, "no flagged rate")


def _pct(v, digits: int = 1) -> str:
    """A rate as a percentage, "n/a" when missing.

    Examples
    --------
    >>> _pct(0.6875), _pct(None)
    ('68.8%', 'n/a')
    """
    return "n/a" if v is None else f"{100 * float(v):.{digits}f}%"


def _fits(study) -> Check:
    mse = study.fits["mse"].to_numpy(dtype=float)
    q1, med, q3 = np.quantile(mse, [0.25, 0.5, 0.75])
    target = ((study.optimisers or {}).get("paper") or {}).get("target")
    comparison = (f"target MSE of the paper's stop rule: {target:.4g} cm²"
                  if target is not None else "no optimiser comparison saved (no target MSE)")
    return Check("fits", "trial fits", f"median MSE {med:.3g} cm² ({len(mse)} trials, K = {study.components}, "
                 f"{study.model.get('info', {}).get('fit', {}).get('method', '?')})",
                 f"quartiles {q1:.3g}-{q3:.3g} cm², worst {mse.max():.3g}", comparison, float(med))


def _posterior(study) -> Check:
    fits = study.fits
    if "tau" not in fits or "converged" not in fits:
        return Check("posterior", "posteriors", "none saved: Laplace approximation at each fit", "–", "–", None,
                     "no chains")
    conv = fits["converged"].astype(str).str.lower().eq("true")
    tau = fits["tau"].to_numpy(dtype=float)
    return Check("posterior", "posteriors", f"{int(conv.sum())} of {len(conv)} chains converged (emcee)",
                 f"autocorrelation time median {np.nanmedian(tau):.3g}, max {np.nanmax(tau):.3g} steps",
                 "converged: longer than 50 autocorrelation times", float(conv.mean()))


def _optimisers(study) -> Check:
    opt = study.optimisers
    method = study.model.get("info", {}).get("fit", {}).get("method")
    if not opt or not opt.get("fair"):
        return Check("optimisers", "optimisers", "no optimiser comparison saved", "–", "–", None,
                     "not saved")
    rows = opt["fair"]["summary"]
    rate = {}
    for r in rows:
        rate.setdefault(r["method"], []).append(float(r["success_rate"]))
    runs = sum(int(r["runs"]) for r in rows if r["method"] == method)
    strokes = len({r["stroke"] for r in rows})
    others = {m: float(np.mean(v)) for m, v in rate.items() if m != method}
    comparison = "no other method" if not others else "best other method, {}: {:.0%}".format(
        *max(others.items(), key=lambda kv: kv[1]))
    if method not in rate:
        return Check("optimisers", "optimisers", f"the study's method {method} was not compared", "–", comparison,
                     None, f"{method} not in the comparison")
    ours = float(np.mean(rate[method]))
    return Check("optimisers", "optimisers", f"{method} (the study's) at the best optimum in {100 * ours:.0f}% "
                 f"of runs ({opt['fair']['max_evals']} evaluations each)",
                 f"{runs} runs on {strokes} stroke(s)", comparison, ours)


def _models(study) -> Check:
    if not study.models:
        return Check("models", "number of sinusoids", "no model comparison saved", "–", "–", None, "not saved")
    best = [r.get("best") for r in study.models]
    same = sum(b == study.components for b in best)
    crit = ", ".join(sorted({str(r.get("criterion", "?")) for r in study.models}))
    ks = sorted({int(m["components"]) for r in study.models for m in r["models"]})
    return Check("models", "sinusoids K", f"K = {study.components} (the study's) best on {same} of "
                 f"{len(best)} stroke(s) by {crit}", "best K per stroke: " + ", ".join(map(str, best)),
                 f"K = {ks[0]}..{ks[-1]}, one Gaussian likelihood", same / len(best))


def summary_checks(study) -> list[Check]:
    """Every part's :class:`reports.summary.Check`, in the order of the summary.

    Parameters
    ----------
    study : puttstat.report.SavedStudy

    Returns
    -------
    list of reports.summary.Check
    """
    return [f(study) for f in (_attribution, _unknown, _fits, _posterior, _optimisers, _models)]


def study_summary(study, tolerances: dict[str, float]) -> Section:
    """The report's "Summary" section.

    Parameters
    ----------
    study : puttstat.report.SavedStudy
    tolerances : dict of str to float
        From :func:`reports.summary.parse_tolerances` with :data:`CRITERIA`.

    Returns
    -------
    reports.Section
    """
    n, players = len(study.fits), study.fits["player"].nunique()
    return summary_section(summary_checks(study), CRITERIA, tolerances,
                           intro=f"{players} players, {n} trials (the saved study {study.folder.name}).",
                           source=f"the saved study {study.folder.name} (evaluation.json, fits.csv and, when saved, "
                                  "compare_optimisers.json and compare_models.json)",
                           how_to_set="puttstat report MODEL_DIR -o REPORT --tolerance PART=VALUE (repeatable)")
