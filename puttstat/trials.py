"""A study's trials: the study folder's layout (:func:`discover_study`), reading a trial
(:func:`load_trial`: a cloud CSV or a video's first stroke), and fitting it into a
:class:`TrialRecord` (:func:`fit_trial`: point fit, posterior or Laplace uncertainty,
phases, attribution features), one by one or many at once on the shared runner
(:func:`fit_trials`, :func:`featurize_files`). The layout and the config are described
in :mod:`puttstat.study`.

Examples
--------
>>> r = TrialRecord("P1", "trial01", "P1/trial01.csv", error="no stroke found")
>>> r.ok
False
"""
from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.io import read_json
from swarmfit.rng import spawn_seeds
from swarmfit.runner import Checkpoint, Unit, run_units, safe_key

from .attribution.features import feature_set, stroke_features
from .cloud import Cloud, check_px_per_cm, read_cloud
from .fit import START_MODES, fit_stroke
from .model import DEFAULT_FPS, check_fps
from .segmentation import find_strokes, stroke_cloud
from .study_archive import trial_arrays

__all__ = [
    "CLOUD_SUFFIXES",
    "VIDEO_SUFFIXES",
    "POSTERIOR_MAX_STEPS",
    "POSTERIOR_DRAWS",
    "DEFAULT_FEATURES",
    "FIT_EXECUTION",
    "POSTERIOR_STATS",
    "TrialJob",
    "TrialRecord",
    "discover_study",
    "discover_unknown",
    "load_config",
    "load_trial",
    "fit_trial",
    "trial_units",
    "fit_trials",
    "featurize_files",
]


CLOUD_SUFFIXES = (".csv",)


VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")


#: per-trial posterior budget in a study (sampler steps, kept draws): a step budget, not a
#: time budget, so results do not depend on the machine's load or the executor; the
#: feature covariance needs a few hundred draws, not the 2000 of a single-stroke report
POSTERIOR_MAX_STEPS = 5000


POSTERIOR_DRAWS = 800


#: the attribution model's default feature set (:func:`puttstat.attribution.features.feature_set`)
DEFAULT_FEATURES = "phases"
#: where a study's trial fits run unless told: two worker processes (in this process for one
#: job or one worker), no progress bar
FIT_EXECUTION = Execution(executor="processes", workers=2, progress=False)


def _natural_key(name: str):
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", name)]


def _trial_files(folder: Path) -> list[Path]:
    files = [f for f in folder.iterdir() if f.is_file() and not f.name.startswith(".")
             and f.suffix.lower() in CLOUD_SUFFIXES + VIDEO_SUFFIXES]
    return sorted(files, key=lambda p: _natural_key(p.name))


def discover_study(data_dir: str | os.PathLike, exclude: Sequence[str | os.PathLike] = ()) -> dict[str, list[Path]]:
    """``{player: [trial files]}`` of a study folder (see the module docstring).

    Parameters
    ----------
    data_dir : path
        The study folder.
    exclude : sequence of path
        Sub-folders left out (e.g. the unknown players' folder of ``puttstat study --unknown``).

    Returns
    -------
    dict
        Player (sub-folder name, natural order) -> trial files (natural name order).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for p in ("P2", "P1"):
    ...     (d / p).mkdir(); _ = (d / p / "t10.csv").write_text(""); _ = (d / p / "t2.csv").write_text("")
    >>> {k: [f.name for f in v] for k, v in discover_study(d).items()}
    {'P1': ['t2.csv', 't10.csv'], 'P2': ['t2.csv', 't10.csv']}
    """
    data_dir = Path(data_dir)
    if not data_dir.exists():
        raise InputFileNotFound(f"{data_dir}: no such study folder")
    if not data_dir.is_dir():
        raise UserInputError(f"{data_dir}: not a folder (a study folder holds one sub-folder per player)")
    players: dict[str, list[Path]] = {}
    left_out = {Path(p).resolve() for p in exclude}
    for sub in sorted(data_dir.iterdir(), key=lambda p: _natural_key(p.name)):
        if not sub.is_dir() or sub.name.startswith(".") or (sub / "model.json").exists() \
                or sub.resolve() in left_out:
            continue
        players[sub.name] = _trial_files(sub)
    if not any(players.values()):
        raise UserInputError(f"{data_dir}: empty study folder (expected one sub-folder per player holding "
                             f"trial clouds {CLOUD_SUFFIXES} or videos)")
    return players


