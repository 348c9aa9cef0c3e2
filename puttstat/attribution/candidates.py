"""The candidates of the attribution model choice besides the signature model: the scikit-learn
baselines (:mod:`puttstat.attribution.baselines`, on the raw features) and the same discriminative
models on the signature model's own features (``log |x|`` of the durations, amplitudes and speed),
fitted with scikit-learn and exported as plain arrays
(:class:`~puttstat.attribution.quadratic.QuadraticClassifier`) so that ``puttstat attribute``
needs numpy only.

scikit-learn is imported inside the functions (about a second), as in the baselines.

Examples
--------
>>> sorted(candidate_estimators(0))
['gaussian_nb', 'lda', 'logistic', 'logistic_log', 'qda', 'qda_log']
"""
from __future__ import annotations

import warnings
from typing import Sequence

import numpy as np

from .baselines import baseline_estimators
from .gaussians import log_transform
from .quadratic import QuadraticClassifier

__all__ = ["LOG_CANDIDATES", "candidate_estimators", "log_feature_mask", "on_log_features", "fit_candidate",
           "export_classifier"]

#: candidates fitted on the signature model's log-scaled features (name -> the baseline they repeat)
LOG_CANDIDATES = {"logistic_log": "logistic", "qda_log": "qda"}


def candidate_estimators(seed=0) -> dict:
    """Every scikit-learn candidate, unfitted: the baselines and :data:`LOG_CANDIDATES`
    (the same estimators, applied to :func:`on_log_features`).

    Parameters
    ----------
    seed : int
        Seed of their inner cross-validation folds.

    Returns
    -------
    dict
        Name -> scikit-learn estimator.
    """
    est = baseline_estimators(seed)
    fresh = baseline_estimators(seed)
    est.update({name: fresh[base] for name, base in LOG_CANDIDATES.items()})
    return est


def log_feature_mask(X) -> np.ndarray:
    """The features the signature model takes as ``log |x|`` by default (every one whose values
    all have one sign and are never 0, :func:`puttstat.attribution.training.fit_attribution`).

    Parameters
    ----------
    X : array (n, d)

    Returns
    -------
    ndarray of bool (d,)

    Examples
    --------
    >>> log_feature_mask(np.array([[1.0, -2.0, 0.0], [3.0, -1.0, 1.0]])).tolist()
    [True, True, False]
    """
    X = np.asarray(X, dtype=float)
    return np.all(X > 0, axis=0) | np.all(X < 0, axis=0)


def on_log_features(X, mask) -> np.ndarray:
    """``X`` with the masked features as ``log |x|``.

    Parameters
    ----------
    X : array (n, d)
    mask : array of bool (d,)

    Returns
    -------
    ndarray (n, d)
    """
    return log_transform(np.asarray(X, dtype=float), None, np.asarray(mask, dtype=bool))[0]


def fit_candidate(est, X, yi):
    """A clone of ``est`` fitted on ``(X, yi)`` (warnings of the inner searches silenced).

    Parameters
    ----------
    est : scikit-learn estimator
    X : ndarray (n, d)
    yi : ndarray of int (n,)

    Returns
    -------
    scikit-learn estimator
    """
    from sklearn.base import clone  # scikit-learn is heavy: imported only when candidates are fitted

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return clone(est).fit(X, yi)


def _unwrapped(est):
    """``(centre, scale, final estimator)`` of a fitted estimator or scaler pipeline."""
    from sklearn.model_selection import GridSearchCV
    from sklearn.pipeline import Pipeline

    centre = scale = None
    if isinstance(est, Pipeline):
        scaler = est.steps[0][1]
        centre, scale = np.asarray(scaler.mean_, dtype=float), np.asarray(scaler.scale_, dtype=float)
        est = est.steps[-1][1]
    if isinstance(est, GridSearchCV):
        est = est.best_estimator_
    return centre, scale, est


def _linear_form(coef, intercept, d: int) -> tuple:
    """``(Q, b, k)`` of linear scores (two classes: scikit-learn's one score is class 1's against 0)."""
    coef, intercept = np.atleast_2d(coef), np.atleast_1d(intercept)
    if coef.shape[0] == 1:
        coef, intercept = np.vstack([np.zeros(d), coef[0]]), np.array([0.0, intercept[0]])
    return np.zeros((len(coef), d, d)), coef, intercept


def _gaussian_form(means, precisions, logdets, priors) -> tuple:
    """``(Q, b, k)`` of Gaussian classes."""
    b = np.einsum("cij,cj->ci", precisions, means)
    k = -0.5 * np.einsum("ci,ci->c", means, b) - 0.5 * logdets + np.log(priors)
    return precisions, b, k


def _scores_form(est, d: int) -> tuple:
    """``(Q, b, k)`` of a fitted final estimator (QDA, LDA, Gaussian naive Bayes or logistic)."""
    from sklearn.discriminant_analysis import QuadraticDiscriminantAnalysis
    from sklearn.naive_bayes import GaussianNB

    if isinstance(est, QuadraticDiscriminantAnalysis):
        prec = np.array([(R / S) @ R.T for R, S in zip(est.rotations_, est.scalings_)])
        logdets = np.array([np.sum(np.log(S)) for S in est.scalings_])
        return _gaussian_form(est.means_, prec, logdets, est.priors_)
    if isinstance(est, GaussianNB):
        prec = np.array([np.diag(1.0 / v) for v in est.var_])
        logdets = np.sum(np.log(2 * np.pi * est.var_), axis=1)
        return _gaussian_form(est.theta_, prec, logdets, est.class_prior_)
    return _linear_form(est.coef_, est.intercept_, d)  # LDA, logistic regression


def export_classifier(est, name: str, classes: Sequence[str], feature_names: Sequence[str],
                      log_features: Sequence[str] = ()) -> QuadraticClassifier:
    """A fitted candidate as plain arrays (its probabilities are scikit-learn's, to rounding).

    Parameters
    ----------
    est : fitted scikit-learn estimator
        One of :func:`candidate_estimators`, fitted on every class (indices ``0 .. C-1``).
    name : str
    classes : sequence of str
    feature_names : sequence of str
    log_features : sequence of str
        The features it was fitted on as ``log |x|``.

    Returns
    -------
    QuadraticClassifier

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X, y = rng.normal(size=(40, 2)) + np.repeat([[0, 0], [2, 2]], 20, axis=0), np.repeat([0, 1], 20)
    >>> est = fit_candidate(candidate_estimators(0)["lda"], X, y)
    >>> clf = export_classifier(est, "lda", ["a", "b"], ["f1", "f2"])
    >>> bool(np.allclose(clf.predict_proba(X), est.predict_proba(X)))
    True
    """
    d = len(feature_names)
    centre, scale, final = _unwrapped(est)
    Q, b, k = _scores_form(final, d)
    return QuadraticClassifier(name, [str(c) for c in classes], [str(n) for n in feature_names],
                               [str(n) for n in log_features],
                               np.zeros(d) if centre is None else centre, np.ones(d) if scale is None else scale,
                               np.asarray(Q, dtype=float), np.asarray(b, dtype=float), np.asarray(k, dtype=float))
