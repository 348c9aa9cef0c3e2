"""The 15-parameter distortion model (microcal.distortion.model)."""
import numpy as np
import pytest

from microcal.distortion.model import (
    PARAM_NAMES,
    TABLE10_BOUNDS,
    apply_model,
    distortion_problem,
    identity_params,
    invert_model,
    model_jacobian,
    norm_radius,
    point_errors,
)
from microcal.synth.distortion import random_params, synthetic_grid


def test_norm_radius_is_the_papers_for_1920x1080_and_scales_with_the_half_diagonal():
    assert norm_radius(1920, 1080) == pytest.approx(1100.1)
    assert norm_radius(640, 480) == pytest.approx(1100.1 * 400 / np.hypot(960, 540))


def test_radial_step_follows_equations_17_18_about_the_optical_centre():
    x = identity_params()
    x[9], x[13], x[14] = 0.04, 4.0, -5.0          # k1, ox, oy
    c = np.array([959.5 + 4.0, 539.5 - 5.0])
    p = np.array([[1700.0, 100.0]])
    r2 = np.sum((p - c) ** 2) / 1100.1 ** 2
    expected = c + (p - c) * (1 + 0.04 * r2)
    assert np.allclose(apply_model(x, p, (1920, 1080)), expected, atol=1e-9)


def test_homography_acts_about_the_image_centre():
    x = identity_params()
    x[0] = x[4] = 1.05                              # scale 5% about the centre
    centre = np.array([[959.5, 539.5]])
    assert np.allclose(apply_model(x, centre, (1920, 1080)), centre)
    assert np.allclose(apply_model(x, centre + [100.0, 0.0], (1920, 1080)), centre + [105.0, 0.0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_analytic_jacobian_matches_central_differences(seed):
    x = random_params(seed, fraction=1.0)
    pts = np.random.default_rng(seed).uniform([0, 0], [1920, 1080], (30, 2))
    J = model_jacobian(x, pts, (1920, 1080))
    for i in range(15):
        h = 1e-4 * (TABLE10_BOUNDS[i, 1] - TABLE10_BOUNDS[i, 0]) if i < 9 or i > 12 else 1e-4
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        num = (apply_model(xp, pts, (1920, 1080)) - apply_model(xm, pts, (1920, 1080))).ravel() / (2 * h)
        assert np.allclose(J[:, i], num, rtol=1e-5, atol=1e-7 * np.abs(num).max()), PARAM_NAMES[i]


@pytest.mark.parametrize("size", [(1920, 1080), (640, 480)])
def test_inverse_model_round_trips(size):
    x = random_params(3, fraction=1.0)
    q = np.random.default_rng(4).uniform([0, 0], size, (200, 2))
    assert np.allclose(apply_model(x, invert_model(x, q, size), size), q, atol=1e-8)


def test_batched_model_equals_one_at_a_time():
    X = np.stack([random_params(s) for s in range(4)])
    pts = np.random.default_rng(0).uniform(0, 1000, (10, 2))
    batch = apply_model(X, pts, (1920, 1080))
    assert batch.shape == (4, 10, 2)
    for k in range(4):
        assert np.allclose(batch[k], apply_model(X[k], pts, (1920, 1080)))


def test_problem_loss_is_the_papers_sum_of_squares():
    g = synthetic_grid(5, 5, 150.0, seed=10)
    p = distortion_problem(g.detected, g.reference, g.size)
    x = random_params(11)
    err = point_errors(x, g.detected, g.reference, g.size)
    assert p.fun(x[None])[0] == pytest.approx(np.sum(err ** 2))


def test_fold_over_names_the_radius_where_the_correction_turns_back():
    from microcal.distortion.model import fold_over, identity_params

    x = identity_params()
    assert fold_over(x, (1920, 1080)) is None
    x[9] = -0.5                                  # d(R S)/dR = 1 - 1.5 s: zero at s = 2/3
    message = fold_over(x, (1920, 1080))
    assert f"beyond {1100.1 * np.sqrt(2 / 3):.1f} px" in message and message.count("\n") == 0
    x[9] = -0.2                                  # zero at s = 5/3: beyond the farthest corner (s about 1)
    assert fold_over(x, (1920, 1080)) is None
    x[9], x[10] = 0.3, -0.25                     # 1 + 0.9 s - 1.25 s^2: zero at s = 1.30, past the corner
    assert fold_over(x, (1920, 1080)) is None
    x[13] = 400.0                                # the centre moved: the far corner is now at s = 1.77
    assert "folds over" in fold_over(x, (1920, 1080))
