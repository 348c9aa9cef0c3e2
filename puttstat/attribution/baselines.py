"""The scikit-learn baselines the attribution model is compared with, on the same features
and folds (:mod:`puttstat.attribution.evaluation`).

scikit-learn is imported inside the functions: it is heavy (about a second), and neither
training nor using a model needs it.

Examples
--------
>>> sorted(baseline_estimators(0))
['gaussian_nb', 'lda', 'logistic', 'qda']
"""
from __future__ import annotations

import warnings

import numpy as np

from swarmfit.extras import import_optional
from swarmfit.rng import legacy_seed

__all__ = ["BASELINES", "QDA_RANK_TOL", "baseline_estimators", "baseline_proba"]

#: the baselines' names, as in ``evaluation.json``
BASELINES = ("qda", "lda", "gaussian_nb", "logistic")
#: QDA's rank test: an eigenvalue of a class's shrunk covariance (standardised features) at or
#: below it is singular. scikit-learn's default 1e-4 is absolute, so a consistent player (a
#: feature's spread under ~1 % of the study's) failed every fit; 1e-12 refuses only covariances
#: that are zero to rounding, and a player without distinct strokes never gets here
QDA_RANK_TOL = 1e-12


def baseline_estimators(seed=0) -> dict:
    """The scikit-learn baselines, unfitted (imports scikit-learn).

    * ``qda``: standardised quadratic discriminant analysis with shrunk class
      covariances (``solver="eigen"``), ``shrinkage`` chosen by inner 3-fold log loss on
      ``[0.03, 0.1, 0.3, 0.6, 0.9]`` (never 0: singular class covariances with few trials);
      its rank test on the shrunk covariance's eigenvalues is :data:`QDA_RANK_TOL` (scikit-learn's
      1e-4 refused a player whose strokes vary little in one feature; players without distinct
      strokes are refused before, :func:`puttstat.inputs.check_distinct_strokes`);
    * ``lda``: linear discriminant analysis with Ledoit-Wolf shrinkage (``lsqr``);
    * ``gaussian_nb``: Gaussian naive Bayes;
    * ``logistic``: standardised multinomial logistic regression, ``C`` chosen among
      ``10^-2 .. 10^2`` by inner 3-fold log loss (``LogisticRegressionCV``).

    Parameters
    ----------
    seed : int
        Seed of the inner cross-validation folds.

    Returns
    -------
    dict
        Name (:data:`BASELINES`) -> scikit-learn estimator.
    """
    # scikit-learn is heavy: imported only when the baselines are evaluated
    import_optional("sklearn", "the attribution baselines")
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis, QuadraticDiscriminantAnalysis
    from sklearn.linear_model import LogisticRegressionCV
    from sklearn.model_selection import GridSearchCV, StratifiedKFold
    from sklearn.naive_bayes import GaussianNB
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    inner = StratifiedKFold(3, shuffle=True, random_state=legacy_seed(seed))
    qda = GridSearchCV(QuadraticDiscriminantAnalysis(solver="eigen", tol=QDA_RANK_TOL),
                       {"shrinkage": [0.03, 0.1, 0.3, 0.6, 0.9]}, scoring="neg_log_loss", cv=inner)
    return {
        "qda": make_pipeline(StandardScaler(), qda),
        "lda": LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto"),
        "gaussian_nb": GaussianNB(),
        "logistic": make_pipeline(StandardScaler(), LogisticRegressionCV(
            Cs=np.logspace(-2, 2, 5), cv=inner, scoring="neg_log_loss", tol=1e-3, max_iter=300)),
    }


def baseline_proba(est, X_train, y_train, X_test, n_classes: int) -> np.ndarray:
    """A clone of the scikit-learn ``est`` fitted on the training part, and its
    probabilities on ``X_test`` over all ``n_classes``.

    Parameters
    ----------
    est : scikit-learn classifier
    X_train : ndarray (n, d)
    y_train : ndarray of int (n,)
        Class indices.
    X_test : ndarray (m, d)
    n_classes : int

    Returns
    -------
    ndarray (m, n_classes)
        A class missing from the training part gets 0.
    """
    from sklearn.base import clone  # scikit-learn is heavy: imported only with the baselines

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = clone(est).fit(X_train, y_train)
        pr = e.predict_proba(X_test)
    full = np.zeros((len(X_test), n_classes))
    full[:, np.asarray(e.classes_, dtype=int)] = pr
    return full
