"""Degenerate data named, never answered (issue 24, item 3), for microcal and the shared CSV reader.

Every case builds its inputs in a fresh folder, runs the real ``microcal`` command line with numpy
warnings turned into errors (a stray warning becomes an internal error and fails the case), and
checks: exit code 2, one line naming the file (and the row and column, or what is degenerate), and
every file that was there before byte-identical, nothing written (no model, no hidden temporary).
"""
from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from _safety import assert_kept, assert_one_line, run_main, snapshot

GOOD_POINTS = "x,y\n" + "".join(f"{50 * math.cos(k) + 100:.3f},{50 * math.sin(2 * k) + 100:.3f}\n" for k in range(12))
GOOD_PATCHES = "patch,r,g,b\n" + "".join(f"{k},{20 + 9 * k},{200 - 7 * k},{50 + 5 * (k % 7)}\n" for k in range(1, 25))
GOOD_CAL_ROWS = "".join(f"{h},{100 + 10 * h + 0.1 * h * h}\n" for h in range(20))
IDENTITY_MODEL = ('{"format": "microcal-distortion-model", "version": 1, "image_size": [64, 48], '
                  '"norm_radius": 40.0, "params": {"h11": 1, "h12": 0, "h13": 0, "h21": 0, "h22": 1, "h23": 0, '
                  '"h31": 0, "h32": 0, "h33": 1, "k1": 0.01, "k2": 0.001, "k3": 0, "k4": 0.0001, "ox": 0, "oy": 0}}')


# ---------------------------------------------------------------- builders
def _text(tmp: Path, name: str, text: str) -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def _with_column(text: str, name: str, value: str) -> str:
    """``text`` (a CSV) with one more column ``name`` holding ``value`` in every row."""
    header, *rows = text.splitlines()
    return "\n".join([f"{header},{name}"] + [f"{row},{value}" for row in rows]) + "\n"


def _cal_rows(**replace: str) -> str:
    """GOOD_CAL_ROWS with the row of height ``h<k>`` holding ``replace['h<k>']`` as its focus_steps."""
    return "".join(f"{h},{replace.get(f'h{h}', 100 + 10 * h + 0.1 * h * h)}\n" for h in range(20))


def _grey(shape=(32, 32), seed=0) -> np.ndarray:
    return np.random.default_rng(seed).random(shape)


def _png_stack(tmp: Path, images, name: str = "stack") -> Path:
    import imageio.v3 as iio

    folder = tmp / name
    folder.mkdir()
    for k, img in enumerate(images):
        iio.imwrite(folder / f"img_{k:02d}.png", img)
    return folder


def _tiff_stack(tmp: Path, pages, name: str = "stack.tif") -> Path:
    import tifffile

    tifffile.imwrite(tmp / name, np.stack(pages), photometric="minisblack")
    return tmp / name


def _focused_stack(tmp: Path) -> Path:
    from scipy import ndimage

    base = _grey()
    return _png_stack(tmp, [(ndimage.gaussian_filter(base, abs(k - 2) + 0.3) * 255).astype(np.uint8)
                            for k in range(5)])


def _linked_stack(tmp: Path) -> Path:
    folder = _focused_stack(tmp)
    os.symlink("img_01.png", folder / "img_05.png")
    return folder


def _same_image_stack(tmp: Path) -> Path:
    return _png_stack(tmp, [(_grey() * 255).astype(np.uint8)] * 4)


def _one_level_stack(tmp: Path) -> Path:
    img = (_grey() * 200).astype(np.uint8)
    rng = np.random.default_rng(1)
    return _png_stack(tmp, [img + rng.integers(0, 2, img.shape, dtype=np.uint8) for _ in range(4)])


def _cal(tmp: Path, rows: str = GOOD_CAL_ROWS, header: str = "height_mm,focus_steps") -> Path:
    return _text(tmp, "cal.csv", header + "\n" + rows)


