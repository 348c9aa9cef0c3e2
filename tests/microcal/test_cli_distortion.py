"""``microcal distortion``, ``undistort`` and ``measure``."""
import json

import imageio.v3 as iio
import numpy as np
import pytest

from microcal.cli import main
from microcal.distortion.undistort import load_model
from microcal.results import load_results
from microcal.synth.distortion import render_grid_image, synthetic_grid, synthetic_ruler
from swarmfit.csvio import read_columns, write_columns


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("distortion")
    g = synthetic_grid(19, 19, 50.0, seed=31)
    write_columns(d / "det.csv", ["x", "y"], g.detected)
    write_columns(d / "ref.csv", ["x", "y"], g.reference)
    iio.imwrite(d / "grid.png", render_grid_image(g, seed=31))
    ruler = synthetic_ruler(g.params, g.size, n=12, seed=32)
    write_columns(d / "ruler.csv", ["x1", "y1", "x2", "y2"], ruler["distorted"])
    return d, g, ruler


def _json(capsys):
    out = capsys.readouterr().out
    return json.loads(out)


def test_points_fit_writes_the_model_and_meets_the_papers_errors(files, capsys, tmp_path):
    d, g, _ = files
    model = tmp_path / "m.json"
    assert main(["distortion", "--points", str(d / "det.csv"), "--reference", str(d / "ref.csv"),
                 "--size", "1920x1080", "-o", str(model), "--json"]) == 0
    out = _json(capsys)
    assert set(out["params"]) == {"h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32", "h33",
                                  "k1", "k2", "k3", "k4", "ox", "oy"}
    assert out["n_points"] == 361 and out["max_px_error"] <= 0.25 and out["mean_px_error"] <= 0.08
    assert load_model(model).size == (1920, 1080)
    assert out["at_bounds"] == []                                      # the least-squares fit is unbounded


def test_points_read_the_image_size_from_an_image(files, capsys, tmp_path):
    """``--size IMAGE`` reads the size (the rendered chart is 1920x1080) and gives the same fit."""
    d, g, _ = files
    argv = ["distortion", "--points", str(d / "det.csv"), "--reference", str(d / "ref.csv"), "--json"]
    assert main([*argv, "--size", str(d / "grid.png"), "-o", str(tmp_path / "a.json")]) == 0
    a = _json(capsys)
    assert main([*argv, "--size", "1920x1080", "-o", str(tmp_path / "b.json")]) == 0
    assert load_model(tmp_path / "a.json").size == (1920, 1080) and a["params"] == _json(capsys)["params"]


def test_image_fit_with_runs_and_save(files, capsys, tmp_path):
    d, g, _ = files
    model, save = tmp_path / "m.json", tmp_path / "res"
    assert main(["distortion", str(d / "grid.png"), "--grid", "19x19", "--runs", "2", "--seed", "3",
                 "-o", str(model), "--json", "--save", str(save)]) == 0
    out = _json(capsys)
    assert out["n_points"] == 361 and out["grid"] == [19, 19] and out["max_px_error"] < 0.25
    assert [r["run"] for r in out["runs"]] == [0, 1] and len({r["seed"] for r in out["runs"]}) == 2
    saved = load_results(save)["distortion"]
    assert saved.result["loss"] == out["loss"] and len(saved.table("runs")) == 2
    assert saved.artefact("model.json").is_file()


def test_undistort_points_and_image(files, capsys, tmp_path):
    d, g, _ = files
    model = tmp_path / "m.json"
    main(["distortion", str(d / "grid.png"), "--grid", "19x19", "-o", str(model), "--json"])
    _json(capsys)
    assert main(["undistort", "--points", str(d / "det.csv"), "--model", str(model), "-o",
                 str(tmp_path / "c.csv")]) == 0
    assert read_columns(tmp_path / "c.csv", ["x", "y"]).shape == (361, 2)
    capsys.readouterr()
    assert main(["undistort", str(d / "grid.png"), "--model", str(model), "-o", str(tmp_path / "u.png"),
                 "--json"]) == 0
    assert _json(capsys)["width"] == 1920
    from microcal.distortion.dots import detect_grid, fit_reference_grid, read_grey_image

    ref = fit_reference_grid(detect_grid(read_grey_image(d / "grid.png"), 19, 19))
    fixed = detect_grid(read_grey_image(tmp_path / "u.png"), 19, 19)
    assert np.hypot(*(fixed - ref).reshape(-1, 2).T).max() < 0.2      # dots land on the ideal grid


