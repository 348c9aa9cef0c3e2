import json

import numpy as np
import pytest

from microcal.cli import main
from microcal.colour import table5
from microcal.results import load_results
from microcal.synth.colour import colour_chart, patch_frame


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _write_chart(tmp_path, measured, reference, encoding="srgb8"):
    patch_frame(measured, encoding).to_csv(tmp_path / "m.csv", index=False)
    patch_frame(reference, encoding).to_csv(tmp_path / "r.csv", index=False)
    return str(tmp_path / "m.csv"), str(tmp_path / "r.csv")


@pytest.fixture(scope="module")
def table5_run(tmp_path_factory, cli_run):
    """``colour`` on the paper's Table 5 (linear), one outlier, -o and --save: (printed JSON, folder)."""
    tmp = tmp_path_factory.mktemp("table5")
    m, r = _write_chart(tmp, *table5(), encoding="linear")
    code, out, err = cli_run(main, ["colour", m, r, "--encoding", "linear", "--outliers", "1", "--json",
                                    "-o", tmp / "ccm.json", "--save", tmp / "res"])
    assert code == 0, err
    return json.loads(out), tmp


def test_colour_json_keys(table5_run):
    d = table5_run[0]
    assert {"ccm", "outliers", "total_abs_error_255", "delta_e00", "patches"} <= set(d)
    assert set(d["delta_e00"]) == {"mean", "max"}


def test_colour_drops_table5s_outlier_and_fits_a_3x3_matrix(table5_run):
    d = table5_run[0]
    assert d["outliers"] == [16] and np.shape(d["ccm"]) == (3, 3)


def test_colour_lists_every_patch(table5_run):
    d = table5_run[0]
    assert len(d["patches"]) == 24 and set(d["patches"][0]) == {"patch", "delta_e00", "abs_error_255"}


def test_colour_model_file_is_the_printed_json(table5_run):
    d, tmp = table5_run
    assert json.loads((tmp / "ccm.json").read_text()) == d


def test_colour_saves_the_patches_with_its_results(table5_run):
    assert load_results(table5_run[1] / "res")["colour"].table("patches").shape[0] == 24


@pytest.fixture(scope="module")
def glare(tmp_path_factory):
    """A chart with two glare patches (sRGB, 8 bits): (chart, measured CSV, reference CSV)."""
    chart = colour_chart(seed=3, glare=2)
    return (chart, *_write_chart(tmp_path_factory.mktemp("glare"), chart.measured, chart.reference))


@pytest.fixture(scope="module")
def glare_posterior(glare, cli_run):
    _, m, r = glare
    code, out, err = cli_run(main, ["colour", m, r, "--outliers", "2", "--json", "--posterior"])
    assert code == 0, err
    return json.loads(out)


def test_glare_patches_are_named_as_outliers(glare, glare_posterior):
    assert glare_posterior["outliers"] == glare[0].glare_patches


def test_glare_chart_matrix_is_recovered(glare, glare_posterior):
    assert np.max(np.abs(np.array(glare_posterior["ccm"]) - glare[0].ccm)) < 0.02


def test_glare_chart_posterior_gives_matrix_and_delta_e_intervals(glare_posterior):
    post = glare_posterior["posterior"]
    assert np.shape(post["ccm_lo"]) == (3, 3) and set(post["delta_e00_mean"]) == {"median", "lo", "hi"}


def test_glare_chart_repeated_runs_name_the_glare_patches_each_run(glare, capsys):
    chart, m, r = glare
    code, out, err = _run(capsys, "colour", m, r, "--outliers", "2", "--json", "--method", "pso", "--runs", "2")
    assert code == 0, err
    runs = json.loads(out)["runs"]
    assert len(runs) == 2 and all(r_["outliers"] == " ".join(map(str, chart.glare_patches)) for r_ in runs)


