"""puttstat.attribution.lopo: unknown players calibrated by leave-one-player-out."""
import math

import numpy as np
import pytest
from _attribution_data import gaussian_classes

from puttstat.attribution.crossval import stratified_folds
from puttstat.attribution.lopo import (
    RuleContext,
    choose_rule,
    conformal_threshold,
    cross_fitted_flags,
    deploy_rule,
    leave_one_player_out,
)

RATE = 0.05


def _context(d=3, seed=0):
    return RuleContext(feature_names=[f"x{i}" for i in range(d)], log_mask=np.zeros(d, dtype=bool), seed=seed)


def _population(seed, n_players=5, n_per=30):
    """Players whose means are drawn from one population (the unknown one is just another draw)."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(0.0, 2.5, size=(n_players, 3))
    X = np.vstack([c + rng.normal(size=(n_per, 3)) for c in centres])
    return X, np.repeat(np.arange(n_players), n_per)


def test_conformal_threshold_bounds_the_exceedance():
    scores = np.arange(1.0, 100.0)   # 99 scores: the 95th
    assert conformal_threshold(scores, 0.05) == 95.0
    assert conformal_threshold(np.array([3.0, 1.0]), 0.05) == 3.0   # too few: the largest


def test_cross_fitted_flags_never_use_a_strokes_own_fold():
    oof = np.array([1.0, 1.0, 1.0, 1.0, 9.0, 9.0])
    folds = np.array([0, 0, 0, 1, 1, 1])
    # fold 1's threshold comes from fold 0's scores (all 1.0): its 9s are flagged
    assert cross_fitted_flags(oof, folds, 0.2).tolist() == [False, False, False, False, True, True]


def test_lopo_false_flags_stay_at_the_stated_rate_over_seeds():
    # pooled over 6 seeds; tolerance: 3 binomial standard errors of the distinct known strokes
    false, n = [], 0
    for seed in range(6):
        X, yi = _population(seed)
        lopo = leave_one_player_out(X, yi, None, [f"P{i}" for i in range(5)], _context(seed=seed), rate=RATE)
        false.append([lopo["overall"][r]["false_flag_rate"] for r in ("signature", "mahalanobis")])
        n += len(X)
    tol = 3 * math.sqrt(RATE * (1 - RATE) / n)
    assert np.mean(false, axis=0).max() <= RATE + tol


def test_lopo_reports_every_player_and_rule():
    X, yi = _population(1, n_players=3, n_per=20)
    lopo = leave_one_player_out(X, yi, None, ["a", "b", "c"], _context())
    assert set(lopo["per_player"]) == {"signature", "mahalanobis", "mahalanobis_log"}
    for rule, per in lopo["per_player"].items():
        assert set(per) == {"a", "b", "c"} and all(v["n_strokes"] == 20 and v["n_others"] == 40 for v in per.values())
        flagged = np.mean([v["flagged_rate"] for v in per.values()])   # equal sizes: the pooled rate
        assert lopo["overall"][rule]["flagged_rate"] == pytest.approx(flagged)


def test_a_far_player_is_flagged_when_held_out():
    X, y = gaussian_classes(25, seed=2, centres=np.array([[0.0, 0, 0], [4, 0, 0], [0, 4, 0], [30, 30, 30]]))
    yi = np.unique(y, return_inverse=True)[1]
    per = leave_one_player_out(X, yi, None, list(np.unique(y)), _context(), rules=["mahalanobis"])["per_player"]
    assert per["mahalanobis"]["P4"]["flagged_rate"] >= 0.9


def test_choice_prefers_flagging_among_rules_within_the_rate():
    overall = {"signature": {"flagged_rate": 0.95, "false_flag_rate": 0.30},
               "mahalanobis": {"flagged_rate": 0.80, "false_flag_rate": 0.05},
               "mahalanobis_log": {"flagged_rate": 0.80, "false_flag_rate": 0.04}}
    assert choose_rule(overall, RATE, 200) == "mahalanobis_log"
    overall["signature"]["flagged_rate"] = None
    assert choose_rule(overall, RATE, 200) == "mahalanobis_log"


def test_deployed_rule_threshold_is_the_conformal_out_of_fold_quantile():
    X, yi = _population(3)
    folds = stratified_folds(yi, 5, 0)
    rule, false = deploy_rule("mahalanobis", X, yi, None, folds, _context(), rate=RATE)
    assert rule.name == "mahalanobis" and rule.rate == RATE and false.shape == (len(X),)
    assert abs(false.mean() - RATE) <= 3 * math.sqrt(RATE * (1 - RATE) / len(X))
