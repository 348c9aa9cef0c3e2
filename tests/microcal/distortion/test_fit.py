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
