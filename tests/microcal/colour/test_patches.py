import numpy as np
import pandas as pd
import pytest

from microcal.colour import check_colour_rank, check_patches, read_patches, table5
from swarmfit.errors import UserInputError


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


def test_linear_references_out_of_gamut_are_accepted():
    from microcal.synth.colour import camera_chart

    chart = camera_chart("Nikon 5100 (NPL)", "D65", seed=0)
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
