"""Unknown-player rules: ours (the signature model's threshold) and the plain baseline
(a pooled Mahalanobis threshold), see :mod:`puttstat.attribution`.

Ours: ``D2 = min_c`` squared Mahalanobis distance of a stroke to the players under the
predictive covariances; a stroke is "unknown" when ``D2`` exceeds the ``1 - q`` quantile
(``q = unknown_quantile``, default 0.03) of the out-of-fold ``D2`` of the training strokes,
so that about ``q`` of known players' strokes are flagged.

Examples
--------
>>> import numpy as np
>>> round(unknown_threshold(np.arange(101.0), 0.03), 6)
97.0
"""
from __future__ import annotations

import math

import numpy as np

from .crossval import stratified_folds
from .gaussians import sym

__all__ = ["BASELINE_UNKNOWN_RATE", "unknown_threshold", "pooled_mahalanobis_unknown"]

#: false-flag rate of the plain Mahalanobis unknown-player rule of the baselines
BASELINE_UNKNOWN_RATE = 0.05


def unknown_threshold(d2: np.ndarray, quantile: float) -> float:
    """The unknown-player threshold: the ``1 - quantile`` quantile of the (out-of-fold)
    nearest-player squared distances of the training strokes.

    Parameters
    ----------
    d2 : ndarray (n,)
        Squared distances (infinite ones, of strokes whose class was absent from their
        fold's training part, are left out).
    quantile : float in (0, 0.5)
        Share of training strokes above the threshold.

    Returns
    -------
    float
        ``inf`` when no distance is finite.
    """
    finite = np.isfinite(d2)
    return float(np.quantile(d2[finite], 1.0 - quantile)) if np.any(finite) else math.inf


def _pooled_d2(X_train, yi_train, X_test) -> np.ndarray:
    """Squared Mahalanobis distance of ``X_test`` to the nearest class mean under the pooled
    within-class sample covariance of the training strokes."""
    classes = np.unique(yi_train)
    means = np.array([X_train[yi_train == c].mean(axis=0) for c in classes])
    dev = X_train - means[np.searchsorted(classes, yi_train)]
    L = np.linalg.cholesky(sym(dev.T @ dev / max(len(X_train) - len(classes), 1)))
    diff = (np.asarray(X_test, dtype=float)[:, None, :] - means[None]).reshape(-1, X_train.shape[1])
    z = np.linalg.solve(L, diff.T).T
    return np.sum(z * z, axis=1).reshape(len(X_test), len(classes)).min(axis=1)


def pooled_mahalanobis_unknown(X_train, yi_train, X_test, *, rate: float = BASELINE_UNKNOWN_RATE,
                               n_splits: int = 5, seed=0):
    """The plain unknown-player baseline: squared Mahalanobis distance to the nearest class
    mean under the pooled within-class sample covariance (LDA's class conditionals),
    flagged above the ``1 - rate`` quantile of the training strokes' out-of-fold distances
    (stratified ``n_splits`` folds), so that about ``rate`` of known strokes are flagged.

    Parameters
    ----------
    X_train : ndarray (n, d)
    yi_train : ndarray of int (n,)
        Class index per training stroke.
    X_test : ndarray (m, d)
    rate : float
        Intended false-flag rate.
    n_splits : int
        Folds for the out-of-fold distances (reduced to the smallest class size).
    seed : int or Generator
        Fold assignment.

    Returns
    -------
    d2 : ndarray (m,)
    flags : ndarray of bool (m,)
    threshold : float

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, (50, 2)) for m in (0.0, 5.0)])
    >>> d2, flag, thr = pooled_mahalanobis_unknown(X, np.repeat([0, 1], 50), np.array([[0.0, 0.0], [20.0, 0.0]]))
    >>> flag.tolist()
    [False, True]
    """
    X_train = np.asarray(X_train, dtype=float)
    yi_train = np.asarray(yi_train)
    folds = stratified_folds(yi_train, int(min(n_splits, np.bincount(yi_train).min())), seed)
    oof = np.empty(len(X_train))
    for f in np.unique(folds):
        tr, te = folds != f, folds == f
        oof[te] = _pooled_d2(X_train[tr], yi_train[tr], X_train[te])
    thr = float(np.quantile(oof, 1.0 - rate))
    d2 = _pooled_d2(X_train, yi_train, X_test)
    return d2, d2 > thr, thr
