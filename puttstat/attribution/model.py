"""The fitted attribution model (:class:`AttributionModel`): plain arrays, numpy-only
predictions, and its ``model.json`` (:meth:`AttributionModel.to_json`, :func:`load_model`).

Import cost matters here: ``puttstat attribute`` loads a model with numpy only (no
scikit-learn, pandas or matplotlib).

Examples
--------
>>> import numpy as np
>>> m = AttributionModel(["a", "b"], ["x"], np.array([[0.0], [4.0]]), np.ones((2, 1, 1)),
...                      np.array([10, 10]), np.array([0.5, 0.5]))
>>> m.predict(np.array([[0.5], [3.0]])).tolist()
['a', 'b']
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.io import read_json, write_json_atomic

from .calibration import calibrated
from .gaussians import log_likelihoods, log_transform, sym
from .quadratic import QuadraticClassifier
from .rules import UnknownRule
from .stacking import STACK, StackedClassifier

__all__ = ["SCHEMA_VERSION", "MODEL_MAGNITUDE", "AttributionModel", "load_model"]

#: ``model.json`` schema; a model of another version is refused on load
SCHEMA_VERSION = "puttstat.attribution/1"
#: a model's means lie within +-MODEL_MAGNITUDE and its covariances' eigenvalues within
#: [1 / MODEL_MAGNITUDE, MODEL_MAGNITUDE]: a squared distance (x - mean)^2 / variance then stays
#: below 1e301, finite; a stroke's features are frames, cm and m/s, far inside (an edited or
#: damaged model.json beyond is named, not computed with: it overflowed with a numpy warning)
MODEL_MAGNITUDE = 1e100


@dataclass
class AttributionModel:
    """A fitted attribution model: plain arrays, JSON round trip, numpy-only predictions.

    Build one with :func:`puttstat.attribution.training.fit_attribution` (or
    :class:`puttstat.attribution.estimator.SignatureClassifier`), save it with :meth:`save`,
    load it with :func:`load_model`.

    Attributes
    ----------
    classes : list of str
        The players.
    feature_names : list of str
    means : ndarray (C, d)
        Class means (on the model's scale: log-scaled features as logs).
    covs : ndarray (C, d, d)
        Class covariances.
    counts : ndarray of int (C,)
        Training strokes per class.
    priors : ndarray (C,)
    temperature : float
        Calibration temperature ``T``.
    shrinkage : float
        Weight of the pooled covariance.
    pooled_gamma : float
        Ledoit-Wolf weight of the pooled covariance.
    unknown_quantile : float
        Share of (out-of-fold) training strokes above the unknown threshold.
    unknown_threshold : float
        Squared Mahalanobis distance above which a stroke is unknown.
    deconvolve : bool
        Whether the strokes' own fit noise was subtracted from the class covariances.
    floor : float
        Calibration floor ``eps``.
    circular : list of str
        Angle features.
    log_features : list of str
        Features modelled as ``log |x|``.
    info : dict
        Training details (selection, cross-validation, study settings).
    classifier : QuadraticClassifier, StackedClassifier or None
        The candidate a study chose by cross-validation when it is not the signature model
        (:func:`puttstat.attribution.selection.choose_model`): it then gives the probabilities;
        None: the signature model's own (calibrated Gaussians).
    unknown_rule : UnknownRule or None
        The unknown-player rule a study chose by leave-one-player-out
        (:func:`puttstat.attribution.lopo.choose_rule`); None: ``distance2 > unknown_threshold``.
    """

    classes: list[str]
    feature_names: list[str]
    means: np.ndarray
    covs: np.ndarray
    counts: np.ndarray
    priors: np.ndarray
    temperature: float = 1.0
    shrinkage: float = 0.5
    pooled_gamma: float = 0.0
    unknown_quantile: float = 0.03
    unknown_threshold: float = math.inf
    deconvolve: bool = True
    floor: float = 0.0
    circular: list[str] = field(default_factory=list)
    log_features: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    classifier: QuadraticClassifier | StackedClassifier | None = None
    unknown_rule: UnknownRule | None = None

    @property
    def rule_name(self) -> str:
        """The name of the unknown-player rule applied (``"signature"`` without a chosen rule)."""
        return "signature" if self.unknown_rule is None else self.unknown_rule.name

    @property
    def model_name(self) -> str:
        """The name of the model giving the probabilities (``"signature"`` or a candidate's)."""
        return "signature" if self.classifier is None else self.classifier.name

    @property
    def _circ(self) -> np.ndarray:
        return np.array([n in self.circular for n in self.feature_names], dtype=bool)

    # -- predictions
    def _check_X(self, X, X_cov):
        X = self._raw(X)
        d = len(self.feature_names)
        if X_cov is not None:
            X_cov = np.asarray(X_cov, dtype=float)
            if X_cov.ndim == 2:
                X_cov = X_cov[None]
            if X_cov.shape != (X.shape[0], d, d):
                raise UserInputError(f"feature covariances: expected shape {(X.shape[0], d, d)}, got {X_cov.shape}")
            if not np.all(np.isfinite(X_cov)):
                raise UserInputError("feature covariances: contain NaN or infinity")
            X_cov = sym(X_cov)
        if self.log_features:
            X, X_cov = log_transform(X, X_cov, np.array([n in self.log_features for n in self.feature_names]))
        return X, X_cov

    def log_likelihoods(self, X, X_cov=None) -> np.ndarray:
        """``log p(x | player)`` under the predictive Gaussians.

        Parameters
        ----------
        X : array (n, d) or (d,)
            Features of the strokes.
        X_cov : array (n, d, d) or (d, d), optional
            Their own feature covariances.

        Returns
        -------
        ndarray (n, C)
        """
        X, X_cov = self._check_X(X, X_cov)
        return log_likelihoods(X, X_cov, self.means, self.covs, self.counts, self._circ)[0]

    def logits(self, X, X_cov=None) -> np.ndarray:
        """Uncalibrated ``log p(x | c) + log pi_c``.

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        ndarray (n, C)
        """
        return self.log_likelihoods(X, X_cov) + np.log(self.priors)

    def predict_proba(self, X, X_cov=None) -> np.ndarray:
        """Calibrated ``P(player | stroke)``, rows summing to 1: the chosen
        :attr:`classifier`'s when there is one (a candidate ignores ``X_cov``; the stack mixes in the
        signature model's own probabilities, which use it), else the signature model's.

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        ndarray (n, C)
        """
        if isinstance(self.classifier, StackedClassifier):
            sig = calibrated(self.logits(X, X_cov), self.temperature, self.floor) \
                if "signature" in self.classifier.weights else None
            return self.classifier.predict_proba(self._raw(X), sig)
        if self.classifier is not None:
            return self.classifier.predict_proba(self._raw(X))
        return calibrated(self.logits(X, X_cov), self.temperature, self.floor)

    def _raw(self, X) -> np.ndarray:
        """``X`` checked (shape, finite) and not log-scaled: what the :attr:`classifier` reads."""
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None]
        d = len(self.feature_names)
        if X.ndim != 2 or X.shape[1] != d:
            raise UserInputError(f"features: expected shape (n, {d}), got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise UserInputError("features: contain NaN or infinity")
        return X

    def predict(self, X, X_cov=None) -> np.ndarray:
        """The most probable player per stroke.

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        ndarray of str (n,)
        """
        return np.asarray(self.classes, dtype=object)[self.predict_proba(X, X_cov).argmax(axis=1)]

    def distance2(self, X, X_cov=None) -> np.ndarray:
        """Squared Mahalanobis distance to the nearest player (the unknown score).

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        ndarray (n,)
        """
        X, X_cov = self._check_X(X, X_cov)
        return log_likelihoods(X, X_cov, self.means, self.covs, self.counts, self._circ)[1].min(axis=1)

    def is_unknown(self, X, X_cov=None) -> np.ndarray:
        """True where a stroke is unlike every known player: the chosen :attr:`unknown_rule`'s
        score above its threshold, or (without one) ``distance2 > unknown_threshold``.

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        ndarray of bool (n,)
        """
        return self.unknown_scores(X, X_cov)[0]

    def unknown_scores(self, X, X_cov=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(flags, scores of the applied rule, distance2)`` of the strokes.

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        tuple of ndarray (n,)
        """
        d2 = self.distance2(X, X_cov)
        if self.unknown_rule is None:
            return d2 > self.unknown_threshold, d2, d2
        score = self.unknown_rule.scores(self._raw(X), d2)
        return score > self.unknown_rule.threshold, score, d2

    def attribute(self, X, X_cov=None) -> list[dict]:
        """One record per stroke: who made it, how sure, and whether it is unknown.

        Parameters
        ----------
        X : array (n, d) or (d,)
        X_cov : array (n, d, d) or (d, d), optional

        Returns
        -------
        list of dict
            ``probabilities`` (player -> p), ``player``, ``unknown``, ``distance2`` (the
            signature model's), ``model`` (:attr:`model_name`), ``unknown_rule``
            (:attr:`rule_name`) and ``unknown_score`` (the rule's score).
        """
        p = self.predict_proba(X, X_cov)
        flags, scores, d2 = self.unknown_scores(X, X_cov)
        out = []
        for row, fl, sc, dd in zip(p, flags, scores, d2):
            out.append({
                "probabilities": {c: float(v) for c, v in zip(self.classes, row)},
                "player": self.classes[int(row.argmax())],
                "unknown": bool(fl),
                "distance2": float(dd),
                "model": self.model_name,
                "unknown_rule": self.rule_name,
                "unknown_score": float(sc),
            })
        return out

    # -- persistence
    def to_json(self) -> dict:
        """The model as a plain JSON dict (``schema_version`` first).

        Returns
        -------
        dict
            What :meth:`from_json` reads back.
        """
        return {
            "schema_version": SCHEMA_VERSION,
            "classes": list(self.classes),
            "feature_names": list(self.feature_names),
            "means": self.means.tolist(),
            "covariances": self.covs.tolist(),
            "counts": [int(c) for c in self.counts],
            "priors": self.priors.tolist(),
            "temperature": float(self.temperature),
            "floor": float(self.floor),
            "circular_features": list(self.circular),
            "log_features": list(self.log_features),
            "shrinkage": float(self.shrinkage),
            "pooled_ledoit_wolf": float(self.pooled_gamma),
            "deconvolve": bool(self.deconvolve),
            "unknown": {
                "rule": "unknown when the squared Mahalanobis distance to the nearest player "
                        "(predictive covariance) exceeds the threshold",
                "quantile": float(self.unknown_quantile),
                "threshold": float(self.unknown_threshold) if math.isfinite(self.unknown_threshold) else None,
            },
            "info": self.info,
            **({} if self.classifier is None else {"classifier": self.classifier.to_json()}),
            **({} if self.unknown_rule is None else {"unknown_rule": self.unknown_rule.to_json()}),
        }

    @classmethod
    def from_json(cls, obj, *, source: str = "model") -> "AttributionModel":
        """Rebuild a model from :meth:`to_json`.

        Fields added to schema version 1 after its first files were written default to
        what the model did before they existed, so older files predict as they did:
        ``log_features`` to ``[]`` (no log scale), ``circular_features`` to ``[]`` (no
        angle wrapping), ``floor`` to ``0`` (plain ``softmax(logits / T)``) and ``classifier``
        to None (the signature model's probabilities), ``unknown_rule`` to None
        (``distance2 > unknown_threshold``).

        Parameters
        ----------
        obj : dict
            The JSON object.
        source : str
            Named in errors (the file).

        Returns
        -------
        AttributionModel

        Raises
        ------
        UserInputError
            A wrong version or a damaged object, naming ``source``.
        """
        if not isinstance(obj, dict):
            raise UserInputError(f"{source}: not an attribution model (expected a JSON object)")
        version = obj.get("schema_version")
        if version != SCHEMA_VERSION:
            raise UserInputError(f"{source}: model schema version {version!r} is not supported "
                                 f"(this puttstat reads {SCHEMA_VERSION!r}); retrain with `puttstat study`")
        try:
            model = cls._from_fields(obj)
        except (KeyError, TypeError, ValueError) as exc:
            raise UserInputError(f"{source}: damaged attribution model ({type(exc).__name__}: {exc})") from None
        if not model._valid():
            raise UserInputError(f"{source}: damaged attribution model (non-finite or invalid values)")
        model._check_magnitudes(source)
        if obj.get("classifier") is not None:
            stacked = isinstance(obj["classifier"], dict) and obj["classifier"].get("name") == STACK
            kind = StackedClassifier if stacked else QuadraticClassifier
            model.classifier = kind.from_json(obj["classifier"], source=source)
            if model.classifier.classes != model.classes or model.classifier.feature_names != model.feature_names:
                raise UserInputError(f"{source}: classifier: its classes or features are not the model's")
        if obj.get("unknown_rule") is not None:
            model.unknown_rule = UnknownRule.from_json(obj["unknown_rule"], n_classes=len(model.classes),
                                                       d=len(model.feature_names), source=source)
        return model

    def _check_magnitudes(self, source: str) -> None:
        """Means and covariances within :data:`MODEL_MAGNITUDE`, or a one-line error naming the field."""
        big = np.abs(self.means).max()
        if big > MODEL_MAGNITUDE:
            raise UserInputError(f"{source}: means: {big:g} is beyond +-{MODEL_MAGNITUDE:g} (damaged attribution "
                                 "model?)")
        eig = np.linalg.eigvalsh(sym(self.covs))
        lo, hi = float(eig.min()), float(eig.max())
        if lo < 1 / MODEL_MAGNITUDE or hi > MODEL_MAGNITUDE:
            raise UserInputError(f"{source}: covariances: eigenvalue {lo if lo < 1 / MODEL_MAGNITUDE else hi:g} "
                                 f"outside [{1 / MODEL_MAGNITUDE:g}, {MODEL_MAGNITUDE:g}] (damaged attribution model?)")

    @classmethod
    def _from_fields(cls, obj: dict) -> "AttributionModel":
        classes = [str(c) for c in obj["classes"]]
        names = [str(n) for n in obj["feature_names"]]
        C, d = len(classes), len(names)
        thr = obj["unknown"]["threshold"]
        return cls(classes, names, np.asarray(obj["means"], dtype=float).reshape(C, d),
                   np.asarray(obj["covariances"], dtype=float).reshape(C, d, d),
                   np.asarray(obj["counts"], dtype=int).reshape(C), np.asarray(obj["priors"], dtype=float).reshape(C),
                   temperature=float(obj["temperature"]), shrinkage=float(obj["shrinkage"]),
                   pooled_gamma=float(obj.get("pooled_ledoit_wolf", 0.0)),
                   unknown_quantile=float(obj["unknown"]["quantile"]),
                   unknown_threshold=math.inf if thr is None else float(thr),
                   deconvolve=bool(obj.get("deconvolve", True)), floor=float(obj.get("floor", 0.0)),
                   circular=[str(n) for n in obj.get("circular_features", [])],
                   log_features=[str(n) for n in obj.get("log_features", [])],
                   info=dict(obj.get("info", {})))

    def _valid(self) -> bool:
        names = set(self.feature_names)
        ok = (len(self.classes) >= 1 and np.all(np.isfinite(self.means)) and np.all(np.isfinite(self.covs))
              and np.all(self.counts >= 1) and np.all(self.priors > 0) and abs(self.priors.sum() - 1) < 1e-6
              and self.temperature > 0 and 0 <= self.floor < 1 and set(self.circular) <= names
              and set(self.log_features) <= names)
        if ok:
            try:
                np.linalg.cholesky(sym(self.covs))
            except np.linalg.LinAlgError:
                ok = False
        return bool(ok)

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``model.json`` atomically.

        Parameters
        ----------
        path : path

        Returns
        -------
        Path
            The file written.
        """
        return write_json_atomic(path, self.to_json())


def load_model(path: str | os.PathLike) -> AttributionModel:
    """Read a model from ``model.json`` or from a folder holding one.

    Parameters
    ----------
    path : path
        The file, or a study's ``MODEL_DIR``.

    Returns
    -------
    AttributionModel

    Examples
    --------
    >>> load_model("/nonexistent/model.json")  # doctest: +IGNORE_EXCEPTION_DETAIL
    Traceback (most recent call last):
    swarmfit.errors.InputFileNotFound: /nonexistent/model.json: no such file
    """
    path = Path(path)
    if path.is_dir():
        path = path / "model.json"
    obj = read_json(path, "model file")
    return AttributionModel.from_json(obj, source=str(path))
