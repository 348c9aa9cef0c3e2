"""Calibration of the signature model's probabilities: temperature scaling with a uniform
floor, and the log losses it is fitted and reported on (see :mod:`puttstat.attribution`).

``P(c | x) = (1 - eps) softmax((log L_c + log pi_c) / T) + eps / C``: the temperature ``T``
(Guo et al. 2017, searched in :data:`T_RANGE`) and the floor ``eps`` (:data:`FLOOR_GRID`:
no player is ever given less than ``eps / C``, which bounds the cost of a stroke unlike its
player's training strokes) minimise the log loss of out-of-fold predictions.

Examples
--------
>>> import numpy as np
>>> logits = np.array([[2.0, 0.0], [0.0, 2.0], [1.0, 0.0]])
>>> T, eps = fit_calibration(logits, np.array([0, 1, 1]))
>>> T > 0 and eps in FLOOR_GRID
True
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["FLOOR_GRID", "T_RANGE", "FIT_PROBA_CLIP", "REPORT_PROBA_CLIP", "softmax", "calibrated",
           "stroke_log_loss", "fit_log_loss", "fit_calibration"]

#: mixing weights with the uniform distribution tried by the calibration: a stroke never
#: gets less than ``eps / C`` for any player (robust to unlike or mislabelled strokes)
FLOOR_GRID = (1e-3, 3e-3, 1e-2, 3e-2)
#: temperature search range
T_RANGE = (0.5, 50.0)
#: probability clip of the log loss the model is fitted and selected on (calibration,
#: shrinkage/structure search, ``info["out_of_fold_log_loss"]``): it only keeps ``log 0``
#: away (with ``temperature="auto"`` the calibration floor bounds every probability by
#: ``eps / C`` anyway; a fixed temperature has no floor)
FIT_PROBA_CLIP = 1e-300
#: probability clip of the reported log loss (:func:`puttstat.attribution.evaluation.classification_metrics`
#: and the paired comparisons of the evaluation): scikit-learn's former ``log_loss``
#: default ``eps``, so ours and the baselines (whose probabilities can be exactly 0) are scored
#: alike and one stroke costs at most ``-log 1e-15 = 34.5`` nats
REPORT_PROBA_CLIP = 1e-15


def softmax(z: np.ndarray) -> np.ndarray:
    """Row-wise softmax.

    Parameters
    ----------
    z : ndarray (n, C)

    Returns
    -------
    ndarray (n, C)
        Rows summing to 1.

    Examples
    --------
    >>> softmax(np.array([[0.0, 0.0]])).tolist()
    [[0.5, 0.5]]
    """
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def calibrated(logits: np.ndarray, T: float, eps: float) -> np.ndarray:
    """``(1 - eps) softmax(logits / T) + eps / C``.

    Parameters
    ----------
    logits : ndarray (n, C)
    T : float
        Temperature.
    eps : float
        Uniform floor.

    Returns
    -------
    ndarray (n, C)

    Examples
    --------
    >>> calibrated(np.array([[0.0, -np.inf]]), 1.0, 0.1).round(12).tolist()
    [[0.95, 0.05]]
    """
    p = softmax(logits / T)
    return (1.0 - eps) * p + eps / p.shape[1]


def stroke_log_loss(p: np.ndarray, yi: np.ndarray, clip: float) -> np.ndarray:
    """Per-stroke log loss ``-log max(p[i, y_i], clip)``.

    The one helper for every log loss here, with two clips on purpose (not unified:
    either choice would change results): :data:`FIT_PROBA_CLIP` for fitting and model
    selection, :data:`REPORT_PROBA_CLIP` for reported metrics (comparable with the
    scikit-learn baselines).

    Parameters
    ----------
    p : ndarray (n, C)
        Probabilities.
    yi : ndarray of int (n,)
        True class indices.
    clip : float
        Smallest probability counted.

    Returns
    -------
    ndarray (n,)

    Examples
    --------
    >>> stroke_log_loss(np.array([[0.5, 0.5], [1.0, 0.0]]), np.array([0, 1]), 1e-15).round(3).tolist()
    [0.693, 34.539]
    """
    return -np.log(np.clip(p[np.arange(len(yi)), yi], clip, None))


def fit_log_loss(p: np.ndarray, yi: np.ndarray) -> float:
    """Mean fitting log loss (:data:`FIT_PROBA_CLIP`).

    Parameters
    ----------
    p : ndarray (n, C)
    yi : ndarray of int (n,)

    Returns
    -------
    float

    Examples
    --------
    >>> round(fit_log_loss(np.array([[0.5, 0.5]]), np.array([1])), 4)
    0.6931
    """
    return float(np.mean(stroke_log_loss(p, yi, FIT_PROBA_CLIP)))


def fit_calibration(logits: np.ndarray, yi: np.ndarray) -> tuple[float, float]:
    """Temperature ``T`` (Guo et al. 2017) and uniform floor ``eps`` minimising the log loss
    of ``(1 - eps) softmax(logits / T) + eps / C`` on out-of-fold logits.

    ``T`` on a 41-point grid in ``log T`` over :data:`T_RANGE`, refined by golden sections,
    for each ``eps`` of :data:`FLOOR_GRID`.

    Parameters
    ----------
    logits : ndarray (n, C)
        Out-of-fold logits.
    yi : ndarray of int (n,)
        True class indices.

    Returns
    -------
    T : float
    eps : float
    """
    lo0, hi0 = (math.log(v) for v in T_RANGE)
    best = (math.inf, 1.0, FLOOR_GRID[0])
    for eps in FLOOR_GRID:
        def f(logt):
            return fit_log_loss(calibrated(logits, math.exp(logt), eps), yi)

        grid = np.linspace(lo0, hi0, 41)
        vals = [f(g) for g in grid]
        i = int(np.argmin(vals))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        for _ in range(30):  # golden-section refinement in log T
            a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
            if f(a) < f(b):
                hi = b
            else:
                lo = a
        logt = 0.5 * (lo + hi)
        val = f(logt)
        if val < best[0]:
            best = (val, math.exp(logt), eps)
    return float(best[1]), float(best[2])
