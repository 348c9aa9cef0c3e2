"""Cross-validation of the signature model: stratified folds, out-of-fold predictions and
the search over covariance structure and shrinkage (see :mod:`puttstat.attribution`).

Examples
--------
>>> import numpy as np
>>> from puttstat.attribution.gaussians import TrainingSet
>>> rng = np.random.default_rng(0)
>>> yi = np.repeat([0, 1], 12)
>>> X = rng.normal(size=(24, 2)) + 3.0 * yi[:, None]
>>> data = TrainingSet(X, yi, 2, folds=stratified_folds(yi, 3, seed=0))
>>> found = search(data, ("full", "diagonal"), (0.3, 1.0))
>>> found.structure in ("full", "diagonal"), found.shrinkage in (0.3, 1.0), len(found.scores)
(True, True, 4)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from swarmfit.rng import legacy_seed, make_rng

from .calibration import FIT_PROBA_CLIP, calibrated, fit_calibration, stroke_log_loss
from .gaussians import TrainingSet, fit_gaussians, log_likelihoods

__all__ = ["SHRINKAGE_GRID", "SELECTION_SE", "STRUCTURES", "stratified_folds", "out_of_fold", "Candidate",
           "SearchResult", "search"]

#: grid of class-to-pooled shrinkage weights tried by ``shrinkage="auto"``
SHRINKAGE_GRID = (0.05, 0.15, 0.3, 0.5, 0.75, 1.0)
#: the search's tolerance in standard errors of the paired per-stroke log-loss difference
#: (see :func:`search`)
SELECTION_SE = 2.0
#: the class covariance structures (``structure="auto"`` tries both)
STRUCTURES = ("full", "diagonal")


def stratified_folds(yi: np.ndarray, n_splits: int, seed) -> np.ndarray:
    """Fold index per sample from scikit-learn's ``StratifiedKFold(n_splits, shuffle=True)``
    (each class spread evenly over the folds; the same folds for a given seed).

    Parameters
    ----------
    yi : ndarray of int (n,)
        Class index per sample.
    n_splits : int
    seed : int or Generator
        ``random_state`` of the shuffle (:func:`swarmfit.rng.legacy_seed` of the seed's integer).

    Returns
    -------
    ndarray of int (n,)

    Examples
    --------
    >>> f = stratified_folds(np.array([0] * 6 + [1] * 4), 2, seed=0)
    >>> sorted(np.bincount(f[:6]).tolist()), sorted(np.bincount(f[6:]).tolist())
    ([3, 3], [2, 2])
    """
    import warnings

    from sklearn.model_selection import StratifiedKFold  # lazy: scikit-learn takes about a second

    seed_int, _ = make_rng(seed)
    yi = np.asarray(yi)
    if int(n_splits) < 2:  # one fold: everything in it (scikit-learn needs two)
        return np.zeros(len(yi), dtype=int)
    folds = np.empty(len(yi), dtype=int)
    splitter = StratifiedKFold(n_splits=int(n_splits), shuffle=True, random_state=legacy_seed(seed_int))
    with warnings.catch_warnings():  # a class smaller than n_splits: some folds lack it (handled by callers)
        warnings.simplefilter("ignore", UserWarning)
        for k, (_, test) in enumerate(splitter.split(np.zeros((len(yi), 1)), yi)):
            folds[test] = k
    return folds


def out_of_fold(data: TrainingSet, lam: float, diagonal: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Out-of-fold logits ``log p(x | c) + log pi_c`` and nearest-player squared distances
    over ``data.folds`` (a class absent from a fold's training part gets ``-inf``).

    Parameters
    ----------
    data : TrainingSet
        With ``folds``.
    lam : float
        Shrinkage toward the pooled covariance.
    diagonal : bool
        Variances only.

    Returns
    -------
    logits : ndarray (n, C)
    d2 : ndarray (n,)
    """
    X, X_cov, folds = data.X, data.X_cov, data.folds
    logits = np.empty((len(X), data.n_classes))
    d2 = np.empty(len(X))
    for f in np.unique(folds):
        tr, te = folds != f, folds == f
        g = fit_gaussians(data.part(tr), lam, diagonal)
        counts = np.maximum(g.counts, 1)
        present = g.counts > 0
        means = np.where(present[:, None], g.means, 0.0)
        ll, m2 = log_likelihoods(X[te], None if X_cov is None else X_cov[te], means, g.covs, counts, data.circ)
        ll[:, ~present] = -np.inf
        m2[:, ~present] = np.inf
        logits[te] = ll + np.log(data.priors)
        d2[te] = m2.min(axis=1)
    return logits, d2


class Candidate(NamedTuple):
    """One candidate's out-of-fold predictions and their calibration."""

    logits: np.ndarray
    d2: np.ndarray
    temperature: float
    floor: float


@dataclass
class SearchResult:
    """What :func:`search` chose.

    Attributes
    ----------
    structure : str
        ``"full"`` or ``"diagonal"``.
    shrinkage : float
    chosen : Candidate
        The choice's out-of-fold logits, distances and calibration.
    scores : dict
        ``(structure, shrinkage)`` -> mean out-of-fold log loss of every candidate.
    """

    structure: str
    shrinkage: float
    chosen: Candidate
    scores: dict


def search(data: TrainingSet, structures: Sequence[str], lams: Sequence[float]) -> SearchResult:
    """Cross-validated search over (structure, shrinkage), each candidate calibrated on its
    out-of-fold logits.

    The choice prefers pooling: among the candidates whose log loss exceeds the best one's
    by at most :data:`SELECTION_SE` (2) standard errors of the paired per-stroke
    difference, the one with the largest shrinkage toward the pooled covariance (ties: the
    lower log loss). A less pooled model must be better beyond the noise of its
    out-of-fold estimate (the standard-error rule of Hastie, Tibshirani & Friedman,
    *Elements of Statistical Learning*, Sect. 7.10, with two standard errors). With 15-30
    strokes per player the out-of-fold estimate of a little-shrunk candidate is noisy, and
    picking the plain minimum chose class covariances that predicted fresh strokes worse
    than the pooled (LDA-like) one: the pooled Gaussian on log-scaled features is the
    model under which LDA is optimal, here calibrated in addition.

    Parameters
    ----------
    data : TrainingSet
        With ``folds``.
    structures : sequence of {"full", "diagonal"}
    lams : sequence of float
        Shrinkage weights.

    Returns
    -------
    SearchResult
    """
    per_stroke, kept = {}, {}
    for st in structures:
        for lam_try in lams:
            lg, d2 = out_of_fold(data, lam_try, st == "diagonal")
            T_try, eps_try = fit_calibration(lg, data.yi)
            per_stroke[(st, lam_try)] = stroke_log_loss(calibrated(lg, T_try, eps_try), data.yi, FIT_PROBA_CLIP)
            kept[(st, lam_try)] = Candidate(lg, d2, T_try, eps_try)
    scores = {k: float(v.mean()) for k, v in per_stroke.items()}
    best = min(scores, key=scores.get)  # (ties: the first)
    n = len(data.yi)
    near = [k for k, v in per_stroke.items()
            if (v - per_stroke[best]).mean() <= SELECTION_SE * (v - per_stroke[best]).std(ddof=1) / math.sqrt(n)]
    choice = min(near, key=lambda k: (-k[1], scores[k]))
    return SearchResult(choice[0], float(choice[1]), kept[choice], scores)
