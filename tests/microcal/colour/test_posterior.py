import numpy as np
import pytest

from microcal.colour import fit_colour
from microcal.colour.posterior import ccm_bootstrap, colour_posterior, posterior_problem
from microcal.synth.colour import colour_chart


@pytest.mark.slow
def test_posterior_intervals_cover_true_entries_at_nominal_rate():
    hits, n = 0, 0
    for seed in range(10):
        chart = colour_chart(seed=100 + seed, noise=0.004)
        fit = fit_colour(chart.measured, chart.reference, "pinv")
        s = colour_posterior(chart.measured, chart.reference, fit, seed=seed, max_time=None, max_steps=6000,
                          max_draws=1000)
        lo, hi = np.array(s["ccm_lo"]), np.array(s["ccm_hi"])
        hits += int(np.sum((lo <= chart.ccm) & (chart.ccm <= hi)))
        n += 9
    # 90 entries: binomial sd 0.032; allow 3.5 sd either way
    assert abs(hits / n - 0.9) < 0.11


def test_bootstrap_intervals_bracket_the_fit():
    chart = colour_chart(seed=5, glare=2)
    fit = fit_colour(chart.measured, chart.reference, "trimmed", 2)
    b = ccm_bootstrap(chart.measured, chart.reference, fit, n_boot=300, seed=1)
    assert np.all(np.array(b["ccm_lo"]) < fit.ccm) and np.all(fit.ccm < np.array(b["ccm_hi"]))
    d = b["delta_e00_mean"]
    assert d["lo"] <= d["median"] <= d["hi"]


def test_posterior_problem_jacobian_matches_differences():
    chart = colour_chart(seed=1)
    x = np.random.default_rng(0).normal(size=9)
    p = posterior_problem(chart.measured, chart.reference, np.eye(3).ravel())
    eps = 1e-6
    J = np.stack([(p.residuals(x + eps * e) - p.residuals(x - eps * e)) / (2 * eps) for e in np.eye(9)], 1)
    np.testing.assert_allclose(p.jacobian(x), J, atol=1e-8)


def test_student_t_posterior_keeps_every_patch_and_discounts_the_glare():
    chart = colour_chart(seed=3, glare=2)
    fit = fit_colour(chart.measured, chart.reference, "trimmed", 2)
    s = colour_posterior(chart.measured, chart.reference, fit, seed=0, likelihood="student-t", df=2.0,
                      max_time=None, max_steps=4000)
    mid = (np.array(s["ccm_lo"]) + np.array(s["ccm_hi"])) / 2
    pinv = fit_colour(chart.measured, chart.reference, "pinv").ccm
    assert np.max(np.abs(mid - chart.ccm)) < 0.5 * np.max(np.abs(pinv - chart.ccm))
