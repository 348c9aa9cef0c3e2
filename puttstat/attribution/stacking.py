"""The stacked candidate of the model choice (issue 22, item 1): a convex combination of every
candidate's probabilities, ``P(c | x) = sum_m w_m P_m(c | x)``, its weights fitted on the
candidates' out-of-fold probabilities of the training strokes.

The weights maximise the out-of-fold log likelihood of the combination under a symmetric Dirichlet
prior with :data:`STACK_PRIOR` pseudo-strokes per candidate (:func:`stack_weights`, EM for mixture
weights: the objective is concave in ``w``, and every step keeps ``w`` on the simplex). The prior
keeps a little weight on every candidate: with 50-100 training strokes the maximum-likelihood
weights often put everything on one candidate, and on fresh strokes that did about as badly as
choosing that candidate alone (``docs/attribution.md``).

Its cross-validated score (:func:`cross_fitted_stack`) is honest about the weights: the strokes of
outer fold ``f`` are combined with weights fitted on the other folds' out-of-fold probabilities,
so no held-out stroke's label enters the weights it is scored with. The deployed combination
(:class:`StackedClassifier`, numpy only) uses every candidate refitted on all strokes and the
weights fitted on all their out-of-fold probabilities.

Examples
--------
>>> P = np.array([[0.9, 0.5], [0.8, 0.5], [0.6, 0.5]])   # P_m(true class) of 3 strokes, 2 candidates
>>> w = stack_weights(P, prior=0.0)
>>> bool(np.isclose(w.sum(), 1.0)), bool(w[0] > 0.5)
(True, True)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from swarmfit.errors import UserInputError

from .quadratic import QuadraticClassifier

__all__ = ["STACK", "STACK_PRIOR", "stack_weights", "true_class_proba", "combine", "cross_fitted_stack",
           "StackedClassifier"]

#: the stacked candidate's name in ``evaluation.json``
STACK = "stack"
#: Dirichlet pseudo-strokes per candidate of :func:`stack_weights`
STACK_PRIOR = 1.0
_EM_STEPS = 300


def stack_weights(P, prior: float = STACK_PRIOR) -> np.ndarray:
    """Convex weights maximising ``sum_i log sum_m w_m P[i, m]`` plus a Dirichlet(``prior + 1``) log prior.

    Parameters
    ----------
    P : array (n, M)
        Each stroke's probability of its true class under each candidate.
    prior : float
        Pseudo-strokes per candidate (0: maximum likelihood).

    Returns
    -------
    ndarray (M,)
        Non-negative, summing to 1.
    """
    P = np.maximum(np.asarray(P, dtype=float), 1e-300)
    n, M = P.shape
    w = np.full(M, 1.0 / M)
    for _ in range(_EM_STEPS):
        r = w * P
        r /= r.sum(axis=1, keepdims=True)
        w = (r.sum(axis=0) + prior) / (n + M * prior)
    return w


def true_class_proba(probas: Mapping[str, np.ndarray], yi) -> np.ndarray:
    """``(n, M)``: each stroke's probability of its true class under each candidate (in ``probas``' order).

    Parameters
    ----------
    probas : mapping of str to ndarray (n, C)
    yi : array of int (n,)

    Returns
    -------
    ndarray (n, M)
    """
    yi = np.asarray(yi, dtype=int)
    return np.column_stack([np.asarray(p)[np.arange(len(yi)), yi] for p in probas.values()])


def combine(probas: Mapping[str, np.ndarray], weights: Mapping[str, float]) -> np.ndarray:
    """``sum_m w_m P_m``.

    Parameters
    ----------
    probas : mapping of str to ndarray (n, C)
    weights : mapping of str to float

    Returns
    -------
    ndarray (n, C)

    Examples
    --------
    >>> combine({"a": np.array([[1.0, 0.0]]), "b": np.array([[0.0, 1.0]])}, {"a": 0.25, "b": 0.75}).tolist()
    [[0.25, 0.75]]
    """
    return sum(float(w) * np.asarray(probas[n], dtype=float) for n, w in weights.items())


def cross_fitted_stack(probas: Mapping[str, np.ndarray], yi, folds, prior: float = STACK_PRIOR):
    """The stack's out-of-fold probabilities (fold ``f`` combined with weights fitted on the other
    folds) and its weights fitted on every stroke.

    Parameters
    ----------
    probas : mapping of str to ndarray (n, C)
        Every candidate's out-of-fold probabilities on the same folds.
    yi : array of int (n,)
    folds : array of int (n,)
    prior : float

    Returns
    -------
    oof : ndarray (n, C)
    weights : dict
        Candidate -> weight (fitted on all strokes).

    Examples
    --------
    >>> yi, folds = np.array([0, 1, 0, 1]), np.array([0, 0, 1, 1])
    >>> good = np.array([[0.9, 0.1], [0.1, 0.9], [0.8, 0.2], [0.2, 0.8]])
    >>> oof, w = cross_fitted_stack({"good": good, "flat": np.full((4, 2), 0.5)}, yi, folds)
    >>> w["good"] > w["flat"], oof.shape
    (True, (4, 2))
    """
    yi, folds = np.asarray(yi, dtype=int), np.asarray(folds)
    names = list(probas)
    P = true_class_proba(probas, yi)
    oof = np.empty_like(np.asarray(probas[names[0]], dtype=float))
    for f in np.unique(folds):
        w = stack_weights(P[folds != f], prior)
        te = folds == f
        oof[te] = combine({n: np.asarray(probas[n])[te] for n in names}, dict(zip(names, w)))
    return oof, dict(zip(names, (float(v) for v in stack_weights(P, prior))))


@dataclass
class StackedClassifier:
    """The deployed stack: weights over the signature model's probabilities and exported candidates.

    Attributes
    ----------
    classes : list of str
    feature_names : list of str
    weights : dict
        Candidate -> weight (``"signature"`` is the model's own calibrated probabilities).
    components : dict
        Candidate (not ``"signature"``) -> :class:`~puttstat.attribution.quadratic.QuadraticClassifier`.
    name : str
    """

    classes: list
    feature_names: list
    weights: dict
    components: dict = field(default_factory=dict)
    name: str = STACK

    def predict_proba(self, X, signature_proba=None) -> np.ndarray:
        """``P(player | stroke)``: the weighted sum of the components' probabilities.

        Parameters
        ----------
        X : array (n, d)
            Raw (not log-scaled) features.
        signature_proba : array (n, C), optional
            The signature model's probabilities (needed when it has a weight).

        Returns
        -------
        ndarray (n, C)
        """
        probas = {n: signature_proba if n == "signature" else self.components[n].predict_proba(X)
                  for n in self.weights}
        return combine(probas, self.weights)

    def to_json(self) -> dict:
        """The stack as a plain JSON dict (what :meth:`from_json` reads).

        Returns
        -------
        dict
        """
        return {"name": self.name, "form": "sum_m weights[m] P_m(player | x)", "classes": list(self.classes),
                "feature_names": list(self.feature_names), "weights": {k: float(v) for k, v in self.weights.items()},
                "components": {k: c.to_json() for k, c in self.components.items()}}

    @classmethod
    def from_json(cls, obj: dict, *, source: str = "model") -> "StackedClassifier":
        """Rebuild a stack from :meth:`to_json`.

        Parameters
        ----------
        obj : dict
        source : str
            Named in errors.

        Returns
        -------
        StackedClassifier
        """
        try:
            weights = {str(k): float(v) for k, v in obj["weights"].items()}
            comps = {str(k): QuadraticClassifier.from_json(v, source=source) for k, v in obj["components"].items()}
            clf = cls([str(c) for c in obj["classes"]], [str(n) for n in obj["feature_names"]], weights, comps)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise UserInputError(f"{source}: classifier: damaged ({type(exc).__name__}: {exc})") from None
        w = np.array(list(weights.values()))
        ok = len(w) > 0 and np.all(np.isfinite(w)) and np.all(w >= 0) and abs(w.sum() - 1.0) < 1e-6
        ok = ok and set(weights) - {"signature"} == set(comps)
        ok = ok and all(c.classes == clf.classes and c.feature_names == clf.feature_names for c in comps.values())
        if not ok:
            raise UserInputError(f"{source}: classifier: damaged stack (weights or components invalid)")
        return clf
