import numpy as np
import pytest

from microcal.focus.fit import fit_focus
from microcal.focus.posterior import focus_posterior, posterior_bands, raw_coefficients
from microcal.synth.focus import calibration_table, true_steps


def test_emcee_bands_match_the_exact_student_t_bands():
    cal = calibration_table(60, seed=1, noise=1.5, noise_kind="gaussian")
    fit = fit_focus(cal.table, order=3, method="lstsq")
    post = focus_posterior(cal.table, fit, seed=0, max_time=None, max_steps=4000)
    assert post.converged
    g = np.linspace(*fit.height_range, 7)
    b, a = posterior_bands(post, fit, g, seed=0), fit.bands(g)
    np.testing.assert_allclose(b["hi"] - b["lo"], a["hi"] - a["lo"], rtol=0.12)
    np.testing.assert_allclose(b["pred_hi"] - b["pred_lo"], a["pred_hi"] - a["pred_lo"], rtol=0.08)
    raw = raw_coefficients(post, fit)
    assert np.allclose(np.median(raw, axis=0), fit.coefficients, atol=4 * np.sqrt(np.diag(fit.cov)))


@pytest.mark.slow
def test_credible_band_covers_the_true_curve_and_prediction_band_new_points():
    # one height per calibration: the points are independent, so the binomial sd holds
    rng = np.random.default_rng(3)
    curve, pred, n = 0, 0, 80
    for seed in range(n):
        cal = calibration_table(50, seed=200 + seed, noise=1.5, noise_kind="gaussian", n_outliers=2)
        fit = fit_focus(cal.table, order=3)
        post = focus_posterior(cal.table, fit, seed=seed, max_time=None, max_steps=4000, max_draws=1200)
        h = rng.uniform(*fit.height_range, size=1)
        b = posterior_bands(post, fit, h, seed=seed)
        truth = true_steps(h)
        new = truth + 1.5 * rng.standard_normal(1)
        curve += int(np.sum((b["lo"] <= truth) & (truth <= b["hi"])))
        pred += int(np.sum((b["pred_lo"] <= new) & (new <= b["pred_hi"])))
    # 80 independent points: binomial sd 0.034; 3 sd either way
    assert abs(curve / n - 0.9) < 0.1
    assert abs(pred / n - 0.9) < 0.1


def test_student_t_posterior_on_every_point_matches_the_inlier_gaussian():
    cal = calibration_table(150, seed=6, n_outliers=5)
    fit = fit_focus(cal.table, order=3)
    t_post = focus_posterior(cal.table, fit, seed=2, likelihood="student-t", max_time=None, max_steps=4000)
    g_post = focus_posterior(cal.table, fit, seed=2, max_time=None, max_steps=4000)
    assert t_post.info["df"] == 4.0 and t_post.log_likelihood.shape[-1] == 150
    g = np.linspace(*fit.height_range, 6)
    bt, bg = posterior_bands(t_post, fit, g, seed=0), posterior_bands(g_post, fit, g, seed=0)
    # the five gross outliers (15-60 steps) hardly move the heavy-tailed posterior
    assert np.max(np.abs(bt["focus_steps"] - bg["focus_steps"])) < 0.5 * np.max(bg["hi"] - bg["lo"])
    assert np.all(bt["hi"] - bt["lo"] < 2.0 * (bg["hi"] - bg["lo"]))
    truth = true_steps(g)
    assert np.mean((bt["lo"] <= truth) & (truth <= bt["hi"])) >= 0.5
