"""The signature model's class Gaussians: class means and shrunk covariances, and the
predictive log-likelihoods of strokes under them (see :mod:`puttstat.attribution`).

Each player is one Gaussian ``N(mu_c, Sigma_c)`` on the (log-scaled) features, with
``Sigma_c = (1 - lam) S_c + lam P``: the class sample covariance shrunk toward the pooled
within-class covariance ``P``, itself Ledoit-Wolf shrunk toward a scaled identity (in
standardised units). A stroke's own feature covariance ``Sigma_x`` widens the predictive
``N(x; mu_c, (1 + 1/n_c) Sigma_c + Sigma_x)``.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, (10, 2)) for m in (0.0, 3.0)])
>>> data = TrainingSet(X, np.repeat([0, 1], 10), 2)
>>> g = fit_gaussians(data, 0.5)
>>> g.means.shape, g.covs.shape
((2, 2), (2, 2, 2))
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmfit.errors import UserInputError

__all__ = ["LOG2PI", "ClassGaussians", "TrainingSet", "sym", "eig_floor", "ledoit_wolf", "wrap_angle",
           "deviations", "log_transform", "fit_gaussians", "log_likelihoods"]

#: ``log(2 pi)``
LOG2PI = math.log(2.0 * math.pi)


def sym(a: np.ndarray) -> np.ndarray:
    """The symmetric part of a matrix (or a stack of matrices).

    Parameters
    ----------
    a : ndarray (..., d, d)

    Returns
    -------
    ndarray (..., d, d)
        ``(a + a^T) / 2`` over the last two axes.

    Examples
    --------
    >>> sym(np.array([[1.0, 2.0], [0.0, 1.0]])).tolist()
    [[1.0, 1.0], [1.0, 1.0]]
    """
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def eig_floor(a: np.ndarray, floor: float) -> np.ndarray:
    """A symmetric matrix with its eigenvalues raised to at least ``floor``.

    Parameters
    ----------
    a : ndarray (d, d)
    floor : float

    Returns
    -------
    ndarray (d, d)

    Examples
    --------
    >>> eig_floor(np.diag([2.0, -1.0]), 0.5).round(12).tolist()
    [[2.0, 0.0], [0.0, 0.5]]
    """
    w, v = np.linalg.eigh(sym(a))
    return sym((v * np.maximum(w, floor)) @ v.T)


def ledoit_wolf(xc: np.ndarray) -> tuple[np.ndarray, float]:
    """Ledoit-Wolf (2004) shrinkage of the covariance of centred rows toward ``mu I``:
    scikit-learn's ``sklearn.covariance.ledoit_wolf(xc, assume_centered=True)``.

    Parameters
    ----------
    xc : ndarray (n, d)
        Centred rows.

    Returns
    -------
    cov : ndarray (d, d)
        ``(1 - gamma) S + gamma mu I`` with ``S = xc^T xc / n`` and ``mu = tr(S) / d``.
    gamma : float
        The shrinkage weight, in [0, 1].

    Examples
    --------
    >>> xc = np.random.default_rng(0).normal(size=(50, 3))
    >>> cov, gamma = ledoit_wolf(xc - xc.mean(axis=0))
    >>> cov.shape, 0 <= gamma <= 1
    ((3, 3), True)
    """
    from sklearn.covariance import ledoit_wolf as sklearn_ledoit_wolf  # lazy: scikit-learn is heavy

    xc = np.asarray(xc, dtype=float)
    n, d = xc.shape
    if n < 2:
        s = xc.T @ xc / max(n, 1)
        return np.trace(s) / d * np.eye(d), 1.0
    cov, gamma = sklearn_ledoit_wolf(xc, assume_centered=True)
    return cov, float(gamma)


def wrap_angle(a):
    """Angles (radians) wrapped into ``[-pi, pi)``.

    Parameters
    ----------
    a : float or ndarray

    Returns
    -------
    float or ndarray

    Examples
    --------
    >>> round(float(wrap_angle(3 * np.pi / 2)), 6)
    -1.570796
    """
    return np.mod(a + math.pi, 2 * math.pi) - math.pi


def deviations(X, mean, circ):
    """``X - mean`` with the circular features (radians) wrapped into ``[-pi, pi)``.

    Parameters
    ----------
    X : ndarray (..., d)
    mean : ndarray (d,)
    circ : ndarray of bool (d,) or None
        Which features are angles.

    Returns
    -------
    ndarray (..., d)

    Examples
    --------
    >>> deviations(np.array([[3.0, 3.0]]), np.array([-3.0, -3.0]), np.array([True, False])).round(3).tolist()
    [[-0.283, 6.0]]
    """
    d = X - mean
    if circ is not None and circ.any():
        d[..., circ] = wrap_angle(d[..., circ])
    return d


def log_transform(X, X_cov, mask):
    """``log |x|`` on the features in ``mask``; stroke covariances by the delta method.

    Parameters
    ----------
    X : ndarray (n, d)
    X_cov : ndarray (n, d, d) or None
    mask : ndarray of bool (d,)

    Returns
    -------
    X : ndarray (n, d)
    X_cov : ndarray (n, d, d) or None

    Raises
    ------
    UserInputError
        When a log-scaled feature is 0.

    Examples
    --------
    >>> X, _ = log_transform(np.array([[np.e, -2.0]]), None, np.array([True, False]))
    >>> X.tolist()
    [[1.0, -2.0]]
    """
    if not mask.any():
        return X, X_cov
    ax = np.abs(X[:, mask])
    if np.any(ax == 0):
        raise UserInputError("features: a log-scaled feature is 0 (a degenerate stroke)")
    X = X.copy()
    X[:, mask] = np.log(ax)
    if X_cov is not None:
        D = np.ones_like(X)
        D[:, mask] = 1.0 / ax
        X_cov = X_cov * D[:, :, None] * D[:, None, :]
    return X, X_cov


def _typical_noise(covs: np.ndarray) -> np.ndarray:
    """Mean of stroke covariances, leaving out those with a trace above 3 times the
    median (a few badly determined strokes must not shrink a whole class)."""
    tr = np.trace(covs, axis1=1, axis2=2)
    keep = tr <= 3.0 * np.median(tr)
    return covs[keep].mean(axis=0) if keep.any() else covs.mean(axis=0)


def _class_mean(Xc, circ):
    m = Xc.mean(axis=0)
    if circ is not None and circ.any():
        m[circ] = np.arctan2(np.sin(Xc[:, circ]).mean(axis=0), np.cos(Xc[:, circ]).mean(axis=0))
    return m


@dataclass
class ClassGaussians:
    """Fitted class Gaussians (:func:`fit_gaussians`).

    Attributes
    ----------
    means : ndarray (C, d)
        Class means (NaN for a class without strokes).
    covs : ndarray (C, d, d)
        Class covariances, before the ``1 + 1/n_c`` inflation of the predictive.
    counts : ndarray of int (C,)
        Strokes per class.
    pooled_gamma : float
        Ledoit-Wolf weight of the pooled covariance.
    """

    means: np.ndarray
    covs: np.ndarray
    counts: np.ndarray
    pooled_gamma: float


@dataclass
class TrainingSet:
    """The training strokes of an attribution model, as the model sees them.

    Attributes
    ----------
    X : ndarray (n, d)
        Features (log-scaled where the model log-scales them).
    yi : ndarray of int (n,)
        Class index per stroke.
    n_classes : int
    X_cov : ndarray (n, d, d) or None
        The strokes' own feature covariances.
    scale : ndarray (d,) or None
        Feature scales (standardised units for the shrinkage; None: ones).
    circ : ndarray of bool (d,) or None
        Circular features (angles).
    deconvolve : bool
        Subtract the strokes' own fit covariance from the class covariances.
    priors : ndarray (C,) or None
        Class priors (None: uniform).
    folds : ndarray of int (n,) or None
        Cross-validation fold per stroke (None: no cross-validation).
    """

    X: np.ndarray
    yi: np.ndarray
    n_classes: int
    X_cov: np.ndarray | None = None
    scale: np.ndarray | None = None
    circ: np.ndarray | None = None
    deconvolve: bool = True
    priors: np.ndarray | None = None
    folds: np.ndarray | None = None

    def __post_init__(self):
        if self.scale is None:
            self.scale = np.ones(self.X.shape[1])
        if self.priors is None:
            self.priors = np.full(self.n_classes, 1.0 / self.n_classes)

    def part(self, rows: np.ndarray) -> "TrainingSet":
        """The strokes selected by ``rows`` (a boolean mask), same classes and settings.

        Parameters
        ----------
        rows : ndarray of bool (n,)

        Returns
        -------
        TrainingSet
        """
        return TrainingSet(self.X[rows], self.yi[rows], self.n_classes,
                           None if self.X_cov is None else self.X_cov[rows], self.scale, self.circ,
                           self.deconvolve, self.priors, None if self.folds is None else self.folds[rows])


def fit_gaussians(data: TrainingSet, lam: float, diagonal: bool = False) -> ClassGaussians:
    """Class means and shrunk covariances, in the original units (circular features:
    circular means, wrapped deviations; ``diagonal``: variances only).

    Parameters
    ----------
    data : TrainingSet
    lam : float in [0, 1]
        Weight of the pooled covariance (a class of one stroke takes the pooled one).
    diagonal : bool
        Variances only (the naive-Bayes family).

    Returns
    -------
    ClassGaussians
    """
    X, yi, n_classes, scale, circ = data.X, data.yi, data.n_classes, data.scale, data.circ
    d = X.shape[1]
    Zc = None if data.X_cov is None else data.X_cov / np.outer(scale, scale)
    means = np.zeros((n_classes, d))
    raw = np.zeros((n_classes, d, d))
    counts = np.zeros(n_classes, dtype=int)
    noise = np.zeros((n_classes, d, d))
    centred = []
    for c in range(n_classes):
        xc = X[yi == c]
        counts[c] = len(xc)
        if len(xc) == 0:
            means[c] = np.nan
            continue
        means[c] = _class_mean(xc, circ)
        dev = deviations(xc, means[c], circ) / scale
        centred.append(dev)
        if len(xc) > 1:
            raw[c] = dev.T @ dev / (len(xc) - 1)
        if Zc is not None:
            noise[c] = _typical_noise(Zc[yi == c])
    allc = np.vstack(centred)
    dof = max(len(allc) - n_classes, 1)
    pooled_lw, gamma = ledoit_wolf(allc * math.sqrt(len(allc) / dof))
    if diagonal:
        pooled_lw = np.diag(np.sum(allc * allc, axis=0) / dof)
        gamma = 0.0
        raw = raw * np.eye(d)
        noise = noise * np.eye(d)
    pooled_noise = (noise * counts[:, None, None]).sum(axis=0) / counts.sum()
    covs = _shrunk_covariances(raw, pooled_lw, noise, pooled_noise, counts, lam,
                               data.deconvolve and Zc is not None)
    back = np.outer(scale, scale)
    return ClassGaussians(means, covs * back, counts, gamma)


def _shrunk_covariances(raw, pooled, noise, pooled_noise, counts, lam, deconvolve) -> np.ndarray:
    """``(1 - w) S_c + w P`` per class (``w = lam``, 1 for a class of one stroke), less the
    expected fit noise when deconvolving, with an eigenvalue floor."""
    d = pooled.shape[0]
    tiny = 1e-9 * max(np.trace(pooled) / d, 1e-300) + 1e-12
    covs = np.zeros_like(raw)
    for c in range(len(raw)):
        w = lam if counts[c] > 1 else 1.0
        cov = (1 - w) * raw[c] + w * pooled
        if deconvolve:
            expected_noise = (1 - w) * noise[c] + w * pooled_noise
            floor = 0.1 * max(np.linalg.eigvalsh(sym(cov)).min(), tiny)
            cov = eig_floor(cov - expected_noise, floor)
        covs[c] = eig_floor(cov, tiny)
    return covs


def log_likelihoods(X, X_cov, means, covs, counts, circ=None) -> tuple[np.ndarray, np.ndarray]:
    """``log N(x; mu_c, (1 + 1/n_c) Sigma_c + Sigma_x)`` and the squared Mahalanobis
    distances under the same covariances.

    Parameters
    ----------
    X : ndarray (n, d)
    X_cov : ndarray (n, d, d) or None
        The strokes' own feature covariances (None: exact features).
    means, covs, counts : ndarray
        The classes (:class:`ClassGaussians` fields).
    circ : ndarray of bool (d,), optional
        Circular features.

    Returns
    -------
    logl : ndarray (n, C)
    maha : ndarray (n, C)

    Examples
    --------
    >>> ll, m2 = log_likelihoods(np.zeros((1, 1)), None, np.zeros((1, 1)), np.ones((1, 1, 1)), np.array([1]))
    >>> round(float(ll[0, 0]), 4), float(m2[0, 0])
    (-1.2655, 0.0)
    """
    n, d = X.shape
    C = len(means)
    logl = np.empty((n, C))
    maha = np.empty((n, C))
    for c in range(C):
        cov = (1.0 + 1.0 / max(counts[c], 1)) * covs[c]
        cov = np.broadcast_to(cov, (n, d, d)) if X_cov is None else cov[None] + X_cov
        L = np.linalg.cholesky(sym(cov))
        r = deviations(X, means[c], circ)[:, :, None]
        z = np.linalg.solve(L, r)[:, :, 0]
        m2 = np.sum(z * z, axis=1)
        logdet = 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2)), axis=1)
        logl[:, c] = -0.5 * (m2 + logdet + d * LOG2PI)
        maha[:, c] = m2
    return logl, maha
