"""The attribution model as a scikit-learn estimator: :class:`SignatureClassifier`
(``fit``, ``predict_proba``, ``classes_``, ``get_params``; usable in pipelines and
``cross_val_score``), and :class:`StrokeFeatures`, the transformer from raw strokes to features.

The class lives in :mod:`puttstat.attribution.sklearn_estimator`, imported on first access
(PEP 562 module ``__getattr__``): scikit-learn is heavy (about a second) and only those who
use the estimator import it. Estimators pickled before the class moved (by reference to this
module) still load.

Examples
--------
>>> import numpy as np
>>> from puttstat.attribution.estimator import SignatureClassifier
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 5.0)])
>>> SignatureClassifier().fit(X, np.repeat([0, 1], 20)).predict(np.array([[0.0, 0.0]])).tolist()
[0]
"""
from __future__ import annotations

__all__ = ["SignatureClassifier", "StrokeFeatures"]  # noqa: F822 (imported lazily: scikit-learn is heavy)


def __getattr__(name):  # PEP 562: scikit-learn is imported only when the estimator is used
    if name in ("SignatureClassifier", "StrokeFeatures"):
        from . import sklearn_estimator

        value = getattr(sklearn_estimator, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