def discover_unknown(folder: str | os.PathLike) -> dict[str, list[Path]]:
    """Strokes of players a study never trains on (``puttstat study --unknown FOLDER``): the
    trial files in ``folder`` (labelled with its name) and in its sub-folders (one per
    unknown player, labelled with theirs).

    Parameters
    ----------
    folder : path

    Returns
    -------
    dict
        Label -> stroke files (natural name order).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "P7"
    >>> d.mkdir(); _ = (d / "s1.csv").write_text("")
    >>> {k: [f.name for f in v] for k, v in discover_unknown(d).items()}
    {'P7': ['s1.csv']}
    """
    folder = Path(folder)
    if not folder.exists():
        raise InputFileNotFound(f"{folder}: no such folder of unknown players' strokes")
    if not folder.is_dir():
        raise UserInputError(f"{folder}: not a folder (--unknown takes a folder of stroke files)")
    found = {folder.name: _trial_files(folder)}
    for sub in sorted(folder.iterdir(), key=lambda p: _natural_key(p.name)):
        if sub.is_dir() and not sub.name.startswith("."):
            found[sub.name] = _trial_files(sub)
    found = {k: v for k, v in found.items() if v}
    if not found:
        raise UserInputError(f"{folder}: no stroke files of unknown players (expected clouds {CLOUD_SUFFIXES} "
                             "or videos in the folder or its sub-folders)")
    return found

def load_config(path: str | os.PathLike | None) -> dict | None:
    """Read a study config (JSON, see the module docstring); ``None`` stays ``None``.

    Parameters
    ----------
    path : path or None

    Returns
    -------
    dict or None
    """
    if path is None:
        return None
    cfg = read_json(path, "config file")
    if not isinstance(cfg, dict):
        raise UserInputError(f"{path}: config must be a JSON object")
    if "fps" in cfg:
        check_fps(cfg["fps"], f"{path}: fps")
    if "px_per_cm" in cfg:
        check_px_per_cm(cfg["px_per_cm"], f"{path}: px_per_cm")
    if cfg.get("start", "error") not in START_MODES:
        raise UserInputError(f"{path}: start: expected one of {', '.join(START_MODES)}, got {cfg['start']!r}")
    return cfg


def load_trial(path: str | os.PathLike, config: dict | None = None, *, default_fps: float = DEFAULT_FPS):
    """A trial as a :class:`puttstat.cloud.Cloud`: a cloud CSV, or a video detected with
    ``config`` (its first stroke).

    The frame rate is the file's (a cloud's ``# fps:`` line, a video's container rate); the
    config's ``fps``, when given, must agree with a cloud's and overrides a video's; a file
    without one is read at the config's ``fps``, else ``default_fps``.

    Parameters
    ----------
    path : path
        A cloud CSV or a video.
    config : dict, optional
        The study config (:func:`load_config`; ``fps``, and ``detect``/``px_per_cm`` for videos).
    default_fps : float
        The frame rate of a cloud without a ``# fps:`` line when the config has no ``fps``
        (``puttstat attribute``: the study's).

    Returns
    -------
    puttstat.cloud.Cloud
    """
    path = Path(path)
    fps = (config or {}).get("fps")
    if path.suffix.lower() in CLOUD_SUFFIXES:
        return read_cloud(path, fps=fps, default_fps=default_fps)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise UserInputError(f"{path}: not a cloud CSV or a video ({', '.join(CLOUD_SUFFIXES + VIDEO_SUFFIXES)})")
    if not config or "detect" not in config or "px_per_cm" not in config:
        raise UserInputError(f"{path}: a video needs a config with 'detect' settings and 'px_per_cm' (--config)")
    from .detect import DetectorSettings, detect_video  # videos only: it imports scipy.ndimage (~1 s)

    det = dict(config["detect"])
    try:
        settings = DetectorSettings(roi=tuple(det["roi"]), rgb_min=tuple(det["rgb_min"]),
                                    rgb_max=tuple(det["rgb_max"]), min_area=int(det.get("min_area", 8)))
    except (KeyError, TypeError) as exc:
        raise UserInputError(f"config: detect: missing or bad field ({exc})") from None
    track = detect_video(path, settings, fps=fps)
    strokes = find_strokes(track.x_px, fps=track.fps)
    if not strokes:
        raise UserInputError(f"{path}: no putting stroke found in the recording")
    scale = check_px_per_cm(config["px_per_cm"], "config: px_per_cm")
    cols = stroke_cloud(track.x_px, strokes[0], scale, fps=track.fps)
    keep = np.isfinite(cols["x_cm"])
    return Cloud(frame=cols["frame"][keep], x_cm=cols["x_cm"][keep], fps=track.fps, path=path)


@dataclass
class TrialJob:
    """One trial to fit (picklable: it crosses process boundaries).

    Attributes
    ----------
    player, trial, path : str
        Who, which trial, and its file.
    seed : int
        The trial's own seed (fit, posterior and feature covariance seeds are spawned from it).
    posterior : bool
        Sample the posterior (else the Laplace approximation).
    config : dict or None
        The study config.
    method : str
        Fit method.
    components : int
        Sinusoids per stroke.
    features : tuple of str
        The attribution features (empty: the default set).
    """

    player: str
    trial: str
    path: str
    seed: int
    posterior: bool = True
    config: dict | None = None
    method: str = "varpro"
    components: int = 3
    features: tuple = ()