def _lookup(tmp: Path, edit=None) -> Path:
    """A calibration and its lookup table (as focus-fit writes them), row ``k`` of the lookup set to ``edit[k]``."""
    rows = [f"{h:.2f},{100 + 10 * h:.3f},{99 + 10 * h:.3f},{101 + 10 * h:.3f},{98 + 10 * h:.3f},{102 + 10 * h:.3f}"
            for h in np.linspace(0, 5, 11)]
    for k, row in (edit or {}).items():
        rows[k - 1] = row
    _text(tmp, "cal.lookup.csv", "height_mm,focus_steps,lo,hi,pred_lo,pred_hi\n" + "\n".join(rows) + "\n")
    return _text(tmp, "cal.json", '{"order": 4, "lookup": "cal.lookup.csv"}')


def _lookup_with_a_second_height(tmp: Path) -> Path:
    cal = _lookup(tmp)
    table = tmp / "cal.lookup.csv"
    table.write_text(_with_column(table.read_text(), "Height_mm", "0"))
    return cal


def _model(tmp: Path) -> Path:
    return _text(tmp, "model.json", IDENTITY_MODEL)


def _tile(tmp: Path, name: str, seed: int) -> Path:
    import imageio.v3 as iio

    iio.imwrite(tmp / name, (np.random.default_rng(seed).random((40, 48)) * 255).astype(np.uint8))
    return tmp / name


def _flat(tmp: Path, name: str, shape=(12, 14, 3), value: int = 120) -> Path:
    import imageio.v3 as iio

    iio.imwrite(tmp / name, np.full(shape, value, np.uint8))
    return tmp / name


def _two_tiles(tmp: Path) -> list[str]:
    a, b = _tile(tmp, "left.png", 0), _tile(tmp, "right.png", 1)
    return [str(a), str(b), f"{tmp}/./left.png"]


