"""``microcal calibrate`` on the opencv-doc photos and on bad input (one line, exit 2, nothing written)."""
import json
import shutil

import numpy as np
import pytest

from microcal.cli import main
from microcal.results import load_results


@pytest.fixture(scope="module")
def photos(opencv_chessboards, tmp_path_factory):
    """Six of the photos copied, a blank image of their size and one of another size."""
    cv2 = pytest.importorskip("cv2")
    d = tmp_path_factory.mktemp("photos")
    for f in opencv_chessboards[:6]:
        shutil.copy(f, d / f.name)
    cv2.imwrite(str(d / "blank.png"), np.full((480, 640), 180, np.uint8))
    cv2.imwrite(str(d / "blank2.png"), np.full((480, 640), 90, np.uint8))
    cv2.imwrite(str(d / "blank3.png"), np.full((480, 640), 30, np.uint8))
    cv2.imwrite(str(d / "small.png"), np.full((240, 320), 180, np.uint8))
    (d / "corrupt.jpg").write_bytes(b"\xff\xd8\xff\xe0 not a whole jpeg")
    return d


def _photos(d, n=6):
    return sorted(str(p) for p in d.glob("left*.jpg"))[:n]


def test_camera_json_views_and_opencv_export(photos, tmp_path, capsys):
    cv2 = pytest.importorskip("cv2")
    cam, yml = tmp_path / "camera.json", tmp_path / "camera.yml"
    argv = ["calibrate", *_photos(photos), str(photos / "blank.png"), "--grid", "6x9", "--square", "25",
            "-o", str(cam), "--export-opencv", str(yml), "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out == json.loads(cam.read_text())
    assert "blank.png: no chessboard of 6x9 (or 9x6) found; view left out" in captured.err
    assert [v["used"] for v in out["views"]] == [True] * 6 + [False] and out["n_views_used"] == 6
    assert np.array(out["camera_matrix"]).shape == (3, 3) and out["image_size"] == [640, 480]
    assert 0.1 < out["rms_px"] < 0.3 and out["leave_one_view_out_rms_px"] > out["rms_px"]
    assert all(v["lovo_rms_px"] > 0 and len(v["rvec"]) == 3 for v in out["views"][:6])
    assert out["standard_errors"]["fx"] > 0 and out["target"] == {"type": "chessboard", "grid": [6, 9], "square": 25.0}
    fs = cv2.FileStorage(str(yml), cv2.FILE_STORAGE_READ)
    assert np.allclose(fs.getNode("camera_matrix").mat(), out["camera_matrix"])
    fs.release()


def test_trim_fix_rational_runs_and_save(photos, tmp_path, capsys):
    save = tmp_path / "results"
    assert main(["calibrate", *_photos(photos), "--grid", "9x6", "--trim-views", "1", "--fix", "tangential",
                 "--rational", "--runs", "2", "--seed", "4", "-o", str(tmp_path / "c.json"), "--json",
                 "--save", str(save)]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert len(out["trimmed"]) == 1 and f"{out['trimmed'][0]}: trimmed (--trim-views 1)" in captured.err
    assert out["n_views_used"] == 5 and out["intrinsics"]["p1"] == 0.0 and len(out["dist_coeffs"]) == 8
    assert "p1" in out["fixed"] and out["standard_errors"]["p1"] is None
    assert [r["run"] for r in out["runs"]] == [0, 1] and out["seed"] == 4
    assert load_results(save)["calibrate"].result["rms_px"] == out["rms_px"]


def test_posterior_intervals_of_the_free_intrinsics(photos, tmp_path, capsys):
    assert main(["calibrate", *_photos(photos, 3), "--grid", "6x9", "--fix", "tangential", "k3", "--posterior",
                 "--max-time", "1", "--seed", "2", "-o", str(tmp_path / "c.json"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    post = out["posterior"]
    assert post["level"] == 0.9 and set(post["intervals"]) == {"fx", "fy", "cx", "cy", "k1", "k2"}
    assert all(lo < hi for lo, hi in post["intervals"].values()) and post["n_draws"] > 0 and out["seed"] == 2
    # a second of sampling gives rough intervals: their content is tests/microcal/calibration/test_posterior.py's


@pytest.mark.parametrize("images, extra, message", [
    (["blank.png", "blank2.png", "blank3.png"], [], r"no chessboard of 6x9 \(or 9x6\) found in any of the 3 images"),
    (["left01.jpg", "left02.jpg", "blank.png"], [], "found in 2 of 3 images .*at least 3 views"),
    (["left01.jpg", "small.png"], [], "small.png: image of 320x240 pixels, but .*left01.jpg has 640x480"),
    (["left01.jpg", "corrupt.jpg"], [], "corrupt.jpg: not an image that can be read"),
    (["left01.jpg"], ["--grid", "1x9"], "--grid: expected ROWSxCOLS"),
    (["left01.jpg", "left02.jpg", "left03.jpg"], ["--trim-views", "1"], "--trim-views: 1 of 3 views would leave"),
    (["left01.jpg"], ["--export-opencv", "cam.json"], "--export-opencv: .*expected a .yml"),
    (["left01.jpg"], ["--square", "-1"], "--square: expected a positive number"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(photos, tmp_path, capsys, images, extra, message):
    import re

    cam = tmp_path / "camera.json"
    argv = ["calibrate", *[str(photos / i) for i in images], "--grid", "6x9", "-o", str(cam), *extra]
    if "--grid" in extra:
        argv = ["calibrate", *[str(photos / i) for i in images], "-o", str(cam), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("microcal: error:") and re.search(message, err[0]), err
    assert not cam.exists() and list(tmp_path.iterdir()) == []


def test_output_equal_to_an_input_is_refused(photos, capsys):
    image = _photos(photos, 1)[0]
    assert main(["calibrate", image, "--grid", "6x9", "-o", image]) == 2
    assert "the output is the input" in capsys.readouterr().err


def test_model_paper_one_lens_on_the_photos(photos, tmp_path, capsys):
    """``--model paper``: the paper's model, one lens and a homography per view, errors in image pixels
    about those of the pinhole camera on the same corners (both within 25 % of each other)."""
    argv = ["calibrate", *_photos(photos), "--grid", "6x9", "--json"]
    assert main([*argv, "--model", "paper", "-o", str(tmp_path / "paper.json"), "--trim-views", "1"]) == 0
    captured = capsys.readouterr()
    paper = json.loads(captured.out)
    assert paper["model"] == "paper" and set(paper["params"]) == {"k1", "k2", "k3", "k4", "ox", "oy"}
    used = [v for v in paper["views"] if v["used"]]
    assert len(used) == 5 and len(paper["trimmed"]) == 1 and "trimmed (--trim-views 1)" in captured.err
    assert all(set(v["homography"]) == {"h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32"} for v in used)
    assert all(v["lovo_rms_px"] >= v["rms_px"] for v in used)
    assert paper["warnings"] == [] and "warning" not in captured.err      # a physical lens: no fold-over
    assert main([*argv, "-o", str(tmp_path / "pin.json")]) == 0
    pin = json.loads(capsys.readouterr().out)
    assert paper["rms_px"] < 0.3 and 0.75 < paper["views"][0]["rms_px"] / pin["views"][0]["rms_px"] < 1.25


def test_model_paper_refuses_pinhole_options(photos, tmp_path, capsys):
    out = tmp_path / "c.json"
    assert main(["calibrate", *_photos(photos, 3), "--grid", "6x9", "--model", "paper", "--export-opencv",
                 str(tmp_path / "c.yml"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--export-opencv: not available with --model paper" in err and err.count("\n") == 1
    assert not out.exists()


@pytest.fixture(scope="module")
def cameras(photos, tmp_path_factory, cli_run):
    """camera.json of both models on the six photos, and left01's corners as CSV."""
    from microcal.calibration.targets import detect_target, read_view
    from swarmfit.csvio import write_columns

    d = tmp_path_factory.mktemp("cameras")
    for model in ("pinhole", "paper"):
        code, _, err = cli_run(main, ["calibrate", *_photos(photos), "--grid", "6x9", "--model", model,
                                      "-o", d / f"{model}.json"])
        assert code == 0, err
    corners = detect_target(read_view(_photos(photos)[0]), "chessboard", 6, 9).image_points
    write_columns(d / "corners.csv", ["x", "y"], corners)
    write_columns(d / "ruler.csv", ["x1", "y1", "x2", "y2"], np.column_stack([corners[:-9], corners[9:]]))
    return d, corners


def test_undistort_points_and_measure_accept_a_pinhole_camera(cameras, photos, capsys):
    """Issue 20 item 3: corrected points are OpenCV's undistortPoints with P = K; measure's lengths
    are the distances between them; the image is OpenCV's undistort (bilinear both)."""
    cv2 = pytest.importorskip("cv2")
    from swarmfit.csvio import read_columns

    d, corners = cameras
    cam = json.loads((d / "pinhole.json").read_text())
    K, dist = np.array(cam["camera_matrix"]), np.array(cam["dist_coeffs"])
    theirs = cv2.undistortPoints(corners.reshape(-1, 1, 2), K, dist, P=K,
                                 criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)).reshape(-1, 2)
    assert main(["undistort", "--points", str(d / "corners.csv"), "--model", str(d / "pinhole.json"),
                 "-o", str(d / "c.csv")]) == 0
    ours = read_columns(d / "c.csv", ["x", "y"])
    assert np.abs(ours - theirs).max() < 1e-3
    capsys.readouterr()
    assert main(["measure", str(d / "ruler.csv"), "--model", str(d / "pinhole.json"), "--json"]) == 0
    lengths = [r["corrected_px"] for r in json.loads(capsys.readouterr().out)["lengths"]]
    assert np.allclose(lengths, np.hypot(*(theirs[9:] - theirs[:-9]).T), atol=1e-3)
    assert main(["undistort", _photos(photos)[0], "--model", str(d / "pinhole.json"), "-o", str(d / "u.png")]) == 0
    image = cv2.imread(_photos(photos)[0], cv2.IMREAD_UNCHANGED)
    mine = cv2.imread(str(d / "u.png"), cv2.IMREAD_UNCHANGED)
    ref = cv2.undistort(image, K, dist)
    inner = (slice(40, -40), slice(40, -40))
    assert mine.shape == image.shape and np.mean(np.abs(mine[inner].astype(float) - ref[inner])) < 0.5   # 28 before correcting


def test_undistort_accepts_a_paper_model_camera(cameras, capsys):
    """``--model paper``'s camera file: the lens with the identity homography."""
    from microcal.distortion.model import apply_model, identity_params
    from swarmfit.csvio import read_columns

    d, corners = cameras
    cam = json.loads((d / "paper.json").read_text())
    assert main(["undistort", "--points", str(d / "corners.csv"), "--model", str(d / "paper.json"),
                 "-o", str(d / "p.csv")]) == 0
    x = identity_params()
    x[9:] = [cam["params"][n] for n in ("k1", "k2", "k3", "k4", "ox", "oy")]
    assert np.allclose(read_columns(d / "p.csv", ["x", "y"]), apply_model(x, corners, (640, 480)), atol=1e-9)


@pytest.mark.slow
def test_report_has_a_calibration_section_comparing_the_models(photos, tmp_path, capsys):
    """Issue 20 item 5: per-view table, intrinsics with intervals, residual vectors per view, and the
    paper model against the pinhole camera when both are saved."""
    from microcal.report import build_report
    from reports import Figure, Table

    base = ["calibrate", *_photos(photos, 4), "--grid", "6x9"]
    assert main([*base, "-o", str(tmp_path / "pin.json"), "--save", str(tmp_path / "pin")]) == 0
    assert main([*base, "--model", "paper", "-o", str(tmp_path / "paper.json"), "--save", str(tmp_path / "paper")]) == 0
    doc = build_report([tmp_path / "pin", tmp_path / "paper"])
    section = next(s for s in doc.sections if s.title == "Camera calibration")
    tables = [b for b in section.blocks if isinstance(b, Table)]
    figures = [b for b in section.blocks if isinstance(b, Figure)]
    views = tables[1].frame
    assert len(views) == 8 and set(views["model"]) == {"pinhole", "paper"} and views["rms (px)"].max() < 0.3
    intr = tables[2].frame.set_index("parameter")
    assert intr.loc["fx", "standard error"] > 0 and intr.loc["fx", "90% (+-1.645 SE)"].startswith("[")
    assert len(figures) == 2
    comparison = tables[-1].frame
    assert len(comparison) == 4 and (comparison["paper / pinhole"].between(0.5, 2.0)).all()
    capsys.readouterr()
    assert main(["report", str(tmp_path / "pin"), str(tmp_path / "paper"), "-o", str(tmp_path / "r.html")]) == 0
    assert "Camera calibration" in (tmp_path / "r.html").read_text()


def test_report_on_the_photos_gives_camera_json_values_and_standard_errors(photos, tmp_path, capsys):
    """``--report`` on real photographs (opencv-doc), not only on rendered boards: the values and
    standard errors it prints are those of ``--json``."""
    argv = ["calibrate", *_photos(photos), "--grid", "6x9", "--square", "25", "-o", str(tmp_path / "camera.json")]
    assert main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert main([*argv, "--report"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("[[Fit]]") and "[[Correlations]]" in text
    K = out["camera_matrix"]
    for name, value in (("fx", K[0][0]), ("fy", K[1][1]), ("cx", K[0][2]), ("cy", K[1][2])):
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(f"{name}:"))
        assert f"{name}:  {value:.6g} +/- {out['standard_errors'][name]:.4g}" in line, line
