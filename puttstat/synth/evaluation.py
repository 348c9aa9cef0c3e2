"""The attribution model against plain baselines on fresh synthetic strokes (issue 10, part 5).

One *evaluation set* (:func:`attribution_set`) is what a user would meet after a study:

* a training study of the six Table 2 players (:func:`puttstat.synth.study.write_synth_study`,
  30 trials each by default) at a trial-to-trial ``variation`` (0.10, 0.15, ...);
* fresh strokes of the same players (20 each: 120 strokes, another seed);
* strokes of the seventh player (:data:`puttstat.synth.study.SEVENTH`, 10 by default), whom
  the study never saw.

Every stroke is fitted like ``puttstat attribute`` fits a query (the default fit, Laplace
feature covariance) and turned into the six phase features; the training strokes too (as
``puttstat study --no-posterior``), so one set costs a few seconds per 100 strokes.
:func:`evaluate_set` trains our model and the scikit-learn baselines on the study and scores
them on the fresh strokes (:func:`puttstat.attribution.evaluation.evaluate_fresh`); :func:`run` repeats it
over seeds and variations and summarises means with standard errors.

Command line (the numbers of the issue's closing note), in :mod:`puttstat.cli.evaluation`::

    python -m puttstat.cli.evaluation --variation 0.10 0.15 --seeds 0 1 2 3 4 -o OUT.json

Those players are the generator's own, and so is the seventh: a harness that flatters us. The
population harness (issue 22, item 3) draws many populations instead
(:mod:`puttstat.synth.populations`: players inside Table 2's ranges, 8-20 % variation each,
correlated phases, unseen players from the same population); :func:`evaluate_population` trains
each as ``puttstat study`` does (the model chosen by nested cross-validation, the unknown rule by
leave-one-player-out) and scores it on fresh strokes; :func:`run_populations` summarises the
distribution of (ours - best baseline) log loss and of the unseen flagged rate, and the share of
populations meeting each goal (:data:`LOG_LOSS_TIE`, :data:`FLAGGED_GOAL`)::

    python -m puttstat.cli.evaluation --populations 20 --seed 0

Examples
--------
>>> summary = summarise([{"models": {"lda": {"log_loss": 0.2}}}, {"models": {"lda": {"log_loss": 0.4}}}])
>>> round(summary["lda"]["log_loss"]["mean"], 3), round(summary["lda"]["log_loss"]["se"], 3)
(0.3, 0.1)
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, as_execution, execution_from_legacy
from swarmfit.rng import child_seed, child_seeds, spawn_seeds
from swarmfit.runner import Unit, run_units

from ..attribution.baselines import BASELINES, baseline_estimators, baseline_proba
from ..attribution.calibration import REPORT_PROBA_CLIP, stroke_log_loss
from ..attribution.candidates import log_feature_mask
from ..attribution.choice import attach_chosen_classifier, unknown_players
from ..attribution.crossval import stratified_folds
from ..attribution.evaluation import evaluate_attribution, evaluate_fresh
from ..attribution.features import FEATURE_NAMES
from ..attribution.lopo import DEFAULT_RATE, RuleContext, deploy_rule
from ..attribution.rules import RULES
from ..attribution.stacking import STACK
from ..attribution.training import encode_labels, fit_attribution
from ..trials import FIT_EXECUTION, featurize_files
from .oracle import POPULATION_PLAYERS, log_features, oracle_rates, player_truth, population_truths
from .populations import FREE_PHASES, VARIATION_RANGE, draw_population, write_strokes
from .study import SEVENTH, player_names, synth_test_strokes, write_synth_study

__all__ = ["attribution_set", "evaluate_set", "summarise", "run", "SUMMARY_KEYS", "LOG_LOSS_TIE", "FLAGGED_GOAL",
           "POPULATION_SIZES", "population_players", "population_set", "evaluate_population", "population_summary",
           "run_populations", "population_oracles", "run_separability"]


def _featurize(paths: Sequence[Path], seed: int, execution: Execution) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    recs = featurize_files(paths, seed=seed, posterior=False, features=FEATURE_NAMES, execution=execution)
    ok = np.array([r.ok for r in recs], dtype=bool)
    X = np.array([r.features for r in recs if r.ok], dtype=float)
    S = np.array([r.feature_cov for r in recs if r.ok], dtype=float)
    return X, S, ok


def attribution_set(folder, *, variation: float = 0.15, seed: int = 0, n_trials: int = 30,
                    n_test: int = 20, n_unknown: int = 10, execution: Execution | Mapping[str, Any] | None = None,
                    workers: int | None = None) -> dict:
    """Fitted features of one evaluation set (see the module docstring), written under ``folder``.

    Returns ``{"train": (X, S, y), "test": (X, S, y), "variation", "seed", "n_failed"}``
    with the seventh player's strokes labelled :data:`~puttstat.synth.study.SEVENTH` in the
    test part; strokes whose fit fails (rare) are left out and counted in ``n_failed``.

    Parameters
    ----------
    folder : str or os.PathLike
        Where the set's clouds are written.
    variation : float
        Trial-to-trial variation of the players.
    seed : int
        Seeds the study, the fresh strokes, the seventh player and the fits.
    n_trials : int
        Training trials per player.
    n_test : int
        Fresh strokes per known player.
    n_unknown : int
        Strokes of the seventh player.
    execution : swarmfit.execution.Execution, mapping or None
        Where the strokes are fitted (default :data:`puttstat.trials.FIT_EXECUTION`, two processes).
    workers : int, optional
        Deprecated (one release): ``execution=Execution(workers=...)``.

    Returns
    -------
    dict
    """
    execution = execution_from_legacy("attribution_set", execution, default=FIT_EXECUTION, workers=workers)
    s_study, s_test, s_unknown, s_fit = spawn_seeds(int(seed), 4)
    folder = Path(folder)
    study = write_synth_study(folder / "study", n_trials=n_trials, variation=variation, seed=s_study)
    six = player_names()
    train_files = [(f, p) for p in six for f in sorted((study / p).glob("trial*.csv"))]
    test = synth_test_strokes(folder / "test", players=six, n_per_player=n_test, variation=variation,
                              seed=s_test)
    test += synth_test_strokes(folder / "unknown", players=[SEVENTH], n_per_player=n_unknown,
                               variation=variation, seed=s_unknown)
    out: dict = {"variation": float(variation), "seed": int(seed), "n_failed": 0}
    for part, files, s in (("train", train_files, s_fit), ("test", test, s_fit + 1)):
        X, S, ok = _featurize([f for f, _ in files], s, execution)
        y = np.array([p for _, p in files])[ok]
        out[part] = (X, S, y)
        out["n_failed"] += int((~ok).sum())
    return out


def evaluate_set(data: dict, **model_options) -> dict:
    """Train on the set's study and score our model and the baselines on its fresh strokes.

    Parameters
    ----------
    data : dict
        A set from :func:`attribution_set`.
    **model_options
        Options of the attribution model.

    Returns
    -------
    dict
        Metrics per model (ours and the baselines), with ``variation``, ``seed``, ``n_failed``.
    """
    X, S, y = data["train"]
    Xt, St, yt = data["test"]
    ev = evaluate_fresh(X, y, S, Xt, yt, St, unknown_label=SEVENTH, seed=data["seed"], **model_options)
    ev.update(variation=data["variation"], seed=data["seed"], n_failed=data["n_failed"])
    return ev


#: the metrics :func:`summarise` averages (mean and standard error over seeds)
SUMMARY_KEYS = ("log_loss", "brier", "accuracy", "unknown_flag_rate", "false_flag_rate")


def summarise(evaluations: Sequence[dict]) -> dict:
    """Mean and standard error over seeds of every model's scalar metrics.

    Returns ``{model: {metric: {"mean", "se", "n"}}}``; ``se`` is the standard deviation
    over seeds over ``sqrt(n)`` (None for one seed).

    Parameters
    ----------
    evaluations : sequence of dict
        Results of :func:`evaluate_set` over seeds.

    Returns
    -------
    dict
    """
    out: dict = {}
    names = [m for m in evaluations[0]["models"]]
    for name in names:
        out[name] = {}
        for key in SUMMARY_KEYS:
            vals = np.array([e["models"][name][key] for e in evaluations
                             if e["models"][name].get(key) is not None], dtype=float)
            if len(vals) == 0:
                continue
            se = float(vals.std(ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else None
            out[name][key] = {"mean": float(vals.mean()), "se": se, "n": int(len(vals))}
    return out


def run(variations: Sequence[float], seeds: Sequence[int], *, n_trials: int = 30, n_test: int = 20,
        n_unknown: int = 10, log=None, execution: Execution | Mapping[str, Any] | None = None,
        workers: int | None = None) -> dict:
    """Every (variation, seed) set evaluated, with per-variation summaries.

    Parameters
    ----------
    variations : sequence of float
        Trial-to-trial variations to evaluate.
    seeds : sequence of int
        One set per seed and variation.
    n_trials, n_test, n_unknown : int
        As :func:`attribution_set`.
    log : callable, optional
        ``log(message)`` after each set.
    execution : swarmfit.execution.Execution, mapping or None
        Where the strokes are fitted (default :data:`puttstat.trials.FIT_EXECUTION`, two processes).
    workers : int, optional
        Deprecated (one release): ``execution=Execution(workers=...)``.

    Returns
    -------
    dict
        ``settings`` and per variation the evaluations and their :func:`summarise`.
    """
    execution = execution_from_legacy("run", execution, default=FIT_EXECUTION, workers=workers)
    result: dict = {"settings": {"n_trials": n_trials, "n_test": n_test, "n_unknown": n_unknown,
                                 "uncertainty": "laplace", "seeds": [int(s) for s in seeds]},
                    "variations": {}}
    for v in variations:
        evs = []
        for s in seeds:
            with tempfile.TemporaryDirectory(prefix="puttstat-eval-") as tmp:
                data = attribution_set(tmp, variation=v, seed=s, n_trials=n_trials, n_test=n_test,
                                       n_unknown=n_unknown, execution=execution)
            evs.append(evaluate_set(data))
            if log is not None:
                m = evs[-1]["models"]
                log(f"variation {v} seed {s}: " + ", ".join(
                    f"{k} {m[k]['log_loss']:.3f}/{m[k]['accuracy']:.3f}" for k in m))
        result["variations"][f"{v:g}"] = {"summary": summarise(evs), "runs": evs}
    return result


# --------------------------------------------------------------------------- populations (issue 22)
#: the goals of issue 22: ours at most this above the best baseline's fresh log loss, and an unseen
#: player's strokes flagged at least this often at most at the stated false-flag rate
LOG_LOSS_TIE = 0.005
FLAGGED_GOAL = 0.90


#: :func:`population_set`'s sizes by default (known players drawn in ``players``, inclusive)
POPULATION_SIZES = {"players": (4, 7), "n_unseen": 2, "n_trials": 20, "n_test": 8, "n_unseen_strokes": 8}


def population_players(seed: int, players=(4, 7), n_unseen: int = 2) -> tuple[list, list]:
    """The known and unseen players of the population of ``seed`` (:func:`population_set`'s).

    Parameters
    ----------
    seed : int
    players : (int, int)
        The number of known players is drawn uniformly in this range (inclusive).
    n_unseen : int

    Returns
    -------
    known, unseen : list of puttstat.synth.populations.PopulationPlayer

    Examples
    --------
    >>> known, unseen = population_players(0, players=(2, 2), n_unseen=1)
    >>> [pp.player.name for pp in known + unseen]
    ['Q1', 'Q2', 'U1']
    """
    n_known = int(np.random.default_rng(child_seed(seed, "player count")).integers(players[0], players[1] + 1))
    return draw_population(child_seed(seed, "players"), n_known, n_unseen)


def population_set(folder, *, seed: int = 0, players=(4, 7), n_unseen: int = 2, n_trials: int = 20,
                   n_test: int = 8, n_unseen_strokes: int = 8,
                   execution: Execution | Mapping[str, Any] | None = None) -> dict:
    """Fitted features of one population (:mod:`puttstat.synth.populations`), written under ``folder``:
    a study of its known players, fresh strokes of each, and strokes of its unseen players.

    Parameters
    ----------
    folder : path
    seed : int
        Seeds the population, its strokes and their fits (named children).
    players : (int, int)
        The number of known players is drawn uniformly in this range (inclusive).
    n_unseen : int
        Unseen players (drawn from the same population).
    n_trials, n_test, n_unseen_strokes : int
        Training trials and fresh strokes per known player; strokes per unseen player.
    execution : swarmfit.execution.Execution, mapping or None
        Where the strokes are fitted (default: in this process; a population is one unit of
        :func:`run_populations`, which spreads the populations over processes).

    Returns
    -------
    dict
        ``train`` and ``test`` as ``(X, S, y)`` (unseen players' strokes in ``test``, named ``U1..``),
        ``unseen`` (their names), ``players`` (name -> variation and Table 2 phases), ``truth``
        (``known`` and ``unseen``: each player's :func:`~puttstat.synth.oracle.player_truth`), ``seed``,
        ``n_failed``.
    """
    execution = as_execution(execution) if execution is not None else Execution(progress=False)
    folder = Path(folder)
    known, unseen = population_players(seed, players, n_unseen)
    train, test = [], []
    for pp in known:
        train += write_strokes(folder / "train", pp, n_trials, child_seed(seed, f"train {pp.player.name}"))
        test += write_strokes(folder / "test", pp, n_test, child_seed(seed, f"test {pp.player.name}"))
    for pp in unseen:
        test += write_strokes(folder / "unseen", pp, n_unseen_strokes, child_seed(seed, f"unseen {pp.player.name}"))
    out: dict = {"seed": int(seed), "n_failed": 0, "unseen": [pp.player.name for pp in unseen],
                 "truth": {"known": [player_truth(pp) for pp in known], "unseen": [player_truth(pp) for pp in unseen]},
                 "players": {pp.player.name: {"variation": pp.variation,
                                              **{k: pp.player.target[k] for k in FREE_PHASES}}
                             for pp in known + unseen}}
    for part, files in (("train", train), ("test", test)):
        X, S, ok = _featurize([f for f, _ in files], child_seed(seed, f"fit {part}"), execution)
        out[part] = (X, S, np.array([p for _, p in files])[ok])
        out["n_failed"] += int((~ok).sum())
    return out


def _fresh_scores(proba, yt) -> dict:
    ll = stroke_log_loss(proba, yt, REPORT_PROBA_CLIP)
    return {"log_loss": float(ll.mean()), "accuracy": float(np.mean(proba.argmax(axis=1) == yt))}


def _rules_on_fresh(model, X, yi, S, Xt, St, unseen, n_splits: int, seed: int) -> dict:
    """Every unknown rule deployed as a study deploys it, on the fresh strokes: the unseen players'
    flagged rate and the known players' false flags."""
    ctx = RuleContext(list(model.feature_names), log_feature_mask(X), float(model.shrinkage),
                      str(model.info.get("structure", "full")), n_splits, seed)
    folds = stratified_folds(yi, int(min(n_splits, np.bincount(yi).min())), seed)
    d2 = model.distance2(Xt, St)
    out = {}
    for name in RULES:
        try:
            rule, _ = deploy_rule(name, X, yi, S, folds, ctx)
        except np.linalg.LinAlgError:
            out[name] = {"flagged_rate": None, "false_flag_rate": None}
            continue
        flags = rule.scores(Xt, d2) > rule.threshold
        out[name] = {"flagged_rate": float(flags[unseen].mean()), "false_flag_rate": float(flags[~unseen].mean())}
    return out


def evaluate_population(data: dict, *, n_splits: int = 5) -> dict:
    """A study of the population's known players as ``puttstat study`` trains it (the model chosen
    by nested cross-validation, the unknown rule by leave-one-player-out), scored on fresh strokes
    against every baseline trained on the same study.

    Parameters
    ----------
    data : dict
        :func:`population_set`.
    n_splits : int
        Folds of the study's cross-validation.

    Returns
    -------
    dict
        ``chosen``, ``chosen_rule``, ``fresh`` (model -> ``log_loss``, ``accuracy``; ``ours`` is the
        chosen model, ``stack`` the stacked candidate whether chosen or not), ``best_baseline``,
        ``log_loss_vs_best_baseline`` (ours minus the best baseline's fresh log loss, the baseline picked
        on the fresh strokes), ``cv_best_baseline`` (the baseline with the best cross-validated log loss:
        an honest pick) with ``log_loss_vs_cv_best_baseline`` and ``best_baseline_optimism`` (its fresh
        log loss minus the after-the-fact best's), ``rules`` (rule -> fresh ``flagged_rate``,
        ``false_flag_rate``), ``unseen`` (the chosen rule's), ``oracle``
        (:func:`puttstat.synth.oracle.oracle_rates`), ``goals`` and the population's ``players``.
    """
    X, S, y = data["train"]
    Xt, St, yt = data["test"]
    seed = data["seed"]
    unseen = np.isin(yt, data["unseen"])
    ev = evaluate_attribution(X, y, S, n_splits=n_splits, seed=seed)
    model = fit_attribution(X, y, S, seed=seed)
    classes, yi = encode_labels(y)
    ytk = np.searchsorted(classes, yt[~unseen])
    fresh = _fresh_models(model, X, yi, Xt[~unseen], St[~unseen], ytk, ev, seed)
    block = unknown_players(model, X, y, S, n_splits=n_splits, seed=seed)
    best = min(BASELINES, key=lambda n: fresh[n]["log_loss"])
    cv_best = min(BASELINES, key=lambda n: ev["models"][n]["log_loss"])
    diff = fresh["ours"]["log_loss"] - fresh[best]["log_loss"]
    acc = fresh[best]["accuracy"]
    acc_se = math.sqrt(acc * (1 - acc) / max(int((~unseen).sum()), 1))
    rules = _rules_on_fresh(model, X, yi, S, Xt, St, unseen, n_splits, seed)
    mine = rules[block["chosen"]]
    oracle = _oracles(data["truth"]["known"], data["truth"]["unseen"], log_features(Xt), unseen, seed)
    return {"seed": seed, "n_known_players": len(classes), "n_failed": data["n_failed"], "chosen": ev["chosen"],
            "chosen_rule": block["chosen"], "cv_log_loss": {n: m["log_loss"] for n, m in ev["models"].items()},
            "fresh": fresh, "best_baseline": best, "log_loss_vs_best_baseline": float(diff),
            "cv_best_baseline": cv_best,
            "log_loss_vs_cv_best_baseline": float(fresh["ours"]["log_loss"] - fresh[cv_best]["log_loss"]),
            "best_baseline_optimism": float(fresh[cv_best]["log_loss"] - fresh[best]["log_loss"]),
            "rules": rules, "unseen": mine, "lopo": block["leave_one_player_out"]["overall"], "oracle": oracle,
            "goals": {"log_loss": bool(diff <= LOG_LOSS_TIE),
                      "log_loss_vs_cv_pick": bool(fresh["ours"]["log_loss"] - fresh[cv_best]["log_loss"]
                                                  <= LOG_LOSS_TIE),
                      "log_loss_in_cv": bool(ev["models"][ev["chosen"]]["log_loss"]
                                             - ev["models"][cv_best]["log_loss"] <= LOG_LOSS_TIE),
                      "accuracy": bool(fresh["ours"]["accuracy"] >= acc - acc_se),
                      "unseen": bool(mine["flagged_rate"] >= FLAGGED_GOAL and mine["false_flag_rate"] <= DEFAULT_RATE),
                      "unseen_flagged": bool(mine["flagged_rate"] >= FLAGGED_GOAL),
                      "false_flags": bool(mine["false_flag_rate"] <= DEFAULT_RATE),
                      "separable_density": bool(oracle["density"]["power"] >= FLAGGED_GOAL),
                      "separable_lr": bool(oracle["lr"]["power"] >= FLAGGED_GOAL),
                      "separable_population": bool(oracle["population"]["power"] >= FLAGGED_GOAL)},
            "players": data["players"]}


def _oracles(known, unseen, Z_fresh, unseen_mask, seed: int) -> dict:
    """The three oracles of a population (:func:`puttstat.synth.oracle.oracle_rates`) at the stated rate."""
    return oracle_rates(known, unseen, Z_fresh, unseen_mask, rate=DEFAULT_RATE, seed=child_seed(seed, "oracle"),
                        population=population_truths(POPULATION_PLAYERS, child_seed(seed, "population oracle")))


def population_oracles(seed: int, players=(4, 7), n_unseen: int = 2) -> dict:
    """The oracles' separability of the population of ``seed`` alone: no stroke is drawn or fitted
    (the oracles' powers are those :func:`evaluate_population` reports for the same seed).

    Parameters
    ----------
    seed : int
    players : (int, int)
    n_unseen : int

    Returns
    -------
    dict
        ``seed``, ``n_known_players`` and ``oracle`` (``density``, ``lr``, ``population``: each with
        ``power`` and ``threshold``).
    """
    known, unseen = population_players(seed, players, n_unseen)
    empty = np.zeros((0, len(FREE_PHASES)))
    oracle = _oracles([player_truth(pp) for pp in known], [player_truth(pp) for pp in unseen], empty,
                      np.zeros(0, dtype=bool), seed)
    return {"seed": int(seed), "n_known_players": len(known), "oracle": oracle}


def run_separability(n_populations: int, *, seed: int = 0, players=(4, 7), n_unseen: int = 2,
                     execution: Execution | Mapping[str, Any] | None = None) -> dict:
    """:func:`population_oracles` on the populations :func:`run_populations` draws for the same
    ``seed``: how many of them any rule could meet the unknown-player goal on (seconds a population).

    Parameters
    ----------
    n_populations : int
    seed : int
    players : (int, int)
    n_unseen : int
    execution : swarmfit.execution.Execution, mapping or None
        Default :data:`puttstat.trials.FIT_EXECUTION`.

    Returns
    -------
    dict
        ``settings``, ``summary`` (per oracle: the spread of its power and the share of populations
        where it reaches :data:`FLAGGED_GOAL`) and ``populations``.
    """
    _check_population_count(n_populations)
    units = [Unit(f"population{i:03d}", (s, tuple(players), n_unseen))
             for i, s in enumerate(child_seeds(seed, "populations", n_populations))]
    execution = as_execution(execution) if execution is not None else FIT_EXECUTION
    evs = run_units(population_oracles, units, execution=execution, chunk_size=1)
    summary = {name: {"power": _spread(e["oracle"][name]["power"] for e in evs),
                      "separable_share": float(np.mean([e["oracle"][name]["power"] >= FLAGGED_GOAL for e in evs]))}
               for name in evs[0]["oracle"]}
    return {"settings": {"n_populations": n_populations, "seed": int(seed), "players": list(players),
                         "n_unseen": n_unseen, "flagged_goal": FLAGGED_GOAL, "false_flag_rate": DEFAULT_RATE},
            "summary": summary, "populations": evs}


def _fresh_models(model, X, yi, Xk, Sk, ytk, ev: dict, seed: int) -> dict:
    """Fresh log loss and accuracy on the known players' fresh strokes of: ``ours`` (the chosen model,
    attached to ``model``), ``signature``, ``stack`` and every baseline trained on the same strokes."""
    fresh = {"signature": _fresh_scores(model.predict_proba(Xk, Sk), ytk)}
    y = np.asarray(model.classes)[yi]
    attach_chosen_classifier(model, X, y, STACK, seed=seed, weights=ev[STACK]["weights"])
    fresh[STACK] = _fresh_scores(model.predict_proba(Xk, Sk), ytk)
    attach_chosen_classifier(model, X, y, ev["chosen"], seed=seed, weights=ev[STACK]["weights"])
    fresh["ours"] = _fresh_scores(model.predict_proba(Xk, Sk), ytk)
    for name, est in baseline_estimators(seed).items():
        fresh[name] = _fresh_scores(baseline_proba(est, X, yi, Xk, len(model.classes)), ytk)
    return fresh


def _population_unit(seed: int, options: dict) -> dict:
    """One population drawn, fitted and evaluated (a unit of :func:`run_populations`)."""
    with tempfile.TemporaryDirectory(prefix="puttstat-population-") as tmp:
        data = population_set(tmp, seed=seed, **options)
    return evaluate_population(data)


def _spread(values) -> dict:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    q = np.quantile(v, [0.0, 0.1, 0.5, 0.9, 1.0]) if len(v) else [None] * 5
    return {"n": int(len(v)), "mean": float(v.mean()) if len(v) else None,
            **{k: None if x is None else float(x) for k, x in zip(("min", "p10", "median", "p90", "max"), q)}}


def population_summary(evaluations: Sequence[dict]) -> dict:
    """The distribution over populations of (ours - best baseline) fresh log loss and of the unseen
    players' flagged rate, with the share of populations where each goal holds; and what separates
    the causes: ours against the baseline an honest pick would use (``log_loss_vs_cv_best_baseline``),
    the after-the-fact pick's optimism, the stack whether chosen or not, the populations where a
    baseline was chosen, and the oracles' flagged rates (:mod:`puttstat.synth.oracle`).

    Parameters
    ----------
    evaluations : sequence of dict
        :func:`evaluate_population` results.

    Returns
    -------
    dict
    """
    share = {g: float(np.mean([e["goals"][g] for e in evaluations])) for g in evaluations[0]["goals"]}
    chosen: dict = {}
    rules: dict = {}
    for e in evaluations:
        chosen[e["chosen"]] = chosen.get(e["chosen"], 0) + 1
        rules[e["chosen_rule"]] = rules.get(e["chosen_rule"], 0) + 1
    as_baseline = [e for e in evaluations if e["chosen"] in BASELINES]
    stack_gap = [e["fresh"][STACK]["log_loss"] - e["fresh"][e["best_baseline"]]["log_loss"] for e in evaluations]
    return {"n_populations": len(evaluations),
            "log_loss_vs_best_baseline": _spread(e["log_loss_vs_best_baseline"] for e in evaluations),
            "log_loss_vs_cv_best_baseline": _spread(e["log_loss_vs_cv_best_baseline"] for e in evaluations),
            "best_baseline_optimism": _spread(e["best_baseline_optimism"] for e in evaluations),
            "stack_vs_best_baseline": _spread(stack_gap),
            "stack_goal_share": float(np.mean([g <= LOG_LOSS_TIE for g in stack_gap])),
            "chosen_is_baseline": {"n": len(as_baseline), "log_loss_vs_best_baseline":
                                   _spread(e["log_loss_vs_best_baseline"] for e in as_baseline)},
            "unseen_flagged_rate": _spread(e["unseen"]["flagged_rate"] for e in evaluations),
            "false_flag_rate": _spread(e["unseen"]["false_flag_rate"] for e in evaluations),
            "mahalanobis_flagged_rate": _spread(e["rules"]["mahalanobis"]["flagged_rate"] for e in evaluations),
            "oracle_density_power": _spread(e["oracle"]["density"]["power"] for e in evaluations),
            "oracle_lr_power": _spread(e["oracle"]["lr"]["power"] for e in evaluations),
            "oracle_population_power": _spread(e["oracle"]["population"]["power"] for e in evaluations
                                               if "population" in e["oracle"]),
            "oracle_density_false_flag_rate": _spread(e["oracle"]["density"]["false_flag_rate"] for e in evaluations),
            "goal_share": share, "chosen_models": chosen, "chosen_rules": rules}


def _check_population_count(n_populations) -> None:
    if isinstance(n_populations, bool) or not isinstance(n_populations, int) or n_populations < 1:
        raise UserInputError(f"n_populations: expected a positive integer, got {n_populations!r}")


def run_populations(n_populations: int, *, seed: int = 0, execution: Execution | Mapping[str, Any] | None = None,
                    log=None, **options) -> dict:
    """:func:`evaluate_population` on ``n_populations`` populations (seeds ``child_seeds(seed,
    "populations", n)``), one population per unit of ``execution``, and their summary.

    Parameters
    ----------
    n_populations : int
    seed : int
    execution : swarmfit.execution.Execution, mapping or None
        Where the populations run, each a unit fitting its strokes in its own process (default
        :data:`puttstat.trials.FIT_EXECUTION`, two processes, no bar).
    log : callable, optional
        ``log(message)`` once the populations are done.
    **options
        Passed to :func:`population_set` (``players``, ``n_unseen``, ``n_trials``, ``n_test``,
        ``n_unseen_strokes``).

    Returns
    -------
    dict
        ``settings``, ``summary`` (:func:`population_summary`) and ``populations``.
    """
    _check_population_count(n_populations)
    unknown = sorted(set(options) - set(POPULATION_SIZES))
    if unknown:
        raise UserInputError(f"run_populations: unknown option {unknown[0]!r} (expected {', '.join(POPULATION_SIZES)})")
    seeds = child_seeds(seed, "populations", n_populations)
    units = [Unit(f"population{i:03d}", (s, dict(options))) for i, s in enumerate(seeds)]
    execution = as_execution(execution) if execution is not None else FIT_EXECUTION
    evs = run_units(_population_unit, units, execution=execution, chunk_size=1)
    if log is not None:
        for i, e in enumerate(evs):
            log(f"population {i}: {e['n_known_players']} players, chosen {e['chosen']}, ours - {e['best_baseline']} "
                f"{e['log_loss_vs_best_baseline']:+.4f}; rule {e['chosen_rule']}: unseen flagged "
                f"{e['unseen']['flagged_rate']:.2f} at {e['unseen']['false_flag_rate']:.3f} false flags")
    sizes = {**POPULATION_SIZES, **options}
    return {"settings": {"n_populations": n_populations, "seed": int(seed), **sizes,
                         "players": list(sizes["players"]),
                         "variation_range": list(VARIATION_RANGE), "log_loss_tie": LOG_LOSS_TIE,
                         "flagged_goal": FLAGGED_GOAL, "false_flag_rate": DEFAULT_RATE},
            "summary": population_summary(evs), "populations": evs}
