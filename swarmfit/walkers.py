"""Where the walkers start: the local (Laplace) covariance, the swarm's population near
the optimum, and an initial ensemble that is always usable (independent walkers strictly
inside the support)."""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .densities import from_full_theta
from .errors import UserInputError
from .problem import LinearPart, Problem

__all__ = ["initial_ensemble", "walkers_independent", "laplace_cov", "numeric_jacobian",
           "population_points", "POINT_JITTER", "MAX_CONDITION", "INTERIOR_MARGIN"]

ArrayFun = Callable[[np.ndarray], np.ndarray]


def _reflect(Z: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    w = hi - lo
    y = np.mod(Z - lo, 2 * w)
    y = np.where(y > w, 2 * w - y, y)
    return lo + y


def laplace_cov(J: np.ndarray, sigma2: float, widths: np.ndarray) -> np.ndarray:
    """Local posterior covariance ``(J^T J / sigma^2 + diag(1/w^2))^-1`` (the ridge keeps
    it finite when a parameter is unidentified, e.g. a phase at zero amplitude).

    Parameters
    ----------
    J : ndarray, shape (m, k)
        Jacobian of the residuals at the optimum.
    sigma2 : float
        Noise variance.
    widths : ndarray, shape (k,)
        Bound widths (the ridge's scale).

    Returns
    -------
    ndarray, shape (k, k)
        Symmetric positive semi-definite.

    Examples
    --------
    >>> laplace_cov(np.eye(2), 1.0, np.array([1e6, 1e6])).round(6).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    H = J.T @ J / sigma2 + np.diag(1.0 / widths ** 2)
    try:
        cov = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        cov = np.diag(widths ** 2)
    cov = 0.5 * (cov + cov.T)
    evals, evecs = np.linalg.eigh(cov)
    return (evecs * np.clip(evals, 0, None)) @ evecs.T


def numeric_jacobian(res: Callable[[np.ndarray], np.ndarray], x: np.ndarray, widths: np.ndarray,
                      lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Central differences of a batch residual function, one batch call.

    Parameters
    ----------
    res : callable
        ``res(X[n, k]) -> (n, m)``.
    x : ndarray, shape (k,)
    widths : ndarray, shape (k,)
        Steps are ``1e-6`` of them.
    lo, hi : ndarray, shape (k,)
        The box the steps stay in.

    Returns
    -------
    ndarray, shape (m, k)

    Examples
    --------
    >>> J = numeric_jacobian(lambda X: X ** 2, np.array([1.0, 2.0]), np.ones(2), np.zeros(2), 3 * np.ones(2))
    >>> J.round(6).tolist()
    [[2.0, 0.0], [0.0, 4.0]]
    """
    d = x.size
    h = 1e-6 * widths
    P = np.repeat(x[None, :], 2 * d, axis=0)
    P[np.arange(d), np.arange(d)] += h
    P[d + np.arange(d), np.arange(d)] -= h
    P = np.clip(P, lo, hi)
    R = res(P)
    step = P[np.arange(d), np.arange(d)] - P[d + np.arange(d), np.arange(d)]
    return ((R[:d] - R[d:]) / step[:, None]).T


#: a population walker is moved by a Gaussian step of this size (in units of the ball's
#: spread): walkers taken from a grid-like population never share a coordinate value,
#: and the move is negligible against the posterior's width
POINT_JITTER = 0.1
#: a start is used only when the walkers' matrix (centred, each column scaled to unit
#: length) has a condition number below this (emcee refuses above 1e8)
MAX_CONDITION = 1e6
#: walkers start at least this fraction of a bound's width inside it
INTERIOR_MARGIN = 1e-9


def _ball_factor(cov: np.ndarray, widths: np.ndarray, scale: float) -> np.ndarray:
    """Cholesky factor of the initial ball: covariance ``scale^2 cov`` with every
    coordinate's spread kept between ``1e-6`` and ``0.25`` of its bound width, plus an
    independent jitter of 5 % of that spread (always full rank)."""
    k = widths.size
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    sd_target = np.clip(sd * scale, 1e-6 * widths, 0.25 * widths)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(sd > 0, sd_target / np.where(sd > 0, sd, 1.0), 1.0)
    C = cov * scale ** 2
    C = C * np.outer(ratio / scale, ratio / scale) * scale ** 2
    C = 0.5 * (C + C.T) + np.diag((0.05 * sd_target) ** 2)  # independent jitter: full rank
    return np.linalg.cholesky(C + 1e-300 * np.eye(k))


def walkers_independent(Z: np.ndarray, max_condition: float = MAX_CONDITION) -> bool:
    """Whether an ensemble ``Z[n, k]`` spans every coordinate: no constant column, and the
    centred matrix with unit-length columns has a condition number at most
    ``max_condition`` (emcee's test of an initial state, with a margin).

    Parameters
    ----------
    Z : ndarray, shape (n_walkers, k)
        Walker positions.
    max_condition : float
        Largest accepted condition number.

    Returns
    -------
    bool

    Examples
    --------
    >>> walkers_independent(np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]]))
    False
    >>> walkers_independent(np.random.default_rng(0).standard_normal((8, 3)))
    True
    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim != 2 or len(Z) <= Z.shape[1] or not np.all(np.isfinite(Z)):
        return False
    C = Z - Z.mean(axis=0)
    colmax = np.abs(C).max(axis=0)
    if np.any(colmax <= 1e-14 * np.maximum(np.abs(Z).max(axis=0), 1e-300)):
        return False
    C = C / colmax
    C = C / np.sqrt((C * C).sum(axis=0))
    return bool(np.linalg.cond(C) <= max_condition)


def initial_ensemble(center: np.ndarray, cov: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     n_walkers: int, rng: np.random.Generator, log_prob: ArrayFun, *,
                     scale: float = 0.5, points: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """Walkers around ``center``: given ``points`` first, then a Gaussian ball; always a
    usable start (linearly independent walkers strictly inside the support).

    The ball has covariance ``scale^2 cov``; every coordinate's spread is kept between
    ``1e-6`` and ``0.25`` of its bound width (never a degenerate ensemble, also when a
    parameter sits on a bound or at zero), draws are reflected into ``[lo, hi]``, kept
    :data:`INTERIOR_MARGIN` of the width inside it, and redrawn closer to ``center``
    while their log-probability is not finite. Each of ``points`` (at most
    ``n_walkers``, chosen at random) is moved by a small Gaussian step
    (:data:`POINT_JITTER` of the ball) the same way, so points on a bound or on a
    grid (many sharing a coordinate) still give independent walkers. Should the
    ensemble still fail :func:`walkers_independent`, it is replaced by a fresh ball.

    Parameters
    ----------
    center : ndarray, shape (k,)
        The optimum in the sampled coordinates (inside ``[lo, hi]``).
    cov : ndarray, shape (k, k)
        Local posterior covariance (Laplace).
    lo, hi : ndarray, shape (k,)
        The support's box.
    n_walkers : int
        Number of walkers (more than ``k``).
    rng : Generator
    log_prob : callable
        Batched log-probability; walkers must have a finite value.
    scale : float
        Spread of the ball in units of the Laplace standard deviations.
    points : ndarray, shape (n, k), optional
        Preferred starting points (a swarm's population near the optimum).

    Returns
    -------
    Z : ndarray, shape (n_walkers, k)
        Walker positions.
    source : str
        ``"population"``, ``"ball"`` or ``"population+ball"``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> Z, src = initial_ensemble(np.array([0.0, 1.0]), np.eye(2), np.array([0.0, 0.0]),
    ...                           np.array([1.0, 1.0]), 8, rng, lambda Z: np.zeros(len(Z)))
    >>> bool(((Z > 0) & (Z < 1)).all()), src, walkers_independent(Z)
    (True, 'ball', True)
    """
    center = np.asarray(center, dtype=float)
    k = center.size
    widths = hi - lo
    L = _ball_factor(cov, widths, scale)
    inner_lo, inner_hi = lo + INTERIOR_MARGIN * widths, hi - INTERIOR_MARGIN * widths

    def place(Z: np.ndarray) -> np.ndarray:
        return np.clip(_reflect(Z, lo, hi), inner_lo, inner_hi)

    def ball(n: int, shrink: float) -> np.ndarray:
        return place(center + shrink * rng.standard_normal((n, k)) @ L.T)

    chosen = np.empty((0, k))
    if points is not None and len(points):
        pts = np.asarray(points, dtype=float)
        pts = pts[np.isfinite(log_prob(pts))]
        if len(pts) > n_walkers:
            pts = pts[rng.choice(len(pts), n_walkers, replace=False)]
        pts = place(pts + POINT_JITTER * rng.standard_normal(pts.shape) @ L.T)
        chosen = pts[np.isfinite(log_prob(pts))] if len(pts) else pts
    source = "population" if len(chosen) == n_walkers else ("population+ball" if len(chosen) else "ball")
    Z = np.vstack([chosen, _finite_ball(ball, n_walkers - len(chosen), k, log_prob)])
    for _ in range(20):
        if walkers_independent(Z):
            return Z, source
        Z, source = _finite_ball(ball, n_walkers, k, log_prob), "ball"
    raise UserInputError("posterior: cannot place linearly independent walkers around the "
                         "optimum (is the posterior's support a single point?)")


def _finite_ball(ball: Callable[[int, float], np.ndarray], n: int, k: int, log_prob: ArrayFun) -> np.ndarray:
    """``n`` ball draws with finite ``log_prob``, redrawn ever closer to the centre."""
    fresh = ball(n, 1.0) if n else np.empty((0, k))
    shrink = 1.0
    for _ in range(40):
        bad = ~np.isfinite(log_prob(fresh)) if len(fresh) else np.zeros(0, bool)
        if not bad.any():
            return fresh
        shrink *= 0.7
        fresh[bad] = ball(int(bad.sum()), shrink)
    if len(fresh) and (~np.isfinite(log_prob(fresh))).any():
        raise UserInputError("posterior: cannot place walkers with finite probability around "
                             "the optimum (is it inside the bounds and the prior?)")
    return fresh




def population_points(result, problem: Problem, center: np.ndarray, cov: np.ndarray, sigma_hat: float,
                      mode: str, lin: LinearPart | None, k: int, rng: np.random.Generator):
    """Distinct population points near the optimum, in sampled coordinates.

    Points inside the bounds whose log-likelihood drop from the optimum is within half the
    99 % chi-square quantile (``k`` degrees of freedom), distinct in units of a hundredth of
    the Laplace standard deviations; in full mode each gets a ``log sigma`` drawn around the
    centre's.

    Parameters
    ----------
    result : Result
        Its ``population`` (and ``population_fun``) and ``fun``.
    problem : Problem
    center : ndarray
        The optimum in sampled coordinates.
    cov : ndarray
        The Laplace covariance there.
    sigma_hat : float
        The noise scale at the optimum.
    mode : {"marginal", "full"}
    lin : LinearPart or None
        The linear part (marginal mode).
    k : int
        Number of sampled parameter coordinates.
    rng : Generator

    Returns
    -------
    ndarray or None
        ``None`` when fewer than two distinct points qualify.
    """
    from scipy.special import gammaincinv

    P = np.asarray(result.population, dtype=float)
    if P.ndim != 2 or P.shape[1] != problem.dim or len(P) == 0:
        return None
    F = result.population_fun
    F = np.asarray(F, dtype=float) if F is not None else np.asarray(problem.fun(P), dtype=float)
    if F.shape != (len(P),):
        return None
    ok = np.isfinite(F) & np.all(np.isfinite(P), axis=1)
    ok &= np.all((P >= problem.lower) & (P <= problem.upper), axis=1)
    drop = (F - float(result.fun)) / problem.scale / (2 * sigma_hat ** 2)
    ok &= drop <= gammaincinv(0.5 * k, 0.99)  # half the 99 % chi-square quantile
    P = P[ok]
    if len(P) == 0:
        return None
    T = from_full_theta(lin, P, k) if mode == "marginal" else P
    # distinct in units of the Laplace standard deviations
    sd = np.sqrt(np.clip(np.diag(cov)[:k], 1e-300, None))
    key = np.round((T - center[:k]) / sd * 100).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    T = T[np.sort(first)]
    if len(T) < 2:
        return None
    if mode == "marginal":
        return T
    return np.column_stack([T, center[k] + rng.standard_normal(len(T)) * math.sqrt(cov[k, k])])

