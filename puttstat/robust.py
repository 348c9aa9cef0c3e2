"""Robust Mahalanobis distances with a false-flag rate that holds for small samples.

Used by the calibrated outlier rule of the signatures
(:func:`puttstat.signature.calibrated_outliers`). Numpy and scipy only.

* :func:`mcd_distances`: FastMCD (Rousseeuw & Van Driessen 1999, *Technometrics* 41,
  212-223) with a ``0.75 n`` subset, grown into the clean subset as in BACON (Billor, Hadi
  & Velleman 2000, *CSDA* 34, 279-298), batched over samples;
* :func:`mcd_cutoff`: the threshold that a stated share of clean Gaussian points exceeds,
  simulated for the sample's size (the chi-square quantile is only the large-sample limit);
* :func:`robust_outlier_flags`: both together, with small-sample fallbacks.

Examples
--------
>>> rng = np.random.default_rng(3)
>>> Z = rng.normal(size=(30, 6)); Z[0] += 8.0
>>> d2, cutoff, method = robust_outlier_flags(Z)
>>> bool(d2[0] > cutoff), method
(True, 'mcd')
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from swarmfit.rng import make_rng

__all__ = ["MCD_SUPPORT", "mcd_distances", "mcd_cutoff", "robust_outlier_flags"]

#: share of the trials in the MCD subset (0.5: highest breakdown; 0.75: the usual choice for
#: efficiency, robust to a quarter of the trials being outliers)
MCD_SUPPORT = 0.75
_MCD_STARTS = 50
_MCD_CSTEPS = 20
_CALIBRATION_REPLICATES = 300
_CALIBRATION_SEED = 20260
_CHUNK = 40


def _mean_cov(Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched mean and sample covariance of ``(..., m, d)``."""
    mu = Z.mean(axis=-2)
    D = Z - mu[..., None, :]
    return mu, np.einsum("...mi,...mj->...ij", D, D) / (Z.shape[-2] - 1)