#: posterior diagnostics of a trial, in the order of their ``fits.csv`` columns
POSTERIOR_STATS = ("sigma", "tau", "converged", "acceptance", "ess")


@dataclass
class TrialRecord:
    """One trial of a study: where it came from, its fit, its features and (set by the
    signature step, :func:`trial_signatures`) its outlier flags.

    A trial that could not be used has ``ok`` False and ``error`` saying why; its fit
    fields keep their defaults. Picklable (it crosses process boundaries).

    Attributes
    ----------
    player, trial, file : str
        Who, which trial, and its file.
    ok : bool
        The trial was fitted.
    error : str
        Why not (one line).
    params : list of float
        Fitted canonical parameters (flat, ``3K``).
    mse : float
    n_points : int
    last_frame : float
        Last fitted frame (the stroke's window).
    fps : float
    phases : dict
        Phase quantities of the fit (:func:`puttstat.phases.stroke_phases`).
    features : list of float
        Attribution features.
    feature_cov : list of list of float
        Their covariance (posterior or Laplace).
    feature_names : list of str
    time_s : float
        Wall time of the trial's work.
    mirrored : bool
        The track was mirrored before the fit.
    frame_shift : int
        Frames the cloud was shifted by (``start: auto``).
    arrays : dict
        Fitted points and thinned draws for reports (:func:`puttstat.study_archive.trial_arrays`).
    posterior_stats : dict
        Posterior diagnostics (:data:`POSTERIOR_STATS`; empty without a posterior).
    n_outside, outlier_paper, robust_d2, outlier_calibrated, outlier
        Outlier flags: ellipses outside and the paper's flag, robust distance and the
        calibrated flag, and the flag of the applied rule.

    Examples
    --------
    >>> r = TrialRecord("P1", "trial01", "P1/trial01.csv", error="no stroke found")
    >>> r.ok, r.exclusion()["reason"]
    (False, 'no stroke found')
    """

    player: str
    trial: str
    file: str
    ok: bool = False
    error: str = ""
    params: list = field(default_factory=list)
    mse: float = math.nan
    n_points: int = 0
    last_frame: float = math.nan
    fps: float = DEFAULT_FPS
    phases: dict = field(default_factory=dict)
    features: list = field(default_factory=list)
    feature_cov: list = field(default_factory=list)
    feature_names: list = field(default_factory=list)
    time_s: float = 0.0
    mirrored: bool = False
    frame_shift: int = 0
    arrays: dict = field(default_factory=dict)
    #: posterior diagnostics (:data:`POSTERIOR_STATS`; empty without a posterior)
    posterior_stats: dict = field(default_factory=dict)
    # outlier flags (set by :func:`trial_signatures`)
    n_outside: int = 0
    outlier_paper: bool = False
    robust_d2: float = math.nan
    outlier_calibrated: bool = False
    outlier: bool = False

    def exclusion(self) -> dict:
        """The JSON-ready entry of an excluded trial (``evaluation.json``, ``excluded``).

        Returns
        -------
        dict
            ``player, trial, file, reason``.
        """
        return {"player": self.player, "trial": self.trial, "file": self.file, "reason": self.error}


def _posterior_stats(post) -> dict:
    stats = {"acceptance": float(post.acceptance), "ess": float(post.ess)}
    for key in ("sigma", "tau", "converged"):
        val = getattr(post, key, None)
        if val is not None:
            stats[key] = val if isinstance(val, bool) else float(np.max(np.asarray(val, dtype=float)))
    return stats


