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
