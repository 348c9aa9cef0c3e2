"""A player study, end to end (golf paper, Sect. 6.2): fit every trial, flag outliers,
compute the signatures, train and evaluate the attribution model, save it all.

Study folder (``DATA_DIR``)::

    DATA_DIR/
        P1/ trial01.csv trial02.csv ...      one sub-folder per player
        P2/ trial01.mp4 ...                  clouds (frame, x_cm) or videos
        truth.csv                            (files beside the folders are ignored)

Hidden entries (names starting with ``.``) are ignored. Trial files are taken in natural
name order; each trial gets its own seed from ``spawn_seeds(seed, n_trials)`` in the
study-wide order (players sorted, then trials), so the results do not depend on the
executor or the number of workers.

Videos need a config (JSON) for the detection step::

    {"detect": {"roi": [x0, y0, x1, y1], "rgb_min": [150, 0, 0], "rgb_max": [255, 90, 90],
                "min_area": 8},
     "px_per_cm": 12.5, "fps": 210}

Each trial's frame rate is its file's (a cloud's ``# fps:`` line, a video's container rate;
:func:`puttstat.trials.load_trial`): the config's optional ``fps`` must agree with a cloud's,
overrides a video's and is the rate of a cloud without the line (else 210); the usable trials
must share one rate (:func:`puttstat.inputs.study_frame_rate`), recorded in ``model.json``.
A video's first stroke (:func:`puttstat.cloud.find_strokes`) is the trial. The config is
stored in ``model.json`` so ``puttstat attribute`` detects query videos the same way.
Every trial goes through the checks of :func:`puttstat.fit.prepare_cloud` (unit, start at
frame 0, direction); ``"start": "auto"`` in the config (CLI ``--start auto``) shifts
clouds that start late instead of excluding them, and ``fits.csv`` records ``mirrored``
and ``frame_shift`` per trial.

Usable trials and exclusions (documented choice): a trial whose file cannot be read or
whose stroke cannot be fitted (or has no backswing/impact) is *excluded*; it is listed
in ``evaluation.json`` (``excluded``) with the reason, and reported on stderr by the
CLI. A player left with fewer than ``min_trials`` (3) usable trials is an **error**
(one line naming the folder): mean and standard deviation need at least 2 and the
classifier's cross-validation at least 3; with the baselines (default) 4, since their inner
3-fold cross-validation needs 3 in every outer fold's training part. An empty study folder, or fewer than 2
players, is an error too. A dangling link (a trial's, or a player folder's, whose target is gone) is excluded
the same way ("dangling link to TARGET"). Degenerate data is refused, naming it (:mod:`puttstat.inputs`):
two trials that are one (a link to another trial, byte-identical copies: almost surely a copying mistake),
before any fit; a player whose usable trials are fewer distinct strokes than it needs, before the training.

Outliers: both rules of :mod:`puttstat.signature` are applied to every player -- the
calibrated one (default, ``outlier_rule="calibrated"``: robust Mahalanobis distance of the
five Table 2 phase quantities, 2.5 % of clean trials flagged) and the paper's (outside >= 3 of 6 1-sd
ellipses); ``fits.csv`` has both flags (``outlier_calibrated``, ``outlier_paper``, and
``outlier`` of the applied rule) and ``evaluation.json`` both counts per player.

The classifier is trained on **all** usable trials, outliers included: the outlier rule
shapes the descriptive signature (Table 2), but an outlying stroke is still
evidence of how the player varies, and dropping it (the paper kept ~15 of 30) would
understate each player's spread and make the probabilities over-confident.

Outputs (``MODEL_DIR``, written atomically: all files or none): ``fits.csv``,
``signatures.csv``, ``evaluation.json``, ``model.json``, ``trials.npz`` (fitted points and
thinned posterior draws per trial) and ``run.json`` (versions, settings, date, machine;
both :mod:`puttstat.study_archive`, read by ``puttstat report``) and ``figures/*.png``
(``ellipses_sinusoid{k}.png`` per sinusoid, ``average_trajectories.png``).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.io import atomic_dir, write_json_atomic
from swarmfit.rng import child_seeds, make_rng, spawn_seeds
from swarmfit.runner import Checkpoint

from .attribution.choice import attach_chosen_classifier, unknown_players
from .attribution.evaluation import evaluate_attribution
from .attribution.features import feature_set
from .attribution.training import fit_attribution
from .columns import written_name
from .inputs import (
    check_distinct_strokes,
    check_no_duplicate_trials,
    check_unknown_apart,
    dangling_links,
    study_frame_rate,
)
from .model import param_names
from .phases import PHASE_NAMES
from .signature import (
    OUTLIER_RATE,
    OUTLIER_RULES,
    calibrated_outliers,
    ellipse_pairs,
    paper_outliers,
    player_signature,
    signature_table,
)
from .study_archive import RUN_FILE, TRIALS_FILE, run_metadata, write_trial_arrays
from .trials import (
    DEFAULT_FEATURES,
    FIT_EXECUTION,
    POSTERIOR_DRAWS,
    POSTERIOR_MAX_STEPS,
    POSTERIOR_STATS,
    TrialJob,
    TrialRecord,
    _natural_key,
    discover_study,
    discover_unknown,
    fit_trials,
)

__all__ = [
    "MIN_TRIALS",
    "MIN_TRIALS_BASELINES",
    "PuttingStudy",
    "study_jobs",
    "unknown_evaluation",
    "study_signature",
    "usable_trials",
    "trial_signatures",
    "train_and_evaluate",
    "run_study",
    "write_study",
    "stderr_log",
]

MIN_TRIALS = 3
#: with the baselines: their inner 3-fold cross-validation runs inside each outer fold's training part
MIN_TRIALS_BASELINES = 4


def study_signature(jobs: Sequence[TrialJob], seed: int) -> dict:
    """What changes a study's trial fits: every trial file (name and SHA-256 of its bytes)
    and the fit settings (seed, method, components, posterior, features, config).

    Parameters
    ----------
    jobs : sequence of TrialJob
    seed : int

    Returns
    -------
    dict
        JSON-able, for :class:`swarmfit.runner.Checkpoint`.
    """
    first = jobs[0]
    files = {f"{j.player}/{Path(j.path).name}": hashlib.sha256(Path(j.path).read_bytes()).hexdigest()
             for j in jobs}
    return {"command": "puttstat study", "seed": int(seed), "method": first.method,
            "components": int(first.components), "posterior": bool(first.posterior),
            "posterior_budget": [POSTERIOR_MAX_STEPS, POSTERIOR_DRAWS], "features": list(first.features),
            "config": first.config, "trials": files}


def _study_execution(execution, out_dir, legacy: dict) -> Execution:
    """``run_study``'s execution settings (the old keywords accepted for one release); the
    checkpoint is ``out_dir``."""
    unknown = sorted(set(legacy) - _LEGACY_EXECUTION)
    if unknown:
        raise TypeError(f"run_study() got an unexpected keyword argument {unknown[0]!r}")
    execution = execution_from_legacy("run_study", execution, default=FIT_EXECUTION, **legacy)
    if execution.checkpoint is not None and (out_dir is None or Path(execution.checkpoint) != Path(out_dir)):
        raise UserInputError("execution: run_study saves its fits in out_dir; execution.checkpoint must be "
                             "None or out_dir")
    return execution.replace(checkpoint=None)


_LEGACY_EXECUTION = {"workers", "executor", "scheduler", "force", "progress"}


def _fit_study_trials(jobs, out_dir, seed, execution: Execution, *, log):
    """The trial fits, saved one by one in ``out_dir`` (the checkpoint) when given."""
    if out_dir is None or not jobs:
        return fit_trials(jobs, execution=execution), None
    checkpoint = Checkpoint(out_dir, study_signature(jobs, seed), force=execution.force)
    if checkpoint.resumed and log is not None:
        log(f"resuming: {checkpoint.resumed} of {len(jobs)} trial fits already saved in {out_dir}")
    return fit_trials(jobs, checkpoint=checkpoint, execution=execution), checkpoint


@dataclass
class PuttingStudy:
    """What :func:`run_study` computed (also written to ``MODEL_DIR``).

    Attributes
    ----------
    fits : list of TrialRecord
        The usable trials, players in order.
    excluded : list of dict
        The excluded trials (:meth:`TrialRecord.exclusion`).
    signatures : list of puttstat.signature.PlayerSignature
    model : puttstat.attribution.model.AttributionModel
    evaluation : dict
        ``evaluation.json``.
    out_dir : Path or None
        Where it was written.
    timings : dict
        Seconds per step.
    settings : dict
        The study's settings (``run.json``).
    """

    fits: list[TrialRecord]
    excluded: list[dict]
    signatures: list
    model: object
    evaluation: dict
    out_dir: Path | None = None
    timings: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)


def _fits_table(rows: list[TrialRecord], components: int):
    import pandas as pd  # heavy: only when a study is written

    names = param_names(components)
    records = []
    for r in rows:
        rec = {"player": r.player, "trial": r.trial, "file": r.file}
        rec.update(dict(zip(names, r.params)))
        rec.update(mse=r.mse, n_points=r.n_points)
        rec.update({k: r.phases[k] for k in PHASE_NAMES})
        sd = np.sqrt(np.diag(np.asarray(r.feature_cov)))
        rec.update({f"{k}_sd": float(v) for k, v in zip(r.feature_names, sd)})
        extra = dict(r.posterior_stats, mirrored=r.mirrored, frame_shift=r.frame_shift)
        rec.update({k: extra[k] for k in POSTERIOR_STATS + ("mirrored", "frame_shift") if k in extra})
        rec.update(n_outside=r.n_outside, outlier_paper=r.outlier_paper, robust_d2=r.robust_d2,
                   outlier_calibrated=r.outlier_calibrated, outlier=r.outlier)
        records.append(rec)
    return pd.DataFrame.from_records(records)


def study_jobs(players: dict[str, list[Path]], *, seed: int, posterior: bool, config: dict | None,
               method: str, components: int, names: Sequence[str],
               unknown: dict[str, list[Path]] | None = None) -> list[TrialJob]:
    """The study's trials as :class:`TrialJob`, players sorted then trials, each with its
    own seed from ``spawn_seeds(seed, n_trials)`` in that order.

    Parameters
    ----------
    players : dict
        :func:`discover_study`.
    seed : int
        The study seed.
    posterior, config, method, components
        As in :func:`run_study`.
    names : sequence of str
        Attribution features.
    unknown : dict, optional
        Strokes of players the study never trains on (:func:`puttstat.trials.discover_unknown`):
        their jobs come after the trials', their seeds continue the sequence (the trials'
        seeds are the same with or without them).

    Returns
    -------
    list of TrialJob
    """
    flat = [(p, f) for group in (players, unknown or {}) for p, files in group.items() for f in files]
    seeds = spawn_seeds(seed, len(flat))
    return [TrialJob(p, f.stem, str(f), s, posterior, config, method, components, tuple(names))
            for (p, f), s in zip(flat, seeds)]


def usable_trials(records: Sequence[TrialRecord], players: Sequence[str], data_dir, *, min_trials: int,
                  log=None) -> tuple[dict[str, list[TrialRecord]], list[dict]]:
    """Usable trials per player and the excluded ones (see the module docstring).

    A player with fewer than ``min_trials`` usable trials, or fewer than 2 players, is a
    :class:`~swarmfit.errors.UserInputError` naming the folder.

    Parameters
    ----------
    records : sequence of TrialRecord
        Every trial's record.
    players : sequence of str
        The players, in order.
    data_dir : path
        The study folder (named in errors).
    min_trials : int
    log : callable, optional
        Called with one line per excluded trial.

    Returns
    -------
    usable : dict
        Player -> usable :class:`TrialRecord` list.
    excluded : list of dict
    """
    excluded = [r.exclusion() for r in records if not r.ok]
    if log is not None:
        for e in excluded:
            log(f"excluded {e['file']}: {e['reason']}")
    usable: dict[str, list[TrialRecord]] = {p: [] for p in players}
    for r in records:
        if r.ok:
            usable[r.player].append(r)
    for p, rows in usable.items():
        if len(rows) < min_trials:
            why = next((e["reason"] for e in excluded if e["player"] == p), None)
            extra = f"; e.g. {why}" if why else ""
            raise UserInputError(f"{Path(data_dir) / p}: only {len(rows)} usable trial(s), a player needs at "
                                 f"least {min_trials} (fix or remove the folder){extra}")
    if len(usable) < 2:
        raise UserInputError(f"{data_dir}: a study needs at least 2 players, found {len(usable)}")
    return usable, excluded


def trial_signatures(usable: dict[str, list[TrialRecord]], fps: float, rule: str, rate: float, seed: int) -> list:
    """Both outlier rules per player (recorded in each :class:`TrialRecord`) and the
    signatures of the inliers of ``rule``.

    Parameters
    ----------
    usable : dict
        Player -> usable trials (:func:`usable_trials`); their outlier fields are set.
    fps : float
    rule : {"calibrated", "paper"}
        The rule whose inliers make the signatures.
    rate : float
        False-flag rate of the calibrated rule.
    seed : int
        The study seed; player ``i`` (in the order of ``usable``) simulates the calibrated rule's
        cutoffs from ``child_seeds(seed, "calibrated outlier cutoffs", len(usable))[i]``.

    Returns
    -------
    list of puttstat.signature.PlayerSignature
    """
    signatures = []
    for (p, rows), s in zip(usable.items(), child_seeds(seed, "calibrated outlier cutoffs", len(usable))):
        params = np.array([r.params for r in rows])
        phases = {k: np.array([r.phases[k] for r in rows]) for k in rows[0].phases}
        paper = paper_outliers(params)
        robust = calibrated_outliers(phases, rate=rate, seed=s)
        out = robust.outlier if rule == "calibrated" else paper.outlier
        inl = ~out if (~out).any() else np.ones_like(out)
        t_end = float(np.median([r.last_frame for r, ok in zip(rows, inl) if ok]))
        sig = player_signature(p, params, phases, t_end=t_end, fps=fps, outlier=out, rule=rule)
        sig.extra["calibrated"] = robust.to_json()
        for i, r in enumerate(rows):
            r.n_outside, r.outlier_paper = int(paper.n_outside[i]), bool(paper.outlier[i])
            r.robust_d2, r.outlier_calibrated = float(robust.d2[i]), bool(robust.outlier[i])
            r.outlier = bool(out[i])
        signatures.append(sig)
    return signatures


#: how ``evaluation.json`` describes the two outlier rules
OUTLIER_RULE_TEXT = {
    "calibrated": "robust Mahalanobis distance of the five Table 2 phase quantities (log scale; MCD grown "
                  "into the clean subset) above a cutoff simulated for the player's trial count",
    "paper": "outside the 1-sd ellipses in at least K of the 2K panels (golf paper Sect. 6.2)",
}


@dataclass
class _Training:
    """What the training and evaluation step needs from the study (its settings)."""

    names: list
    seed: int
    n_splits: int
    baselines: bool
    method: str
    components: int
    posterior: bool
    config: dict | None
    data_dir: str


def train_and_evaluate(usable: dict[str, list[TrialRecord]], excluded: list[dict], signatures: list,
                       fps: float, setup: _Training, outlier_rule: str, outlier_rate: float):
    """Train the attribution model on all usable trials (outliers included), cross-validate
    it against the baselines and the other candidates, and give it the chosen classifier
    (:func:`puttstat.attribution.choice.attach_chosen_classifier`) and the unknown-player rule
    chosen by leave-one-player-out (:func:`puttstat.attribution.choice.unknown_players`:
    ``evaluation.json``'s ``unknown_players``).

    Parameters
    ----------
    usable : dict
        Player -> usable trials (with outlier flags).
    excluded : list of dict
    signatures : list of puttstat.signature.PlayerSignature
    fps : float
    setup : _Training
        The study's settings for this step.
    outlier_rule : str
    outlier_rate : float

    Returns
    -------
    model : puttstat.attribution.model.AttributionModel
    evaluation : dict
        ``evaluation.json``.
    """
    rows = [r for p in usable for r in usable[p]]
    X = np.array([r.features for r in rows])
    S = np.array([r.feature_cov for r in rows])
    y = np.array([r.player for r in rows])
    model = fit_attribution(X, y, S, feature_names=setup.names, seed=setup.seed)
    model.info.update(
        fit={"method": setup.method, "components": int(setup.components), "fps": fps,
             "uncertainty": "posterior" if setup.posterior else "laplace"},
        detect_config=setup.config, study={"data_dir": setup.data_dir, "seed": int(setup.seed),
                                           "n_players": len(usable), "n_trials": len(rows),
                                           "n_excluded": len(excluded)},
        trained_on="all usable trials (outliers included)")
    evaluation = evaluate_attribution(X, y, S, n_splits=setup.n_splits, seed=setup.seed, baselines=setup.baselines,
                                      feature_names=setup.names)
    attach_chosen_classifier(model, X, y, evaluation["chosen"], seed=setup.seed,
                             weights=evaluation.get("stack", {}).get("weights"))
    evaluation["unknown_players"] = unknown_players(model, X, y, S, n_splits=setup.n_splits, seed=setup.seed)
    model.info.update(chosen=evaluation["chosen"], unknown_rule=model.rule_name)
    evaluation["excluded"] = excluded
    evaluation["players"] = {p: {"n_trials": len(v), "n_outliers": int(sum(r.outlier for r in v)),
                                 "n_outliers_calibrated": int(sum(r.outlier_calibrated for r in v)),
                                 "n_outliers_paper": int(sum(r.outlier_paper for r in v)),
                                 "calibrated_cutoff": sig.extra["calibrated"]["cutoff"]}
                             for (p, v), sig in zip(usable.items(), signatures)}
    evaluation["outlier_rule"] = {"applied": outlier_rule, "calibrated_rate": float(outlier_rate),
                                  **OUTLIER_RULE_TEXT}
    evaluation["features"] = list(setup.names)
    evaluation["uncertainty"] = "posterior" if setup.posterior else "laplace"
    return model, evaluation


def unknown_evaluation(model, usable: dict[str, list[TrialRecord]], records: Sequence[TrialRecord], setup: _Training,
                       folder, log=None) -> dict:
    """Unknown-player detection on the strokes of ``--unknown`` (``evaluation.json``,
    ``unknown_players``): :func:`puttstat.attribution.choice.unknown_players` with the usable
    ones (every rule's flagged rate on them), with the excluded ones and every stroke's scores
    and flags.

    Parameters
    ----------
    model : puttstat.attribution.model.AttributionModel
        The study's model (its unknown rule is the one chosen again here, the same).
    usable : dict
        Player -> usable trials (the known players).
    records : sequence of TrialRecord
        The unknown players' strokes, fitted.
    setup : _Training
        The study's settings for the training step.
    folder : path
        The ``--unknown`` folder (named in errors and in the output).
    log : callable, optional
        Called with one line per excluded stroke.

    Returns
    -------
    dict
    """
    ok = [r for r in records if r.ok]
    excluded = [r.exclusion() for r in records if not r.ok]
    for e in excluded if log is not None else ():
        log(f"excluded unknown-player stroke {e['file']}: {e['reason']}")
    if not ok:
        why = f"; e.g. {excluded[0]['reason']}" if excluded else ""
        raise UserInputError(f"{folder}: no usable stroke of an unknown player{why}")
    rows = [r for p in usable for r in usable[p]]
    ev = unknown_players(model, np.array([r.features for r in rows]), np.array([r.player for r in rows]),
                         np.array([r.feature_cov for r in rows]), n_splits=setup.n_splits, seed=setup.seed,
                         X_unknown=np.array([r.features for r in ok]), S_unknown=np.array([r.feature_cov for r in ok]))
    scores = ev.pop("scores")
    thresholds = {n: m["threshold"] for n, m in ev["models"].items()}
    ev["strokes"] = [{"file": r.file, "player": r.player,
                      "scores": {n: None if v is None else v[i] for n, v in scores.items()},
                      "flagged": {n: None if v is None else thresholds[n] is not None and bool(v[i] > thresholds[n])
                                  for n, v in scores.items()}}
                     for i, r in enumerate(ok)]
    players = {}
    for r in ok:
        players[r.player] = players.get(r.player, 0) + 1
    return {"folder": str(folder), "players": players, "excluded": excluded, **ev}


def _check_outlier_options(outlier_rule: str, outlier_rate: float) -> None:
    if not 0 < outlier_rate < 0.5:
        raise UserInputError(f"outlier rate: expected a value in (0, 0.5), got {outlier_rate}")
    if outlier_rule not in OUTLIER_RULES:
        raise UserInputError(f"outlier rule: expected one of {', '.join(OUTLIER_RULES)}, got {outlier_rule!r}")


def _in_study_order(records: list[TrialRecord], players: list[str]) -> list[TrialRecord]:
    """Records by player (the study's order; a player folder's dangling link last), then file name."""
    order = {p: i for i, p in enumerate(players)}
    return sorted(records, key=lambda r: (order.get(r.player, len(order)), _natural_key(Path(r.file).name)))


def run_study(
    data_dir: str | os.PathLike,
    out_dir: str | os.PathLike | None = None,
    *,
    config: dict | None = None,
    seed: int = 0,
    posterior: bool = True,
    method: str = "varpro",
    components: int = 3,
    min_trials: int = MIN_TRIALS,
    n_splits: int = 5,
    figures: bool = True,
    baselines: bool = True,
    features: str = DEFAULT_FEATURES,
    outlier_rule: str = "calibrated",
    outlier_rate: float = OUTLIER_RATE,
    log=None,
    unknown: str | os.PathLike | None = None,
    execution: Execution | Mapping[str, Any] | None = None,
    **legacy,
) -> PuttingStudy:
    """Run a player study (see the module docstring) and, with ``out_dir``, write it.

    The steps: the trials' fits (:func:`study_jobs`, :func:`puttstat.trials.fit_trial`), the usable trials
    (:func:`usable_trials`), the outlier flags and signatures (:func:`trial_signatures`),
    training and evaluation (:func:`train_and_evaluate`) and the outputs (:func:`write_study`).

    Parameters
    ----------
    data_dir : path
        The study folder.
    out_dir : path, optional
        ``MODEL_DIR``; written atomically. It is also the checkpoint of the trial fits
        (:class:`swarmfit.runner.Checkpoint`: ``checkpoint.json``, ``units/``): each fit is
        saved as it finishes, so a study interrupted (Ctrl-C, a kill) and rerun with the same
        arguments fits only the missing trials and ends with the same files; a folder holding
        the fits of other data or settings is refused unless ``force``. Options used only
        after the fits (outlier rule and rate, folds, baselines, figures) reuse the saved
        fits. A study that fails on its input removes the folder it created.
    config : dict, optional
        Study config (:func:`puttstat.trials.load_config`); needed for videos.
    seed : int
        Study seed: per-trial seeds, cross-validation folds.
    posterior : bool
        Fit every trial's posterior (:func:`puttstat.posterior.stroke_posterior`) and
        take the feature covariance from it; False uses the Laplace approximation.
    execution : swarmfit.execution.Execution, mapping or None
        Where the trial fits run (default :data:`puttstat.trials.FIT_EXECUTION`: two worker
        processes, in this process for one worker; a Dask ``scheduler`` address, default a
        LocalCluster of ``workers``); the results do not depend on it. ``force`` discards fits
        saved in ``out_dir`` by another study; ``progress`` is a bar of the fits on stderr
        (None: only when stderr is a terminal). The fits are saved in ``out_dir``, so
        ``execution.checkpoint`` must be None or ``out_dir``.
    method, components : str, int
        The fit method and the number of sinusoids per stroke.
    min_trials : int
        Usable trials a player needs (at least 4 with the baselines).
    n_splits : int
        Cross-validation folds of the evaluation.
    figures : bool
        Draw the figures into ``out_dir``.
    baselines : bool
        Evaluate the scikit-learn baselines beside the model.
    features : {"both", "phases", "params"}
        The attribution model's features (:func:`puttstat.attribution.features.feature_set`).
    outlier_rule : {"calibrated", "paper"}
        The rule whose inliers make the signatures
        (:func:`puttstat.signature.calibrated_outliers` or the paper's
        :func:`puttstat.signature.paper_outliers`); both are recorded in ``fits.csv`` and
        ``evaluation.json``.
    outlier_rate : float
        False-flag rate of the calibrated rule (share of clean trials flagged).
    log : callable, optional
        Called with one line per excluded trial (and when resuming).

    unknown : path, optional
        A folder of strokes of players the study never trains on (a sub-folder of
        ``data_dir`` is left out of the training): ``evaluation.json`` gets
        ``unknown_players``, the share of their strokes flagged unknown against the share
        of held-out known strokes flagged, for ours and the pooled Mahalanobis baseline
        (:func:`unknown_evaluation`).
    **legacy
        Deprecated (one release): ``workers``, ``executor``, ``scheduler``, ``force``, ``progress``,
        the fields of ``execution``.

    Returns
    -------
    PuttingStudy
    """
    execution = _study_execution(execution, out_dir, legacy)
    seed, _ = make_rng(seed)
    _check_outlier_options(outlier_rule, outlier_rate)
    t0 = time.perf_counter()
    names = feature_set(features, components)
    players = discover_study(data_dir, exclude=() if unknown is None else (unknown,))
    if unknown is not None:
        check_unknown_apart(data_dir, unknown)
    strangers = None if unknown is None else discover_unknown(unknown)
    links = dangling_links(data_dir, exclude=() if unknown is None else (unknown,))
    stranger_links = [] if unknown is None else dangling_links(unknown, unknown=True)
    check_no_duplicate_trials([f for group in (players, strangers or {}) for files in group.values()
                               for f in files])
    jobs = study_jobs(players, seed=seed, posterior=posterior, config=config, method=method,
                      components=components, names=names, unknown=strangers)
    n_known = sum(len(v) for v in players.values())
    new_folder = out_dir is not None and not Path(out_dir).exists()
    records, checkpoint = _fit_study_trials(jobs, out_dir, seed, execution, log=log)
    t_fit = time.perf_counter() - t0
    try:
        if baselines:
            min_trials = max(min_trials, MIN_TRIALS_BASELINES)
        usable, excluded = usable_trials(_in_study_order(records[:n_known] + links, list(players)), list(players),
                                         data_dir, min_trials=min_trials, log=log)
        check_distinct_strokes(usable, data_dir, min_trials=min_trials)
        fps = study_frame_rate(usable, data_dir)
        signatures = trial_signatures(usable, fps, outlier_rule, outlier_rate, seed)
        t1 = time.perf_counter()
        setup = _Training(names, seed, n_splits, baselines, method, components, posterior, config, str(data_dir))
        model, evaluation = train_and_evaluate(usable, excluded, signatures, fps, setup, outlier_rule, outlier_rate)
        if unknown is not None:
            evaluation["unknown_players"] = unknown_evaluation(model, usable, records[n_known:] + stranger_links,
                                                               setup, unknown, log)
        timings = {"fit_s": t_fit, "train_evaluate_s": time.perf_counter() - t1}
        settings = {"data_dir": str(data_dir), "seed": int(seed), "workers": execution.workers, "method": method,
                    "components": int(components), "posterior": bool(posterior), "min_trials": int(min_trials),
                    "n_splits": int(n_splits), "features": features, "outlier_rule": outlier_rule,
                    "outlier_rate": float(outlier_rate), "detect_config": config,
                    **({} if unknown is None else {"unknown": str(unknown)})}
        rows = [r for p in usable for r in usable[p]]
        result = PuttingStudy(rows, excluded, signatures, model, evaluation, timings=timings, settings=settings)
        if out_dir is not None:
            result.out_dir = write_study(result, out_dir, components=components, figures=figures,
                                         checkpoint=checkpoint, force=execution.force)
        timings["total_s"] = time.perf_counter() - t0
        return result
    except UserInputError:
        if new_folder:  # bad input found after the fits (too few usable trials): leave nothing behind
            shutil.rmtree(out_dir, ignore_errors=True)
        raise


def write_study(result: PuttingStudy, out_dir, *, components: int = 3, figures: bool = True,
                checkpoint: Checkpoint | None = None, force: bool = False) -> Path:
    """Write ``fits.csv``, ``signatures.csv``, ``evaluation.json``, ``model.json``,
    ``trials.npz``, ``run.json`` and the figures into ``out_dir`` atomically (keeping the
    trial fits of ``checkpoint``, the folder's own, in the new version).

    Parameters
    ----------
    result : PuttingStudy
    out_dir : path
        Replaced atomically.
    components : int
        Sinusoids per stroke.
    figures : bool
        Draw the figures.
    checkpoint : swarmfit.runner.Checkpoint, optional
        The trial fits saved in ``out_dir`` (kept in the new version).
    force : bool
        ``out_dir`` may hold files this toolkit did not write (they are kept; see
        :func:`swarmfit.io.atomic_dir`).

    Returns
    -------
    Path
        ``out_dir``.
    """
    fits = _fits_table(result.fits, components)
    table = signature_table(result.signatures)
    with atomic_dir(out_dir, force=force) as tmp:
        fits.rename(columns=written_name).to_csv(tmp / "fits.csv", index=False)   # units in the names
        table.rename(columns=written_name).to_csv(tmp / "signatures.csv", index=False)   # and here
        write_json_atomic(tmp / "evaluation.json", result.evaluation)
        write_json_atomic(tmp / "model.json", result.model.to_json())
        write_trial_arrays(tmp / TRIALS_FILE, result.fits)
        write_json_atomic(tmp / RUN_FILE, run_metadata(result.settings, result.timings))
        if figures:
            (tmp / "figures").mkdir()
            _figures(result, tmp / "figures", components)
        if checkpoint is not None:
            checkpoint.copy_into(tmp)
    return Path(out_dir)


def _figures(result: PuttingStudy, folder: Path, components: int) -> None:
    import matplotlib  # heavy: only when a study draws its figures

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse as EllipsePatch

    by_player: dict[str, list[TrialRecord]] = {}
    for r in result.fits:
        by_player.setdefault(r.player, []).append(r)
    colours = plt.get_cmap("tab10")
    pairs = ellipse_pairs(components)
    for k in range(components):
        fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
        for j, ax in enumerate(axes):
            (xn, yn), (kk, ix, iy) = pairs[2 * k + j]
            for ci, sig in enumerate(result.signatures):
                rows = by_player[sig.player]
                P = np.array([r.params for r in rows]).reshape(len(rows), -1, 3)
                col = colours(ci % 10)
                out = sig.outliers
                ax.scatter(P[~out, kk, ix], P[~out, kk, iy], s=12, color=col, label=sig.player)
                ax.scatter(P[out, kk, ix], P[out, kk, iy], s=28, color=col, marker="x")
                e = sig.flags.ellipses[2 * k + j]
                ax.add_patch(EllipsePatch(e.centre, 2 * e.semi_axes[0], 2 * e.semi_axes[1], fill=False,
                                          color=col, lw=1.5))
            ax.set_xlabel(xn)
            ax.set_ylabel(yn)
            ax.set_title(f"sinusoid {k + 1}: {xn} vs {yn} (paper's 1-sd ellipses; x = outlier, "
                         f"{result.signatures[0].rule} rule)",
                         fontsize=9)
        axes[0].legend(fontsize=7, ncol=2)
        fig.tight_layout()
        fig.savefig(folder / f"ellipses_sinusoid{k + 1}.png", dpi=90)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for ci, sig in enumerate(result.signatures):
        ax.plot(sig.t, sig.curve, color=colours(ci % 10), label=f"{sig.player} ({sig.n_inliers} inliers)")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("frame")
    ax.set_ylabel("x (cm)")
    ax.set_title("average putter trajectory per player (inliers; golf paper Fig. 14)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(folder / "average_trajectories.png", dpi=90)
    plt.close(fig)


def stderr_log(message: str) -> None:
    """Print a study's note on stderr (``puttstat study: ...``).

    Parameters
    ----------
    message : str
    """
    print(f"puttstat study: {message}", file=sys.stderr)


def __getattr__(name: str):
    """``StudyResult``, the old name of :class:`PuttingStudy` (swarmfit has its own
    :class:`swarmfit.study.StudyResult`): kept for one release, with a DeprecationWarning."""
    if name == "StudyResult":
        import warnings

        warnings.warn("puttstat.study.StudyResult is deprecated (kept for one release): use "
                      "puttstat.study.PuttingStudy", DeprecationWarning, stacklevel=2)
        return PuttingStudy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
