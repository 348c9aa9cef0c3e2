"""The scikit-learn estimator class :class:`SignatureClassifier` (the attribution model in
scikit-learn's conventions) and the transformer :class:`StrokeFeatures` (raw strokes -> their
attribution features), so ``make_pipeline(StrokeFeatures(), SignatureClassifier())`` takes
strokes as they come.

This module imports scikit-learn at the top (about a second); its public home is
:mod:`puttstat.attribution.estimator`, which imports this module only when the estimator
is used.

Examples
--------
>>> import numpy as np
>>> from puttstat.attribution.sklearn_estimator import SignatureClassifier
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 5.0)])
>>> SignatureClassifier().fit(X, np.repeat([0, 1], 20)).predict(np.array([[5.0, 5.0]])).tolist()
[1]
"""
from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from swarmfit.rng import child_seed, make_rng

from .features import feature_set, stroke_features
from .training import fit_attribution

__all__ = ["SignatureClassifier", "StrokeFeatures"]


class SignatureClassifier(ClassifierMixin, BaseEstimator):
    """scikit-learn estimator around :func:`puttstat.attribution.training.fit_attribution`.

    ``fit(X, y, X_cov=None)``, ``predict_proba(X, X_cov=None)``, ``predict``,
    ``classes_``, ``is_unknown``; hyper-parameters as in ``fit_attribution``
    (``random_state`` is its ``seed``). ``model_`` is the fitted
    :class:`~puttstat.attribution.model.AttributionModel` (save it as ``model.json``).

    Parameters
    ----------
    shrinkage, temperature, unknown_quantile, deconvolve, priors, cv, structure, log_transform
        As in ``fit_attribution``.
    random_state : int
        Fold assignment.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.model_selection import cross_val_score
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 5.0)])
    >>> y = np.repeat([0, 1], 20)
    >>> float(cross_val_score(SignatureClassifier(), X, y, cv=4).mean()) > 0.9
    True
    """

    def __init__(self, shrinkage="auto", temperature="auto", unknown_quantile=0.03,
                 deconvolve=True, priors="uniform", cv=5, structure="auto", log_transform="auto",
                 random_state=0):
        self.structure = structure
        self.log_transform = log_transform
        self.shrinkage = shrinkage
        self.temperature = temperature
        self.unknown_quantile = unknown_quantile
        self.deconvolve = deconvolve
        self.priors = priors
        self.cv = cv
        self.random_state = random_state

    def fit(self, X, y, X_cov=None):
        """Train on ``X`` (and the strokes' own covariances ``X_cov``).

        Parameters
        ----------
        X : array (n, d)
        y : array (n,)
        X_cov : array (n, d, d), optional

        Returns
        -------
        SignatureClassifier
            ``self``.
        """
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError("SignatureClassifier needs at least 2 classes; got 1 class")
        yi = np.searchsorted(self.classes_, y)
        names = [str(n) for n in getattr(self, "feature_names_in_", [f"x{i}" for i in range(X.shape[1])])]
        self.model_ = fit_attribution(
            X, yi, X_cov, feature_names=names, shrinkage=self.shrinkage, temperature=self.temperature,
            unknown_quantile=self.unknown_quantile, deconvolve=self.deconvolve, priors=self.priors,
            cv=self.cv, structure=self.structure, log_transform=self.log_transform,
            seed=self.random_state)
        self.model_.classes = [str(c) for c in self.classes_]
        return self

    def _X(self, X):
        check_is_fitted(self, "model_")
        return validate_data(self, X, dtype=np.float64, reset=False)

    def predict_proba(self, X, X_cov=None):
        """Calibrated probabilities per class.

        Parameters
        ----------
        X : array (n, d)
        X_cov : array (n, d, d), optional

        Returns
        -------
        ndarray (n, C)
        """
        X = self._X(X)
        return self.model_.predict_proba(X, X_cov)

    def predict_log_proba(self, X, X_cov=None):
        """Logarithms of :meth:`predict_proba` (clipped at ``1e-300``).

        Parameters
        ----------
        X : array (n, d)
        X_cov : array (n, d, d), optional

        Returns
        -------
        ndarray (n, C)
        """
        return np.log(np.clip(self.predict_proba(X, X_cov), 1e-300, None))

    def predict(self, X, X_cov=None):
        """The most probable class per stroke.

        Parameters
        ----------
        X : array (n, d)
        X_cov : array (n, d, d), optional

        Returns
        -------
        ndarray (n,)
        """
        proba = self.predict_proba(X, X_cov)
        return self.classes_[proba.argmax(axis=1)]

    def is_unknown(self, X, X_cov=None):
        """True where a stroke is unlike every class (the model's unknown threshold).

        Parameters
        ----------
        X : array (n, d)
        X_cov : array (n, d, d), optional

        Returns
        -------
        ndarray of bool (n,)
        """
        X = self._X(X)
        return self.model_.is_unknown(X, X_cov)


