"""Fit the golf paper's K-sinusoid model to one stroke's point cloud.

The golf paper (Sect. 6 and 6.1) minimises the mean squared error of
``x(t) = sum_k a_k sin(b_k t + c_k)`` over the cloud with five optimisers and needs
8 to 1000 s per fit. :func:`fit_stroke` accepts any :mod:`swarmfit` method; the default,
``"varpro"`` (:mod:`swarmfit.optimizers.varpro`), uses the separable structure of the
model: for fixed frequencies the amplitudes and phases follow from linear least squares
(with the amplitude bound ``a_k <= 35`` kept exactly: a sinusoid over it is held on its
bound and its phase becomes a parameter), so only the K frequencies are searched -- a
product grid screened from inner products of the design columns alone -- the best
distinct candidates are polished over the frequencies with the linear part exact (the
exact variable-projection Jacobian), and the best is finished in all 3K parameters with a
bounded Levenberg-Marquardt step and the analytic Jacobian. Other methods minimise the
plain 3K-dimensional MSE (:func:`puttstat.model.stroke_problem`).

The result, :class:`StrokeFit`, holds the canonical parameters (:func:`puttstat.model.canonical`),
the MSE, the evaluation count, the swarmfit :class:`~swarmfit.result.Result` and the
Table 2 phases of the fitted curve on ``[0, last frame]`` (:mod:`puttstat.phases`).

Examples
--------
>>> import numpy as np
>>> from puttstat.synth.players import player_params, synth_stroke
>>> cloud, truth = synth_stroke(player_params("P3"), np.random.default_rng(0))
>>> fit = fit_stroke(cloud, seed=1)
>>> fit.params.shape, fit.mse < 1.2, fit.method
((3, 3), True, 'varpro')
>>> sorted(fit.to_json_dict())
['components', 'file', 'method', 'mse', 'nfev', 'params', 'phases', 'time_s']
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

from . import model
from .phases import PHASE_NAMES, stroke_phases

__all__ = ["StrokeFit", "fit_stroke", "reference_mse", "DEFAULT_METHOD", "DEFAULT_FALLBACK_EVALS"]

#: the default method (fast and reliable; see the module docstring)
DEFAULT_METHOD = "varpro"
#: evaluation budget for other methods when no stop rule is given (MSE of 3K parameters)
DEFAULT_FALLBACK_EVALS = 20_000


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

    def curve(self, t) -> np.ndarray:
        """The fitted curve at frames ``t``."""
        return model.curve(self.x, np.asarray(t, dtype=float))

    def to_json_dict(self) -> dict[str, Any]:
        """The ``puttstat fit --json`` object: ``file, method, components, params, mse,
        nfev, time_s, phases`` (plain floats, no NaN)."""
        return {
            "file": self.file,
            "method": self.method,
            "components": int(self.components),
            "params": [{"a": float(a), "b": float(b), "c": float(c)} for a, b, c in self.params],
            "mse": float(self.mse),
            "nfev": int(self.nfev),
            "time_s": float(self.time_s),
            "phases": {k: float(self.phases[k]) for k in PHASE_NAMES},
        }


def _load(cloud, fps):
    """(frames, x_cm, fps, file) from a Cloud-like object, a path, or a (frames, x_cm) pair."""
    if isinstance(cloud, (str, os.PathLike)):
        from .cloud import read_cloud

        c = read_cloud(cloud) if fps is None else read_cloud(cloud, fps=fps)
        return c.frame, c.x_cm, float(c.fps), str(cloud)
    if isinstance(cloud, tuple) and len(cloud) == 2:
        frames, x_cm = cloud
        return np.asarray(frames), np.asarray(x_cm), float(fps or model.DEFAULT_FPS), ""
    if hasattr(cloud, "frame") and hasattr(cloud, "x_cm"):
        path = getattr(cloud, "path", None)
        label = str(path) if path is not None else str(getattr(cloud, "name", "") or "")
        c_fps = float(getattr(cloud, "fps", model.DEFAULT_FPS) or model.DEFAULT_FPS)
        return np.asarray(cloud.frame), np.asarray(cloud.x_cm), float(fps or c_fps), label
    raise UserInputError(f"cloud: expected a Cloud, a CSV path or (frames, x_cm), got {type(cloud).__name__}")


def _check_fps(fps):
    if fps is not None and not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise UserInputError(f"fps: expected a positive number, got {fps!r}")


def fit_stroke(cloud, method: str = DEFAULT_METHOD, components: int = 3, seed=None,
               fps: float | None = None, max_evals: int | None = None,
               max_time: float | None = None, target: float | None = None,
               options: dict | None = None) -> StrokeFit:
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
        ``time_s`` and ``impact_speed`` use it.
    max_evals, max_time, target : optional
        Stop rules passed to :func:`swarmfit.minimize`. Methods other than ``"varpro"``
        get ``max_evals = DEFAULT_FALLBACK_EVALS`` when none is given.
    options : dict, optional
        Method options.

    Raises
    ------
    UserInputError
        Too few points for the model, NaN/inf or non-increasing frames (message names
        the file and point), an unknown method or option.
    puttstat.phases.PhaseError
        The fitted curve has no backswing or never returns to the address position.
    """
    t0 = time.perf_counter()
    _check_fps(fps)
    frames, x_cm, fps_used, label = _load(cloud, fps)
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
                     fps=fps_used, file=label)


def reference_mse(frames, x_cm, components: int = 3, seed: int = 0, effort: int = 1,
                  fps: float = model.DEFAULT_FPS) -> float:
    """The best MSE of two exhaustive, independent searches: what "the best optimum any
    method finds" is measured against (reliability tests, ``make bench``).

    One is the default variable projection made dense (``4096 * effort`` grid points, 8
    polished candidates); the other polishes 8 candidates of a Kronecker design of
    ``2048 * effort`` points in *all* parameters (no projected polish, no norm-bound
    caps) with a long final polish -- so the reference does not rest on the default's own
    machinery. ``fps`` sets the frequency bounds as in :func:`fit_stroke`.

    Examples
    --------
    >>> from puttstat.synth.players import player_params, synth_stroke
    >>> cloud, _ = synth_stroke(player_params("P3"), np.random.default_rng(0))
    >>> reference_mse(cloud.frame, cloud.x_cm) <= fit_stroke(cloud, seed=1).mse * (1 + 1e-9)
    True
    """
    problem = model.stroke_problem(frames, x_cm, components, fps=fps)
    dense = swarmfit.minimize(problem, method="varpro", seed=seed,
                              options={"n_init": 4096 * effort, "n_polish": 8})
    full = swarmfit.minimize(problem, method="varpro", seed=seed + 1,
                             options={"search": "kronecker", "n_init": 2048 * effort, "n_polish": 8,
                                      "polish": "full", "final_max_nfev": 1500})
    return float(min(dense.fun, full.fun))
