"""Fit the golf paper's K-sinusoid model to one stroke's point cloud (golf paper, Sect. 6 and 6.1).

:func:`fit_stroke` takes any :mod:`swarmfit` method; the default, ``"varpro"``, searches
only the K frequencies (for fixed frequencies the amplitudes and phases follow by linear
least squares, the amplitude bound kept exactly) and finishes in all 3K parameters.
:func:`prepare_cloud` checks every cloud first, so ``puttstat fit``, ``study`` and
``attribute`` check alike: a position beyond :data:`MAX_POSITION_CM` from address is refused
(millimetres?), a first frame later than :data:`START_TOLERANCE_S` is refused unless
``start="auto"`` shifts it, and a mirrored track is fitted as ``x -> -x`` and reported
``mirrored``. The result is a :class:`StrokeFit`. Design notes: ``docs/puttstat.md``
(Fitting a stroke).

Examples
--------
>>> import numpy as np
>>> from puttstat.synth.players import player_params, synth_stroke
>>> cloud, truth = synth_stroke(player_params("P3"), np.random.default_rng(0))
>>> fit = fit_stroke(cloud, seed=1)
>>> fit.params.shape, fit.mse < 1.2, fit.method
((3, 3), True, 'varpro')
>>> sorted(fit.to_json_dict())
['components', 'file', 'fit_time_s', 'frame_shift', 'method', 'mirrored', 'mse', 'nfev', 'params', 'phases']
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.result import Result
from swarmfit.rng import child_seed

from . import model
from .cloud import agree_fps, read_cloud
from .phases import PHASE_NAMES, phase_output_name, stroke_phases

__all__ = ["StrokeFit", "fit_stroke", "reference_mse", "DEFAULT_METHOD", "DEFAULT_FALLBACK_EVALS",
           "cloud_arrays", "PreparedCloud", "prepare_cloud", "prepared_notes", "is_mirrored", "MAX_POSITION_CM",
           "START_TOLERANCE_S", "START_MODES"]

#: the default method (fast and reliable; see the module docstring)
DEFAULT_METHOD = "varpro"
#: evaluation budget for other methods when no stop rule is given (MSE of 3K parameters)
DEFAULT_FALLBACK_EVALS = 20_000
#: a position farther than this from address (cm) cannot be a putt measured in cm
MAX_POSITION_CM = 100.0
#: a cloud whose first frame is later than this (seconds) does not start at address
START_TOLERANCE_S = 0.05
#: what :func:`prepare_cloud` does with a late first frame: refuse it, or shift it to 0
START_MODES = ("error", "auto")


@dataclass
class StrokeFit:
    """One stroke's fit.

    Attributes
    ----------
    params : ndarray, shape (K, 3)
        Canonical parameters, one row ``(a, b, c)`` per sinusoid.
    x : ndarray, shape (3K,)
        The same, flat (``a1, b1, c1, a2, ...``).
    mse : float
        Mean squared error (cm^2) at ``x``.
    nfev : int
        Objective evaluations used.
    time_s : float
        Wall time of the fit (optimiser and phases).
    method, components, seed, stop_reason
        As run (``seed`` is the integer seed the run used).
    phases : dict
        :data:`puttstat.phases.PHASE_NAMES` -> float.
    result : swarmfit.result.Result
    frames, x_cm : ndarray
        The fitted points.
    fps : float
    file : str
        The cloud's file (or name) for messages and JSON.
    mirrored : bool
        The cloud moved towards positive x first and was fitted mirrored (``x_cm`` holds
        the mirrored track; see :func:`prepare_cloud`).
    frame_shift : int
        Frames subtracted from the cloud's frames (``start="auto"``); 0 otherwise.
    """

    params: np.ndarray
    x: np.ndarray
    mse: float
    nfev: int
    time_s: float
    method: str
    components: int
    seed: int
    stop_reason: str
    phases: dict
    result: Result
    frames: np.ndarray
    x_cm: np.ndarray
    fps: float
    file: str = ""
    extra: dict = field(default_factory=dict)
    mirrored: bool = False
    frame_shift: int = 0

    def curve(self, t) -> np.ndarray:
        """The fitted curve at frames ``t``.

        Parameters
        ----------
        t : array_like
            Frames.

        Returns
        -------
        ndarray
            Position in cm, same shape as ``t``.
        """
        return model.curve(self.x, np.asarray(t, dtype=float))

    def report(self, posterior=None) -> str:
        """The plain-text report of the fit (:func:`swarmfit.fit_report.fit_report`: values,
        standard errors and 90 % intervals from the Jacobian at the optimum, correlations), and
        of its ``posterior`` when given (a :class:`swarmfit.posterior.Posterior`).

        Parameters
        ----------
        posterior : swarmfit.posterior.Posterior, optional
            The stroke's posterior (``stroke_posterior(fit).posterior``).

        Returns
        -------
        str
        """
        import dataclasses

        from swarmfit.fit_report import fit_report

        problem = model.stroke_problem(self.frames, self.x_cm, self.components, fps=self.fps)
        names = list(model.param_names(self.components))
        text = fit_report(dataclasses.replace(self.result, x=np.asarray(self.x, dtype=float), names=names),
                          problem)
        return text if posterior is None else text + "\n" + fit_report(posterior)

    def to_json_dict(self) -> dict[str, Any]:
        """The ``puttstat fit --json`` object: ``file, method, components, params, mse,
        nfev, fit_time_s`` (the fit's compute time), ``phases`` (named with their units:
        :data:`puttstat.phases.PHASE_OUTPUT_NAMES`), ``mirrored, frame_shift`` (plain floats, no NaN).

        Returns
        -------
        dict
        """
        return {
            "file": self.file,
            "method": self.method,
            "components": int(self.components),
            "params": [{"a": float(a), "b": float(b), "c": float(c)} for a, b, c in self.params],
            "mse": float(self.mse),
            "nfev": int(self.nfev),
            "fit_time_s": float(self.time_s),
            "phases": {phase_output_name(k): float(self.phases[k]) for k in PHASE_NAMES},
            "mirrored": bool(self.mirrored),
            "frame_shift": int(self.frame_shift),
        }

    def notes(self) -> list[str]:
        """What :func:`prepare_cloud` changed, one sentence each (for the text output).

        Returns
        -------
        list of str
            Empty when the cloud was fitted as given.
        """
        return prepared_notes(self.mirrored, self.frame_shift)


@dataclass
class PreparedCloud:
    """A cloud as fitted: ``frames`` from address, ``x_cm`` backswing negative.

    Attributes
    ----------
    frames : ndarray
        Frame numbers, 0 at address.
    x_cm : ndarray
        Positions in cm, the backswing negative.
    mirrored : bool
        The track was mirrored (``x -> -x``).
    frame_shift : int
        Frames subtracted (``start="auto"``), 0 otherwise.
    """

    frames: np.ndarray
    x_cm: np.ndarray
    mirrored: bool
    frame_shift: int


def prepared_notes(mirrored: bool, frame_shift: int) -> list[str]:
    """The sentences the CLIs print for a mirrored or shifted cloud.

    Parameters
    ----------
    mirrored : bool
        The cloud was mirrored.
    frame_shift : int
        Frames the cloud was shifted by.

    Returns
    -------
    list of str
    """
    notes = []
    if frame_shift:
        notes.append(f"frames shifted by {-frame_shift:+d} (--start auto): frame {frame_shift} is frame 0")
    if mirrored:
        notes.append("mirrored: the backswing goes towards +x; fitted the mirrored track (x -> -x)")
    return notes


def _check_units(x: np.ndarray, label: str) -> None:
    i = int(np.argmax(np.abs(x)))
    if abs(x[i]) > MAX_POSITION_CM:
        raise UserInputError(
            f"{label}: x_cm reaches {x[i]:g} cm (point {i + 1}), but a putt stays within "
            f"{MAX_POSITION_CM:g} cm of address: is the track in millimetres (divide by 10) or "
            f"pixels? x_cm must be centimetres relative to the address position")


def _check_start(t: np.ndarray, fps: float, start: str, label: str) -> int:
    if start not in START_MODES:
        raise UserInputError(f"start: expected one of {', '.join(START_MODES)}, got {start!r}")
    first = int(round(t[0]))
    if 0 <= t[0] <= START_TOLERANCE_S * fps:
        return 0
    if start == "auto":
        return first
    raise UserInputError(
        f"{label}: the cloud starts at frame {first}, but frame 0 must be the address (the last "
        f"frame before the backswing) and the fit starts there; renumber the frames from the "
        f"address, or use --start auto to shift them so that frame {first} becomes frame 0")


def _smooth(x: np.ndarray, half: int = 2) -> np.ndarray:
    """Running median over ``2 * half + 1`` points (a single outlier cannot set an extreme)."""
    if x.size <= 2 * half:
        return x
    pad = np.pad(x, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1)
    return np.median(windows, axis=1)


def is_mirrored(x_cm) -> bool:
    """Whether a track is a mirrored putt (backswing towards +x): its largest positive
    excursion (the backswing top) comes before its largest negative one (the finish),
    both are at least 10 % of the largest excursion, and the track ends on the negative
    side (its last quarter averages below 0: the follow-through). A track that fails any
    of these is taken as given (a forward press larger than the follow-through does not
    make a stroke mirrored).

    Parameters
    ----------
    x_cm : array_like
        A track in cm relative to address.

    Returns
    -------
    bool

    Examples
    --------
    >>> t = np.arange(200.0)
    >>> is_mirrored(-10 * np.sin(np.pi * t / 100)), is_mirrored(10 * np.sin(np.pi * t / 100))
    (False, True)
    """
    s = _smooth(np.asarray(x_cm, dtype=float))
    if s.size == 0:
        return False
    i_max, i_min = int(np.argmax(s)), int(np.argmin(s))
    floor = 0.1 * float(np.max(np.abs(s)))
    tail = s[-max(1, s.size // 4):]
    return bool(i_max < i_min and s[i_max] > floor and s[i_min] < -floor and tail.mean() < 0)


def prepare_cloud(frames, x_cm, *, fps: float = model.DEFAULT_FPS, start: str = "error",
                  label: str = "") -> PreparedCloud:
    """The checks every fit runs on a cloud from elsewhere (see the module docstring).

    Parameters
    ----------
    frames, x_cm : array_like
        The cloud (frames increasing; checked by :func:`puttstat.model.stroke_problem`).
    fps : float
        Frame rate (the start tolerance is :data:`START_TOLERANCE_S` seconds).
    start : {"error", "auto"}
        A cloud whose first frame is late: refuse it (default) or shift it to frame 0.
    label : str
        The file, for messages.

    Returns
    -------
    PreparedCloud
        The frames and positions to fit, ``mirrored`` and ``frame_shift``.

    Raises
    ------
    UserInputError
        Positions beyond :data:`MAX_POSITION_CM` (the unit), a late first frame with
        ``start="error"`` (says what frame 0 must be), a bad ``start``.

    Examples
    --------
    >>> t = np.arange(118.0, 318.0)
    >>> p = prepare_cloud(t, 10 * np.sin(np.pi * (t - 118) / 100), start="auto")
    >>> p.frame_shift, p.mirrored, float(p.frames[0]), float(p.x_cm[50])
    (118, True, 0.0, -10.0)
    """
    where = label or "cloud"
    t = np.asarray(frames, dtype=float)
    x = np.asarray(x_cm, dtype=float)
    if t.size == 0 or t.shape != x.shape or not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        return PreparedCloud(t, x, False, 0)          # stroke_problem names the defect
    _check_units(x, where)
    shift = _check_start(t, float(fps), start, where)
    mirrored = is_mirrored(x)
    return PreparedCloud(frames=t - shift if shift else t, x_cm=-x if mirrored else x,
                         mirrored=mirrored, frame_shift=shift)


def cloud_arrays(cloud, fps=None):
    """(frames, x_cm, fps, file) from a Cloud-like object, a path, or a (frames, x_cm) pair.

    Parameters
    ----------
    cloud : Cloud, path or (frames, x_cm)
        As :func:`fit_stroke` takes it.
    fps : float, optional
        Frame rate (default: the cloud's, else 210). A file's ``# fps:`` line, or a cloud read
        from one, must agree with it (:func:`puttstat.cloud.agree_fps`).

    Returns
    -------
    frames, x_cm : ndarray
        The points.
    fps : float
        The frame rate used.
    file : str
        The file (or name) for messages; empty for arrays.
    """
    if fps is not None:
        fps = model.check_fps(fps)
    if isinstance(cloud, (str, os.PathLike)):
        c = read_cloud(cloud, fps=fps)
        return c.frame, c.x_cm, float(c.fps), str(cloud)
    if isinstance(cloud, tuple) and len(cloud) == 2:
        frames, x_cm = cloud
        return np.asarray(frames), np.asarray(x_cm), float(fps or model.DEFAULT_FPS), ""
    if hasattr(cloud, "frame") and hasattr(cloud, "x_cm"):
        path = getattr(cloud, "path", None)
        label = str(path) if path is not None else str(getattr(cloud, "name", "") or "")
        c_fps = float(getattr(cloud, "fps", model.DEFAULT_FPS) or model.DEFAULT_FPS)
        if getattr(cloud, "fps_source", "") == "file":
            c_fps = agree_fps(c_fps, fps, label)
        return np.asarray(cloud.frame), np.asarray(cloud.x_cm), float(fps or c_fps), label
    raise UserInputError(f"cloud: expected a Cloud, a CSV path or (frames, x_cm), got {type(cloud).__name__}")


def fit_stroke(cloud, method: str = DEFAULT_METHOD, components: int = 3, seed=None,
               fps: float | None = None, max_evals: int | None = None,
               max_time: float | None = None, target: float | None = None,
               options: dict | None = None, start: str = "error") -> StrokeFit:
    """Fit ``components`` sinusoids to a stroke's cloud.

    Parameters
    ----------
    cloud : Cloud, path or (frames, x_cm)
        A :class:`puttstat.cloud.Cloud` (or any object with ``frame``, ``x_cm``, ``fps``),
        a cloud CSV path (read with :func:`puttstat.cloud.read_cloud`), or two arrays.
    method : str
        Any :func:`swarmfit.minimize` method; ``"varpro"`` by default.
    components : int
        K = 1..4 sinusoids.
    seed : int or Generator, optional
    fps : float, optional
        Frame rate (default: the cloud's, else 210). The frequency bounds scale with it
        (the paper's bounds are per frame at 210 fps: :func:`puttstat.model.bounds`), and
        ``time_s`` and ``impact_speed`` use it. A cloud file's own rate (its ``# fps:`` line)
        comes first: an ``fps`` that disagrees with it is an error naming both.
    max_evals, max_time, target : optional
        Stop rules passed to :func:`swarmfit.minimize`. Methods other than ``"varpro"``
        get ``max_evals = DEFAULT_FALLBACK_EVALS`` when none is given.
    options : dict, optional
        Method options.
    start : {"error", "auto"}
        A cloud that does not start at frame 0: refuse it (default) or shift it
        (:func:`prepare_cloud`, which also mirrors a cloud whose backswing is positive).

    Returns
    -------
    StrokeFit
        Canonical parameters, MSE, evaluations, Table 2 phases and the run's ``Result``.

    Raises
    ------
    UserInputError
        Too few points for the model, NaN/inf or non-increasing frames (message names
        the file and point), an unknown method or option, positions beyond 100 cm (the
        unit), a cloud that starts after frame 0 (without ``start="auto"``).
    puttstat.phases.PhaseError
        The fitted curve has no backswing or never returns to the address position.
    """
    t0 = time.perf_counter()
    frames, x_cm, fps_used, label = cloud_arrays(cloud, fps)
    prepared = prepare_cloud(frames, x_cm, fps=fps_used, start=start, label=label)
    frames, x_cm = prepared.frames, prepared.x_cm
    problem = model.stroke_problem(frames, x_cm, components, name=label, fps=fps_used)
    k = int(problem.extra["components"])
    if method != "varpro" and max_evals is None and max_time is None and target is None:
        max_evals = DEFAULT_FALLBACK_EVALS
    res = swarmfit.minimize(problem, method=method, seed=seed, max_evals=max_evals,
                            max_time=max_time, target=target, options=options)
    if res.x is None or not np.all(np.isfinite(res.x)):
        raise UserInputError(f"{label or 'cloud'}: the {method} fit produced no finite parameters "
                             f"(stop reason {res.stop_reason})")
    x = model.canonical(res.x)
    x = np.clip(x, problem.lower, problem.upper)
    mse = float(problem.fun(x[None, :])[0])
    if not math.isfinite(mse):
        raise UserInputError(f"{label or 'cloud'}: the fitted MSE is not finite")
    t_max = float(np.max(frames))
    phases = stroke_phases(x, fps=fps_used, t_max=t_max, name=label)
    return StrokeFit(params=model.as_params(x), x=x, mse=mse, nfev=int(res.nfev),
                     time_s=time.perf_counter() - t0, method=method, components=k,
                     seed=int(res.seed), stop_reason=res.stop_reason, phases=phases, result=res,
                     frames=np.asarray(frames, dtype=float), x_cm=np.asarray(x_cm, dtype=float),
                     fps=fps_used, file=label, mirrored=prepared.mirrored,
                     frame_shift=prepared.frame_shift)


def reference_mse(frames, x_cm, components: int = 3, seed: int = 0, effort: int = 1,
                  fps: float = model.DEFAULT_FPS) -> float:
    """The best MSE of two exhaustive, independent searches: what "the best optimum any
    method finds" is measured against (reliability tests, ``make bench``).

    One is the default variable projection made dense (``4096 * effort`` grid points, 8
    polished candidates); the other polishes 8 candidates of a Kronecker design of
    ``2048 * effort`` points in *all* parameters (no projected polish, no norm-bound
    caps) with a long final polish -- so the reference does not rest on the default's own
    machinery. ``fps`` sets the frequency bounds as in :func:`fit_stroke`.

    Parameters
    ----------
    frames, x_cm : array_like
        The stroke's points.
    components : int
        Sinusoids of the model.
    seed : int
        Seed of the dense search; the Kronecker search's is its child ``"kronecker search"``
        (:func:`swarmfit.rng.child_seed`).
    effort : int
        Multiplies the grid sizes.
    fps : float
        Frame rate (sets the frequency bounds).

    Returns
    -------
    float
        The smaller of the two searches' MSEs.

    Examples
    --------
    >>> from puttstat.synth.players import player_params, synth_stroke
    >>> cloud, _ = synth_stroke(player_params("P3"), np.random.default_rng(0))
    >>> reference_mse(cloud.frame, cloud.x_cm) <= fit_stroke(cloud, seed=1).mse * 1.001
    True
    """
    problem = model.stroke_problem(frames, x_cm, components, fps=fps)
    dense = swarmfit.minimize(problem, method="varpro", seed=seed,
                              options={"n_init": 4096 * effort, "n_polish": 8})
    full = swarmfit.minimize(problem, method="varpro", seed=child_seed(seed, "kronecker search"),
                             options={"search": "kronecker", "n_init": 2048 * effort, "n_polish": 8,
                                      "polish": "full", "final_max_nfev": 1500})
    return float(min(dense.fun, full.fun))
