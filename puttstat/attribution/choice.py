"""What a study's model answers with: the classifier chosen by nested cross-validation
(:func:`attach_chosen_classifier`, :mod:`puttstat.attribution.selection`) and the unknown-player
rule chosen by leave-one-player-out (:func:`unknown_players`, :mod:`puttstat.attribution.lopo`),
both attached to the study's :class:`~puttstat.attribution.model.AttributionModel` and reported
in ``evaluation.json``.

Examples
--------
>>> import numpy as np
>>> from puttstat.attribution.training import fit_attribution
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, (15, 2)) for m in (0.0, 5.0, 10.0)])
>>> y = np.repeat(["a", "b", "c"], 15)
>>> model = fit_attribution(X, y, seed=0)
>>> block = unknown_players(model, X, y, None, n_splits=3, seed=0)
>>> block["chosen"] == model.rule_name, sorted(block["models"])
(True, ['mahalanobis', 'mahalanobis_log', 'signature'])
"""
from __future__ import annotations

import math

import numpy as np

from .candidates import LOG_CANDIDATES, candidate_estimators, fit_candidate, log_feature_mask, on_log_features
from .crossval import stratified_folds
from .lopo import DEFAULT_RATE, RuleContext, choose_rule, deploy_rule, leave_one_player_out
from .model import AttributionModel
from .rules import RULE_TEXT, RULES
from .stacking import STACK, StackedClassifier
from .training import encode_labels

__all__ = ["attach_chosen_classifier", "unknown_players"]


def _exported(name: str, X, yi, model: AttributionModel, seed: int):
    """Candidate ``name`` fitted on every stroke and exported as plain arrays."""
    from .candidates import export_classifier

    mask = log_feature_mask(X) if name in LOG_CANDIDATES else np.zeros(X.shape[1], dtype=bool)
    est = fit_candidate(candidate_estimators(seed)[name], on_log_features(X, mask), yi)
    logs = [n for n, m in zip(model.feature_names, mask) if m]
    return export_classifier(est, name, model.classes, model.feature_names, logs)


def attach_chosen_classifier(model: AttributionModel, X, y, chosen: str, *, seed: int = 0,
                             weights: dict | None = None) -> AttributionModel:
    """Give ``model`` the candidate ``chosen`` (evaluation's ``chosen``), fitted on every stroke;
    the signature model keeps its own probabilities; the stack gets every candidate with a weight.

    Parameters
    ----------
    model : AttributionModel
        The study's signature model (trained on the same strokes).
    X : array (n, d)
    y : array (n,)
    chosen : str
        ``"signature"``, ``"stack"`` or a name of :func:`~puttstat.attribution.candidates.candidate_estimators`.
    seed : int
        Seed of the candidates' inner cross-validation.
    weights : dict, optional
        The stack's weights (evaluation's ``stack.weights``); needed when ``chosen`` is ``"stack"``.

    Returns
    -------
    AttributionModel
        ``model``, with :attr:`~puttstat.attribution.model.AttributionModel.classifier` set.
    """
    if chosen == "signature":
        model.classifier = None
        return model
    X = np.asarray(X, dtype=float)
    _, yi = encode_labels(y)
    if chosen != STACK:
        model.classifier = _exported(chosen, X, yi, model, seed)
        return model
    if not weights:
        raise ValueError("attach_chosen_classifier: the stack needs its weights")
    comps = {n: _exported(n, X, yi, model, seed) for n, w in weights.items() if n != "signature" and w > 0}
    kept = {n: float(w) for n, w in weights.items() if w > 0}
    total = sum(kept.values())
    model.classifier = StackedClassifier(list(model.classes), list(model.feature_names),
                                         {n: w / total for n, w in kept.items()}, comps)
    return model


def _entry(name: str, rule, overall: dict, flagged, false) -> dict:
    """One rule's line of ``unknown_players.models``."""
    thr = None if rule is None or not math.isfinite(rule.threshold) else rule.threshold
    out = {"flagged_rate": flagged, "false_flag_rate": false, "threshold": thr, "rule": RULE_TEXT[name],
           "leave_one_player_out": overall}
    if overall.get("note"):
        out["note"] = overall["note"]
    return out


def unknown_players(model: AttributionModel, X, y, S, *, n_splits: int = 5, seed: int = 0,
                    rate: float = DEFAULT_RATE, X_unknown=None, S_unknown=None) -> dict:
    """Leave-one-player-out over the study's players, the rule chosen from it, fitted on every
    known stroke and attached to ``model`` (``model.unknown_rule``); with ``X_unknown`` (strokes of
    players the study never saw) every rule's flagged rate on them.

    Parameters
    ----------
    model : AttributionModel
        The study's model (its shrinkage and structure are the ``signature`` rule's).
    X : array (n, d)
    y : array (n,)
    S : array (n, d, d) or None
    n_splits : int
        Folds of the out-of-fold scores.
    seed : int
    rate : float
        The stated false-flag rate.
    X_unknown : array (m, d), optional
    S_unknown : array (m, d, d), optional

    Returns
    -------
    dict
        ``unknown_players`` of ``evaluation.json``: ``rate``, ``leave_one_player_out``, ``models``
        (per rule: ``flagged_rate`` and ``false_flag_rate``, measured on ``X_unknown`` and the
        cross-fitted known strokes when given, else leave-one-player-out; ``threshold``, ``rule``),
        ``measured_on``, ``chosen`` and ``choice``; with ``X_unknown`` also ``scores`` (rule ->
        per unknown stroke) and ``n_known, n_unknown``.
    """
    X = np.asarray(X, dtype=float)
    classes, yi = encode_labels(y)
    ctx = RuleContext(list(model.feature_names), log_feature_mask(X), float(model.shrinkage),
                      str(model.info.get("structure", "full")), int(n_splits), int(seed))
    lopo = leave_one_player_out(X, yi, S, classes, ctx, rate=rate)
    chosen = choose_rule(lopo["overall"], rate, len(X))
    folds = stratified_folds(yi, int(min(n_splits, np.bincount(yi).min())), seed)
    models, scores = {}, {}
    for name in RULES:
        overall = lopo["overall"][name]
        if overall["flagged_rate"] is None:
            models[name] = _entry(name, None, overall, None, None)
            scores[name] = None
            continue
        rule, false = deploy_rule(name, X, yi, S, folds, ctx, rate=rate)
        if name == chosen:
            model.unknown_rule = rule
        if X_unknown is None:
            models[name] = _entry(name, rule, overall, overall["flagged_rate"], overall["false_flag_rate"])
            continue
        sc = rule.scores(X_unknown, model.distance2(X_unknown, S_unknown) if name == "signature" else None)
        scores[name] = [float(v) for v in sc]
        models[name] = _entry(name, rule, overall, float(np.mean(sc > rule.threshold)), float(false.mean()))
    out = {"rate": float(rate), "leave_one_player_out": lopo, "models": models, "chosen": chosen,
           "choice": "the rule with the best leave-one-player-out flagged rate among those whose false-flag rate "
                     f"is within two binomial standard errors of {rate:g}; attribute applies it",
           "measured_on": ("flagged_rate: the unknown players' strokes; false_flag_rate: known strokes, "
                           "cross-fitted thresholds" if X_unknown is not None else "leave-one-player-out")}
    if X_unknown is not None:
        out.update(n_known=int(len(X)), n_unknown=int(len(X_unknown)), scores=scores)
    return out
