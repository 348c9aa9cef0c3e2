"""Training the attribution model (:func:`fit_attribution`): validation of everything
before any work, the cross-validated search over structure and shrinkage
(:mod:`puttstat.attribution.crossval`), the calibration
(:mod:`puttstat.attribution.calibration`) and the unknown-player threshold
(:mod:`puttstat.attribution.unknown`). The method: :mod:`puttstat.attribution`.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 4.0)])
>>> model = fit_attribution(X, np.repeat(["P1", "P2"], 20), feature_names=["f1", "f2"], seed=0)
>>> model.predict(np.array([[0.0, 0.0], [4.0, 4.0]])).tolist()
['P1', 'P2']
"""
from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError

from .calibration import FLOOR_GRID, calibrated, fit_calibration, fit_log_loss
from .crossval import SELECTION_SE, SHRINKAGE_GRID, STRUCTURES, out_of_fold, search, stratified_folds
from .gaussians import ClassGaussians, TrainingSet, fit_gaussians, log_likelihoods, sym
from .gaussians import log_transform as log_scaled  # the name log_transform is fit_attribution's option
from .model import AttributionModel
from .unknown import unknown_threshold

__all__ = ["encode_labels", "fit_attribution"]


def encode_labels(y) -> tuple[list, np.ndarray]:
    """Sorted class labels and the class index of every label.

    Parameters
    ----------
    y : array (n,)

    Returns
    -------
    classes : list
    yi : ndarray of int (n,)

    Examples
    --------
    >>> classes, yi = encode_labels(["b", "a", "b"])
    >>> [str(c) for c in classes], yi.tolist()
    (['a', 'b'], [1, 0, 1])
    """
    y = np.asarray(y)
    if y.ndim != 1:
        raise UserInputError(f"labels: expected a 1-D array, got shape {y.shape}")
    classes, yi = np.unique(y, return_inverse=True)
    return list(classes), yi.astype(int)


@dataclass
class _Plan:
    """The validated request: what the search tries and how the model is finished."""

    classes: list
    names: list
    circular: list
    log_names: list
    structures: tuple
    lams: tuple
    auto_shrinkage: bool
    temperature: float | None  # None: "auto"
    unknown_quantile: float
    n_splits: int  # cross-validation folds (0: none)


