"""puttstat.attribution.evaluation: metrics, cross-validation against the baselines, fresh
strokes with an unknown player, and the unknown-player comparison."""
import json

import numpy as np
import pytest
from _attribution_data import CENTRES, gaussian_classes, shared_covariance_world

from puttstat.attribution.evaluation import (
    classification_metrics,
    evaluate_attribution,
    evaluate_fresh,
    evaluate_unknown,
)
from swarmfit.errors import UserInputError


@pytest.fixture(scope="module")
def hand():
    proba = np.array([[0.7, 0.2, 0.1], [0.1, 0.6, 0.3], [0.5, 0.4, 0.1], [0.2, 0.2, 0.6]])
    return classification_metrics(proba, np.array([0, 1, 1, 2]), ["a", "b", "c"])


def test_metrics_accuracy(hand):
    assert hand["accuracy"] == 0.75


def test_metrics_log_loss(hand):
    assert hand["log_loss"] == pytest.approx(-np.mean(np.log([0.7, 0.6, 0.4, 0.6])))


def test_metrics_brier(hand):
    brier = np.mean([0.09 + 0.04 + 0.01, 0.01 + 0.16 + 0.09, 0.25 + 0.36 + 0.01, 0.04 + 0.04 + 0.16])
    assert hand["brier"] == pytest.approx(brier)


def test_metrics_ece(hand):
    # bins: 0.7 (correct), 0.6 + 0.6 (both correct), 0.5 (wrong)
    assert hand["ece"] == pytest.approx((1 * abs(1 - 0.7) + 2 * abs(1 - 0.6) + 1 * abs(0 - 0.5)) / 4)


def test_metrics_confusion_matrix(hand):
    assert hand["confusion_matrix"] == [[1, 0, 0], [1, 1, 0], [0, 0, 1]]


def test_metrics_reliability_counts_every_stroke(hand):
    assert sum(b["count"] for b in hand["reliability"]["a"]) == 4


@pytest.fixture(scope="module")
def cross_validated():
    X, y = gaussian_classes(12, seed=5, centres=CENTRES[:3])
    return len(X), evaluate_attribution(X, y, seed=0, n_splits=3)


def test_evaluation_reports_every_model(cross_validated):
    assert set(cross_validated[1]["models"]) == {"signature", "qda", "lda", "gaussian_nb", "logistic",
                                                 "logistic_log", "qda_log", "stack"}


def test_chosen_is_the_lowest_cv_log_loss_or_the_signature_model_within_one_se(cross_validated):
    ev = cross_validated[1]
    lowest = min(ev["models"], key=lambda n: ev["models"][n]["log_loss"])
    assert ev["model_choice"]["lowest"] == lowest
    if ev["chosen"] != lowest:
        d = ev["model_choice"]["against"][lowest]
        assert ev["chosen"] == "signature" and 0 <= d["log_loss_difference"] <= max(0.005, d["standard_error"])
    assert ev["model_choice"]["log_loss"] == ev["models"][ev["chosen"]]["log_loss"]
    for name, d in ev["model_choice"]["against"].items():
        assert d["log_loss_difference"] == pytest.approx(ev["models"][ev["chosen"]]["log_loss"]
                                                         - ev["models"][name]["log_loss"], abs=1e-12)


def test_a_linear_world_chooses_a_linear_model_or_ties():
    # three classes with one shared covariance: logistic regression's (and LDA's) boundaries are right
    rng = np.random.default_rng(11)
    centres = np.array([[0.0, 0.0], [2.0, 0.5], [0.5, 2.0]])
    X = np.vstack([c + rng.normal(size=(24, 2)) @ np.array([[1.0, 0.4], [0.0, 0.8]]) for c in centres])
    ev = evaluate_attribution(X, np.repeat(["a", "b", "c"], 24), seed=0, n_splits=3)
    against = ev["model_choice"]["against"].get("logistic")
    tie = against is not None and against["log_loss_difference"] >= -2 * against["standard_error"]
    assert ev["chosen"] in ("logistic", "logistic_log", "lda") or tie


def test_evaluation_names_a_best_baseline(cross_validated):
    assert cross_validated[1]["best_baseline"] in cross_validated[1]["models"]


def test_evaluation_scores_every_model_on_every_stroke(cross_validated):
    n, ev = cross_validated
    assert all(met["n"] == n and 0 <= met["ece"] <= 1 for met in ev["models"].values())


