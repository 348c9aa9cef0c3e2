"""Scoring the attribution model against the scikit-learn baselines
(:mod:`puttstat.attribution.baselines`): metrics of probabilistic predictions,
cross-validation on a study's strokes, and fresh strokes with an unknown player.

Examples
--------
>>> import numpy as np
>>> m = classification_metrics(np.array([[0.9, 0.1], [0.2, 0.8]]), np.array([0, 1]), ["a", "b"])
>>> m["accuracy"], round(m["log_loss"], 4)
(1.0, 0.1643)
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.rng import child_seeds, make_rng

from .baselines import BASELINES, baseline_estimators, baseline_proba
from .calibration import REPORT_PROBA_CLIP, stroke_log_loss
from .candidates import LOG_CANDIDATES, candidate_estimators, log_feature_mask, on_log_features
from .crossval import stratified_folds
from .selection import PREFERRED, STACK_SELECTION_SE, choose_model
from .stacking import STACK, STACK_PRIOR, cross_fitted_stack
from .training import encode_labels, fit_attribution
from .unknown import BASELINE_UNKNOWN_RATE, pooled_mahalanobis_unknown

__all__ = ["classification_metrics", "paired_comparison", "evaluate_attribution", "evaluate_fresh",
           "evaluate_unknown"]


def _bin_of(p: np.ndarray, n_bins: int) -> np.ndarray:
    """Bin ``k`` holds ``[k / n_bins, (k + 1) / n_bins)``; 1.0 goes to the last bin."""
    return np.clip(np.floor(p * n_bins + 1e-9).astype(int), 0, n_bins - 1)


def _reliability(proba, onehot, classes, n_bins: int) -> dict:
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    reliability = {}
    for c, name in enumerate(classes):
        bc = _bin_of(proba[:, c], n_bins)
        curve = []
        for k in range(n_bins):
            m = bc == k
            if m.any():
                curve.append({"bin": [float(edges[k]), float(edges[k + 1])],
                              "mean_predicted": float(proba[m, c].mean()),
                              "observed": float(onehot[m, c].mean()), "count": int(m.sum())})
        reliability[str(name)] = curve
    return reliability


def classification_metrics(proba, yi, classes: Sequence[str], *, n_bins: int = 10) -> dict:
    """Accuracy, log loss, Brier score, expected calibration error, confusion matrix and
    one-vs-rest reliability curves of probabilistic predictions.

    The Brier score is the mean over strokes of ``sum_c (p_c - [y = c])^2`` (0 best, 2
    worst); the expected calibration error (ECE) is top-label: ``sum_bins n_b / n *
    |accuracy_b - confidence_b|`` over ``n_bins`` equal-width confidence bins. Reliability
    curves: per class, strokes binned by ``p_c``; per bin the mean ``p_c``, the observed
    frequency of the class and the count (empty bins left out). The log loss clips
    probabilities at :data:`~puttstat.attribution.calibration.REPORT_PROBA_CLIP`.

    Parameters
    ----------
    proba : array (n, C)
        Predicted probabilities.
    yi : array of int (n,)
        True class indices.
    classes : sequence of str
        Class names.
    n_bins : int
        Confidence bins.

    Returns
    -------
    dict
        ``n, accuracy, log_loss, brier, ece, classes, confusion_matrix, reliability``.

    Examples
    --------
    >>> m = classification_metrics(np.array([[0.9, 0.1], [0.2, 0.8]]), np.array([0, 1]), ["a", "b"])
    >>> m["accuracy"], round(m["log_loss"], 4), m["confusion_matrix"]
    (1.0, 0.1643, [[1, 0], [0, 1]])
    """
    proba = np.asarray(proba, dtype=float)
    yi = np.asarray(yi, dtype=int)
    n, C = proba.shape
    onehot = np.zeros_like(proba)
    onehot[np.arange(n), yi] = 1.0
    pred = proba.argmax(axis=1)
    conf = proba.max(axis=1)
    correct = (pred == yi).astype(float)
    b = _bin_of(conf, n_bins)
    ece = 0.0
    for k in range(n_bins):
        m = b == k
        if m.any():
            ece += m.sum() / n * abs(correct[m].mean() - conf[m].mean())
    cm = np.zeros((C, C), dtype=int)
    np.add.at(cm, (yi, pred), 1)
    return {
        "n": int(n),
        "accuracy": float(correct.mean()),
        "log_loss": float(np.mean(stroke_log_loss(proba, yi, REPORT_PROBA_CLIP))),
        "brier": float(np.mean(np.sum((proba - onehot) ** 2, axis=1))),
        "ece": float(ece),
        "classes": [str(c) for c in classes],
        "confusion_matrix": cm.tolist(),
        "reliability": _reliability(proba, onehot, classes, n_bins),
    }


def paired_comparison(ours: np.ndarray, theirs: np.ndarray, baseline: str, note: str) -> dict:
    """Mean and standard error of the paired per-stroke log-loss difference, ours minus a
    baseline's, over the same strokes.

    Parameters
    ----------
    ours, theirs : ndarray (n,)
        Per-stroke log losses.
    baseline : str
        The baseline's name.
    note : str
        What the strokes are.

    Returns
    -------
    dict
        ``baseline, log_loss_difference, standard_error, note`` (negative: ours better).

    Examples
    --------
    >>> round(paired_comparison(np.array([0.1, 0.2]), np.array([0.3, 0.3]), "lda", "x")["log_loss_difference"], 6)
    -0.15
    """
    diff = ours - theirs
    return {"baseline": baseline, "log_loss_difference": float(diff.mean()),
            "standard_error": float(diff.std(ddof=1) / math.sqrt(len(diff))), "note": note}


def _cross_validated_baselines(X, yi, folds, k: int, C: int, seed: int) -> dict:
    """Out-of-fold probabilities of every scikit-learn candidate on the given folds: the
    baselines on the raw features, :data:`~puttstat.attribution.candidates.LOG_CANDIDATES` on
    the log-scaled ones."""
    out = {}
    X_log = on_log_features(X, log_feature_mask(X))
    for name, est in candidate_estimators(seed).items():
        Xn = X_log if name in LOG_CANDIDATES else X
        pb = np.empty((len(X), C))
        for f in range(k):
            tr, te = folds != f, folds == f
            pb[te] = baseline_proba(est, Xn[tr], yi[tr], Xn[te], C)
        out[name] = pb
    return out


def _fold_model_seeds(seed: int, k: int) -> list[int]:
    """The seeds of the models trained on the ``k`` folds (and of the baseline beside each):
    ``child_seeds(seed, "fold models", k)``, the same in :func:`evaluate_attribution` and
    :func:`evaluate_unknown`, so both hold out the same models."""
    return child_seeds(seed, "fold models", k)


def evaluate_attribution(X, y, X_cov=None, *, n_splits: int = 5, seed=0, baselines: bool = True,
                         feature_names: Sequence[str] | None = None, **model_options) -> dict:
    """Stratified ``n_splits``-fold cross-validation of the attribution model, the
    scikit-learn baselines and the other candidates on the same folds and features, and the
    model choice among them (:func:`puttstat.attribution.selection.choose_model`).

    The candidates: the signature model, the baselines
    (:data:`~puttstat.attribution.baselines.BASELINES`, raw features) and
    :data:`~puttstat.attribution.candidates.LOG_CANDIDATES` (logistic regression and QDA on the
    signature model's log-scaled features). Each is trained on each outer training part with
    its own inner cross-validation, so the comparison is nested.

    Parameters
    ----------
    X : array (n, d)
        Features.
    y : array (n,)
        Player labels.
    X_cov : array (n, d, d), optional
        The strokes' own feature covariances.
    n_splits : int
        Folds (reduced to the smallest class size).
    seed : int or Generator
        Folds, and the seeds of the models trained on them (fold ``f``'s is
        ``child_seeds(seed, "fold models", k)[f]``, :func:`swarmfit.rng.child_seeds`).
    baselines : bool
        Evaluate the baselines too.
    feature_names : sequence of str, optional
    **model_options
        Passed to :func:`~puttstat.attribution.training.fit_attribution`.

    Returns
    -------
    dict
        JSON-ready: ``cv``, ``models`` (name -> :func:`classification_metrics`),
        ``unknown_rate_known`` (share of held-out known strokes our model flags), ``chosen``
        (the candidate with the lowest log loss, or the signature model when that one beats it by
        at most one paired standard error; ``"signature"`` without the baselines),
        ``model_choice`` (:func:`~puttstat.attribution.selection.choose_model`) and, with the
        baselines, ``best_baseline`` (the best of :data:`~puttstat.attribution.baselines.BASELINES`)
        and ``vs_best_baseline`` (:func:`paired_comparison`, the signature model against it).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, size=(15, 2)) for m in (0.0, 3.0)])
    >>> ev = evaluate_attribution(X, np.repeat(["a", "b"], 15), baselines=False)
    >>> ev["models"]["signature"]["accuracy"] > 0.8
    True
    """
    X = np.asarray(X, dtype=float)
    classes, yi = encode_labels(y)
    C = len(classes)
    counts = np.bincount(yi, minlength=C)
    k = int(min(n_splits, counts.min()))
    if C < 2 or k < 2:
        raise UserInputError("evaluation: needs at least 2 players with at least 2 trials each")
    seed_int, _ = make_rng(seed)
    folds = stratified_folds(yi, k, seed_int)
    proba = np.empty((len(X), C))
    unknown = np.zeros(len(X), dtype=bool)
    for f, fold_seed in enumerate(_fold_model_seeds(seed_int, k)):
        tr, te = folds != f, folds == f
        m = fit_attribution(X[tr], yi[tr], None if X_cov is None else X_cov[tr],
                            feature_names=feature_names, seed=fold_seed, **model_options)
        xc = None if X_cov is None else X_cov[te]
        proba[te] = m.predict_proba(X[te], xc)
        unknown[te] = m.is_unknown(X[te], xc)
    models = {"signature": classification_metrics(proba, yi, classes)}
    out = {"cv": {"method": "stratified k-fold", "n_splits": k, "seed": seed_int},
           "models": models, "unknown_rate_known": float(unknown.mean())}
    per_stroke = {"signature": stroke_log_loss(proba, yi, REPORT_PROBA_CLIP)}
    if baselines:
        candidate_proba = _cross_validated_baselines(X, yi, folds, k, C, seed_int)
        for name, pb in candidate_proba.items():
            models[name] = classification_metrics(pb, yi, classes)
            per_stroke[name] = stroke_log_loss(pb, yi, REPORT_PROBA_CLIP)
        best = min((n for n in models if n in BASELINES), key=lambda n: models[n]["log_loss"])
        out["best_baseline"] = best
        out["vs_best_baseline"] = paired_comparison(per_stroke["signature"], per_stroke[best], best,
                                                    "paired over the same held-out strokes; negative = ours better")
    preferred = PREFERRED
    if baselines:
        oof_probas = {"signature": proba, **candidate_proba}
        stack_oof, weights = cross_fitted_stack(oof_probas, yi, folds)
        models[STACK] = classification_metrics(stack_oof, yi, classes)
        per_stroke[STACK] = stroke_log_loss(stack_oof, yi, REPORT_PROBA_CLIP)
        out[STACK] = {"weights": weights, "prior": STACK_PRIOR,
                      "method": "convex weights over every candidate's out-of-fold probabilities (Dirichlet prior, "
                                f"{STACK_PRIOR:g} pseudo-stroke per candidate); its cross-validated score combines "
                                "each fold with weights fitted on the other folds; attribute uses the weights fitted "
                                "on every stroke"}
        preferred = STACK
    choice = choose_model(per_stroke, folds, preferred=preferred,
                          tolerance_se=STACK_SELECTION_SE if preferred == STACK else 1.0)
    out["chosen"] = choice["chosen"]
    out["model_choice"] = choice
    return out


def _fresh_metrics(proba: dict, unknown: dict, yt, unk, classes) -> dict:
    """Per model: classification metrics on the known test strokes, and its unknown-player
    flag rates (None for a model without an unknown rule)."""
    models = {}
    for name, p in proba.items():
        m = classification_metrics(p, yt, classes)
        fl = unknown.get(name)
        m["unknown_flag_rate"] = float(fl[unk].mean()) if fl is not None and unk.any() else None
        m["false_flag_rate"] = float(fl[~unk].mean()) if fl is not None else None
        models[name] = m
    return models


def evaluate_fresh(X, y, X_cov, X_test, y_test, X_cov_test=None, *, unknown_label: str | None = None,
                   seed=0, baselines: bool = True, feature_names: Sequence[str] | None = None,
                   **model_options) -> dict:
    """Train on ``(X, y)`` and score on fresh strokes, ours and the scikit-learn baselines.

    Test strokes labelled ``unknown_label`` belong to a player the training never saw: they
    are left out of the classification metrics (:func:`classification_metrics` on the
    known test strokes) and give ``unknown_flag_rate`` (share flagged unknown), while
    ``false_flag_rate`` is the share of known test strokes flagged. Our model flags by
    :meth:`~puttstat.attribution.model.AttributionModel.is_unknown`; the ``lda`` baseline by
    :func:`~puttstat.attribution.unknown.pooled_mahalanobis_unknown` (a plain Mahalanobis
    threshold at 5 % out-of-fold false flags; the other baselines have no unknown rule: None).

    Parameters
    ----------
    X : array (n, d)
        Training features.
    y : array (n,)
        Training labels.
    X_cov : array (n, d, d) or None
        Training strokes' own feature covariances.
    X_test : array (m, d)
    y_test : array (m,)
        Test labels (``unknown_label`` for strokes of a player the training never saw).
    X_cov_test : array (m, d, d), optional
    unknown_label : str, optional
    seed : int or Generator
    baselines : bool
    feature_names : sequence of str, optional
    **model_options
        Passed to :func:`~puttstat.attribution.training.fit_attribution`.

    Returns
    -------
    dict
        ``n_train, n_test_known, n_test_unknown, models, model_info`` and, with the
        baselines, ``best_baseline`` and ``vs_best_baseline`` (:func:`paired_comparison`).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, (20, 2)) for m in (0.0, 4.0)])
    >>> Xt = np.vstack([rng.normal(m, 1.0, (5, 2)) for m in (0.0, 4.0, 30.0)])
    >>> ev = evaluate_fresh(X, np.repeat(["a", "b"], 20), None, Xt, np.repeat(["a", "b", "z"], 5),
    ...                     unknown_label="z", baselines=False)
    >>> ev["models"]["signature"]["unknown_flag_rate"]
    1.0
    """
    X, X_test = np.asarray(X, dtype=float), np.asarray(X_test, dtype=float)
    y_test = np.asarray(y_test)
    classes, yi = encode_labels(y)
    unk = (y_test == unknown_label) if unknown_label is not None else np.zeros(len(y_test), dtype=bool)
    if not set(y_test[~unk]) <= set(classes):
        raise UserInputError(f"test labels: {sorted(set(y_test[~unk]) - set(classes))} are not training players")
    yt = np.searchsorted(classes, y_test[~unk])
    seed_int, _ = make_rng(seed)
    model = fit_attribution(X, yi, X_cov, feature_names=feature_names, seed=seed_int, **model_options)
    flags = model.is_unknown(X_test, X_cov_test)
    proba = {"signature": model.predict_proba(X_test[~unk], None if X_cov_test is None else X_cov_test[~unk])}
    unknown = {"signature": flags}
    if baselines:
        for name, est in baseline_estimators(seed_int).items():
            proba[name] = baseline_proba(est, X, yi, X_test[~unk], len(classes))
        unknown["lda"] = pooled_mahalanobis_unknown(X, yi, X_test, seed=seed_int)[1]
    models = _fresh_metrics(proba, unknown, yt, unk, classes)
    out = {"n_train": int(len(X)), "n_test_known": int((~unk).sum()), "n_test_unknown": int(unk.sum()),
           "models": models, "model_info": {k: model.info.get(k) for k in ("structure", "cv_log_loss")}}
    out["model_info"].update(shrinkage=model.shrinkage, temperature=model.temperature, floor=model.floor)
    if baselines:
        best = min((n for n in models if n != "signature"), key=lambda n: models[n]["log_loss"])
        out["best_baseline"] = best
        ours, theirs = (stroke_log_loss(proba[n], yt, REPORT_PROBA_CLIP) for n in ("signature", best))
        out["vs_best_baseline"] = paired_comparison(ours, theirs, best,
                                                    "paired over the same fresh strokes; negative = ours better")
    return out


def _held_out_false_flags(X, yi, X_cov, folds, k: int, seed_int: int, rate: float, feature_names,
                          model_options) -> tuple[np.ndarray, np.ndarray | None]:
    """Known strokes flagged unknown when held out: by our fold models and by the pooled
    Mahalanobis baseline trained on the same training parts (None where its pooled sample
    covariance is singular: too few strokes for the features)."""
    ours = np.zeros(len(X), dtype=bool)
    base = np.zeros(len(X), dtype=bool)
    for f, fold_seed in enumerate(_fold_model_seeds(seed_int, k)):
        tr, te = folds != f, folds == f
        m = fit_attribution(X[tr], yi[tr], None if X_cov is None else X_cov[tr],
                            feature_names=feature_names, seed=fold_seed, **model_options)
        ours[te] = m.is_unknown(X[te], None if X_cov is None else X_cov[te])
        if base is not None:
            try:
                base[te] = pooled_mahalanobis_unknown(X[tr], yi[tr], X[te], rate=rate, seed=fold_seed)[1]
            except np.linalg.LinAlgError:
                base = None
    return ours, base


def _mahalanobis_entry(X, yi, X_unknown, base_false, rate: float, seed_int: int):
    """The baseline's rates, threshold and rule, and its distances (None: it cannot be computed)."""
    rule = f"pooled within-player covariance (LDA's), out-of-fold {1 - rate:.3g} quantile"
    try:
        if base_false is None:
            raise np.linalg.LinAlgError
        d2, flags, thr = pooled_mahalanobis_unknown(X, yi, X_unknown, rate=rate, seed=seed_int)
    except np.linalg.LinAlgError:
        return {"flagged_rate": None, "false_flag_rate": None, "threshold": None, "rule": rule,
                "note": "not computed: the pooled sample covariance is singular (too few known strokes "
                        "per fold for the features)"}, [None] * len(X_unknown)
    return {"flagged_rate": float(flags.mean()), "false_flag_rate": float(base_false.mean()),
            "threshold": float(thr), "rule": rule}, [float(v) for v in d2]