def test_colour_apply_keeps_bit_depth(tmp_path, capsys):
    import imageio.v3 as iio
    import tifffile

    (tmp_path / "ccm.json").write_text(json.dumps({"ccm": np.eye(3).tolist(), "encoding": "srgb8"}))
    img8 = (np.random.default_rng(0).random((6, 7, 3)) * 255).astype(np.uint8)
    iio.imwrite(tmp_path / "a.png", img8)
    code, _, err = _run(capsys, "colour-apply", str(tmp_path / "a.png"), "--ccm", str(tmp_path / "ccm.json"),
                        "-o", str(tmp_path / "b.png"))
    assert code == 0, err
    assert np.array_equal(iio.imread(tmp_path / "b.png"), img8)
    img16 = (np.random.default_rng(1).random((6, 7, 3)) * 65535).astype(np.uint16)
    tifffile.imwrite(tmp_path / "a.tif", img16)
    code, _, err = _run(capsys, "colour-apply", str(tmp_path / "a.tif"), "--ccm", str(tmp_path / "ccm.json"),
                        "-o", str(tmp_path / "b.tif"))
    assert code == 0, err
    assert tifffile.imread(tmp_path / "b.tif").dtype == np.uint16


@pytest.mark.parametrize("measured, reference, message", [
    ("patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n4,1,2,3\n", "patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n", "different numbers"),
    ("patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n4,1,2,3\n", "patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n9,1,2,3\n", "different patch numbers"),
    ("patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n", "patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n", "at least 4"),
    ("patch,r,g,b\n1,1,2,3\n2,1,2,300\n3,1,2,3\n4,1,2,3\n", "patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n4,1,2,3\n", "outside the srgb8 range"),
    ("patch,r,g,b\n1,1,2,3\n2,nan,2,3\n3,1,2,3\n4,1,2,3\n", "patch,r,g,b\n1,1,2,3\n2,1,2,3\n3,1,2,3\n4,1,2,3\n", "not a finite number"),
])
def test_bad_patch_tables_exit_2_and_write_nothing(tmp_path, capsys, measured, reference, message):
    (tmp_path / "m.csv").write_text(measured)
    (tmp_path / "r.csv").write_text(reference)
    code, out, err = _run(capsys, "colour", str(tmp_path / "m.csv"), str(tmp_path / "r.csv"),
                          "-o", str(tmp_path / "ccm.json"))
    assert code == 2 and message in err and err.count("\n") == 1 and ".csv" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "r.csv"]