def test_evaluation_is_json(cross_validated):
    assert json.loads(json.dumps(cross_validated[1])) == cross_validated[1]


@pytest.fixture(scope="module")
def lda_world():
    """LDA's world (shared covariance, Gaussian classes), 6 seeds of 6 x 30 training strokes
    and 6 x 40 fresh ones, with 10 strokes of a far player."""
    out = []
    for seed in range(6):
        X, y = shared_covariance_world(seed, 30)
        Xt, yt = shared_covariance_world(100 + seed, 40)
        far = np.random.default_rng(seed).normal(size=(10, 5)) + 9.0
        out.append(evaluate_fresh(X, y, None, np.vstack([Xt, far]), np.concatenate([yt, ["new"] * 10]),
                                  unknown_label="new", seed=seed))
    return out


@pytest.mark.slow
def test_fresh_evaluation_reports_every_model_and_count(lda_world):
    for ev in lda_world:
        assert set(ev["models"]) == {"signature", "qda", "lda", "gaussian_nb", "logistic"}
        assert ev["n_test_known"] == 240 and ev["n_test_unknown"] == 10


@pytest.mark.slow
def test_as_good_as_lda_where_lda_is_right(lda_world):
    ours = [ev["models"]["signature"]["log_loss"] for ev in lda_world]
    lda = [ev["models"]["lda"]["log_loss"] for ev in lda_world]
    assert np.mean(ours) <= np.mean(lda), (ours, lda)


@pytest.mark.slow
def test_finds_the_unknown_player_on_every_stroke(lda_world):
    assert min(ev["models"]["signature"]["unknown_flag_rate"] for ev in lda_world) == 1.0


@pytest.mark.slow
def test_known_strokes_flagged_at_most_the_stated_share(lda_world):
    false = np.array([ev["models"]["signature"]["false_flag_rate"] for ev in lda_world])
    assert false.mean() <= 0.05 + 2 * false.std(ddof=1) / np.sqrt(len(false)), false


def test_fresh_evaluation_refuses_test_players_the_training_never_saw():
    X, y = gaussian_classes(10, seed=0)
    with pytest.raises(UserInputError, match="not training players"):
        evaluate_fresh(X, y, None, X[:3], np.array(["P1", "P2", "Q"]), baselines=False)


def test_fresh_evaluation_counts_the_unknown_label_apart():
    X, y = gaussian_classes(10, seed=0)
    ev = evaluate_fresh(X, y, None, X[:3], np.array(["P1", "P1", "Q"]), unknown_label="Q", baselines=False)
    assert ev["n_test_unknown"] == 1 and ev["models"]["signature"]["unknown_flag_rate"] in (0.0, 1.0)


@pytest.fixture(scope="module")
def unknown_eval():
    X, y = shared_covariance_world(0, 30)
    far = np.random.default_rng(3).normal(size=(12, 5)) + 9.0
    near = shared_covariance_world(5, 2)[0]   # strokes of the known players, passed as "unknown"
    return (evaluate_unknown(X, y, None, far, seed=1), evaluate_unknown(X, y, None, near, seed=1),
            evaluate_attribution(X, y, seed=1, baselines=False))


def test_unknown_evaluation_flags_a_far_player(unknown_eval):
    models = unknown_eval[0]["models"]
    assert models["signature"]["flagged_rate"] == 1.0 and models["mahalanobis"]["flagged_rate"] == 1.0


def test_unknown_evaluation_rarely_flags_known_players_strokes(unknown_eval):
    assert unknown_eval[1]["models"]["signature"]["flagged_rate"] <= 0.25


def test_unknown_evaluation_false_flags_are_those_of_the_cross_validation(unknown_eval):
    assert unknown_eval[0]["models"]["signature"]["false_flag_rate"] == unknown_eval[2]["unknown_rate_known"]


def test_unknown_evaluation_baseline_false_flags_near_its_rate(unknown_eval):
    assert unknown_eval[0]["models"]["mahalanobis"]["false_flag_rate"] <= 0.15


def test_unknown_evaluation_without_strokes_is_refused():
    X, y = gaussian_classes(10, seed=0)
    with pytest.raises(UserInputError, match="no strokes"):
        evaluate_unknown(X, y, None, np.zeros((0, 3)))