def test_measure_recovers_ruler_lengths_within_0_3_px(files, capsys, tmp_path):
    d, g, ruler = files
    model = tmp_path / "m.json"
    main(["distortion", "--points", str(d / "det.csv"), "--reference", str(d / "ref.csv"), "--size", "1920x1080",
          "-o", str(model)])
    capsys.readouterr()
    assert main(["measure", str(d / "ruler.csv"), "--model", str(model), "--mm-per-px", "0.0052",
                 "--json"]) == 0
    rows = _json(capsys)["lengths"]
    corrected = np.array([r["corrected_px"] for r in rows])
    raw = np.array([r["raw_px"] for r in rows])
    assert np.abs(corrected - ruler["length"]).max() < 0.3 < np.abs(raw - ruler["length"]).max()
    assert rows[0]["corrected_mm"] == pytest.approx(rows[0]["corrected_px"] * 0.0052)
    assert "lo_px" not in rows[0]


@pytest.fixture(scope="module")
def posterior_model(tmp_path_factory, cli_run):
    """``distortion --posterior`` on an 8 x 14 chart over most of the field, then ``measure`` and
    ``undistort --points`` with its model: {"dir", "posterior", "lengths", "undistort"}. (A 7 x 7
    chart in the middle leaves k3, k4 free enough that rulers near the edges, an extrapolation,
    get intervals of a pixel or more, honestly, now that no box holds them.)"""
    d = tmp_path_factory.mktemp("distortion-posterior")
    g = synthetic_grid(8, 14, 130.0, seed=33)
    write_columns(d / "det.csv", ["x", "y"], g.detected)
    write_columns(d / "ref.csv", ["x", "y"], g.reference)
    ruler = synthetic_ruler(g.params, g.size, n=4, seed=34)
    write_columns(d / "r.csv", ["x1", "y1", "x2", "y2"], ruler["distorted"])
    code, out, err = cli_run(main, ["distortion", "--points", d / "det.csv", "--reference", d / "ref.csv",
                                    "--size", "1920x1080", "--posterior", "--max-time", "3", "-o", d / "m.json", "--json"])
    assert code == 0, err
    measured = cli_run(main, ["measure", d / "r.csv", "--model", d / "m.json", "--json"])
    undistorted = cli_run(main, ["undistort", "--points", d / "det.csv", "--model", d / "m.json",
                                 "-o", d / "c.csv"])
    return {"dir": d, "posterior": json.loads(out)["posterior"], "lengths": json.loads(measured[1])["lengths"],
            "undistort": undistorted}


def test_posterior_summary_has_draws_and_the_detection_noise(posterior_model):
    post = posterior_model["posterior"]
    assert post["n_draws"] > 50 and 0.02 < post["sigma_px"] < 0.1


def test_measure_gives_narrow_intervals_around_each_length(posterior_model):
    for row in posterior_model["lengths"]:
        assert row["lo_px"] < row["corrected_px"] < row["hi_px"] and row["hi_px"] - row["lo_px"] < 0.5


def test_undistort_points_gives_intervals_around_each_coordinate(posterior_model):
    assert posterior_model["undistort"][0] == 0, posterior_model["undistort"][2]
    c = read_columns(posterior_model["dir"] / "c.csv", ["x", "y", "x_lo", "x_hi", "y_lo", "y_hi"])
    assert np.all((c[:, 2] < c[:, 0]) & (c[:, 0] < c[:, 3]) & (c[:, 4] < c[:, 1]) & (c[:, 1] < c[:, 5]))


