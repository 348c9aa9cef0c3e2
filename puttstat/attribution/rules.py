"""Unknown-player rules a study chooses from (:mod:`puttstat.attribution.lopo`), and the chosen
one as plain arrays (:class:`UnknownRule`, numpy only: ``puttstat attribute`` applies it).

Each rule scores a stroke by a squared distance to the nearest known player and flags it above
a threshold (the ``1 - rate`` quantile of the known strokes' out-of-fold scores):

``signature``
    The signature model's own distance: Mahalanobis under each player's predictive covariance
    ``(1 + 1/n_c) Sigma_c + Sigma_x`` (class covariances shrunk toward the pooled one, the
    stroke's own fit covariance added), on the log-scaled features.
``mahalanobis``
    The plain baseline: Mahalanobis distance to the nearest player mean under the pooled
    within-player sample covariance (LDA's class conditionals) of the raw features.
``mahalanobis_log``
    The same on the signature model's log-scaled features (durations, amplitudes and speed
    vary multiplicatively from trial to trial).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, (30, 2)) for m in (0.0, 5.0)])
>>> fitted = fit_pooled(X, np.repeat([0, 1], 30), [False, False])
>>> (pooled_scores(fitted, np.array([[0.0, 0.0], [20.0, 0.0]])) > 9).tolist()
[False, True]
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmfit.errors import UserInputError

from .gaussians import log_transform, sym

__all__ = ["RULES", "RULE_TEXT", "PooledGaussians", "fit_pooled", "pooled_scores", "UnknownRule"]

#: the unknown-player rules, in the order ties are broken
RULES = ("signature", "mahalanobis", "mahalanobis_log")
#: how ``evaluation.json`` describes them
RULE_TEXT = {
    "signature": "squared Mahalanobis distance to the nearest player under the signature model's predictive "
                 "covariances (log-scaled features, the stroke's own fit covariance added)",
    "mahalanobis": "squared Mahalanobis distance to the nearest player mean under the pooled within-player "
                   "sample covariance (raw features)",
    "mahalanobis_log": "squared Mahalanobis distance to the nearest player mean under the pooled within-player "
                       "sample covariance of the log-scaled features",
}


@dataclass
class PooledGaussians:
    """Player means and the Cholesky factor of the pooled within-player covariance.

    Attributes
    ----------
    means : ndarray (C, d)
    chol : ndarray (d, d)
        Lower triangular, ``chol @ chol.T`` the pooled covariance.
    log_mask : ndarray of bool (d,)
        Features taken as ``log |x|`` first.
    """

    means: np.ndarray
    chol: np.ndarray
    log_mask: np.ndarray


def fit_pooled(X, yi, log_mask) -> PooledGaussians:
    """Player means and pooled within-player sample covariance (``n - C`` degrees of freedom).

    Parameters
    ----------
    X : array (n, d)
    yi : array of int (n,)
    log_mask : array of bool (d,)

    Returns
    -------
    PooledGaussians

    Raises
    ------
    numpy.linalg.LinAlgError
        When the pooled covariance is singular (too few strokes for the features).
    """
    log_mask = np.asarray(log_mask, dtype=bool)
    X = log_transform(np.asarray(X, dtype=float), None, log_mask)[0]
    yi = np.asarray(yi)
    classes = np.unique(yi)
    means = np.array([X[yi == c].mean(axis=0) for c in classes])
    dev = X - means[np.searchsorted(classes, yi)]
    cov = sym(dev.T @ dev / max(len(X) - len(classes), 1))
    return PooledGaussians(means, np.linalg.cholesky(cov), log_mask)


def pooled_scores(fitted: PooledGaussians, X) -> np.ndarray:
    """Squared Mahalanobis distance of each stroke to the nearest player mean.

    Parameters
    ----------
    fitted : PooledGaussians
    X : array (m, d)

    Returns
    -------
    ndarray (m,)
    """
    X = log_transform(np.asarray(X, dtype=float), None, fitted.log_mask)[0]
    diff = (X[:, None, :] - fitted.means[None]).reshape(-1, X.shape[1])
    z = np.linalg.solve(fitted.chol, diff.T).T
    return np.sum(z * z, axis=1).reshape(len(X), len(fitted.means)).min(axis=1)


@dataclass
class UnknownRule:
    """The unknown-player rule a study chose, ready to apply.

    Attributes
    ----------
    name : str
        One of :data:`RULES`.
    rate : float
        The false-flag rate it was calibrated for.
    threshold : float
        Flag a stroke whose score exceeds it.
    pooled : PooledGaussians or None
        The Mahalanobis rules' means and covariance (None for ``signature``, which uses the
        model's own distance).
    """

    name: str
    rate: float
    threshold: float
    pooled: PooledGaussians | None = None

    def scores(self, X, signature_d2=None) -> np.ndarray:
        """The rule's score of each stroke (``signature_d2``: the model's distances, for ``signature``).

        Parameters
        ----------
        X : array (m, d)
        signature_d2 : array (m,), optional

        Returns
        -------
        ndarray (m,)
        """
        if self.pooled is None:
            return np.asarray(signature_d2, dtype=float)
        return pooled_scores(self.pooled, X)

    def to_json(self) -> dict:
        """The rule as a plain JSON dict (what :meth:`from_json` reads).

        Returns
        -------
        dict
        """
        out = {"name": self.name, "rule": RULE_TEXT.get(self.name, self.name), "rate": float(self.rate),
               "threshold": float(self.threshold) if math.isfinite(self.threshold) else None}
        if self.pooled is not None:
            out.update(means=self.pooled.means.tolist(), cholesky=self.pooled.chol.tolist(),
                       log_mask=[bool(v) for v in self.pooled.log_mask])
        return out

    @classmethod
    def from_json(cls, obj: dict, *, n_classes: int, d: int, source: str = "model") -> "UnknownRule":
        """Rebuild a rule from :meth:`to_json`.

        Parameters
        ----------
        obj : dict
        n_classes, d : int
            The model's players and features.
        source : str
            Named in errors.

        Returns
        -------
        UnknownRule
        """
        try:
            name = str(obj["name"])
            thr = math.inf if obj["threshold"] is None else float(obj["threshold"])
            pooled = None
            if name != "signature":
                pooled = PooledGaussians(np.asarray(obj["means"], dtype=float).reshape(n_classes, d),
                                         np.asarray(obj["cholesky"], dtype=float).reshape(d, d),
                                         np.asarray(obj["log_mask"], dtype=bool).reshape(d))
            rule = cls(name, float(obj["rate"]), thr, pooled)
        except (KeyError, TypeError, ValueError) as exc:
            raise UserInputError(f"{source}: unknown_rule: damaged ({type(exc).__name__}: {exc})") from None
        ok = name in RULES and 0 < rule.rate < 1 and not math.isnan(thr)
        if pooled is not None:
            finite = np.all(np.isfinite(pooled.means)) and np.all(np.isfinite(pooled.chol))
            ok = ok and bool(finite and np.all(np.diag(pooled.chol) > 0))
        if not ok:
            raise UserInputError(f"{source}: unknown_rule: damaged (non-finite or invalid values)")
        return rule
