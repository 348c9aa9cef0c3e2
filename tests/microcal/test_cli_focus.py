import json

import numpy as np
import pandas as pd
import pytest
import tifffile

from microcal.cli import main
from microcal.results import load_results
from microcal.synth.focus import calibration_table, render_stack, true_steps


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_focus_stack_json_keys_and_save(tmp_path, capsys):
    tifffile.imwrite(tmp_path / "s.tif", np.stack(render_stack(11, 6.2, seed=1, size=64)))
    code, out, _ = _run(capsys, "focus-stack", str(tmp_path / "s.tif"), "--json", "--measure",
                        "tenengrad", "--roi", "8,8,56,56", "--save", str(tmp_path / "res"))
    assert code == 0
    d = json.loads(out)
    assert set(d) == {"schema_version", "measure", "files", "scores", "peak_index", "peak"}
    assert d["measure"] == "tenengrad" and d["peak_index"] == 6 and abs(d["peak"] - 6.2) < 0.3
    saved = load_results(tmp_path / "res")["focus-stack"]
    assert saved.result == d and saved.settings["roi"] == [8, 8, 56, 56]


@pytest.fixture(scope="module")
def focus_fit(tmp_path_factory, cli_run):
    """``focus-fit`` on 260 points with 5 outliers (--save), then ``height`` of the model."""
    tmp = tmp_path_factory.mktemp("focusfit")
    cal = calibration_table(260, seed=8, n_outliers=5)
    cal.table.to_csv(tmp / "cal.csv", index=False)
    fit = cli_run(main, ["focus-fit", tmp / "cal.csv", "-o", tmp / "cal.json", "--json", "--step", "0.05",
                         "--save", tmp / "res"])
    height = cli_run(main, ["height", tmp / "cal.json", "--focus-steps", float(true_steps(10.0)), "--json"])
    return {"cal": cal, "dir": tmp, "fit": fit, "height": height}


def _fit_json(focus_fit):
    code, out, err = focus_fit["fit"]
    assert code == 0, err
    return json.loads(out)


def test_focus_fit_json_keys(focus_fit):
    assert {"order", "method", "coefficients", "rms_residual", "max_residual", "outliers",
            "lookup"} <= set(_fit_json(focus_fit))


def test_focus_fit_robust_fit_names_the_outliers(focus_fit):
    d = _fit_json(focus_fit)
    assert d["outliers"] == focus_fit["cal"].outlier_rows.tolist() and d["method"] == "robust" and d["order"] == 4


def test_focus_fit_model_file_is_the_printed_json(focus_fit):
    assert json.loads((focus_fit["dir"] / "cal.json").read_text()) == _fit_json(focus_fit)


def test_focus_fit_lookup_table_has_bands_on_the_step(focus_fit):
    _fit_json(focus_fit)
    lk = pd.read_csv(focus_fit["dir"] / "cal.lookup.csv")
    assert list(lk.columns) == ["height_mm", "focus_steps", "lo", "hi", "pred_lo", "pred_hi"]
    assert np.allclose(np.diff(lk["height_mm"]), 0.05, atol=1e-6)


def test_focus_fit_saves_the_lookup_with_its_results(focus_fit):
    _fit_json(focus_fit)
    lk = pd.read_csv(focus_fit["dir"] / "cal.lookup.csv")
    assert load_results(focus_fit["dir"] / "res")["focus-fit"].table("lookup").shape == lk.shape


def test_height_interval_holds_the_true_height(focus_fit):
    code, out, err = focus_fit["height"]
    assert code == 0, err
    h = json.loads(out)
    assert set(h) == {"schema_version", "height_mm", "lo", "hi"} and h["lo"] < 10.0 < h["hi"]


@pytest.fixture(scope="module")
def cal80(tmp_path_factory):
    path = tmp_path_factory.mktemp("cal80") / "cal.csv"
    calibration_table(80, seed=9).table.to_csv(path, index=False)
    return path


def test_focus_fit_repeated_runs_list_each_run(cal80, tmp_path, capsys):
    code, out, err = _run(capsys, "focus-fit", str(cal80), "-o", str(tmp_path / "c.json"),
                          "--json", "--method", "nlopt:LN_BOBYQA", "--runs", "2", "--order", "3")
    assert code == 0, err
    runs = json.loads(out)["runs"]
    assert [sorted(r) for r in runs] == [["fit_time_s", "loss", "max_deviation_steps", "seed"]] * 2


