"""The 15-parameter distortion model and its fits (microcal.distortion)."""
import numpy as np
import pytest

from microcal.distortion import (
    PARAM_NAMES,
    TABLE10_BOUNDS,
    apply_model,
    distortion_problem,
    fit_distortion,
    identity_params,
    invert_model,
    model_jacobian,
    norm_radius,
    point_errors,
    repeat_fits,
)
from microcal.synth.distortion import random_params, synthetic_grid
from swarmfit.errors import UserInputError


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


@pytest.mark.parametrize("seed", range(8))
def test_lm_meets_the_papers_errors_on_a_19x19_chart(seed):
    """Perspective and radial distortion within Table 10, optical centre (4, -5), 0.05 px noise:
    max <= 0.25 px and mean <= 0.08 px (the paper: 0.22-0.28 and 0.08-0.09), over 8 charts."""
    g = synthetic_grid(19, 19, 50.0, seed=100 + seed, noise_px=0.05)
    fit = fit_distortion(g.detected, g.reference, g.size)
    assert fit.max_px_error <= 0.25 and fit.mean_px_error <= 0.08
    assert fit.params[8] == 1.0 and fit.n_points == 361
    # the corrected truth: each corrected detection is near the ideal position of the exact point
    truth = apply_model(g.params, g.detected, g.size)
    assert np.max(np.hypot(*(apply_model(fit.params, g.detected, g.size) - truth).T)) < 0.1


def test_noise_free_chart_recovers_the_model():
    g = synthetic_grid(19, 19, 50.0, seed=5, noise_px=0.0)
    fit = fit_distortion(g.detected, g.reference, g.size)
    assert fit.max_px_error < 1e-6
    x = g.params.copy()
    x[:9] /= x[8]                                    # a homography is defined up to scale
    assert np.allclose(fit.params, x, rtol=1e-6, atol=1e-6 * np.abs(TABLE10_BOUNDS[:, 1]))


def test_finite_difference_lm_agrees_with_the_analytic_one():
    g = synthetic_grid(11, 11, 80.0, seed=6)
    a = fit_distortion(g.detected, g.reference, g.size, method="lm")
    b = fit_distortion(g.detected, g.reference, g.size, method="lm-fd")
    assert b.loss == pytest.approx(a.loss, rel=1e-6) and b.nfev > a.nfev


@pytest.mark.slow
def test_cma_reaches_the_least_squares_optimum():
    g = synthetic_grid(7, 7, 120.0, seed=7)
    lm = fit_distortion(g.detected, g.reference, g.size)
    cma = fit_distortion(g.detected, g.reference, g.size, method="cma", seed=3)
    # CMA-ES searches Table 10's box, LM a tenfold wider one (k3, k4 are barely identified
    # by 49 dots and LM may use the room): CMA-ES comes within 5 % of LM's loss
    assert lm.loss <= cma.loss * (1 + 1e-6) and cma.loss <= 1.05 * lm.loss
    assert cma.max_px_error <= 0.25


def test_pso_table9_settings_are_used_and_improve_on_the_identity():
    g = synthetic_grid(7, 7, 120.0, seed=8)
    fit = fit_distortion(g.detected, g.reference, g.size, method="pso", seed=1, max_iter=300)
    identity = point_errors(identity_params(), g.detected, g.reference, g.size)
    assert fit.nfev <= 300 * 50 and fit.loss < 0.2 * np.sum(identity ** 2)
    again = fit_distortion(g.detected, g.reference, g.size, method="pso", seed=1, max_iter=300)
    assert np.array_equal(fit.params, again.params)


def test_repeat_fits_give_one_row_per_seeded_run():
    g = synthetic_grid(9, 9, 100.0, seed=9)
    fits, study = repeat_fits(g.detected, g.reference, g.size, runs=3, seed=4)
    assert len(fits) == 3 and len(set(f.seed for f in fits)) == 3
    assert all(f.max_px_error < 0.25 for f in fits)
    assert study.table.shape[0] == 3


def test_problem_loss_is_the_papers_sum_of_squares():
    g = synthetic_grid(5, 5, 150.0, seed=10)
    p = distortion_problem(g.detected, g.reference, g.size)
    x = random_params(11)
    err = point_errors(x, g.detected, g.reference, g.size)
    assert p.fun(x[None])[0] == pytest.approx(np.sum(err ** 2))


@pytest.mark.parametrize("case", ["mismatch", "few", "nan", "method"])
def test_bad_input_is_a_one_line_user_error(case):
    g = synthetic_grid(5, 5, 150.0, seed=12)
    det, ref, method = g.detected, g.reference, "lm"
    if case == "mismatch":
        ref = ref[:-1]
    elif case == "few":
        det, ref = det[:5], ref[:5]
    elif case == "nan":
        det = det.copy()
        det[3, 0] = np.nan
    else:
        method = "newton"
    with pytest.raises(UserInputError) as exc:
        fit_distortion(det, ref, g.size, method=method)
    assert "\n" not in str(exc.value)