def _bad(tmp_path, files, case):
    d, g, _ = files
    out = tmp_path / "out.json"
    if case == "few-dots":
        return ["distortion", str(d / "grid.png"), "--grid", "19x21", "-o", str(out)], "found 361 dots"
    if case == "truncated":
        cut = tmp_path / "cut.png"
        cut.write_bytes((d / "grid.png").read_bytes()[:5000])
        return ["distortion", str(cut), "--grid", "19x19", "-o", str(out)], "unreadable or truncated"
    if case == "few-points":
        write_columns(tmp_path / "two.csv", ["x", "y"], np.ones((2, 2)))
        return ["distortion", "--points", str(tmp_path / "two.csv"), "--reference", str(tmp_path / "two.csv"),
                "--size", "1920x1080", "-o", str(out)], "at least 3"
    if case == "no-size":
        return ["distortion", "--points", str(d / "det.csv"), "--reference", str(d / "ref.csv"), "-o", str(out)], \
            "--points needs --size WxH (or --size IMAGE"
    if case == "ruler-columns":
        (tmp_path / "r.csv").write_text("x1,y1,x2\n1,2,3\n")
        main(["distortion", "--points", str(d / "det.csv"), "--reference", str(d / "ref.csv"),
              "--size", "1920x1080", "-o", str(tmp_path / "m.json")])
        return ["measure", str(tmp_path / "r.csv"), "--model", str(tmp_path / "m.json"), "--save",
                str(tmp_path / "res")], "missing column 'y2'"
    if case == "bad-model":
        (tmp_path / "m.json").write_text("{}")
        return ["undistort", "--points", str(d / "det.csv"), "--model", str(tmp_path / "m.json"),
                "-o", str(out)], "not a microcal distortion model"
    raise AssertionError(case)


