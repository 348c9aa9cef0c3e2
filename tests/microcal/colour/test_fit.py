import numpy as np
import pytest

from microcal.colour import (
    TABLE6,
    TABLE8,
    apply_ccm,
    colour_metrics,
    fit_colour,
    table5,
)
from microcal.synth.colour import colour_chart
from swarmfit.errors import UserInputError


def test_table6_and_table8_reproduced_and_one_outlier_lowers_the_error():
    m, r = table5()
    pinv = fit_colour(m, r, "pinv").ccm
    diff6 = np.abs(pinv - np.array(TABLE6))
    # every entry within 0.005 of Table 6 but c21, printed -0.649 in Table 6 and -0.639 in
    # Table 8 (which the paper calls virtually identical): we get -0.639
    assert np.sum(diff6 > 0.005) == 1 and diff6[2, 1] == pytest.approx(0.010, abs=0.001)
    assert np.max(np.abs(pinv - np.array(TABLE8))) < 0.005
    pso = fit_colour(m, r, "pso", seed=3).ccm
    assert np.max(np.abs(pso - np.array(TABLE8))) < 0.005
    e0 = colour_metrics(pinv, m, r)["total_abs_error_255"]
    one = fit_colour(m, r, "pso", 1, seed=4)
    e1 = colour_metrics(one.ccm, m, r)["total_abs_error_255"]
    # the paper: 310 -> 274 (-11.3 %); Table 5's three printed decimals give 316.7 -> 280.6
    assert abs(e0 - 310) / 310 < 0.03 and abs(e1 - 274) / 274 < 0.03
    assert 0.10 < 1 - e1 / e0 < 0.125
    assert one.dropped == fit_colour(m, r, "trimmed", 1).dropped == [15]


def test_trimmed_is_the_exact_best_subset():
    m, r = table5()
    fit = fit_colour(m, r, "trimmed", 2)
    rng = np.random.default_rng(0)
    for _ in range(200):
        drop = rng.choice(24, 2, replace=False)
        keep = np.setdiff1d(np.arange(24), drop)
        C = np.linalg.lstsq(m[keep], r[keep], rcond=None)[0].T
        assert np.sum((m[keep] @ C.T - r[keep]) ** 2) >= fit.loss - 1e-12


def test_glare_patches_named_and_matrix_recovered():
    for seed in range(8):
        chart = colour_chart(seed=seed, glare=2)
        fit = fit_colour(chart.measured, chart.reference, "trimmed", 2)
        assert [d + 1 for d in fit.dropped] == chart.glare_patches
        assert np.max(np.abs(fit.ccm - chart.ccm)) < 0.02
        assert np.max(np.abs(fit_colour(chart.measured, chart.reference, "pinv").ccm - chart.ccm)) > 0.02


def test_pso_with_outlier_rejection_matches_trimmed_on_glare_chart():
    chart = colour_chart(seed=1, glare=2)
    pso = fit_colour(chart.measured, chart.reference, "pso", 2, seed=0)
    exact = fit_colour(chart.measured, chart.reference, "trimmed", 2)
    assert pso.dropped == exact.dropped and np.max(np.abs(pso.ccm - exact.ccm)) < 2e-3


def test_delta_e_is_zero_for_a_perfect_correction_and_apply_keeps_dtype():
    m, r = table5()
    met = colour_metrics(np.eye(3), r, r)
    assert np.allclose(met["delta_e00"], 0.0) and met["total_abs_error_255"] == 0.0
    img16 = (np.random.default_rng(0).random((4, 5, 3)) * 65535).astype(np.uint16)
    out = apply_ccm(img16, np.eye(3))
    assert out.dtype == np.uint16 and np.max(np.abs(out.astype(int) - img16)) <= 1
    dark = apply_ccm(np.full((2, 2, 4), 200, np.uint8), 0.5 * np.eye(3))
    assert dark[0, 0, 3] == 200 and dark[0, 0, 0] < 200


@pytest.mark.filterwarnings("ignore:pso. the search's loss:RuntimeWarning")
def test_the_patches_kept_after_dropping_outliers_must_span_three_dimensions():
    M = np.vstack([np.outer(np.linspace(0.1, 0.9, 8), [1.0, 1.0, 1.0]), [[0.9, 0.1, 0.1], [0.1, 0.9, 0.1]]])
    with pytest.raises(UserInputError, match=r"^m.csv: the 8 patches kept \(with 2 outliers dropped\) span 1"):
        fit_colour(M, M * 0.9 + 0.01 * np.eye(3)[np.arange(10) % 3], "pso", 2, seed=1, max_iter=5, where="m.csv")


def test_repeat_colour_runs_pso_once_per_derived_seed_and_the_closed_forms_alike():
    from microcal.colour import repeat_colour
    from swarmfit.rng import spawn_seeds

    m, r = table5()
    fits = repeat_colour(m, r, "pso", 1, runs=2, seed=3)
    assert fits[0].info["seed"] != fits[1].info["seed"]
    single = fit_colour(m, r, "pso", 1, seed=fits[1].info["seed"])
    assert np.allclose(fits[1].ccm, single.ccm) and fits[1].dropped == single.dropped
    closed = repeat_colour(m, r, "trimmed", 1, runs=2, seed=3)
    assert [f.info["seed"] for f in closed] == spawn_seeds(3, 2)
    assert all(np.array_equal(f.ccm, fit_colour(m, r, "trimmed", 1).ccm) for f in closed)


# ---------------------------------------------------------------- issue 21 item 4: real charts
@pytest.fixture(scope="module")
def real_charts():
    """A ColorChecker through two cameras' measured sensitivities under daylight and tungsten."""
    from microcal.synth.colour import camera_chart

    return [camera_chart(cam, ill, seed=k) for k, (cam, ill) in
            enumerate([("Nikon 5100 (NPL)", "D65"), ("Canon EOS 5D Mark II", "A"), ("Sigma SDMerill (NPL)", "D65"),
                       ("Nikon 5100 (NPL)", "FL2")])]


def test_pso_is_never_worse_than_the_closed_form_without_saying_so(real_charts):
    import warnings

    for chart in real_charts:
        for k in (0, 1):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                pso = fit_colour(chart.measured, chart.reference, "pso", k, seed=0, max_iter=300)
            closed = fit_colour(chart.measured, chart.reference, "trimmed", k)
            said = "worse than the closed form" in pso.info.get("warning", "")
            assert pso.loss <= closed.loss * (1 + 1e-9) or (said and len(caught) == 1)
            assert pso.info["closed_form_loss"] == pytest.approx(closed.loss)
    # a search left far from the optimum (one iteration) is polished back to the closed form
    chart = real_charts[0]
    rough = fit_colour(chart.measured, chart.reference, "pso", 0, seed=0, max_iter=1)
    assert rough.info["swarm_loss"] > 10 * rough.loss and rough.loss == pytest.approx(
        fit_colour(chart.measured, chart.reference, "pinv").loss)
