"""puttstat.attribution.selection: the candidate with the lowest cross-validated log loss."""
import numpy as np
import pytest

from puttstat.attribution.selection import choose_model, fold_paired_difference


def test_chosen_is_the_lowest_mean_log_loss():
    rng = np.random.default_rng(0)
    losses = {n: rng.exponential(s, 40) for n, s in (("signature", 0.3), ("lda", 0.2), ("qda", 0.5))}
    folds = np.arange(40) % 5
    choice = choose_model(losses, folds, preferred=None)
    assert choice["chosen"] == min(losses, key=lambda n: losses[n].mean())
    assert choice["log_loss"] == pytest.approx(losses[choice["chosen"]].mean())
    assert set(choice["against"]) == set(losses) - {choice["chosen"]}
    assert all(v["log_loss_difference"] <= 0 for v in choice["against"].values())


def test_ties_go_to_the_first_named():
    same = np.array([0.1, 0.2, 0.3, 0.4])
    assert choose_model({"signature": same, "lda": same.copy()}, np.array([0, 0, 1, 1]))["chosen"] == "signature"


def test_the_signature_model_is_kept_when_the_lowest_wins_within_one_standard_error():
    rng = np.random.default_rng(1)
    folds = np.arange(50) % 5
    sig = rng.exponential(0.3, 50)
    noisy = sig + np.array([-0.05, 0.03, -0.04, 0.02, -0.01])[folds]   # 0.01 better on average, inside the noise
    choice = choose_model({"lda": noisy, "signature": sig}, folds)
    d = fold_paired_difference(noisy, sig, folds)
    assert d["log_loss_difference"] < 0 and -d["log_loss_difference"] < d["standard_error"]
    assert choice["chosen"] == "signature" and choice["lowest"] == "lda" and choice["runner_up"] == "lda"
    assert choice["margin"]["log_loss_difference"] == pytest.approx(-d["log_loss_difference"])


def test_a_clear_win_beats_the_signature_model():
    folds = np.arange(50) % 5
    sig = np.random.default_rng(2).exponential(0.3, 50)
    choice = choose_model({"signature": sig, "lda": sig - 0.05}, folds)
    assert choice["chosen"] == "lda" == choice["lowest"]


def test_a_tie_below_the_tie_width_keeps_the_signature_model():
    folds = np.arange(10) % 5
    sig = np.full(10, 0.2)
    assert choose_model({"signature": sig, "lda": sig - 0.004}, folds)["chosen"] == "signature"
    assert choose_model({"signature": sig, "lda": sig - 0.004}, folds, tie=0.001)["chosen"] == "lda"


def test_fold_standard_error_is_over_fold_means():
    ours, theirs = np.array([0.5, 0.7, 0.1, 0.3, 0.9, 0.9]), np.array([0.4, 0.4, 0.2, 0.2, 0.2, 0.2])
    folds = np.array([0, 0, 1, 1, 2, 2])
    per_fold = np.array([0.2, 0.0, 0.7])
    d = fold_paired_difference(ours, theirs, folds)
    assert d["log_loss_difference"] == pytest.approx((ours - theirs).mean())
    assert d["standard_error"] == pytest.approx(per_fold.std(ddof=1) / np.sqrt(3)) and d["n_folds"] == 3


def test_one_candidate_has_no_runner_up():
    choice = choose_model({"signature": np.ones(4)}, np.array([0, 1, 0, 1]))
    assert choice["chosen"] == "signature" and choice["runner_up"] is None and choice["margin"] is None