def fit_trial(job: TrialJob) -> TrialRecord:
    """Fit one trial (point fit, posterior or Laplace uncertainty, phases, features).

    Parameters
    ----------
    job : TrialJob

    Returns
    -------
    TrialRecord
        ``ok`` False with ``error`` for an unusable trial.
    """
    s_fit, s_post, s_cov = spawn_seeds(job.seed, 3)
    rec = TrialRecord(job.player, job.trial, job.path)
    t0 = time.perf_counter()
    try:
        cloud = load_trial(job.path, job.config)
        fit = fit_stroke(cloud, method=job.method, components=job.components, seed=s_fit,
                         start=(job.config or {}).get("start", "error"))
        post = None
        if job.posterior:
            from .posterior import stroke_posterior  # it imports pandas (through swarmfit.posterior)

            post = stroke_posterior(fit, seed=s_post, max_time=None, max_steps=POSTERIOR_MAX_STEPS,
                                    max_draws=POSTERIOR_DRAWS)
        names = list(job.features) or feature_set(DEFAULT_FEATURES, job.components)
        feats, cov = stroke_features(fit, posterior=post, seed=s_cov, names=names)
    except UserInputError as exc:
        rec.error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return rec
    rec.ok = True
    rec.params = np.asarray(fit.x, dtype=float).tolist()
    rec.mse, rec.n_points = float(fit.mse), int(len(fit.frames))
    rec.last_frame, rec.fps = float(np.asarray(fit.frames)[-1]), float(fit.fps)
    rec.phases = {k: float(v) for k, v in fit.phases.items()}
    rec.features, rec.feature_cov, rec.feature_names = feats.tolist(), cov.tolist(), names
    rec.time_s = time.perf_counter() - t0
    rec.mirrored, rec.frame_shift = bool(fit.mirrored), int(fit.frame_shift)
    rec.arrays = trial_arrays(fit, post)
    if post is not None:
        rec.posterior_stats = _posterior_stats(post)
    return rec


def trial_units(jobs: Sequence[TrialJob]) -> list[Unit]:
    """The trials as units of :func:`swarmfit.runner.run_units` (``fit_trial(job)``), keyed
    ``PLAYER.TRIAL`` (with the index when two trials of a player share a name).

    Parameters
    ----------
    jobs : sequence of TrialJob

    Returns
    -------
    list of swarmfit.runner.Unit
    """
    keys = [safe_key(f"{j.player}.{j.trial}" if j.player else j.trial) for j in jobs]
    if len(set(keys)) < len(keys):
        keys = [f"{i:04d}-{k}" for i, k in enumerate(keys)]
    return [Unit(k, (j,)) for k, j in zip(keys, jobs)]


def fit_trials(jobs: Sequence[TrialJob], workers: int | None = None, executor: str | None = None, scheduler=None,
               checkpoint: Checkpoint | None = None, progress=None, *,
               execution: Execution | Mapping[str, Any] | None = None) -> list[TrialRecord]:
    """Fit the jobs on the shared runner (:func:`swarmfit.runner.run_units`): in this
    process, in worker processes or on Dask; results in the order of ``jobs`` whatever the executor.

    Parameters
    ----------
    jobs : sequence of TrialJob
    workers, executor, scheduler, progress
        Deprecated (one release): the fields of ``execution``.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Finished trials are loaded from it and new ones saved in it.
    execution : swarmfit.execution.Execution, mapping or None
        Where the fits run (default: :data:`FIT_EXECUTION`, two worker processes, no
        progress bar); worker processes only when there are several jobs and more than one
        worker (else in this process).

    Returns
    -------
    list of TrialRecord
    """
    execution = execution_from_legacy("fit_trials", execution, default=FIT_EXECUTION, workers=workers,
                                      executor=executor, scheduler=scheduler, progress=progress)
    n_workers = execution.workers or os.cpu_count() or 1
    if execution.executor == "processes" and (n_workers <= 1 or len(jobs) <= 1):
        execution = execution.replace(executor="serial")
    return run_units(fit_trial, trial_units(jobs), execution=execution, checkpoint=checkpoint, desc="trial fits",
                     chunk_size=1)


def featurize_files(paths: Sequence[str | os.PathLike], *, seed: int = 0, posterior: bool = False,
                    workers: int | None = None, config: dict | None = None, method: str = "varpro",
                    components: int = 3, features: Sequence[str] = (),
                    execution: Execution | Mapping[str, Any] | None = None) -> list[TrialRecord]:
    """Fit many stroke files, seeded per file like a study's trials.

    Parameters
    ----------
    paths : sequence of path
        Cloud CSVs or videos.
    seed : int
        Seeds of the files: ``spawn_seeds(seed, len(paths))``.
    posterior : bool
        Sample posteriors (else Laplace).
    workers : int, optional
        Deprecated (one release): ``execution=Execution(workers=...)``.
    config : dict, optional
        Study config (videos).
    method, components : str, int
        Fit method and sinusoids per stroke.
    features : sequence of str
        Attribution features (empty: the default set).
    execution : swarmfit.execution.Execution, mapping or None
        Where the fits run (default: :data:`FIT_EXECUTION`; see :func:`fit_trials`).

    Returns
    -------
    list of TrialRecord
        In the order of ``paths`` (``features``, ``feature_cov``, ``ok``/``error``, ...).
    """
    seeds = spawn_seeds(int(seed), len(paths))
    jobs = [TrialJob("", Path(p).stem, str(p), s, posterior, config, method, components, tuple(features))
            for p, s in zip(paths, seeds)]
    return fit_trials(jobs, execution=execution_from_legacy("featurize_files", execution, default=FIT_EXECUTION,
                                                            workers=workers))