def _number(value, what: str, allowed: str) -> float:
    """``value`` as a float, or a UserInputError saying what was expected."""
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise UserInputError(f"{what}: expected {allowed}, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise UserInputError(f"{what}: expected {allowed}, got {value!r}")
    return value


def _check_options(*, shrinkage, temperature, unknown_quantile, structure, cv) -> tuple:
    """The scalar options, checked: ``(lams, structures, temperature or None)``."""
    if structure not in ("auto",) + STRUCTURES:
        raise UserInputError(f"structure: expected 'auto', 'full' or 'diagonal', got {structure!r}")
    lams = SHRINKAGE_GRID
    if not (isinstance(shrinkage, str) and shrinkage == "auto"):
        lam = _number(shrinkage, "shrinkage", "'auto' or a number in [0, 1]")
        if not 0 <= lam <= 1:
            raise UserInputError(f"shrinkage: expected 'auto' or a number in [0, 1], got {shrinkage!r}")
        lams = (lam,)
    T = None
    if not (isinstance(temperature, str) and temperature == "auto"):
        T = _number(temperature, "temperature", "'auto' or a positive number")
        if not T > 0:
            raise UserInputError(f"temperature: expected 'auto' or a positive number, got {temperature!r}")
    q = _number(unknown_quantile, "unknown_quantile", "a value in (0, 0.5)")
    if not 0 < q < 0.5:
        raise UserInputError(f"unknown_quantile: expected a value in (0, 0.5), got {unknown_quantile}")
    if isinstance(cv, bool) or not isinstance(cv, (numbers.Integral, np.integer)) or cv < 1:
        raise UserInputError(f"cv: expected a positive integer, got {cv!r}")
    return lams, (STRUCTURES if structure == "auto" else (structure,)), T, q


def _check_arrays(X, y, X_cov) -> tuple:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[0] < 2 or X.shape[1] < 1:
        raise UserInputError(f"features: expected shape (n >= 2, d >= 1), got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise UserInputError("features: contain NaN or infinity")
    classes, yi = encode_labels(y)
    if len(yi) != len(X):
        raise UserInputError(f"labels: {len(yi)} labels for {len(X)} strokes")
    d = X.shape[1]
    if X_cov is not None:
        X_cov = np.asarray(X_cov, dtype=float)
        if X_cov.shape != (len(X), d, d) or not np.all(np.isfinite(X_cov)):
            raise UserInputError(f"feature covariances: expected finite values of shape {(len(X), d, d)}")
        X_cov = sym(X_cov)
    return X, classes, yi, X_cov


def _feature_roles(X, feature_names, circular, log_transform_names) -> tuple[list, list, list]:
    """Feature names, the circular ones and the log-scaled ones."""
    d = X.shape[1]
    names = list(feature_names) if feature_names is not None else [f"x{i}" for i in range(d)]
    if len(names) != d:
        raise UserInputError(f"feature_names: {len(names)} names for {d} features")
    if circular is None:
        circular = [n for n in names if re.fullmatch(r"c\d+", n)]
    circular = [str(n) for n in circular]
    if not set(circular) <= set(names):
        raise UserInputError(f"circular: {sorted(set(circular) - set(names))} are not feature names")
    if isinstance(log_transform_names, str) and log_transform_names == "auto":
        log_names = [n for i, n in enumerate(names) if n not in circular
                     and (np.all(X[:, i] > 0) or np.all(X[:, i] < 0))]
    elif log_transform_names is False or log_transform_names is None:
        log_names = []
    else:
        log_names = [str(n) for n in log_transform_names]
        if not set(log_names) <= set(names) or set(log_names) & set(circular):
            raise UserInputError("log_transform: expected names of non-circular features")
    return names, circular, log_names


def _class_priors(priors, counts: np.ndarray) -> np.ndarray:
    C = len(counts)
    if isinstance(priors, str):
        if priors == "uniform":
            return np.full(C, 1.0 / C)
        if priors == "empirical":
            return counts / counts.sum()
        raise UserInputError(f"priors: expected 'uniform', 'empirical' or numbers, got {priors!r}")
    try:
        pri = np.asarray(priors, dtype=float)
    except (TypeError, ValueError):
        raise UserInputError(f"priors: expected {C} positive numbers") from None
    if pri.shape != (C,) or not np.all(np.isfinite(pri)) or np.any(pri <= 0):
        raise UserInputError(f"priors: expected {C} positive numbers")
    return pri / pri.sum()


def _feature_scale(X: np.ndarray, circ: np.ndarray) -> np.ndarray:
    """Standard deviation per feature (circular standard deviation for angles; 1 where 0)."""
    sd = X.std(axis=0)
    if circ.any():
        R = np.hypot(np.cos(X[:, circ]).mean(axis=0), np.sin(X[:, circ]).mean(axis=0))
        sd[circ] = np.sqrt(-2.0 * np.log(np.clip(R, 1e-12, 1.0)))  # circular standard deviation
    return np.where(sd > 0, sd, 1.0)


def _validated(X, y, X_cov, *, feature_names, shrinkage, temperature, unknown_quantile, deconvolve, priors, cv,
               circular, structure, log_transform_names, seed) -> tuple[TrainingSet, _Plan]:
    """Every check of :func:`fit_attribution` before any work, and the training set as
    the model sees it (log-scaled features, scales, priors, folds)."""
    lams, structures, T, q = _check_options(shrinkage=shrinkage, temperature=temperature,
                                            unknown_quantile=unknown_quantile, structure=structure, cv=cv)
    X, classes, yi, X_cov = _check_arrays(X, y, X_cov)
    names, circular, log_names = _feature_roles(X, feature_names, circular, log_transform_names)
    circ = np.array([n in circular for n in names], dtype=bool)
    X, X_cov = log_scaled(X, X_cov, np.array([n in log_names for n in names], dtype=bool))
    C = len(classes)
    counts = np.bincount(yi, minlength=C)
    pri = _class_priors(priors, counts)
    n_splits = int(min(cv, counts.min())) if C > 1 else 0
    folds = stratified_folds(yi, n_splits, seed) if n_splits >= 2 else None
    data = TrainingSet(X, yi, C, X_cov, _feature_scale(X, circ), circ, bool(deconvolve), pri, folds)
    plan = _Plan(classes, names, circular, log_names, structures, tuple(lams), len(lams) > 1, T, q,
                 n_splits if folds is not None else 0)
    return data, plan


def _choose(data: TrainingSet, plan: _Plan, info: dict):
    """Structure and shrinkage: the cross-validated search when there is a choice and
    folds to choose on; returns ``(lam, diagonal, search result or None)``."""
    diagonal = plan.structures[0] == "diagonal"
    if data.folds is None:
        return (0.5 if plan.auto_shrinkage else plan.lams[0]), diagonal, None
    if len(plan.structures) * len(plan.lams) == 1:
        return plan.lams[0], diagonal, None
    found = search(data, plan.structures, plan.lams)
    info["cv_log_loss"] = {f"{k[0]}:{k[1]}": float(v) for k, v in found.scores.items()}
    info["selection"] = (f"the most pooled candidate within {SELECTION_SE:g} standard errors of the best "
                         "cross-validated log loss")
    return found.shrinkage, found.structure == "diagonal", found


def _held_out_scores(data: TrainingSet, g: ClassGaussians, lam: float, diagonal: bool, found):
    """Logits and nearest-player distances of the training strokes for the calibration and
    the threshold: out of fold (kept from the search, or computed), in-sample without folds."""
    if found is not None:
        return found.chosen.logits, found.chosen.d2
    if data.folds is not None:
        return out_of_fold(data, lam, diagonal)
    ll, m2 = log_likelihoods(data.X, data.X_cov, g.means, g.covs, g.counts, data.circ)
    return ll + np.log(data.priors), m2.min(axis=1)


def _calibration(logits: np.ndarray, data: TrainingSet, plan: _Plan, found) -> tuple[float, float]:
    """``(T, eps)``: the search's calibration of the chosen candidate, or fitted on the
    held-out logits (``T = 1`` without folds); a fixed temperature has no floor."""
    if plan.temperature is not None:
        return plan.temperature, 0.0
    if found is not None:
        return found.chosen.temperature, found.chosen.floor
    return fit_calibration(logits, data.yi) if data.folds is not None else (1.0, FLOOR_GRID[0])


def fit_attribution(
    X,
    y,
    X_cov=None,
    *,
    feature_names: Sequence[str] | None = None,
    shrinkage: float | str = "auto",
    temperature: float | str = "auto",
    unknown_quantile: float = 0.03,
    deconvolve: bool = True,
    priors: str | Sequence[float] = "uniform",
    cv: int = 5,
    circular: Sequence[str] | None = None,
    structure: str = "auto",
    log_transform: str | bool | Sequence[str] = "auto",
    seed=0,
) -> AttributionModel:
    """Train the attribution model (see :mod:`puttstat.attribution` for the method).

    Every option and array is checked before any work (a
    :class:`~swarmfit.errors.UserInputError` naming it); then the cross-validated search
    (:func:`puttstat.attribution.crossval.search`), the class Gaussians on all strokes,
    the calibration and the unknown threshold on out-of-fold predictions.

    Parameters
    ----------
    X : array (n, d)
        Features of the training strokes (e.g. :data:`~puttstat.attribution.features.FEATURE_NAMES`).
    y : array (n,)
        Player labels.
    X_cov : array (n, d, d), optional
        Each stroke's feature covariance (fit uncertainty).
    feature_names : sequence of str, optional
        Default ``x0, x1, ...``.
    shrinkage : "auto" or float in [0, 1]
        Weight of the pooled covariance; "auto" picks it on the grid
        :data:`~puttstat.attribution.crossval.SHRINKAGE_GRID` by stratified ``cv``-fold log loss.
    temperature : "auto" or float > 0
        "auto" fits it, with the uniform floor ``eps``
        (:data:`~puttstat.attribution.calibration.FLOOR_GRID`), on out-of-fold predictions;
        a number fixes ``T`` (and ``eps = 0``).
    unknown_quantile : float in (0, 0.5)
        Share of (out-of-fold) training strokes above the unknown threshold.
    deconvolve : bool
        Subtract the training strokes' own fit covariance from the class covariances.
    priors : "uniform", "empirical" or a sequence
        Class priors.
    cv : int
        Folds for the shrinkage, temperature and threshold (reduced to the smallest
        class size; with fewer than 2 trials per class: ``T = 1``, in-sample threshold).
    circular : list of str, optional
        Features that are angles (radians; wrapped means and deviations). Default: the
        names ``c1, c2, ...`` (sinusoid phases).
    structure : "auto", "full" or "diagonal"
        Class covariance structure; "auto" picks it with the shrinkage by
        cross-validated log loss ("diagonal" is the naive-Bayes family: variances only,
        shrunk toward the pooled variances).
    log_transform : "auto", False or list of str
        Features modelled as ``log |x|`` (durations, amplitudes and speeds vary
        multiplicatively from trial to trial, so their logs are closer to Gaussian).
        "auto": every non-circular feature whose training values all have one sign and
        are never 0. Stroke covariances are transformed by the delta method.
    seed : int or Generator
        Fold assignment.

    Returns
    -------
    AttributionModel

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> X = np.vstack([rng.normal(m, 1.0, size=(15, 3)) for m in (0.0, 3.0, 6.0)])
    >>> m = fit_attribution(X, np.repeat(["a", "b", "c"], 15), seed=1)
    >>> m.classes, m.temperature > 0, 0 < m.shrinkage <= 1
    (['a', 'b', 'c'], True, True)
    """
    data, plan = _validated(X, y, X_cov, feature_names=feature_names, shrinkage=shrinkage, temperature=temperature,
                            unknown_quantile=unknown_quantile, deconvolve=deconvolve, priors=priors, cv=cv,
                            circular=circular, structure=structure, log_transform_names=log_transform, seed=seed)
    info: dict = {"n_strokes": int(len(data.X)), "cv_folds": plan.n_splits}
    lam, diagonal, found = _choose(data, plan, info)
    info["structure"] = "diagonal" if diagonal else "full"
    g = fit_gaussians(data, lam, diagonal)
    logits, d2 = _held_out_scores(data, g, lam, diagonal, found)
    T, eps = _calibration(logits, data, plan, found)
    info["out_of_fold_log_loss"] = fit_log_loss(calibrated(logits, T, eps), data.yi)
    return AttributionModel([str(c) for c in plan.classes], plan.names, g.means, g.covs, g.counts, data.priors,
                            temperature=T, shrinkage=lam, pooled_gamma=g.pooled_gamma,
                            unknown_quantile=plan.unknown_quantile,
                            unknown_threshold=unknown_threshold(d2, plan.unknown_quantile),
                            deconvolve=bool(deconvolve), floor=eps, circular=plan.circular,
                            log_features=plan.log_names, info=info)
