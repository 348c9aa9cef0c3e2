"""Robust losses for least-squares problems: soft-L1, Huber, Cauchy; scale from the data.

A robust fit replaces ``sum(r**2)`` by ``sum(s**2 * rho((r / s)**2))`` with a loss ``rho``
that grows like ``z`` near zero (so small residuals are treated as by least squares) and
more slowly for large ``z`` (so gross outliers pull less). The conventions follow
``scipy.optimize.least_squares`` (``loss``, ``f_scale``): ``rho`` acts on the squared,
scaled residual ``z = (r / s)**2``.

``"linear"``  ``rho(z) = z`` (least squares)
``"soft_l1"`` ``rho(z) = 2 (sqrt(1 + z) - 1)`` (a smooth L1)
``"huber"``   ``rho(z) = z`` for ``z <= 1``, ``2 sqrt(z) - 1`` beyond
``"cauchy"``  ``rho(z) = log(1 + z)`` (redescending: outliers all but ignored)

Three uses:

* :func:`robust_objective` turns batched residuals into a vectorised objective for any
  swarmfit method (PSO, CMA-ES, nlopt);
* :func:`irls` solves a linear model ``y ~ A beta`` under a robust loss by iteratively
  reweighted least squares, with the scale re-estimated from the residuals (MAD);
* :func:`least_trimmed_squares` (Rousseeuw 1984; the concentration steps of FAST-LTS,
  Rousseeuw & Van Driessen 2006) fits the ``h`` best-fitting points exactly.

Examples
--------
>>> import numpy as np
>>> A = np.vander(np.linspace(0, 1, 50), 2, increasing=True)
>>> y = A @ [1.0, 2.0]; y[[3, 30]] += 40.0
>>> beta, scale, w = irls(A, y, "soft_l1")
>>> np.round(beta, 3).tolist(), bool(w[3] < 0.1 and w[30] < 0.1)
([1.0, 2.0], True)
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .errors import UserInputError
from .rng import make_rng

__all__ = ["LOSSES", "rho", "weights", "mad_scale", "robust_objective", "irls",
           "least_trimmed_squares", "outlier_mask"]

#: the robust loss names
LOSSES = ("linear", "soft_l1", "huber", "cauchy")
#: MAD of a standard normal: ``1.4826 * MAD`` estimates a Gaussian standard deviation
MAD_TO_SD = 1.482602218505602


def _check_loss(loss: str) -> str:
    if loss not in LOSSES:
        raise UserInputError(f"loss: unknown {loss!r}; expected one of {', '.join(LOSSES)}")
    return loss


def rho(z: np.ndarray, loss: str) -> np.ndarray:
    """The loss of squared scaled residuals ``z = (r / s)**2``.

    Parameters
    ----------
    z : ndarray
        Non-negative squared scaled residuals.
    loss : str
        One of :data:`LOSSES`.

    Returns
    -------
    ndarray
        ``rho(z)``, same shape.

    Examples
    --------
    >>> rho(np.array([0.0, 1.0, 4.0]), "huber").tolist()
    [0.0, 1.0, 3.0]
    """
    _check_loss(loss)
    z = np.asarray(z, dtype=float)
    if loss == "linear":
        return z
    if loss == "soft_l1":
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss == "huber":
        return np.where(z <= 1.0, z, 2.0 * np.sqrt(np.maximum(z, 1.0)) - 1.0)
    return np.log1p(z)


def weights(z: np.ndarray, loss: str) -> np.ndarray:
    """IRLS weights ``rho'(z)`` (1 for least squares, falling for large ``z``).

    Parameters
    ----------
    z : ndarray
        Squared scaled residuals.
    loss : str
        One of :data:`LOSSES`.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> weights(np.array([0.0, 3.0]), "soft_l1").tolist()
    [1.0, 0.5]
    """
    _check_loss(loss)
    z = np.asarray(z, dtype=float)
    if loss == "linear":
        return np.ones_like(z)
    if loss == "soft_l1":
        return 1.0 / np.sqrt(1.0 + z)
    if loss == "huber":
        return np.where(z <= 1.0, 1.0, 1.0 / np.sqrt(np.maximum(z, 1.0)))
    return 1.0 / (1.0 + z)


def mad_scale(r: np.ndarray, floor: float = 1e-12) -> float:
    """Robust standard deviation of residuals: ``1.4826 * median(|r - median(r)|)``.

    Parameters
    ----------
    r : ndarray
        Residuals.
    floor : float
        Smallest scale returned (an exact fit has MAD 0).

    Returns
    -------
    float

    Examples
    --------
    >>> round(mad_scale(np.array([-1.0, 0.0, 1.0, 100.0])), 4)
    1.4826
    """
    r = np.asarray(r, dtype=float)
    mad = float(np.median(np.abs(r - np.median(r))))
    return max(MAD_TO_SD * mad, floor)


def robust_objective(batch_residuals: Callable[[np.ndarray], np.ndarray], loss: str,
                     f_scale: float, *, mean: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    """A vectorised objective ``f(X) = sum_i s^2 rho((r_i(X) / s)^2)`` (divided by ``m`` when ``mean``).

    Parameters
    ----------
    batch_residuals : callable
        ``R = batch_residuals(X)`` with ``X`` of shape ``(n, d)`` and ``R`` of shape ``(n, m)``.
    loss : str
        One of :data:`LOSSES` (``"linear"`` gives the mean squared error).
    f_scale : float
        The residual scale ``s`` at which the loss turns from quadratic to robust.
    mean : bool
        Divide by the number of residuals.

    Returns
    -------
    callable
        ``fun(X) -> (n,)`` for :class:`swarmfit.Problem`.

    Examples
    --------
    >>> t = np.arange(4.0)
    >>> f = robust_objective(lambda X: X[:, :1] * t - t, "huber", 1.0, mean=False)
    >>> f(np.array([[1.0], [2.0]])).tolist()
    [0.0, 9.0]
    """
    _check_loss(loss)
    s = float(f_scale)
    if not (np.isfinite(s) and s > 0):
        raise UserInputError(f"f_scale: expected a positive number, got {f_scale!r}")

    def fun(X: np.ndarray) -> np.ndarray:
        R = np.asarray(batch_residuals(X), dtype=float)
        total = (s * s) * rho((R / s) ** 2, loss).sum(axis=1)
        return total / R.shape[1] if mean else total

    return fun


def _weighted_lstsq(A: np.ndarray, y: np.ndarray, w: np.ndarray) -> np.ndarray:
    sw = np.sqrt(w)
    return np.linalg.lstsq(A * sw[:, None], y * sw, rcond=None)[0]


def irls(A: np.ndarray, y: np.ndarray, loss: str = "soft_l1", f_scale: float | None = None, *,
         tuning: float = 1.5, max_iter: int = 100, tol: float = 1e-10,
         beta0: np.ndarray | None = None) -> tuple[np.ndarray, float, np.ndarray]:
    """Robust linear fit ``y ~ A beta`` by iteratively reweighted least squares.

    Parameters
    ----------
    A : ndarray, shape (m, p)
        Design matrix.
    y : ndarray, shape (m,)
        Data.
    loss : str
        One of :data:`LOSSES`.
    f_scale : float, optional
        Fixed residual scale; by default ``tuning`` times the MAD scale of the current
        residuals, re-estimated every iteration (an M-estimate with a robust scale).
    tuning : float
        Multiplier of the MAD scale (1.5: about 95 % Gaussian efficiency for Huber).
    max_iter, tol : int, float
        Iteration limit and relative change of ``beta`` that stops.
    beta0 : ndarray, optional
        Start (default: least squares).

    Returns
    -------
    beta : ndarray, shape (p,)
    scale : float
        The residual scale used in the last iteration.
    w : ndarray, shape (m,)
        The final weights (near 0 for outliers).

    Examples
    --------
    >>> A = np.ones((5, 1)); y = np.array([1.0, 1.1, 0.9, 1.0, 9.0])
    >>> beta, s, w = irls(A, y, "huber")
    >>> bool(abs(beta[0] - 1.0) < 0.1), bool(w[-1] < 0.1)
    (True, True)
    """
    _check_loss(loss)
    A = np.asarray(A, dtype=float)
    y = np.asarray(y, dtype=float)
    beta = _weighted_lstsq(A, y, np.ones(y.size)) if beta0 is None else np.asarray(beta0, float)
    w = np.ones(y.size)
    s = float(f_scale) if f_scale is not None else tuning * mad_scale(y - A @ beta)
    for _ in range(max_iter):
        r = y - A @ beta
        if f_scale is None:
            s = tuning * mad_scale(r)
        w = weights((r / s) ** 2, loss)
        new = _weighted_lstsq(A, y, w)
        change = np.linalg.norm(new - beta) / max(np.linalg.norm(beta), 1e-300)
        beta = new
        if change < tol:
            break
    return beta, float(s), w


def outlier_mask(r: np.ndarray, scale: float | None = None, threshold: float = 3.5) -> np.ndarray:
    """Residuals more than ``threshold`` robust standard deviations from zero.

    Parameters
    ----------
    r : ndarray
        Residuals of a robust fit.
    scale : float, optional
        The noise standard deviation (default :func:`mad_scale` of ``r``).
    threshold : float
        Cut in standard deviations (3.5: a Gaussian point is flagged with probability 5e-4).

    Returns
    -------
    ndarray of bool

    Examples
    --------
    >>> outlier_mask(np.array([0.1, -0.2, 0.05, 0.0, 8.0]), scale=0.2).tolist()
    [False, False, False, False, True]
    """
    r = np.asarray(r, dtype=float)
    s = mad_scale(r) if scale is None else float(scale)
    return np.abs(r) > threshold * s


def least_trimmed_squares(A: np.ndarray, y: np.ndarray, h: int | None = None, *,
                          n_starts: int = 200, seed=None, max_csteps: int = 50
                          ) -> tuple[np.ndarray, np.ndarray]:
    """Least trimmed squares: the ``beta`` whose ``h`` smallest squared residuals sum least.

    Random elemental starts (``p`` points each), improved by concentration steps (refit on
    the ``h`` points with the smallest residuals until the subset repeats), the best kept
    (Rousseeuw & Van Driessen 2006, *Data Min. Knowl. Disc.* 12:29-45). All starts are
    stepped together (batched solves).

    Parameters
    ----------
    A : ndarray, shape (m, p)
    y : ndarray, shape (m,)
    h : int, optional
        Points kept (default ``(m + p + 1) // 2``, the highest breakdown point).
    n_starts : int
        Random elemental starts.
    seed : int or Generator, optional
    max_csteps : int
        Concentration steps per start.

    Returns
    -------
    beta : ndarray, shape (p,)
    kept : ndarray of bool, shape (m,)
        The ``h`` points of the best subset.

    Examples
    --------
    >>> A = np.vander(np.arange(20.0), 2, increasing=True)
    >>> y = A @ [0.5, 1.0]; y[:4] += 30
    >>> beta, kept = least_trimmed_squares(A, y, seed=0)
    >>> np.round(beta, 6).tolist(), int(kept[:4].sum())
    ([0.5, 1.0], 0)
    """
    A = np.asarray(A, dtype=float)
    y = np.asarray(y, dtype=float)
    m, p = A.shape
    h = (m + p + 1) // 2 if h is None else int(h)
    if not p <= h <= m:
        raise UserInputError(f"h: expected {p}..{m} points kept, got {h}")
    _, rng = make_rng(seed)
    starts = np.stack([rng.choice(m, size=p, replace=False) for _ in range(n_starts)])
    betas = _batched_solve(A[starts], y[starts])
    subset = None
    for _ in range(max_csteps):
        R2 = (y[None, :] - betas @ A.T) ** 2
        new = np.argpartition(R2, h - 1, axis=1)[:, :h]
        new.sort(axis=1)
        if subset is not None and np.array_equal(new, subset):
            break
        subset = new
        betas = _batched_solve(A[subset], y[subset])
    R2 = (y[None, :] - betas @ A.T) ** 2
    trimmed = np.sort(R2, axis=1)[:, :h].sum(axis=1)
    best = int(np.argmin(trimmed))
    kept = np.zeros(m, dtype=bool)
    kept[np.argsort(R2[best])[:h]] = True
    return betas[best], kept


def _batched_solve(As: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Least-squares solutions of a batch of systems ``As[n, k, p] beta = ys[n, k]``."""
    G = np.swapaxes(As, 1, 2) @ As
    b = np.einsum("nkp,nk->np", As, ys)
    p = G.shape[-1]
    G = G + 1e-12 * np.trace(G, axis1=1, axis2=2)[:, None, None] * np.eye(p) / p
    return np.linalg.solve(G, b[..., None])[..., 0]