def evaluate_unknown(X, y, X_cov, X_unknown, X_cov_unknown=None, *, n_splits: int = 5, seed=0,
                     rate: float = BASELINE_UNKNOWN_RATE, feature_names: Sequence[str] | None = None,
                     **model_options) -> dict:
    """Unknown-player detection on strokes of players the training never saw, ours against
    the plain pooled Mahalanobis threshold (:func:`~puttstat.attribution.unknown.pooled_mahalanobis_unknown`).

    ``flagged_rate``: the share of the unknown players' strokes flagged by a model trained
    on every known stroke (the model a study saves). ``false_flag_rate``: the share of
    known strokes flagged when held out, by the models of a stratified ``n_splits``-fold
    cross-validation (the folds and seeds of :func:`evaluate_attribution`). The baseline is
    trained on the same strokes and folds.

    Parameters
    ----------
    X : array (n, d)
        Features of the known strokes.
    y : array (n,)
        Their players.
    X_cov : array (n, d, d) or None
        Their own feature covariances.
    X_unknown : array (m, d)
        Features of the unknown players' strokes.
    X_cov_unknown : array (m, d, d), optional
    n_splits : int
        Folds (reduced to the smallest class size).
    seed : int or Generator
        Folds and model seeds.
    rate : float
        The baseline's intended false-flag rate.
    feature_names : sequence of str, optional
    **model_options
        Passed to :func:`~puttstat.attribution.training.fit_attribution`.

    Returns
    -------
    dict
        ``n_known, n_unknown, protocol, models`` (``signature`` and ``mahalanobis``: ``flagged_rate``,
        ``false_flag_rate``, ``threshold``, ``rule``; the baseline's are None, with a ``note``, when its
        pooled covariance is singular) and ``distance2`` (per unknown stroke, both rules).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, (20, 2)) for m in (0.0, 4.0)])
    >>> ev = evaluate_unknown(X, np.repeat(["a", "b"], 20), None, rng.normal(30.0, 1.0, (5, 2)))
    >>> ev["models"]["signature"]["flagged_rate"], ev["models"]["mahalanobis"]["flagged_rate"]
    (1.0, 1.0)
    """
    X, X_unknown = np.asarray(X, dtype=float), np.asarray(X_unknown, dtype=float)
    classes, yi = encode_labels(y)
    k = int(min(n_splits, np.bincount(yi).min()))
    if len(classes) < 2 or k < 2:
        raise UserInputError("evaluation: needs at least 2 players with at least 2 trials each")
    if X_unknown.ndim != 2 or len(X_unknown) == 0:
        raise UserInputError("unknown players: no strokes to evaluate")
    seed_int, _ = make_rng(seed)
    folds = stratified_folds(yi, k, seed_int)
    ours_false, base_false = _held_out_false_flags(X, yi, X_cov, folds, k, seed_int, rate, feature_names,
                                                   model_options)
    model = fit_attribution(X, yi, X_cov, feature_names=feature_names, seed=seed_int, **model_options)
    d2 = model.distance2(X_unknown, X_cov_unknown)
    baseline, base_d2 = _mahalanobis_entry(X, yi, X_unknown, base_false, rate, seed_int)
    thr = model.unknown_threshold
    return {
        "n_known": int(len(X)), "n_unknown": int(len(X_unknown)),
        "protocol": "flagged_rate: the model trained on every known stroke, on the unknown players' strokes; "
                    f"false_flag_rate: known strokes held out in stratified {k}-fold cross-validation",
        "models": {
            "signature": {"flagged_rate": float(np.mean(d2 > thr)), "false_flag_rate": float(ours_false.mean()),
                          "threshold": float(thr) if np.isfinite(thr) else None,
                          "rule": f"squared Mahalanobis distance to the nearest player (predictive covariance) "
                                  f"above the out-of-fold {1 - model.unknown_quantile:.3g} quantile"},
            "mahalanobis": baseline},
        "distance2": {"signature": [float(v) for v in d2], "mahalanobis": base_d2},
    }