def test_focus_fit_posterior_gives_the_bands(cal80, tmp_path, capsys):
    code, out, err = _run(capsys, "focus-fit", str(cal80), "-o", str(tmp_path / "p.json"),
                          "--json", "--posterior", "--order", "3", "--step", "0.5")
    assert code == 0, err
    assert json.loads(out)["band_source"] == "posterior"


def test_focus_fit_posterior_with_a_student_t_likelihood(cal80, tmp_path, capsys):
    code, out, err = _run(capsys, "focus-fit", str(cal80), "-o", str(tmp_path / "t.json"),
                          "--json", "--posterior", "--likelihood", "student-t", "--order", "3", "--step", "0.5")
    assert code == 0, err
    assert json.loads(out)["posterior"]["likelihood"] == "student-t"


@pytest.mark.parametrize("content, message", [
    ("height_mm,focus_steps\n1,2\n2,x\n", "row 2"),
    ("height_mm,focus_steps\n1,2\n2,3\n3,4\n", "fewer than needed"),
    ("h,f\n1,2\n", "missing column"),
])
def test_bad_calibration_tables_exit_2_and_write_nothing(tmp_path, capsys, content, message):
    (tmp_path / "c.csv").write_text(content)
    code, out, err = _run(capsys, "focus-fit", str(tmp_path / "c.csv"), "-o", str(tmp_path / "o.json"))
    assert code == 2 and message in err and err.count("\n") == 1 and "c.csv" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv"]


def test_non_monotone_table_and_bad_stacks(tmp_path, capsys):
    h = np.linspace(0, 10, 40)
    (tmp_path / "v.csv").write_text("height_mm,focus_steps\n" + "".join(f"{a},{(a - 5) ** 2}\n" for a in h))
    code, _, err = _run(capsys, "focus-fit", str(tmp_path / "v.csv"), "-o", str(tmp_path / "o.json"))
    assert code == 2 and "not monotone" in err and not (tmp_path / "o.json").exists()
    (tmp_path / "empty").mkdir()
    code, _, err = _run(capsys, "focus-stack", str(tmp_path / "empty"))
    assert code == 2 and "empty focus stack" in err and str(tmp_path / "empty") in err


def test_unreadable_and_mixed_size_stacks_exit_2(tmp_path, capsys):
    import imageio.v3 as iio

    mixed = tmp_path / "mixed"
    mixed.mkdir()
    iio.imwrite(mixed / "a.png", np.zeros((10, 10), np.uint8))
    iio.imwrite(mixed / "b.png", np.zeros((12, 10), np.uint8))
    code, out, err = _run(capsys, "focus-stack", str(mixed), "--json")
    assert code == 2 and "different sizes" in err and "b.png" in err and out == ""
    (tmp_path / "bad.tif").write_bytes(b"II*\x00garbage")
    code, out, err = _run(capsys, "focus-stack", str(tmp_path / "bad.tif"), "--save", str(tmp_path / "res"))
    assert code == 2 and "bad.tif" in err and err.count("\n") == 1 and not (tmp_path / "res").exists()


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.assign(height_mm=t["height_mm"][::-1].to_numpy()), "row 2: height_mm"),
    (lambda t: t.assign(focus_steps=200.0), "row 2: focus_steps"),
    (lambda t: t.assign(focus_steps=np.r_[t["focus_steps"][:5], t["focus_steps"][4] - 1, t["focus_steps"][6:]]),
     "row 6: focus_steps"),
    (lambda t: t.assign(pred_lo=np.r_[1e12, t["pred_lo"][1:]]), "row 1: pred_lo is 1e+12"),
])
def test_height_refuses_an_edited_lookup_table(focus_fit, tmp_path, capsys, edit, message):
    """The lookup is the calibration's companion: an edited one is named, never inverted."""
    for name in ("cal.json", "cal.lookup.csv"):
        (tmp_path / name).write_bytes((focus_fit["dir"] / name).read_bytes())
    table = pd.read_csv(tmp_path / "cal.lookup.csv")
    edit(table).to_csv(tmp_path / "cal.lookup.csv", index=False)
    code, out, err = _run(capsys, "height", str(tmp_path / "cal.json"), "--focus-steps", "150")
    assert code == 2 and out == ""
    assert err.startswith(f"microcal: error: {tmp_path / 'cal.lookup.csv'}: {message}") and err.count("\n") == 1