def test_named_reference_patches_and_encodings_on_the_command_line(tmp_path, capsys):
    from microcal.colour import COLORCHECKER_NAMES

    chart = colour_chart(seed=5)
    m, _ = _write_chart(tmp_path, chart.measured, chart.reference, "srgb16")
    ref = patch_frame(chart.reference, "srgb16")
    ref["patch"] = list(COLORCHECKER_NAMES)
    ref.iloc[::-1].to_csv(tmp_path / "named.csv", index=False)
    code, out, err = _run(capsys, "colour", m, str(tmp_path / "named.csv"), "--encoding", "srgb16", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert [p["patch"] for p in d["patches"]] == list(range(1, 25)) and d["encoding"] == "srgb16"
    assert np.max(np.abs(np.array(d["ccm"]) - chart.ccm)) < 0.02
    code, out, err = _run(capsys, "colour", str(tmp_path / "named.csv"), m, "--encoding", "srgb16", "--json")
    assert code == 0, err
    assert json.loads(out)["patches"][0]["patch"] == "black 2 (1.5 D)"


def test_a_search_worse_than_the_closed_form_says_so_in_one_note(glare, capsys):
    _, m, r = glare
    code, out, err = _run(capsys, "colour", m, r, "--outliers", "2", "--method", "pso", "--json")
    assert code == 0 and ("worse than the closed form" in err) == (err != ""), err
    d = json.loads(out)
    closed = json.loads(_run(capsys, "colour", m, r, "--outliers", "2", "--json")[1])
    assert d["loss"] <= closed["loss"] * (1 + 1e-9) or "worse than the closed form" in err


def test_identical_patches_are_refused_naming_them(tmp_path, capsys):
    rows = "".join(f"{k},{20 + 9 * k},{200 - 7 * k},{50 + 5 * (k % 7)}\n" for k in range(1, 9))
    (tmp_path / "m.csv").write_text("patch,r,g,b\n" + rows + "9,29,193,55\n")
    (tmp_path / "r.csv").write_text("patch,r,g,b\n" + rows + "9,29,193,55\n")
    code, out, err = _run(capsys, "colour", str(tmp_path / "m.csv"), str(tmp_path / "r.csv"), "-o",
                          str(tmp_path / "ccm.json"))
    assert code == 2 and "patches 1 and 9 have the same measured and reference colour" in err and err.count("\n") == 1
    assert not (tmp_path / "ccm.json").exists()


def test_model_auto_reports_its_leave_one_out_error_and_colour_apply_uses_the_model(tmp_path, capsys):
    import imageio.v3 as iio

    from microcal.colour import apply_ccm
    from microcal.synth.colour import camera_chart

    chart = camera_chart("Nikon 5100 (NPL)", "D65", seed=4)
    m, r = _write_chart(tmp_path, chart.measured, chart.reference, "linear")
    code, out, err = _run(capsys, "colour", m, r, "--encoding", "linear", "--model", "auto", "--json",
                          "-o", str(tmp_path / "ccm.json"))
    assert code == 0, err
    d = json.loads(out)
    assert d["model"] in [row["model"] for row in d["models"]] and len(d["terms"]) == np.shape(d["ccm"])[1]
    assert d["loo_delta_e00"] == pytest.approx(min(row["loo_delta_e00"] for row in d["models"]))
    img = (np.random.default_rng(0).random((5, 6, 3)) * 255).astype(np.uint8)
    iio.imwrite(tmp_path / "a.png", img)
    code, _, err = _run(capsys, "colour-apply", str(tmp_path / "a.png"), "--ccm", str(tmp_path / "ccm.json"),
                        "-o", str(tmp_path / "b.png"))
    assert code == 0, err
    assert np.array_equal(iio.imread(tmp_path / "b.png"), apply_ccm(img, np.array(d["ccm"]), "linear", d["model"]))


@pytest.mark.parametrize("extra, message", [
    (["--model", "rp2", "--posterior"], "--posterior: the posterior is of the 3x3 matrix"),
    (["--model", "rp2", "--method", "pso"], "--model rp2: pso searches the 3x3 matrix only"),
])
def test_models_beside_the_3x3_refuse_what_is_only_the_3x3s(glare, capsys, extra, message):
    _, m, r = glare
    code, _, err = _run(capsys, "colour", m, r, *extra)
    assert code == 2 and message in err and err.count("\n") == 1


def test_8_bit_camera_values_against_a_published_linear_reference_with_cyan_out_of_gamut(tmp_path, capsys):
    from microcal.synth.colour import camera_chart

    chart = camera_chart("Sigma SDMerill (NPL)", "D65", seed=1, noise=0.0)
    assert chart.reference[17, 0] < 0
    patch_frame(chart.measured, "srgb8").to_csv(tmp_path / "m.csv", index=False)
    patch_frame(chart.reference, "linear").to_csv(tmp_path / "r.csv", index=False)
    m, r = str(tmp_path / "m.csv"), str(tmp_path / "r.csv")
    code, out, err = _run(capsys, "colour", m, r, "--reference-encoding", "linear", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["reference_encoding"] == "linear"
    C = np.linalg.lstsq(chart.measured, chart.reference, rcond=None)[0].T   # 8-bit rounding aside, the same fit
    assert np.max(np.abs(np.array(d["ccm"]) - C)) < 0.01
    code, _, err = _run(capsys, "colour", m, r)
    assert code == 2 and "r.csv: row 18: r = -" in err and "outside the srgb8 range" in err
