import numpy as np
import pandas as pd
import pytest

from microcal.colour import (
    TABLE6,
    TABLE8,
    apply_ccm,
    check_colour_rank,
    check_patches,
    colour_metrics,
    fit_colour,
    linearise,
    read_patches,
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


def _frame(values):
    f = pd.DataFrame(values, columns=["r", "g", "b"])
    f.insert(0, "patch", np.arange(1, len(values) + 1))
    return f


@pytest.mark.parametrize("change, message", [
    (lambda m, r: (m.iloc[:5], r), "different numbers of patches"),
    (lambda m, r: (m.assign(patch=m["patch"] + 100), r), "different patch numbers"),
    (lambda m, r: (m.iloc[:3], r.iloc[:3]), "at least 4"),
    (lambda m, r: (m.assign(r=m["r"] * 300), r), "outside the srgb8 range"),
])
def test_bad_patch_tables(change, message):
    m = _frame(np.full((6, 3), 100.0))
    m2, r2 = change(m, m.copy())
    with pytest.raises(UserInputError, match=message):
        check_patches(m2, r2, "srgb8", ("m.csv", "r.csv"))


def test_nan_and_text_rows_named(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("patch,r,g,b\n1,1,2,3\n2,nan,2,3\n")
    with pytest.raises(UserInputError, match="m.csv: row 2: r"):
        read_patches(p)
    assert linearise(np.array([255.0]))[0] == 1.0


@pytest.mark.parametrize("values, rank", [
    (np.zeros((6, 3)), 0),
    (np.outer(np.linspace(0.1, 0.9, 6), [1.0, 1.0, 1.0]), 1),              # greys
    (np.tile([0.4, 0.2, 0.1], (6, 1)), 1),                                # one colour
    (np.outer(np.linspace(0, 1, 6), [0.4, 0.2, 0.1]) + np.outer(np.linspace(1, 0, 6), [0.1, 0.5, 0.2]), 2),
])
def test_patch_colours_spanning_fewer_than_three_dimensions_are_refused(values, rank):
    with pytest.raises(UserInputError, match=rf"^m.csv: the measured patches span {rank} of the 3 colour dimensions"):
        check_colour_rank(values, "m.csv: the measured patches")


def test_check_patches_names_the_degenerate_file():
    good = pd.DataFrame({"patch": range(1, 7), "r": [10, 200, 30, 40, 90, 120], "g": [20, 30, 180, 60, 90, 10],
                         "b": [200, 10, 20, 60, 90, 40]})
    grey = good.assign(g=good["r"], b=good["r"])
    check_patches(good, good, "srgb8", ("m.csv", "r.csv"))
    with pytest.raises(UserInputError, match="^r.csv: the reference patches span 1"):
        check_patches(good, grey, "srgb8", ("m.csv", "r.csv"))
    with pytest.raises(UserInputError, match="^m.csv: the measured patches span 1"):
        check_patches(grey, good, "srgb8", ("m.csv", "r.csv"))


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
