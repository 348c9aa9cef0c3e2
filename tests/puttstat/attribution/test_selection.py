"""puttstat.attribution.selection: the candidate with the lowest cross-validated log loss."""
import numpy as np
import pytest

from puttstat.attribution.selection import choose_model, fold_paired_difference


def test_chosen_is_the_lowest_mean_log_loss():
    rng = np.random.default_rng(0)
    losses = {n: rng.exponential(s, 40) for n, s in (("signature", 0.3), ("lda", 0.2), ("qda", 0.5))}
    folds = np.arange(40) % 5
    choice = choose_model(losses, folds)
    assert choice["chosen"] == min(losses, key=lambda n: losses[n].mean())
    assert choice["log_loss"] == pytest.approx(losses[choice["chosen"]].mean())
    assert set(choice["against"]) == set(losses) - {choice["chosen"]}
    assert all(v["log_loss_difference"] <= 0 for v in choice["against"].values())


def test_ties_go_to_the_first_named():
    same = np.array([0.1, 0.2, 0.3, 0.4])
    assert choose_model({"signature": same, "lda": same.copy()}, np.array([0, 0, 1, 1]))["chosen"] == "signature"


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
