"""The fits of the 15-parameter distortion model (microcal.distortion.fit)."""
import numpy as np
import pytest

from microcal.distortion.fit import fit_distortion, repeat_distortion
from microcal.distortion.model import TABLE10_BOUNDS, apply_model, identity_params, point_errors
from microcal.synth.distortion import synthetic_grid
from swarmfit.errors import UserInputError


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
    # CMA-ES searches Table 10's box, LM is unbounded (k3, k4 are barely identified by 49 dots
    # and LM uses the room beyond the box: 6 % lower loss here): CMA-ES comes within 10 % of LM's loss
    assert lm.loss <= cma.loss * (1 + 1e-6) and cma.loss <= 1.10 * lm.loss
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
    fits, study = repeat_distortion(g.detected, g.reference, g.size, runs=3, seed=4)
    assert len(fits) == 3 and len(set(f.seed for f in fits)) == 3
    assert all(f.max_px_error < 0.25 for f in fits)
    assert study.table.shape[0] == 3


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


def _perspective_view(seed: int, noise_px: float = 0.05):
    """A 9x6 grid seen in strong perspective with barrel distortion, k2 beyond Table 10's box,
    against an ideal square reference in millimetres (25 mm squares) far from the pixels."""
    from microcal.distortion.model import invert_model

    rng = np.random.default_rng(seed)
    size = (640, 480)
    jj, ii = np.meshgrid(np.arange(9.0), np.arange(6.0))
    ref = np.column_stack([jj.ravel(), ii.ravel()]) * 25.0
    # the model's homography takes centred undistorted pixels to centred reference coordinates
    # (its inverse written here, with perspective terms ~5e-4 / mm; the old box: +-5e-5)
    Hinv = np.array([[1.6, 0.1, 360.0], [-0.05, 1.52, 280.0], [5e-4, 2e-4, 1.0]])
    H = np.linalg.inv(Hinv)
    x = identity_params()
    x[:9] = (H / H[2, 2]).ravel()
    x[9:13] = [-0.3 + 0.02 * rng.standard_normal(), 0.2, -0.05, 0.0]
    x[13:] = rng.uniform(-5, 5, 2)
    det = invert_model(x, ref, size) + noise_px * rng.standard_normal((len(ref), 2))
    return det, ref, size, x


@pytest.mark.parametrize("seed", range(4))
def test_lm_is_unbounded_an_ideal_square_reference_in_mm_fits(seed):
    """Issue 20: the perspective terms were boxed at +-5e-5 and k2-k4 sat on the box's faces.
    Now a strong-perspective view against a reference in millimetres fits to the noise, with
    nothing reported on a bound and k2 well outside the old box."""
    det, ref, size, truth = _perspective_view(seed)
    fit = fit_distortion(det, ref, size)
    assert fit.at_bounds() == []
    assert abs(fit.params[6]) > 5e-5 and abs(fit.params[10]) > 5e-3       # both beyond the old box
    # the fit is as good as the truth on these points (it is the least-squares optimum)
    truth_loss = np.sum(point_errors(truth, det, ref, size) ** 2)
    assert fit.loss <= truth_loss * (1 + 1e-9)
    assert fit.max_px_error < 0.15                               # mm: 0.05 px noise is ~0.03 mm
    assert np.abs(apply_model(fit.params, det, size) - apply_model(truth, det, size)).max() < 0.1
