"""A fitted discriminative or Gaussian classifier as plain arrays (:class:`QuadraticClassifier`):
the form every scikit-learn candidate of the model choice is saved in, so that ``puttstat attribute``
predicts with numpy only (:mod:`puttstat.attribution.candidates` exports them).

Every candidate's class scores are a quadratic function of the standardised features
``z = (f(x) - centre) / scale`` (``f``: ``log |x|`` on the log-scaled features, the identity
elsewhere): ``logit_c(z) = -z^T Q_c z / 2 + b_c^T z + k_c`` and ``P(c | x) = softmax(logit(z))``.
A Gaussian class (QDA, naive Bayes) has ``Q_c`` its precision, ``b_c = Q_c mu_c`` and
``k_c = -mu_c^T Q_c mu_c / 2 - log|Sigma_c| / 2 + log pi_c``; a linear model (logistic regression,
LDA) has ``Q_c = 0`` (Hastie, Tibshirani & Friedman, *Elements of Statistical Learning*,
Sect. 4.3-4.4).

Examples
--------
>>> import numpy as np
>>> clf = QuadraticClassifier("linear", ["a", "b"], ["x"], [], np.zeros(1), np.ones(1),
...                           np.zeros((2, 1, 1)), np.array([[0.0], [1.0]]), np.zeros(2))
>>> clf.predict_proba(np.array([[0.0], [50.0]])).round(3).tolist()
[[0.5, 0.5], [0.0, 1.0]]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmfit.errors import UserInputError

from .calibration import softmax
from .gaussians import log_transform

__all__ = ["QuadraticClassifier"]


@dataclass
class QuadraticClassifier:
    """Class scores quadratic in the standardised features (see the module docstring).

    Attributes
    ----------
    name : str
        The candidate's name in ``evaluation.json`` (``"logistic"``, ``"qda_log"``, ...).
    classes : list of str
    feature_names : list of str
    log_features : list of str
        Features taken as ``log |x|`` before standardising.
    centre, scale : ndarray (d,)
    Q : ndarray (C, d, d)
    b : ndarray (C, d)
    k : ndarray (C,)
    """

    name: str
    classes: list
    feature_names: list
    log_features: list
    centre: np.ndarray
    scale: np.ndarray
    Q: np.ndarray
    b: np.ndarray
    k: np.ndarray

    def logits(self, X) -> np.ndarray:
        """Class scores ``logit_c`` of the strokes' features.

        Parameters
        ----------
        X : array (n, d)

        Returns
        -------
        ndarray (n, C)
        """
        X = np.asarray(X, dtype=float)
        mask = np.array([n in self.log_features for n in self.feature_names], dtype=bool)
        X, _ = log_transform(X, None, mask)
        z = (X - self.centre) / self.scale
        quad = np.einsum("ni,cij,nj->nc", z, self.Q, z)
        return -0.5 * quad + z @ self.b.T + self.k

    def predict_proba(self, X) -> np.ndarray:
        """``P(player | stroke)``, rows summing to 1.

        Parameters
        ----------
        X : array (n, d)

        Returns
        -------
        ndarray (n, C)
        """
        return softmax(self.logits(X))

    def to_json(self) -> dict:
        """The classifier as a plain JSON dict (what :meth:`from_json` reads).

        Returns
        -------
        dict
        """
        return {"name": self.name, "form": "softmax(-z'Qz/2 + b'z + k), z = (f(x) - centre) / scale",
                "classes": list(self.classes), "feature_names": list(self.feature_names),
                "log_features": list(self.log_features), "centre": self.centre.tolist(),
                "scale": self.scale.tolist(), "Q": self.Q.tolist(), "b": self.b.tolist(), "k": self.k.tolist()}

    @classmethod
    def from_json(cls, obj: dict, *, source: str = "model") -> "QuadraticClassifier":
        """Rebuild a classifier from :meth:`to_json`.

        Parameters
        ----------
        obj : dict
        source : str
            Named in errors.

        Returns
        -------
        QuadraticClassifier

        Raises
        ------
        UserInputError
            A damaged object, naming ``source``.
        """
        try:
            classes, names = [str(c) for c in obj["classes"]], [str(n) for n in obj["feature_names"]]
            C, d = len(classes), len(names)
            arr = {key: np.asarray(obj[key], dtype=float) for key in ("centre", "scale", "Q", "b", "k")}
            clf = cls(str(obj["name"]), classes, names, [str(n) for n in obj["log_features"]],
                      arr["centre"].reshape(d), arr["scale"].reshape(d), arr["Q"].reshape(C, d, d),
                      arr["b"].reshape(C, d), arr["k"].reshape(C))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise UserInputError(f"{source}: classifier: damaged ({type(exc).__name__}: {exc})") from None
        finite = all(np.all(np.isfinite(a)) for a in (clf.centre, clf.scale, clf.Q, clf.b, clf.k))
        if not finite or np.any(clf.scale <= 0) or not set(clf.log_features) <= set(names):
            raise UserInputError(f"{source}: classifier: damaged (non-finite or invalid values)")
        return clf
