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


def test_colour_on_table5_linear_json_keys(tmp_path, capsys):
    m, r = _write_chart(tmp_path, *table5(), encoding="linear")
    code, out, err = _run(capsys, "colour", m, r, "--encoding", "linear", "--outliers", "1", "--json",
                          "-o", str(tmp_path / "ccm.json"), "--save", str(tmp_path / "res"))
    assert code == 0, err
    d = json.loads(out)
    assert {"ccm", "outliers", "total_abs_error_255", "delta_e00", "patches"} <= set(d)
    assert d["outliers"] == [16] and np.shape(d["ccm"]) == (3, 3)
    assert set(d["delta_e00"]) == {"mean", "max"} and len(d["patches"]) == 24
    assert set(d["patches"][0]) == {"patch", "delta_e00", "abs_error_255"}
    assert json.loads((tmp_path / "ccm.json").read_text()) == d
    assert load_results(tmp_path / "res")["colour"].table("patches").shape[0] == 24


def test_glare_chart_srgb8_names_glare_patches_with_posterior_and_runs(tmp_path, capsys):
    chart = colour_chart(seed=3, glare=2)
    m, r = _write_chart(tmp_path, chart.measured, chart.reference)
    code, out, err = _run(capsys, "colour", m, r, "--outliers", "2", "--json", "--posterior")
    assert code == 0, err
    d = json.loads(out)
    assert d["outliers"] == chart.glare_patches
    assert np.max(np.abs(np.array(d["ccm"]) - chart.ccm)) < 0.02
    post = d["posterior"]
    assert np.shape(post["ccm_lo"]) == (3, 3) and set(post["delta_e00_mean"]) == {"median", "lo", "hi"}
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
