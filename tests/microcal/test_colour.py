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


def test_srgb8_is_the_iec_curve_and_gamma_is_the_papers():
    v = np.array([0.0, 10.0, 128.0, 255.0])
    x = v / 255
    iec = np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)
    assert np.allclose(linearise(v, "srgb8"), iec) and np.allclose(linearise(v * 257, "srgb16"), iec)
    assert np.allclose(linearise(x, "srgb"), iec) and np.allclose(linearise(v, "gamma2.2-8"), x ** 2.2)
    assert abs(linearise(np.array(128.0), "srgb8") - 0.2158605) < 1e-6
    from microcal.colour import encode_as
    lin = np.linspace(-0.0, 1.0, 50)
    for enc in ("srgb8", "srgb16", "srgb", "gamma2.2-8", "linear"):
        assert np.allclose(linearise(encode_as(lin, enc), enc), lin)


def test_srgb8_decoded_by_the_srgb_curve_fits_real_charts_better_than_the_power_2_2(real_charts):
    from microcal.colour import delta_e00, encode_as

    ratios = []
    for chart in real_charts:
        m8 = np.round(encode_as(chart.measured, "srgb8"))
        r8 = np.round(encode_as(chart.reference, "srgb8"))
        de = {}
        for enc in ("srgb8", "gamma2.2-8"):
            M, R = linearise(m8, enc), linearise(r8, enc)
            C = fit_colour(M, R, "pinv").ccm
            de[enc] = float(np.mean(delta_e00(chart.reference, M @ C.T)))   # pixels decoded alike
        ratios.append(de["gamma2.2-8"] / de["srgb8"])
    assert min(ratios) > 1.03, ratios        # the issue measured 1.07-1.23x on real charts


def test_linear_references_out_of_gamut_are_accepted(real_charts):
    chart = real_charts[0]
    assert chart.reference[17, 0] < 0          # cyan is outside sRGB: r < 0 in linear sRGB
    patch, M, R = check_patches(_frame(chart.measured), _frame(chart.reference * 1.2), "linear", ("m.csv", "r.csv"))
    assert R[17, 0] < 0 and R.max() > 1 and np.array_equal(patch, np.arange(1, 25))
    with pytest.raises(UserInputError, match="outside the srgb8 range"):
        check_patches(_frame(chart.measured), _frame(chart.reference * 255), "srgb8", ("m.csv", "r.csv"))


def test_near_duplicate_and_repeated_patches_are_refused_and_named():
    rng = np.random.default_rng(0)
    greys = np.outer(np.linspace(0.1, 0.9, 6), [1.0, 1.0, 1.0]) + 1e-4 * rng.standard_normal((6, 3))
    with pytest.raises(UserInputError, match=r"^m.csv: the measured patches nearly span only 1 .*\(patches 1-6\)"):
        check_colour_rank(greys, "m.csv: the measured patches", [1, 2, 3, 4, 5, 6])
    m, r = table5()
    m2, r2 = m.copy(), r.copy()
    m2[20], r2[20] = m2[3], r2[3]
    with pytest.raises(UserInputError, match="^m.csv, r.csv: patches 4 and 21 have the same measured and reference"):
        check_patches(_frame(m2), _frame(r2), "linear", ("m.csv", "r.csv"))
    m2[20] += 1e-3                                          # a different measurement of the same colour: kept
    check_patches(_frame(m2), _frame(r2), "linear", ("m.csv", "r.csv"))


def test_patches_by_name_match_patches_by_number(tmp_path):
    from microcal.colour import COLORCHECKER_NAMES

    m, r = table5()
    order = np.random.default_rng(1).permutation(24)
    (tmp_path / "m.csv").write_text("patch,r,g,b\n" + "".join(f"{k + 1},{a},{b},{c}\n" for k, (a, b, c) in
                                                               enumerate(m)))
    names = [COLORCHECKER_NAMES[i].split(" (")[0].title() if i % 2 else COLORCHECKER_NAMES[i] for i in order]
    (tmp_path / "r.csv").write_text('patch,r,g,b\n' + "".join(f'"{n}",{a},{b},{c}\n' for n, (a, b, c) in
                                                               zip(names, r[order])))
    patch, M, R = check_patches(read_patches(tmp_path / "m.csv"), read_patches(tmp_path / "r.csv"), "linear",
                                ("m.csv", "r.csv"))
    assert np.array_equal(R, r) and np.array_equal(patch, np.arange(1, 25))
    named = read_patches(tmp_path / "r.csv")
    assert named["patch"].iloc[0] == names[0] and named["key"].iloc[0] == order[0] + 1
    (tmp_path / "x.csv").write_text("patch,r,g,b\n" + "".join(f"p{k},{a},{b},{c}\n" for k, (a, b, c) in enumerate(m)))
    with pytest.raises(UserInputError, match="different patch numbers or names"):
        check_patches(read_patches(tmp_path / "x.csv"), read_patches(tmp_path / "r.csv"), "linear", ("x.csv", "r.csv"))
    (tmp_path / "d.csv").write_text("patch,r,g,b\ncyan,1,2,3\n18,1,2,3\n")
    with pytest.raises(UserInputError, match=r"d.csv: row 2: patch '18' appears twice \(first in row 1\)"):
        read_patches(tmp_path / "d.csv")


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