def _d2(X: np.ndarray, mu: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Batched squared Mahalanobis distances of ``X (..., n, d)`` (a tiny ridge keeps
    exactly singular start covariances invertible)."""
    d = cov.shape[-1]
    ridge = 1e-10 * np.trace(cov, axis1=-2, axis2=-1)[..., None, None] / d + 1e-300
    P = np.linalg.inv(cov + ridge * np.eye(d))
    D = X - mu[..., None, :]
    return np.einsum("...ni,...ij,...nj->...n", D, P, D)


def _c_step(X: np.ndarray, mu: np.ndarray, cov: np.ndarray, h: int):
    """One concentration step (Rousseeuw & Van Driessen 1999): the ``h`` points nearest
    under ``(mu, cov)``, their mean and covariance. ``X`` is ``(R, S, n, d)``."""
    idx = np.argpartition(_d2(X, mu, cov), h - 1, axis=-1)[..., :h]
    return _mean_cov(np.take_along_axis(X, idx[..., None], axis=-2))


def mcd_distances(X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Reweighted MCD squared distances of every point, batched over samples ``(R, n, d)``.

    FastMCD (Rousseeuw & Van Driessen 1999) with ``h = (n + d + 1) // 2``: ``_MCD_STARTS``
    random ``(d + 1)``-subsets, two C-steps each, the 10 of least determinant iterated
    ``_MCD_CSTEPS`` more. The best subset's covariance is scaled to consistency at the
    normal (``median d2 / chi2_d(0.5)``: the subset is the most central points, so its own
    covariance is too small), the points within :func:`_exclusion_cut` of it start the
    clean subset, which is grown (:func:`_grow_subset`); its mean and covariance give the
    distances.

    Parameters
    ----------
    X : ndarray, shape (R, n, d)
        ``R`` samples of ``n`` points in ``d`` dimensions.
    rng : numpy.random.Generator
        Draws the starting subsets.

    Returns
    -------
    ndarray, shape (R, n)
        Squared robust distances.
    """
    from scipy.stats import chi2

    R, n, d = X.shape
    h = _mcd_support(n, d)
    starts = np.argsort(rng.random((R, _MCD_STARTS, n)), axis=-1)[..., : d + 1]
    XS = np.broadcast_to(X[:, None], (R, _MCD_STARTS, n, d))
    mu, cov = _mean_cov(np.take_along_axis(XS, starts[..., None], axis=-2))
    for _ in range(2):
        mu, cov = _c_step(XS, mu, cov, h)
    best = np.argsort(np.linalg.slogdet(cov)[1], axis=-1)[:, :10]
    mu = np.take_along_axis(mu, best[..., None], axis=1)
    cov = np.take_along_axis(cov, best[..., None, None], axis=1)
    XS = XS[:, :10]
    for _ in range(_MCD_CSTEPS):
        mu, cov = _c_step(XS, mu, cov, h)
    pick = np.argmin(np.linalg.slogdet(cov)[1], axis=-1)
    mu, cov = mu[np.arange(R), pick], cov[np.arange(R), pick]
    d2 = _d2(X, mu, cov)
    cov = cov * (np.median(d2, axis=-1) / chi2.ppf(0.5, d))[:, None, None]  # consistency at the normal
    d2 = _d2(X, mu, cov)
    return np.stack([_grow_subset(X[r], d2[r] <= _exclusion_cut(h, d)) for r in range(R)])


def _mcd_support(n: int, d: int) -> int:
    """Points in the MCD subset: ``ceil(MCD_SUPPORT n)``, at least ``(n + d + 1) // 2``."""
    return max(int(math.ceil(MCD_SUPPORT * n)), (n + d + 1) // 2)


@lru_cache(maxsize=256)
def _exclusion_cut(m: int, d: int, level: float = 0.99) -> float:
    """``level`` quantile of the squared distance of a new Gaussian point to the mean and
    sample covariance of ``m`` others: ``d (m - 1) (m + 1) / (m (m - d)) F(d, m - d)``."""
    from scipy.stats import f

    return float(d * (m - 1) * (m + 1) / (m * (m - d)) * f.ppf(level, d, m - d))


def _grow_subset(X: np.ndarray, keep: np.ndarray, max_iter: int = 10) -> np.ndarray:
    """Squared distances under the mean and covariance of the clean subset grown from
    ``keep`` (the MCD subset): points within :func:`_exclusion_cut` of the current subset's
    estimate form the next subset, until it no longer changes (as in BACON, Billor, Hadi
    and Velleman 2000). On clean data it ends with nearly every point (nearly the
    classical, efficient estimate); outliers stay outside it and do not mask each other."""
    n, d = X.shape
    for _ in range(max_iter):
        mu, cov = _mean_cov(X[keep])
        d2 = _d2(X, mu, cov)
        new = d2 <= _exclusion_cut(int(keep.sum()), d)
        if new.sum() <= d + 1 or np.array_equal(new, keep):
            break
        keep = new
    return d2


@lru_cache(maxsize=64)
def mcd_cutoff(n: int, d: int, rate: float = 0.025) -> float:
    """Threshold on :func:`mcd_distances` that ``rate`` of clean (Gaussian) points exceed,
    for samples of ``n`` points in ``d`` dimensions.

    The distances are affine invariant, so their distribution under a Gaussian depends on
    ``n`` and ``d`` only; it is simulated (``_CALIBRATION_REPLICATES`` standard normal
    samples, fixed seed) and the ``1 - rate`` quantile of all their points' distances is
    the cutoff. The chi-square quantile is only the large-sample limit: the clean points
    of a small sample sit inside the subset that estimates the covariance, so their
    distances are smaller than chi-square ones, and the outside points' larger.

    Examples
    --------
    >>> c = mcd_cutoff(30, 5)
    >>> bool(5.0 < c < 30.0)
    True
    """
    rng = np.random.default_rng(_CALIBRATION_SEED)
    d2 = []
    for start in range(0, _CALIBRATION_REPLICATES, _CHUNK):
        m = min(_CHUNK, _CALIBRATION_REPLICATES - start)
        d2.append(mcd_distances(rng.standard_normal((m, int(n), int(d))), rng).ravel())
    return float(np.quantile(np.concatenate(d2), 1.0 - float(rate)))


def robust_outlier_flags(Z, *, rate: float = 0.025, seed=0) -> tuple[np.ndarray, float, str]:
    """Squared robust distances of the rows of ``Z (n, d)``, the cutoff that a share
    ``rate`` of clean rows exceeds, and the method.

    ``"mcd"`` (:func:`mcd_distances`, :func:`mcd_cutoff`) from ``2 (d + 1)`` rows;
    ``"classical"`` (sample mean and covariance, exact cutoff for in-sample distances of
    Gaussian rows: ``n d2 / (n - 1)^2 ~ Beta(d / 2, (n - d - 1) / 2)``) for fewer;
    ``"none"`` (zeros, infinite cutoff) with ``d + 1`` rows or fewer.

    Parameters
    ----------
    Z : array_like, shape (n, d)
        One row per trial (the standardised features).
    rate : float
        Share of clean rows expected above the cutoff.
    seed : int or Generator
        Seed of the MCD subsets and the cutoff's simulation.

    Returns
    -------
    d2 : ndarray, shape (n,)
        Squared robust distances.
    cutoff : float
        Flag rows with ``d2 > cutoff``.
    method : {"mcd", "classical", "none"}

    Examples
    --------
    >>> robust_outlier_flags(np.zeros((3, 2)))[1:]
    (inf, 'none')
    """
    from scipy.stats import beta

    Z = np.asarray(Z, dtype=float)
    n, d = Z.shape
    _, rng = make_rng(seed)
    if n >= 2 * (d + 1):
        return mcd_distances(Z[None], rng)[0], mcd_cutoff(n, d, float(rate)), "mcd"
    if n > d + 1:
        mu, cov = _mean_cov(Z)
        cutoff = float(beta.ppf(1.0 - rate, d / 2, (n - d - 1) / 2) * (n - 1) ** 2 / n)
        return _d2(Z, mu, cov), cutoff, "classical"
    return np.zeros(n), math.inf, "none"