# ------------------------------------------------------------------ focus-map
@pytest.fixture(scope="module")
def depth_stack(tmp_path_factory):
    """A 9-frame stack of a real photo (skimage's brick) with two halves at depths 2.4 and 6.2."""
    from skimage import data, transform

    from microcal.synth.focus import render_depth_stack

    tmp = tmp_path_factory.mktemp("focusmap")
    scene = transform.resize(data.brick() / 255.0, (64, 64), anti_aliasing=True)
    depth = np.full((64, 64), 2.4)
    depth[:, 32:] = 6.2
    tifffile.imwrite(tmp / "s.tif", np.stack(render_depth_stack(scene, depth, 9, seed=2)))
    return tmp


def test_focus_map_writes_the_maps_and_prints_their_names(depth_stack, tmp_path, capsys):
    code, out, _ = _run(capsys, "focus-map", str(depth_stack / "s.tif"), "-o", str(tmp_path / "fm"), "--json")
    assert code == 0
    d = json.loads(out)
    assert {"depth_map", "all_in_focus", "confidence", "map_time_s", "measure", "window"} <= set(d)
    assert d["measure"] == "tenengrad" and d["map_time_s"] > 0
    depth = tifffile.imread(d["depth_map"])
    assert depth.dtype == np.float32 and depth.shape == (64, 64)
    assert abs(np.median(depth[8:-8, 8:24]) - 2.4) < 0.25 and abs(np.median(depth[8:-8, 40:-8]) - 6.2) < 0.25
    assert tifffile.imread(d["confidence"]).dtype == np.float32
    assert sorted(p.name for p in (tmp_path / "fm").iterdir()) == [
        "all_in_focus.png", "confidence.tiff", "depth.tiff", "focus_map.json", "swarmfit-manifest.json"]
    assert json.loads((tmp_path / "fm" / "focus_map.json").read_text()) == d


def test_focus_map_heights_through_a_calibration(depth_stack, focus_fit, tmp_path, capsys):
    code, out, _ = _run(capsys, "focus-map", str(depth_stack / "s.tif"), "-o", str(tmp_path / "fm"), "--json",
                        "--calibration", str(focus_fit["dir"] / "cal.json"), "--first-steps", "30",
                        "--steps-per-frame", "12")
    assert code == 0
    d = json.loads(out)
    heights = tifffile.imread(d["height_map"])
    steps = 30 + 12 * tifffile.imread(d["depth_map"])
    inner = (slice(8, -8), slice(8, 24))
    # the map's heights are the calibration's inverse: true_steps(height) is the focus position
    assert np.allclose(true_steps(np.median(heights[inner])), np.median(steps[inner]), atol=1.5)
    assert d["outside_calibration"] == 0


@pytest.mark.parametrize("extra, message", [
    (["--window", "4"], "--window: expected an odd positive"),
    (["--steps-per-frame", "0"], "--steps-per-frame"),
    (["--calibration", "missing.json"], "missing.json"),
])
def test_focus_map_bad_options_exit_2_and_write_nothing(depth_stack, tmp_path, capsys, extra, message):
    code, out, err = _run(capsys, "focus-map", str(depth_stack / "s.tif"), "-o", str(tmp_path / "fm"), *extra)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "fm").exists()


def test_focus_map_refuses_a_folder_of_yours(depth_stack, tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.docx").write_text("x")
    code, _, err = _run(capsys, "focus-map", str(depth_stack / "s.tif"), "-o", str(tmp_path / "mine"))
    assert code == 2 and "thesis.docx" in err
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["thesis.docx"]


def test_focus_map_saved_for_the_report_shows_both_maps(depth_stack, tmp_path, capsys):
    from microcal.report import build_report
    from reports import Figure

    code, out, _ = _run(capsys, "focus-map", str(depth_stack / "s.tif"), "-o", str(tmp_path / "fm"), "--json",
                        "--save", str(tmp_path / "res"))
    assert code == 0
    saved = load_results(tmp_path / "res")["focus-map"]
    assert saved.result == json.loads(out)
    assert {"depth.tiff", "all_in_focus.png", "confidence.tiff"} <= {p.name for p in saved.path.iterdir()}
    section = next(s for s in build_report([tmp_path / "res"]).sections if s.title == "Focus map")
    figures = [b for b in section.blocks if isinstance(b, Figure)]
    assert len(figures) == 1 and "height map" in figures[0].caption and "all-in-focus" in figures[0].caption
    assert "9 images, tenengrad measure" in figures[0].caption
