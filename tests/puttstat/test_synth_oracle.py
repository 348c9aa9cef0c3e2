"""puttstat.synth.oracle: how far unseen players can be told from known ones, by rules knowing the truth."""
import numpy as np
import pytest

from puttstat.synth.oracle import log_features, oracle_rates, player_truth
from puttstat.synth.populations import random_player


def _gauss(mean, sd=0.1, d=5):
    return np.full(d, float(mean)), sd ** 2 * np.eye(d)


def test_an_unseen_player_on_top_of_a_known_one_cannot_be_flagged():
    r = oracle_rates([_gauss(0.0)], [_gauss(0.0)], np.zeros((0, 5)), np.zeros(0, dtype=bool), seed=1, n_draws=4000)
    assert r["lr"]["power"] <= 0.07 and r["density"]["power"] == pytest.approx(0.05, abs=0.02)


def test_the_lr_oracle_is_at_least_the_density_oracle():
    shifted = _gauss(0.0)[0].copy()
    shifted[0] = 0.5
    known = [_gauss(0.0), (shifted, 0.01 * np.eye(5))]
    unseen = [(shifted / 2, 0.01 ** 2 * np.eye(5))]    # between them, where the known players' strokes go too
    r = oracle_rates(known, unseen, np.zeros((0, 5)), np.zeros(0, dtype=bool), seed=2, n_draws=4000)
    assert r["lr"]["power"] > 0.9 > r["density"]["power"]


def test_rates_on_fresh_strokes_split_unseen_and_known():
    Z = np.vstack([np.zeros((4, 5)), np.full((4, 5), 3.0)])
    mask = np.repeat([False, True], 4)
    r = oracle_rates([_gauss(0.0)], [_gauss(3.0)], Z, mask, seed=0, n_draws=2000)
    assert r["density"]["flagged_rate"] == 1.0 and r["density"]["false_flag_rate"] == 0.0


def test_a_drawn_players_truth_matches_its_strokes_phases():
    pp = random_player("Q1", 7)
    mean, cov = player_truth(pp)
    assert np.allclose(np.diag(cov), pp.variation ** 2)
    target = np.array([[pp.player.target[k] for k in ("backswing_frames", "neg_amplitude", "downswing_frames",
                                                      "follow_through_frames", "pos_amplitude")] + [1.0]])
    assert np.allclose(log_features(target)[0], mean)


def test_the_population_oracle_is_the_lr_oracle_when_the_population_is_the_unseen_player():
    known, unseen = [_gauss(0.0)], [_gauss(0.3)]
    r = oracle_rates(known, unseen, np.zeros((0, 5)), np.zeros(0, dtype=bool), seed=3, n_draws=4000,
                     population=unseen)
    assert r["population"]["power"] == r["lr"]["power"] and r["population"]["threshold"] == r["lr"]["threshold"]


def test_population_players_lie_inside_table2s_log_ranges_with_the_drawn_variation():
    from puttstat.synth.oracle import TRUTH_FEATURES, population_truths
    from puttstat.synth.populations import VARIATION_RANGE, table2_ranges

    truths = population_truths(500, seed=5)
    means = np.array([m for m, _ in truths])
    logs = np.log(np.abs(np.array([table2_ranges()[k] for k in TRUTH_FEATURES])))
    assert np.all(means >= logs.min(axis=1) - 1e-12) and np.all(means <= logs.max(axis=1) + 1e-12)
    sd = np.array([np.sqrt(np.diag(c)) for _, c in truths])
    assert np.allclose(sd, sd[:, :1]) and VARIATION_RANGE[0] <= sd.min() and sd.max() <= VARIATION_RANGE[1]
    # each phase uniform on the raw scale: the mean of a drawn phase is the middle of its range (4 se)
    raw = np.exp(means)
    mid = np.abs(np.array([table2_ranges()[k] for k in TRUTH_FEATURES])).mean(axis=1)
    se = np.abs(np.diff(np.array([table2_ranges()[k] for k in TRUTH_FEATURES]), axis=1)[:, 0]) / np.sqrt(12 * 500)
    assert np.all(np.abs(raw.mean(axis=0) - mid) < 4 * se)


def test_the_vectorised_mixture_equals_one_gaussian_at_a_time():
    from scipy.stats import multivariate_normal

    from puttstat.synth.oracle import _log_mixture, population_truths

    truths = population_truths(7, seed=6)
    Z = np.random.default_rng(0).normal(4.0, 0.5, (2500, 5))
    ref = np.logaddexp.reduce(np.column_stack([multivariate_normal(m, c).logpdf(Z) for m, c in truths]), axis=1)
    assert np.allclose(_log_mixture(Z, truths), ref - np.log(7), rtol=0, atol=1e-9)