# ---------------------------------------------------------------- the corpus
# (id, build(tmp) -> argv, words the one error line must hold)
CASES = [
    # ---- a repeated column (pandas would rename the second x to x.1 and use the first)
    ("register-points-repeated-x", lambda t: [
        "register-points", _text(t, "a.csv", "x,y,x\n" + "".join(f"{k},{k * k % 7},{-k}\n" for k in range(12))),
        _text(t, "b.csv", GOOD_POINTS)], ["a.csv", "column 'x' appears twice", "columns 1 and 3"]),
    ("measure-repeated-x1", lambda t: [
        "measure", _text(t, "ruler.csv", "x1,y1,x2,y2,X1\n1,2,30,40,9\n"), "--model", _model(t)],
     ["ruler.csv", "'x1'", "twice", "columns 1 and 5"]),
    ("colour-repeated-g", lambda t: [
        "colour", _text(t, "m.csv", _with_column(GOOD_PATCHES, "G ", "0")),
        _text(t, "r.csv", GOOD_PATCHES), "-o", t / "ccm.json"], ["m.csv", "'g'", "twice", "columns 3 and 5"]),
    ("focus-fit-repeated-height", lambda t: [
        "focus-fit", _text(t, "cal.csv", _with_column("height_mm,focus_steps\n" + GOOD_CAL_ROWS, " Height_mm", "1")),
        "-o", t / "cal.json"],
     ["cal.csv", "'height_mm'", "twice", "columns 1 and 3"]),
    ("distortion-repeated-y", lambda t: [
        "distortion", "--points", _text(t, "det.csv", _with_column(GOOD_POINTS, "y", "1")),
        "--reference", _text(t, "ref.csv", GOOD_POINTS),
        "--size", "200x200", "-o", t / "model.json"], ["det.csv", "'y'", "twice", "columns 2 and 3"]),

    # ---- values that would overflow: named by file, row and column before any numpy warning
    ("focus-fit-1e300-height", lambda t: [
        "focus-fit", _cal(t, GOOD_CAL_ROWS + "1e300,5\n"), "-o", t / "cal.json"],
     ["cal.csv", "row 21", "height_mm", "1e+300"]),
    ("focus-fit-1e20-steps", lambda t: [
        "focus-fit", _cal(t, _cal_rows(h3="1e20")),
        "-o", t / "cal.json"], ["cal.csv", "row 4", "focus_steps", "1e+20"]),
    ("measure-1e300-ruler", lambda t: [
        "measure", _text(t, "ruler.csv", "x1,y1,x2,y2\n1,2,30,40\n1e300,2,3,4\n"), "--model", _model(t)],
     ["ruler.csv", "row 2", "x1", "1e+300"]),
    ("measure-1e140-ruler", lambda t: [
        "measure", _text(t, "ruler.csv", "x1,y1,x2,y2\n1,2,30,40\n3,4,5,-1e140\n"), "--model", _model(t)],
     ["ruler.csv", "row 2", "y2", "outside the 64x48 image"]),
    ("measure-1e8-ruler", lambda t: [
        "measure", _text(t, "ruler.csv", "x1,y1,x2,y2\n1,2,30,40\n1e8,2,3,4\n"), "--model", _model(t)],
     ["ruler.csv", "row 2", "x1", "1e+08"]),
    ("undistort-1e300-points", lambda t: [
        "undistort", "--points", _text(t, "p.csv", "x,y\n1,2\n3,-1e300\n"), "--model", _model(t),
        "-o", t / "out.csv"], ["p.csv", "row 2", "y"]),
    ("register-points-1e300", lambda t: [
        "register-points", _text(t, "a.csv", GOOD_POINTS), _text(t, "b.csv", GOOD_POINTS + "1e300,1\n")],
     ["b.csv", "row 13", "x"]),
    ("register-points-1e10-is-not-a-pixel", lambda t: [
        "register-points", _text(t, "a.csv", GOOD_POINTS + "1e10,5\n"), _text(t, "b.csv", GOOD_POINTS),
        "--method", "icp"], ["a.csv", "row 13", "x", "not a pixel coordinate"]),
    ("colour-1e300-patch", lambda t: [
        "colour", _text(t, "m.csv", GOOD_PATCHES.replace("\n5,65,", "\n5,1e300,")), _text(t, "r.csv", GOOD_PATCHES),
        "-o", t / "ccm.json"], ["m.csv", "row 5", "r"]),
    ("distortion-1e300-reference", lambda t: [
        "distortion", "--points", _text(t, "det.csv", GOOD_POINTS),
        "--reference", _text(t, "ref.csv", GOOD_POINTS.replace("x,y\n", "x,y\n1e300,1e300\n")),
        "--size", "200x200", "-o", t / "model.json"], ["ref.csv", "row 1", "x"]),

    ("height-1e300-in-the-lookup", lambda t: [
        "height", _lookup(t, {4: "1.5,1e300,1,1,1,1"}), "--focus-steps", "120"],
     ["cal.lookup.csv", "row 4", "focus_steps", "1e+300"]),
    ("height-repeated-column-in-the-lookup", lambda t: [
        "height", _lookup_with_a_second_height(t), "--focus-steps", "120"],
     ["cal.lookup.csv", "'height_mm'", "twice"]),
    ("height-edited-lookup-not-monotone", lambda t: [
        "height", _lookup(t, {6: "2.5,90,89,91,88,92"}), "--focus-steps", "120"],
     ["cal.lookup.csv", "row 6", "not monotone"]),

    # ---- a focus stack without focus variation
    ("focus-stack-identical-pngs", lambda t: ["focus-stack", _same_image_stack(t)],
     ["stack", "no focus variation", "4 images"]),
    ("focus-stack-flat-pngs", lambda t: ["focus-stack", _png_stack(t, [np.full((24, 24), 90, np.uint8)] * 5)],
     ["stack", "no focus variation"]),
    ("focus-stack-one-grey-level", lambda t: ["focus-stack", _one_level_stack(t), "--measure", "tenengrad"],
     ["stack", "no focus variation", "one grey level"]),
    ("focus-stack-identical-float-tiff", lambda t: ["focus-stack", _tiff_stack(t, [_grey()] * 4)],
     ["stack.tif", "no focus variation", "tenengrad"]),          # the message names the measure used
    ("focus-stack-identical-float-tiff-laplacian", lambda t: [
        "focus-stack", _tiff_stack(t, [_grey()] * 4), "--measure", "laplacian"],
     ["stack.tif", "no focus variation", "laplacian"]),
    ("focus-stack-rounding-only-tiff", lambda t: [
        "focus-stack", _tiff_stack(t, [_grey(), _grey() * (1 + 1e-13), _grey() + 1e-12]), "--roi", "2,2,20,20"],
     ["stack.tif", "no focus variation"]),
    ("focus-stack-one-image", lambda t: ["focus-stack", _tiff_stack(t, [_grey()])],
     ["stack.tif", "1 image", "at least two"]),
    ("focus-stack-image-linked-twice", lambda t: ["focus-stack", _linked_stack(t)],
     ["img_05.png", "img_01.png", "twice"]),

    # ---- a calibration table that cannot determine the polynomial
    ("focus-fit-two-heights", lambda t: [
        "focus-fit", _cal(t, "".join(f"{5 + k % 2},{200 + k}\n" for k in range(20))), "-o", t / "cal.json"],
     ["cal.csv", "2 distinct heights", "order-4"]),
    ("focus-fit-one-height", lambda t: [
        "focus-fit", _cal(t, "".join(f"5,{200 + k}\n" for k in range(20))), "--order", "auto",
        "-o", t / "cal.json"], ["cal.csv", "distinct heights"]),
    ("focus-fit-a-far-height", lambda t: [
        "focus-fit", _cal(t, GOOD_CAL_ROWS + "1e5,5\n"), "-o", t / "cal.json"],
     ["cal.csv", "row 21", "100000 mm", "not determined"]),
    ("focus-fit-a-far-height-pso", lambda t: [
        "focus-fit", _cal(t, GOOD_CAL_ROWS + "1e5,5\n"), "--method", "pso", "-o", t / "cal.json"],
     ["cal.csv", "row 21", "not determined"]),
    ("focus-fit-constant-steps", lambda t: [
        "focus-fit", _cal(t, "".join(f"{h},200\n" for h in range(20))), "-o", t / "cal.json"],
     ["cal.csv", "focus_steps is 200 in every row"]),

    # ---- degenerate point clouds, patches and fit points
    ("register-points-all-one-point", lambda t: [
        "register-points", _text(t, "a.csv", "x,y\n" + "5,5\n" * 12), _text(t, "b.csv", GOOD_POINTS)],
     ["a.csv", "all 12 points", "(5, 5)", "rotation is not determined"]),
    ("colour-grey-patches", lambda t: [
        "colour", _text(t, "m.csv", "patch,r,g,b\n" + "".join(f"{k},{9 * k},{9 * k},{9 * k}\n" for k in range(1, 25))),
        _text(t, "r.csv", GOOD_PATCHES), "-o", t / "ccm.json"], ["m.csv", "measured patches", "1 of the 3"]),
    ("colour-identical-reference-patches", lambda t: [
        "colour", _text(t, "m.csv", GOOD_PATCHES),
        _text(t, "r.csv", "patch,r,g,b\n" + "".join(f"{k},100,50,20\n" for k in range(1, 25))), "-o", t / "ccm.json"],
     ["r.csv", "reference patches", "1 of the 3"]),
    ("colour-two-colour-patches", lambda t: [
        "colour", _text(t, "m.csv", "patch,r,g,b\n" + "".join(
            f"{k},{100 if k % 2 else 10},{50 if k % 2 else 80},{20 if k % 2 else 5}\n" for k in range(1, 25))),
        _text(t, "r.csv", GOOD_PATCHES)], ["m.csv", "2 of the 3"]),
    ("distortion-points-on-a-line", lambda t: [
        "distortion", "--points", _text(t, "det.csv", "x,y\n" + "".join(f"{10 + k},{20 + 2 * k}\n" for k in range(12))),
        "--reference", _text(t, "ref.csv", GOOD_POINTS), "--size", "200x200", "-o", t / "model.json"],
     ["det.csv", "one line"]),
    ("distortion-reference-one-point", lambda t: [
        "distortion", "--points", _text(t, "det.csv", GOOD_POINTS),
        "--reference", _text(t, "ref.csv", "x,y\n" + "50,60\n" * 12), "--size", "200x200", "-o", t / "model.json"],
     ["ref.csv", "only 1 distinct point"]),

    ("match-flat-template", lambda t: ["match", _flat(t, "t.png", (12, 14)), _tile(t, "board.png", 0), "--method", "ncc"],
     ["t.png", "no detail", "value channel"]),
    ("match-flat-image", lambda t: ["match", _tile(t, "t.png", 0), _flat(t, "board.png", (60, 60))],
     ["board.png", "no detail"]),
    ("match-hue-of-grey-pixels", lambda t: [
        "match", _flat(t, "t.png", value=200), _flat(t, "board.png", (50, 50, 3), 90), "--channel", "hue"],
     ["t.png", "hue channel"]),

    # ---- the same file given twice where it would be counted twice or mean nothing
    ("register-points-a-a", lambda t: ["register-points", _text(t, "a.csv", GOOD_POINTS), t / "a.csv"],
     ["a.csv", "given twice"]),
    ("register-points-a-dot-a", lambda t: ["register-points", _text(t, "a.csv", GOOD_POINTS), f"{t}/./a.csv"],
     ["./a.csv", "given twice"]),
    ("register-points-a-and-its-link", lambda t: [
        "register-points", _text(t, "a.csv", GOOD_POINTS), (t / "b.csv").symlink_to("a.csv") or t / "b.csv"],
     ["b.csv", "a.csv", "given twice"]),
    ("colour-same-table-twice", lambda t: [
        "colour", _text(t, "m.csv", GOOD_PATCHES), t / "m.csv", "-o", t / "ccm.json"], ["m.csv", "given twice"]),
    ("stitch-same-tile-twice", lambda t: ["stitch", *_two_tiles(t), "-o", t / "mosaic.png"],
     ["left.png", "given twice", "tiles"]),
    ("distortion-points-as-reference", lambda t: [
        "distortion", "--points", _text(t, "det.csv", GOOD_POINTS), "--reference", t / "det.csv",
        "--size", "200x200", "-o", t / "model.json"], ["det.csv", "given twice"]),
]


@pytest.mark.parametrize("build, words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_degenerate_input_is_named_and_nothing_is_written(tmp_path, capsys, build, words):
    argv = build(tmp_path)
    before = snapshot(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # a numpy warning on the way is a failure
        code, out, err = run_main("microcal", argv, capsys)
    assert code == 2, (code, err)
    assert_one_line(err, "microcal", *words)
    assert_kept(before, tmp_path)


def test_a_copy_of_a_file_is_not_the_same_file(tmp_path, capsys):
    """Two files with equal content are two inputs (a cloud registered onto its copy is identity)."""
    a = _text(tmp_path, "a.csv", GOOD_POINTS)
    b = _text(tmp_path, "b.csv", GOOD_POINTS)
    before = snapshot(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, out, err = run_main("microcal", ["register-points", a, b, "--json"], capsys)
    assert code == 0, err
    assert '"theta_deg": 0.0' in out.replace("-0.0", "0.0")
    assert_kept(before, tmp_path)


def test_a_stack_with_focus_variation_still_finds_its_peak(tmp_path, capsys):
    stack = _focused_stack(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code, out, err = run_main("microcal", ["focus-stack", stack], capsys)
    assert code == 0, err
    assert "peak at index 2" in out
