"""``microcal match`` and ``microcal stitch``: JSON keys, repeated runs, saved results, bad input."""
import json

import numpy as np
import pytest

from microcal.cli import main
from microcal.images import write_image
from microcal.results import load_results
from microcal.synth.matching import template_case, tiles_case


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    d = tmp_path_factory.mktemp("match")
    case = template_case("rocket", size=(320, 180), template_size=(52, 90), position=(129, 56), seed=2)
    write_image(d / "template.png", case.template)
    write_image(d / "image.png", case.image)
    return d, case


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_match_json_has_the_documented_keys(pair, capsys):
    d, case = pair
    code, out, _ = _run(capsys, ["match", str(d / "template.png"), str(d / "image.png"), "--json"])
    assert code == 0
    got = json.loads(out)
    assert {"x", "y", "loss", "nfev", "fit_time_s"} <= set(got)
    assert (got["x"], got["y"]) == (case.x, case.y) and got["method"] == "sea"


PSO_RAMP = ["--method", "pso-ramp", "--runs", "3", "--seed", "5", "--max-iter", "150", "--json"]


@pytest.fixture(scope="module")
def pso_runs(pair, tmp_path_factory, cli_run):
    """Three seeded pso-ramp runs saved with --save: (the printed JSON, the results folder)."""
    d, _ = pair
    res = tmp_path_factory.mktemp("match-res") / "res"
    code, out, err = cli_run(main, ["match", d / "template.png", d / "image.png", *PSO_RAMP, "--save", res])
    assert code == 0, err
    return json.loads(out), res


def test_match_runs_are_listed_with_their_seeds(pso_runs):
    runs = pso_runs[0]["runs"]
    assert len(runs) == 3 and {"seed", "x", "y", "loss", "nfev", "fit_time_s"} <= set(runs[0])
    assert len({r["seed"] for r in runs}) == 3


def test_match_runs_are_saved_with_their_settings(pso_runs):
    got, res = pso_runs
    saved = load_results(res)["match"]
    assert saved.settings["method"] == "pso-ramp" and saved.table("runs")["x"].tolist() == [r["x"] for r in got["runs"]]


def test_match_same_seed_gives_the_same_runs(pair, pso_runs, cli_run):
    d, _ = pair
    _, again, _ = cli_run(main, ["match", d / "template.png", d / "image.png", *PSO_RAMP])

    def strip(runs):
        return [{k: v for k, v in r.items() if k != "fit_time_s"} for r in runs]

    assert strip(json.loads(again)["runs"]) == strip(pso_runs[0]["runs"])


def test_match_text_output_names_the_files(pair, capsys):
    d, case = pair
    code, out, _ = _run(capsys, ["match", str(d / "template.png"), str(d / "image.png"), "--channel", "hsv"])
    assert code == 0 and f"found at x={case.x}, y={case.y} (sub-pixel x=" in out and " in image.png" in out


def test_stitch_writes_the_mosaic_and_offsets(tmp_path, capsys):
    tiles, truth = tiles_case("coffee", n=3, seed=1)
    paths = []
    for k, t in enumerate(tiles):
        paths.append(tmp_path / f"tile {k} é.png")  # spaces and unicode in names
        write_image(paths[-1], t)
    mosaic = tmp_path / "mosaic.png"
    code, out, _ = _run(capsys, ["stitch", *map(str, paths), "-o", str(mosaic), "--json",
                                 "--save", str(tmp_path / "res")])
    assert code == 0
    got = json.loads(out)
    assert [(o["x"], o["y"]) for o in got["offsets"]] == truth
    assert mosaic.is_file() and got["width"] == truth[-1][0] + tiles[-1].shape[1]
    saved = load_results(tmp_path / "res")["stitch"]
    assert saved.artefact("mosaic.png").read_bytes() == mosaic.read_bytes()


def test_stitch_a_grid_gives_sub_pixel_positions_and_residuals(tmp_path, capsys):
    from microcal.synth.matching import grid_case

    tiles, truth = grid_case("camera", rows=2, cols=3, overlap=0.15, seed=7)
    paths = []
    for k, t in enumerate(tiles):
        paths.append(tmp_path / f"t{k}.tif")
        write_image(paths[-1], t, bits=16)
    mosaic = tmp_path / "mosaic.png"
    code, out, err = _run(capsys, ["stitch", *map(str, paths), "--grid", "2x3", "--overlap", "0.15",
                                   "-o", str(mosaic), "--json"])
    assert code == 0, err
    got = json.loads(out)
    est = np.array([o["position"] for o in got["offsets"]])
    error = (est - est.mean(axis=0)) - (truth - truth.mean(axis=0))
    assert np.hypot(*error.T).max() < 0.2        # 16-bit tiles: the grid's sub-pixel positions
    assert len(got["pairs"]) == 7 and all(p["weight"] > 0 for p in got["pairs"])
    assert {"residual_px", "pairs", "position"} <= set(got["offsets"][0]) and mosaic.is_file()


def _bad(tmp_path, case):
    rng = np.random.default_rng(0)
    img = tmp_path / "img.png"
    write_image(img, rng.random((40, 60, 3)))
    if case == "larger":
        big = tmp_path / "big.png"
        write_image(big, rng.random((50, 20, 3)))
        return ["match", str(big), str(img)], "larger than the image"
    if case == "channels":
        grey = tmp_path / "grey.png"
        write_image(grey, rng.random((10, 10)))
        return ["match", str(grey), str(img)], "same channels"
    if case == "truncated":
        cut = tmp_path / "cut.png"
        cut.write_bytes(img.read_bytes()[:200])
        return ["match", str(cut), str(img)], "unreadable or truncated"
    if case == "missing":
        return ["match", str(tmp_path / "nope.png"), str(img)], "no such image file"
    if case == "folder":
        (tmp_path / "afolder").mkdir()
        return ["match", str(tmp_path / "afolder"), str(img)], "found a folder"
    if case == "runs":
        return ["match", str(img), str(img), "--runs", "0"], "--runs"
    if case == "no_overlap":
        other = tmp_path / "other.png"
        write_image(other, rng.random((40, 60, 3)))
        return ["stitch", str(img), str(other), "-o", str(tmp_path / "m.png")], "no overlap found"
    if case == "grid":
        return ["stitch", str(img), str(img), "--grid", "2x2", "-o", str(tmp_path / "m.png")], "--grid: 2x2 needs 4"
    if case == "grid_format":
        return ["stitch", str(img), str(img), "--grid", "2by1", "-o", str(tmp_path / "m.png")], "--grid: expected"
    if case == "overlap":
        return ["stitch", str(img), str(img), "--overlap", "0.2", "-o", str(tmp_path / "m.png")], "--overlap: needs"
    if case == "suffix":
        return ["stitch", str(img), str(img), "-o", str(tmp_path / "m.jpg")], "must be a .png"
    raise AssertionError(case)


@pytest.mark.parametrize("case", ["larger", "channels", "truncated", "missing", "folder", "runs",
                                  "no_overlap", "suffix", "grid", "grid_format", "overlap"])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, case):
    argv, message = _bad(tmp_path, case)
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = _run(capsys, argv + ["--save", str(tmp_path / "res")] if argv[0] == "match" else argv)
    assert code == 2, err
    assert err.startswith("microcal: error: ") and err.count("\n") == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