class StrokeFeatures(TransformerMixin, BaseEstimator):
    """scikit-learn transformer from raw strokes to their attribution features: each stroke is
    fitted (:func:`puttstat.fit.fit_stroke`) and described by the named feature set
    (:func:`puttstat.attribution.features.feature_set`, the six phase quantities by default).

    Stateless (``fit`` learns nothing but the feature names), so it may sit in a Pipeline before
    :class:`SignatureClassifier` and be cross-validated (``cross_val_score`` on a list of strokes).

    Parameters
    ----------
    features : {"phases", "params", "both"}
        The feature set.
    components : int
        Sinusoids per stroke.
    method : str
        The fit's method (default ``"varpro"``, the exact least-squares optimum).
    fps : float, optional
        Frame rate of strokes given as ``(frames, x_cm)`` pairs (default the paper's 210).
    random_state : int
        Seed of the fits (each stroke's is a named child of it and of its position in the input).

    Examples
    --------
    >>> import numpy as np
    >>> from puttstat.synth.players import player_params, synth_stroke
    >>> strokes = [synth_stroke(player_params("P2"), np.random.default_rng(i))[0] for i in range(2)]
    >>> StrokeFeatures().fit_transform(strokes).shape
    (2, 6)
    """

    def __init__(self, features="phases", components=3, method="varpro", fps=None, random_state=0):
        self.features = features
        self.components = components
        self.method = method
        self.fps = fps
        self.random_state = random_state

    def fit(self, X, y=None):
        """Check the settings and record the feature names (nothing is learnt from ``X``).

        Parameters
        ----------
        X : sequence of strokes
            :class:`puttstat.cloud.Cloud` objects, CSV paths, ``(frames, x_cm)`` pairs or
            fitted :class:`puttstat.fit.StrokeFit` objects.
        y : ignored

        Returns
        -------
        StrokeFeatures
            ``self``.
        """
        self.feature_names_ = feature_set(self.features, int(self.components))
        self.n_features_out_ = len(self.feature_names_)
        return self

    def transform(self, X):
        """The feature matrix of the strokes ``X``.

        Parameters
        ----------
        X : sequence of strokes
            As in :meth:`fit`.

        Returns
        -------
        ndarray (n, d)
        """
        from ..fit import fit_stroke  # lazy: the fit pulls in swarmfit's optimisers

        check_is_fitted(self, "feature_names_")
        seed_int, _ = make_rng(self.random_state)
        rows = []
        for i, stroke in enumerate(_strokes(X)):
            fit = stroke if hasattr(stroke, "phases") and hasattr(stroke, "x") else fit_stroke(
                stroke, method=self.method, components=int(self.components), fps=self.fps,
                seed=child_seed(seed_int, f"stroke features {i}"))
            rows.append(stroke_features(fit, names=self.feature_names_)[0])
        return np.asarray(rows, dtype=float).reshape(len(rows), len(self.feature_names_))

    def get_feature_names_out(self, input_features=None):
        """The output feature names.

        Parameters
        ----------
        input_features : ignored

        Returns
        -------
        ndarray of str
        """
        check_is_fitted(self, "feature_names_")
        return np.asarray(self.feature_names_, dtype=object)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False  # strokes, not a numeric matrix
        tags.requires_fit = True
        tags.non_deterministic = False
        return tags


def _strokes(X) -> list:
    """The strokes of ``X`` as a list (a list, a tuple of strokes, or an object array)."""
    if isinstance(X, np.ndarray) and X.dtype != object:
        raise ValueError("StrokeFeatures: expected a sequence of strokes (clouds, CSV paths, (frames, x_cm) "
                         "pairs or fits), got a numeric array")
    return list(X)