@pytest.mark.parametrize("case", ["few-dots", "truncated", "few-points", "no-size", "ruler-columns", "bad-model"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(files, tmp_path, capsys, case):
    argv, message = _bad(tmp_path, files, case)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "res").exists()


def test_a_chessboard_photo_is_recognised_with_target_auto(opencv_chessboards, tmp_path, capsys):
    """Issue 20: ``microcal distortion left01.jpg --grid 6x9`` finds the chessboard (--target auto)."""
    assert main(["distortion", str(opencv_chessboards[0]), "--grid", "6x9", "-o", str(tmp_path / "m.json"),
                 "--json"]) == 0
    out = _json(capsys)
    assert out["target"] == "chessboard" and out["n_points"] == 54 and sorted(out["grid"]) == [6, 9]
    blank = tmp_path / "blank.png"
    iio.imwrite(blank, np.full((120, 160), 200, np.uint8))
    assert main(["distortion", str(blank), "--grid", "6x9", "--target", "chessboard", "-o", str(tmp_path / "x.json")]) == 2
    assert "no chessboard of 6x9 (or 9x6) found: check --grid" in capsys.readouterr().err


def _view_files(tmp_path, n_views=3):
    """Detected and reference CSVs of ``n_views`` charts of one lens, with a ``view`` column."""
    import pandas as pd

    from microcal.synth.distortion import random_params

    rng = np.random.default_rng(40)
    lens = random_params(rng, k1=-0.03)[9:]
    det, ref = [], []
    for k in range(n_views):
        x = random_params(rng)
        x[9:] = lens
        g = synthetic_grid(6, 9, 130.0, params=x, seed=rng, noise_px=0.05)
        det.append(pd.DataFrame({"view": f"v{k}", "x": g.detected[:, 0], "y": g.detected[:, 1]}))
        ref.append(pd.DataFrame({"x": g.reference[:, 0], "y": g.reference[:, 1], "view": f"v{k}"}))
    pd.concat(det).to_csv(tmp_path / "det.csv", index=False)
    pd.concat(ref).to_csv(tmp_path / "ref.csv", index=False)
    return lens


def test_a_view_column_fits_one_lens_with_a_homography_per_view(tmp_path, capsys):
    """Issue 20: the ``view`` column was silently ignored (one homography for every view)."""
    lens = _view_files(tmp_path)
    argv = ["distortion", "--points", str(tmp_path / "det.csv"), "--reference", str(tmp_path / "ref.csv"),
            "--size", "1920x1080", "-o", str(tmp_path / "m.json"), "--json", "--save", str(tmp_path / "res")]
    assert main(argv) == 0
    out = _json(capsys)
    assert out["n_views"] == 3 and [v["view"] for v in out["views"]] == ["v0", "v1", "v2"]
    assert all(v["n_points"] == 54 and v["rms_px"] < 0.1 for v in out["views"])
    assert abs(out["params"]["ox"] - lens[4]) < 1.0 and abs(out["params"]["oy"] - lens[5]) < 1.0
    model = load_model(tmp_path / "m.json")
    assert model.params[[0, 4, 8]].tolist() == [1.0, 1.0, 1.0] and model.params[9] == out["params"]["k1"]
    saved = load_results(tmp_path / "res")["distortion"]
    assert sorted(set(saved.table("points")["view"])) == ["v0", "v1", "v2"]
    from microcal.report import build_report
    from reports import Table

    section = next(x for x in build_report([tmp_path / "res"]).sections if x.title == "Lens distortion")
    assert any("the lens shared by 3 views" in b.caption for b in section.blocks if isinstance(b, Table))


def test_a_view_column_refuses_runs_and_mismatched_views(tmp_path, capsys):
    _view_files(tmp_path)
    base = ["distortion", "--points", str(tmp_path / "det.csv"), "--size", "1920x1080", "-o", str(tmp_path / "m.json")]
    assert main([*base, "--reference", str(tmp_path / "ref.csv"), "--runs", "2"]) == 2
    assert "--runs: not available with a 'view' column" in capsys.readouterr().err
    text = (tmp_path / "ref.csv").read_text().replace(",v1\n", ",v2\n", 1)
    (tmp_path / "bad.csv").write_text(text)
    assert main([*base, "--reference", str(tmp_path / "bad.csv")]) == 2
    err = capsys.readouterr().err
    assert "bad.csv: row 55: view 'v2' where" in err and err.count("\n") == 1
    assert not (tmp_path / "m.json").exists()


def test_a_folding_correction_is_a_warning_in_the_result_and_on_stderr(tmp_path, capsys):
    """Issue 20: the lm fit did not check a non-monotonic radial correction."""
    from microcal.distortion.model import identity_params

    x = identity_params()
    x[9] = -0.5                                  # folds over 898 px from the centre; the points stay inside
    g = synthetic_grid(9, 9, 90.0, params=x, seed=3, noise_px=0.0)
    write_columns(tmp_path / "det.csv", ["x", "y"], g.detected)
    write_columns(tmp_path / "ref.csv", ["x", "y"], g.reference)
    assert main(["distortion", "--points", str(tmp_path / "det.csv"), "--reference", str(tmp_path / "ref.csv"),
                 "--size", "1920x1080", "-o", str(tmp_path / "m.json"), "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert len(out["warnings"]) == 1 and "folds over" in out["warnings"][0]
    assert captured.err.count("microcal distortion: warning: non-physical distortion") == 1
    assert captured.err.count("\n") == 1


def test_a_view_of_a_shared_lens_model_keeps_its_own_homography(tmp_path, capsys):
    """Issue 20: the model file of a shared-lens fit held only the identity homography."""
    _view_files(tmp_path)
    assert main(["distortion", "--points", str(tmp_path / "det.csv"), "--reference", str(tmp_path / "ref.csv"),
                 "--size", "1920x1080", "-o", str(tmp_path / "m.json"), "--json"]) == 0
    out = _json(capsys)
    lens_only, v1 = load_model(tmp_path / "m.json"), load_model(tmp_path / "m.json", view="v1")
    assert lens_only.params[[0, 4, 8]].tolist() == [1.0, 1.0, 1.0]
    assert v1.params[:8].tolist() == [out["views"][1]["params"][n] for n in
                                      ("h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32")]
    assert v1.params[9:].tolist() == lens_only.params[9:].tolist()
    import pandas as pd

    det, ref = pd.read_csv(tmp_path / "det.csv"), pd.read_csv(tmp_path / "ref.csv")
    pts = det[det["view"] == "v1"][["x", "y"]].to_numpy()
    write_columns(tmp_path / "v1.csv", ["x", "y"], pts)
    assert main(["undistort", "--points", str(tmp_path / "v1.csv"), "--model", str(tmp_path / "m.json"),
                 "--view", "v1", "-o", str(tmp_path / "c.csv")]) == 0
    corrected = read_columns(tmp_path / "c.csv", ["x", "y"])
    assert np.sqrt(np.mean(np.sum((corrected - ref[ref["view"] == "v1"][["x", "y"]].to_numpy()) ** 2, 1))) < 0.1
    capsys.readouterr()
    assert main(["undistort", "--points", str(tmp_path / "v1.csv"), "--model", str(tmp_path / "m.json"),
                 "--view", "v9", "-o", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert "--view v9: no such view; the model's views: v0, v1, v2" in err and err.count("\n") == 1
    assert not (tmp_path / "d.csv").exists()
