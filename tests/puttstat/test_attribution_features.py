"""puttstat.attribution.features: a stroke's feature covariance, Laplace by the delta method
or by draws."""
from types import SimpleNamespace

import numpy as np
import pytest

from puttstat.attribution.features import stroke_features
from puttstat.model import curve
from puttstat.phases import stroke_phases
from puttstat.synth.players import player_params, stroke_window
from swarmfit.errors import UserInputError

N_DRAWS = 2000  # sd of a standard deviation estimate: 1 / sqrt(2 n) = 1.6 %


def _exact_stroke(player: str, noise_cm: float):
    """A stroke "fitted" at its true parameters (curve + Gaussian noise of ``noise_cm``)."""
    x = np.asarray(player_params(player), dtype=float).reshape(-1)
    frames = np.arange(0.0, np.floor(stroke_window(x)) + 1)
    x_cm = curve(x, frames) + np.random.default_rng(1).normal(0.0, noise_cm, len(frames))
    return SimpleNamespace(x=x, frames=frames, x_cm=x_cm, fps=210.0, phases=stroke_phases(x, 210.0, frames[-1]))


@pytest.fixture(scope="module")
def precise():
    stroke = _exact_stroke("P1", 0.05)
    return stroke, stroke_features(stroke), stroke_features(stroke, laplace="draws", n_draws=N_DRAWS, seed=3)


@pytest.fixture(scope="module")
def noisy():
    stroke = _exact_stroke("P1", 1.5)
    return stroke_features(stroke)[1], stroke_features(stroke, laplace="draws", n_draws=N_DRAWS, seed=3)[1]


def test_the_feature_vector_is_the_point_fit_s_either_way(precise):
    assert np.array_equal(precise[1][0], precise[2][0])


def test_laplace_draws_give_the_delta_method_s_variances_when_linear(precise):
    ratio = np.sqrt(np.diag(precise[2][1]) / np.diag(precise[1][1]))
    assert np.all(np.abs(ratio - 1) < 0.12), ratio  # ~7 sd; a wrong draw scale is off by far more


def test_laplace_draws_give_the_delta_method_s_shape_when_linear(precise):
    Li = np.linalg.inv(np.linalg.cholesky(precise[1][1]))
    ev = np.linalg.eigvalsh(Li @ precise[2][1] @ Li.T)  # same shape, not only the same variances
    assert 0.75 < ev.min() and ev.max() < 1.45, ev


def test_laplace_draws_are_seeded(precise):
    again = stroke_features(precise[0], laplace="draws", n_draws=N_DRAWS, seed=3)[1]
    assert np.array_equal(again, precise[2][1])


def test_laplace_draws_of_another_seed_differ(precise):
    other = stroke_features(precise[0], laplace="draws", n_draws=N_DRAWS, seed=4)[1]
    assert not np.array_equal(other, precise[2][1])


def test_laplace_draws_are_wider_than_the_delta_method_when_not_linear(noisy):
    # a 30 times noisier stroke: the draws leave the linear regime and spread the phases more
    # than the delta method (the reason "delta" is the default; see stroke_features). P1's
    # stroke (no cancelling sinusoids since the players were re-solved) stays nearly linear
    # up to about 1 cm of noise (ratios 1.02-1.4 at 0.5 cm, where the old P1 gave > 1.8).
    ratio = np.sqrt(np.diag(noisy[1]) / np.diag(noisy[0]))
    assert np.all(ratio > 1.05) and ratio.max() > 1.8, ratio


def test_an_unknown_laplace_mode_is_refused(precise):
    with pytest.raises(UserInputError, match="laplace"):
        stroke_features(precise[0], laplace="sampled")
