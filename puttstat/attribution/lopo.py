"""Unknown players calibrated without a made-up unknown: leave-one-player-out on the study's own
players (:func:`leave_one_player_out`), the rule with the best flagged rate at the stated
false-flag rate (:func:`choose_rule`) and that rule fitted on every known stroke
(:func:`deploy_rule`). The rules: :mod:`puttstat.attribution.rules`.

Each known player in turn plays the unknown one: every rule is fitted on the other players'
strokes, its threshold set at the conformal ``1 - rate`` quantile of their out-of-fold scores
(:func:`conformal_threshold`; stratified folds over the other players), and the held-out player's strokes flagged above
it (``flagged_rate``). The other players' false flags are cross-fitted: a fold's strokes are
flagged against the threshold of the other folds' out-of-fold scores, so no stroke sets the
threshold it is judged by (``false_flag_rate``). Overall rates pool every held-out stroke.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, (20, 2)) for m in (0.0, 6.0, 12.0)])
>>> ctx = RuleContext(feature_names=["f1", "f2"], log_mask=np.array([False, False]))
>>> lopo = leave_one_player_out(X, np.repeat([0, 1, 2], 20), None, ["a", "b", "c"], ctx, rules=["mahalanobis"])
>>> lopo["overall"]["mahalanobis"]["flagged_rate"] > 0.9
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .crossval import stratified_folds
from .rules import RULES, UnknownRule, fit_pooled, pooled_scores
from .training import fit_attribution

__all__ = ["DEFAULT_RATE", "RuleContext", "conformal_threshold", "out_of_fold_scores", "cross_fitted_flags",
           "leave_one_player_out", "choose_rule", "deploy_rule"]

#: the stated false-flag rate the unknown rule is calibrated for
DEFAULT_RATE = 0.05


@dataclass
class RuleContext:
    """What fitting a rule needs besides the strokes.

    Attributes
    ----------
    feature_names : list of str
    log_mask : ndarray of bool (d,)
        The log-scaled features (``mahalanobis_log``).
    shrinkage : float
        The signature model's shrinkage (the ``signature`` rule uses the study model's settings).
    structure : str
        ``"full"`` or ``"diagonal"``.
    n_splits : int
        Folds of the out-of-fold scores.
    seed : int
    """

    feature_names: list
    log_mask: np.ndarray
    shrinkage: float = 0.5
    structure: str = "full"
    n_splits: int = 5
    seed: int = 0


def conformal_threshold(scores: np.ndarray, rate: float) -> float:
    """The ``ceil((n + 1)(1 - rate))``-th smallest of ``n`` scores: a new score exchangeable with
    them exceeds it with probability at most ``rate`` (split-conformal quantile; Vovk, Gammerman
    & Shafer, *Algorithmic Learning in a Random World*, 2005). With too few scores for ``rate``
    (``n < 1 / rate - 1``) the largest one: the smallest false-flag rate reachable, ``1 / (n + 1)``.

    Parameters
    ----------
    scores : ndarray (n,)
    rate : float

    Returns
    -------
    float

    Examples
    --------
    >>> conformal_threshold(np.arange(1.0, 20.0), 0.1), conformal_threshold(np.arange(5.0), 0.1)
    (18.0, 4.0)
    """
    s = np.sort(np.asarray(scores, dtype=float))
    i = math.ceil((len(s) + 1) * (1.0 - rate)) - 1
    return float(s[min(i, len(s) - 1)])


def _fit_score(name: str, X, yi, S, X_test, S_test, ctx: RuleContext) -> np.ndarray:
    """Scores of ``X_test`` by rule ``name`` fitted on ``(X, yi, S)``."""
    if name == "signature":
        m = fit_attribution(X, yi, S, feature_names=ctx.feature_names, shrinkage=ctx.shrinkage,
                            structure=ctx.structure, temperature=1.0, cv=1, seed=ctx.seed)
        return m.distance2(X_test, S_test)
    mask = ctx.log_mask if name == "mahalanobis_log" else np.zeros(X.shape[1], dtype=bool)
    return pooled_scores(fit_pooled(X, yi, mask), X_test)


def _part(S, idx):
    return None if S is None else S[idx]


def out_of_fold_scores(name: str, X, yi, S, folds, ctx: RuleContext) -> np.ndarray:
    """Each stroke's score by the rule fitted without its fold.

    Parameters
    ----------
    name : str
        One of :data:`~puttstat.attribution.rules.RULES`.
    X : ndarray (n, d)
    yi : ndarray of int (n,)
    S : ndarray (n, d, d) or None
        The strokes' own feature covariances.
    folds : ndarray of int (n,)
    ctx : RuleContext

    Returns
    -------
    ndarray (n,)
    """
    out = np.empty(len(X))
    for f in np.unique(folds):
        tr, te = folds != f, folds == f
        out[te] = _fit_score(name, X[tr], yi[tr], _part(S, tr), X[te], _part(S, te), ctx)
    return out


def cross_fitted_flags(oof: np.ndarray, folds: np.ndarray, rate: float) -> np.ndarray:
    """A fold's strokes flagged against the :func:`conformal_threshold` of the other folds' scores.

    Parameters
    ----------
    oof : ndarray (n,)
        Out-of-fold scores.
    folds : ndarray of int (n,)
    rate : float

    Returns
    -------
    ndarray of bool (n,)

    Examples
    --------
    >>> cross_fitted_flags(np.array([1.0, 2.0, 3.0, 10.0]), np.array([0, 1, 0, 1]), 0.4).tolist()
    [False, False, False, True]
    """
    flags = np.zeros(len(oof), dtype=bool)
    for f in np.unique(folds):
        te = folds == f
        flags[te] = oof[te] > conformal_threshold(oof[~te], rate)
    return flags


def _held_out_player(name: str, X, yi, S, player: int, ctx: RuleContext, rate: float):
    """``(flags of the player's strokes, cross-fitted false flags of the others)``."""
    others = yi != player
    Xo, So = X[others], _part(S, others)
    _, yo = np.unique(yi[others], return_inverse=True)
    k = int(min(ctx.n_splits, np.bincount(yo).min()))
    folds = stratified_folds(yo, k, ctx.seed)
    oof = out_of_fold_scores(name, Xo, yo, So, folds, ctx)
    mine = _fit_score(name, Xo, yo, So, X[~others], _part(S, ~others), ctx)
    return mine > conformal_threshold(oof, rate), cross_fitted_flags(oof, folds, rate)


def _rule_lopo(name: str, X, yi, S, classes, ctx: RuleContext, rate: float):
    """Per player and overall rates of one rule (None: it cannot be computed, with why)."""
    per, flagged, false = {}, [], []
    try:
        for c, player in enumerate(classes):
            mine, fl = _held_out_player(name, X, yi, S, c, ctx, rate)
            per[str(player)] = {"n_strokes": int(len(mine)), "flagged_rate": float(mine.mean()),
                                "false_flag_rate": float(fl.mean()), "n_others": int(len(fl))}
            flagged.append(mine)
            false.append(fl)
    except np.linalg.LinAlgError:
        note = "not computed: a covariance is singular (too few strokes for the features)"
        return None, {"flagged_rate": None, "false_flag_rate": None, "note": note}
    return per, {"flagged_rate": float(np.concatenate(flagged).mean()),
                 "false_flag_rate": float(np.concatenate(false).mean())}


def leave_one_player_out(X, yi, S, classes: Sequence[str], ctx: RuleContext, *, rate: float = DEFAULT_RATE,
                         rules: Sequence[str] = RULES) -> dict:
    """Every rule's leave-one-player-out rates (see the module docstring).

    Parameters
    ----------
    X : ndarray (n, d)
        Known strokes' features.
    yi : ndarray of int (n,)
        Their player indices (at least 2 players, at least 2 strokes each).
    S : ndarray (n, d, d) or None
        Their own feature covariances.
    classes : sequence of str
        The players.
    ctx : RuleContext
    rate : float
        The stated false-flag rate.
    rules : sequence of str

    Returns
    -------
    dict
        ``protocol``, ``rate``, ``per_player`` (rule -> player -> ``n_strokes, flagged_rate,
        false_flag_rate, n_others``) and ``overall`` (rule -> ``flagged_rate, false_flag_rate``).
    """
    X, yi = np.asarray(X, dtype=float), np.asarray(yi, dtype=int)
    per_player, overall = {}, {}
    for name in rules:
        per_player[name], overall[name] = _rule_lopo(name, X, yi, S, classes, ctx, rate)
    return {"protocol": "each known player in turn held out as the unknown one: the rule fitted on the other "
                        f"players, its threshold at the conformal out-of-fold {1 - rate:.3g} quantile of their strokes "
                        "(stratified folds); the held-out player's strokes flagged (flagged_rate); the other "
                        "players' strokes flagged against the threshold of the other folds (false_flag_rate)",
            "rate": float(rate), "per_player": per_player, "overall": overall}


def choose_rule(overall: dict, rate: float, n_known: int) -> str:
    """The rule with the best leave-one-player-out flagged rate among those whose false-flag rate
    is within two binomial standard errors of ``rate`` (all computed rules if none is); ties:
    the lower false-flag rate, then the order of :data:`~puttstat.attribution.rules.RULES`.

    Parameters
    ----------
    overall : dict
        Rule -> ``flagged_rate, false_flag_rate`` (:func:`leave_one_player_out`).
    rate : float
    n_known : int
        Known strokes (the binomial standard error ``sqrt(rate (1 - rate) / n_known)``).

    Returns
    -------
    str

    Examples
    --------
    >>> choose_rule({"signature": {"flagged_rate": 0.5, "false_flag_rate": 0.04},
    ...              "mahalanobis": {"flagged_rate": 0.9, "false_flag_rate": 0.05}}, 0.05, 180)
    'mahalanobis'
    """
    done = [n for n in overall if overall[n]["flagged_rate"] is not None]
    if not done:
        return "signature"
    limit = rate + 2.0 * math.sqrt(rate * (1.0 - rate) / max(n_known, 1))
    eligible = [n for n in done if overall[n]["false_flag_rate"] <= limit] or done
    order = list(RULES)
    return min(eligible, key=lambda n: (-overall[n]["flagged_rate"], overall[n]["false_flag_rate"],
                                        order.index(n) if n in order else len(order)))


def deploy_rule(name: str, X, yi, S, folds, ctx: RuleContext, *, rate: float = DEFAULT_RATE):
    """Rule ``name`` fitted on every known stroke, its threshold the :func:`conformal_threshold`
    of their out-of-fold scores; and those strokes' cross-fitted false flags.

    Parameters
    ----------
    name : str
    X : ndarray (n, d)
    yi : ndarray of int (n,)
    S : ndarray (n, d, d) or None
    folds : ndarray of int (n,)
    ctx : RuleContext
    rate : float

    Returns
    -------
    rule : UnknownRule
    false_flags : ndarray of bool (n,)
    """
    oof = out_of_fold_scores(name, X, yi, S, folds, ctx)
    thr = conformal_threshold(oof, rate)
    pooled = None
    if name != "signature":
        pooled = fit_pooled(X, yi, ctx.log_mask if name == "mahalanobis_log" else np.zeros(X.shape[1], dtype=bool))
    return UnknownRule(name, float(rate), thr, pooled), cross_fitted_flags(oof, folds, rate)

