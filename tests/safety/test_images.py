"""Images keep their depth (issue 24, item 2), through the real commands.

A 16-bit PNG or TIFF, grey or colour, is read with every one of its values (Pillow read a 16-bit
colour PNG as 8 bits, silently), the output is written at the input's depth in PNG or TIFF (a
16-bit PNG output was "internal error: Cannot handle this data type"), and a format that cannot
hold it (JPEG) is one line naming the output file, before any work. Inputs are made here with
imagecodecs and tifffile directly and outputs read back the same way (not through
microcal.images); every input file is byte-identical afterwards.
"""
from __future__ import annotations

import json
from pathlib import Path

import imagecodecs
import numpy as np
import pytest
import tifffile
from _safety import assert_kept, assert_one_line, run_main, snapshot

CCM = [[1.12, -0.07, -0.05], [-0.09, 1.18, -0.09], [0.03, -0.11, 1.08]]


def _srgb_decode(v: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1, written out here (not microcal's) so that the test checks the curve itself."""
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def _srgb_encode(x: np.ndarray) -> np.ndarray:
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


# ---------------------------------------------------------------- inputs and outputs, without microcal
def _deep(shape, seed: int = 0) -> np.ndarray:
    """16-bit values spread over the whole range, most of them not a multiple of 257."""
    a = np.random.default_rng(seed).integers(0, 65536, shape, dtype=np.uint16)
    a.flat[0], a.flat[-1] = 0, 65535
    return a


def _photo16(seed: int = 0) -> np.ndarray:
    """scikit-image's 8-bit astronaut (no 16-bit photograph is on the machine), cropped, scaled by
    257 and given +-128 counts of noise: a 16-bit photograph whose low byte carries information."""
    from skimage import data

    rgb = data.astronaut()[40:200, 140:380].astype(np.int64) * 257
    noise = np.random.default_rng(seed).integers(-128, 129, rgb.shape)
    return np.clip(rgb + noise, 0, 65535).astype(np.uint16)


def _write(path: Path, array: np.ndarray) -> Path:
    if path.suffix == ".png":
        path.write_bytes(imagecodecs.png_encode(array))
    else:
        tifffile.imwrite(path, array, photometric="rgb" if array.ndim == 3 else "minisblack")
    return path


def _read(path: Path) -> np.ndarray:
    if path.suffix == ".png":
        data = path.read_bytes()
        assert data[24] in (8, 16)                              # IHDR bit depth
        return imagecodecs.png_decode(data)
    return tifffile.imread(path)


def _ccm_file(tmp: Path, encoding: str) -> Path:
    path = tmp / f"ccm {encoding}.json"
    path.write_text(json.dumps({"ccm": CCM, "encoding": encoding}))
    return path


def _corrected(image: np.ndarray, encoding: str) -> np.ndarray:
    """The expected colour-apply output, computed here from the matrix: rgb -> (linearise) ->
    CCM -> clip -> (re-encode) -> the input's integer range."""
    top = float(np.iinfo(image.dtype).max)
    rgb = image[..., :3].astype(np.float64) / top
    lin = _srgb_decode(rgb) if encoding == "srgb8" else rgb
    out = np.clip(np.einsum("ij,hwj->hwi", np.array(CCM), lin), 0.0, 1.0)
    if encoding == "srgb8":
        out = _srgb_encode(out)
    return np.rint(out * top)


def _assert_within_one_count(got: np.ndarray, image16: np.ndarray, encoding: str) -> None:
    expected = _corrected(image16, encoding)
    assert got.dtype == np.uint16
    assert np.abs(got[..., :3].astype(np.int64) - expected).max() <= 1
    # the check can tell: the same image read at 8 bits (Pillow's reading) is off by far more
    as8 = (image16 >> 8).astype(np.uint8)
    assert np.abs(_corrected(as8, encoding) * 257 - expected).max() > 50


# ---------------------------------------------------------------- colour-apply
@pytest.mark.parametrize("encoding", ["srgb8", "linear"])
@pytest.mark.parametrize("channels", [3, 4])
def test_colour_apply_on_a_16_bit_png_writes_the_16_bit_correction(tmp_path, capsys, encoding, channels):
    image = _write(tmp_path / "photo 16.png", _deep((12, 17, channels)))
    ccm = _ccm_file(tmp_path, encoding)
    before = snapshot(tmp_path)
    code, out, err = run_main("microcal", ["colour-apply", image, "--ccm", ccm, "-o", tmp_path / "fixed.png"], capsys)
    assert code == 0 and err == "", err
    assert "uint16" in out
    got = _read(tmp_path / "fixed.png")
    _assert_within_one_count(got, _read(image), encoding)
    if channels == 4:
        assert np.array_equal(got[..., 3], _read(image)[..., 3])      # alpha kept, every value
    assert_kept(before, tmp_path, exactly=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*before, "fixed.png"])


@pytest.mark.parametrize("source, output", [("a.tif", "out.png"), ("a.png", "out.tif"), ("a.tif", "out.tiff")])
def test_colour_apply_keeps_16_bits_from_and_to_either_format(tmp_path, capsys, source, output):
    image = _write(tmp_path / source, _deep((9, 11, 3), seed=1))
    ccm = _ccm_file(tmp_path, "srgb8")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["colour-apply", image, "--ccm", ccm, "-o", tmp_path / output], capsys)
    assert code == 0, err
    _assert_within_one_count(_read(tmp_path / output), _read(image), "srgb8")
    assert_kept(before, tmp_path, exactly=False)


def test_colour_apply_on_a_16_bit_photograph(tmp_path, capsys):
    image = _write(tmp_path / "astronaut16.png", _photo16())
    ccm = _ccm_file(tmp_path, "srgb8")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["colour-apply", image, "--ccm", ccm, "-o", tmp_path / "fixed.png"], capsys)
    assert code == 0, err
    _assert_within_one_count(_read(tmp_path / "fixed.png"), _read(image), "srgb8")
    assert_kept(before, tmp_path, exactly=False)


def test_colour_apply_on_the_16_bit_png_scikit_image_ships(tmp_path, capsys):
    """skimage/data/chessboard_RGB.png is a real 16-bit RGB PNG made by other software."""
    import skimage

    shipped = Path(skimage.__file__).parent / "data" / "chessboard_RGB.png"
    if not shipped.is_file():
        pytest.skip("this scikit-image does not ship chessboard_RGB.png")
    image = tmp_path / "chessboard_RGB.png"
    image.write_bytes(shipped.read_bytes())
    assert _read(image).dtype == np.uint16
    ccm = _ccm_file(tmp_path, "srgb8")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["colour-apply", image, "--ccm", ccm, "-o", tmp_path / "fixed.tif"], capsys)
    assert code == 0, err
    got, expected = _read(tmp_path / "fixed.tif"), _corrected(_read(image), "srgb8")
    assert got.dtype == np.uint16 and np.abs(got.astype(np.int64) - expected).max() <= 1
    assert_kept(before, tmp_path, exactly=False)


def test_colour_apply_keeps_8_bits_as_8_bits(tmp_path, capsys):
    image = _write(tmp_path / "a.png", np.random.default_rng(2).integers(0, 256, (8, 9, 3), dtype=np.uint8))
    ccm = _ccm_file(tmp_path, "srgb8")
    code, _, err = run_main("microcal", ["colour-apply", image, "--ccm", ccm, "-o", tmp_path / "b.png"], capsys)
    assert code == 0, err
    got = _read(tmp_path / "b.png")
    assert got.dtype == np.uint8 and np.abs(got.astype(np.int64) - _corrected(_read(image), "srgb8")).max() <= 1


# ---------------------------------------------------------------- a JPEG cannot hold 16 bits
def _jpeg_argv(tmp: Path, command: str, source: str) -> list:
    if command == "colour-apply":
        image = _write(tmp / source, _deep((9, 11, 3)))
        return ["colour-apply", image, "--ccm", _ccm_file(tmp, "srgb8"), "-o", tmp / "out.jpg"]
    if command == "undistort":
        image = _write(tmp / source, _deep((48, 64, 3)))
        return ["undistort", image, "--model", _identity_model(tmp), "-o", tmp / "out.jpg"]
    left, right = _tiles(tmp, source)
    return ["stitch", left, right, "-o", tmp / "out.jpg"]


@pytest.mark.parametrize("command, source", [("colour-apply", "a.png"), ("colour-apply", "a.tif"),
                                             ("undistort", "a.png"), ("stitch", ".png")])
def test_a_jpeg_output_of_a_16_bit_image_is_refused_naming_it(tmp_path, capsys, command, source):
    argv = _jpeg_argv(tmp_path, command, source)
    before = snapshot(tmp_path)
    code, out, err = run_main("microcal", argv, capsys)
    assert code == 2 and out == ""
    assert_one_line(err, "microcal", "out.jpg", "16-bit", ".png", ".tif")
    assert_kept(before, tmp_path)                              # nothing written, no temporary


# ---------------------------------------------------------------- undistort
def _identity_model(tmp: Path, size=(64, 48)) -> Path:
    params = {n: 0.0 for n in ("h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32", "h33",
                               "k1", "k2", "k3", "k4", "ox", "oy")}
    params.update(h11=1.0, h22=1.0, h33=1.0)
    path = tmp / "model.json"
    path.write_text(json.dumps({"format": "microcal-distortion-model", "version": 1, "image_size": list(size),
                                "norm_radius": 40.0, "params": params}))
    return path


@pytest.mark.parametrize("source, output, shape", [("g.png", "u.png", (48, 64)), ("c.png", "u.png", (48, 64, 3)),
                                                   ("c.tif", "u.png", (48, 64, 3)), ("c.png", "u.tif", (48, 64, 4))])
def test_undistort_keeps_16_bits(tmp_path, capsys, source, output, shape):
    image = _write(tmp_path / source, _deep(shape, seed=3))
    model = _identity_model(tmp_path)
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["undistort", image, "--model", model, "-o", tmp_path / output], capsys)
    assert code == 0, err
    got = _read(tmp_path / output)
    assert got.dtype == np.uint16 and np.array_equal(got, _read(image))    # the identity: every value back
    assert_kept(before, tmp_path, exactly=False)


def test_undistort_refuses_a_suffix_that_is_no_image_format_before_resampling(tmp_path, capsys):
    image = _write(tmp_path / "a.png", _deep((48, 64, 3)))
    argv = ["undistort", image, "--model", _identity_model(tmp_path), "-o", tmp_path / "out.docx"]
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", argv, capsys)
    assert code == 2
    assert_one_line(err, "microcal", "out.docx")
    assert_kept(before, tmp_path)


# ---------------------------------------------------------------- stitch
def _tiles(tmp: Path, suffix: str) -> tuple[Path, Path]:
    """Two overlapping tiles of the 16-bit photograph, side by side (offset 150, 0)."""
    full = _photo16(seed=4)
    return _write(tmp / f"left{suffix}", full[:, :200]), _write(tmp / f"right{suffix}", full[:, 150:])


@pytest.mark.parametrize("suffix, output", [(".png", "mosaic.png"), (".tif", "mosaic.png"), (".png", "mosaic.tif")])
def test_stitch_of_16_bit_tiles_writes_a_16_bit_mosaic(tmp_path, capsys, suffix, output):
    left, right = _tiles(tmp_path, suffix)
    before = snapshot(tmp_path)
    code, out, err = run_main("microcal", ["stitch", left, right, "-o", tmp_path / output, "--json"], capsys)
    assert code == 0, err
    assert [(o["x"], o["y"]) for o in json.loads(out)["offsets"]] == [(0, 0), (150, 0)]
    mosaic, full = _read(tmp_path / output), _photo16(seed=4)
    assert mosaic.dtype == np.uint16 and mosaic.shape == full.shape
    # the same photograph at 16 bits: stitch resamples each tile at its sub-pixel position (about 0.01 px
    # off the integer here), which moves a count by at most ~12 of 65535; read at 8 bits it would err by 255
    assert np.abs(mosaic.astype(np.int64) - full).max() <= 64
    assert_kept(before, tmp_path, exactly=False)


# ---------------------------------------------------------------- focus-stack
def test_focus_stack_sees_detail_below_one_8_bit_level(tmp_path, capsys):
    """A dim 16-bit stack whose texture (at most 60 counts) never crosses an 8-bit level: read at
    8 bits every image was the same flat grey ("peak at index 0"); at 16 bits the sharpest is found."""
    pattern = np.random.default_rng(5).standard_normal((40, 50))
    stack = tmp_path / "stack"
    stack.mkdir()
    for k in range(7):
        amplitude = 60 * np.exp(-0.5 * (k - 4) ** 2)
        grey = np.rint(30080 + np.clip(pattern, -1, 1) * amplitude).astype(np.uint16)
        _write(stack / f"z{k}.png", np.repeat(grey[..., None], 3, axis=2))
        assert np.unique(_read(stack / f"z{k}.png") >> 8).size == 1        # one 8-bit level
    before = snapshot(tmp_path)
    code, out, err = run_main("microcal", ["focus-stack", stack, "--json"], capsys)
    assert code == 0, err
    got = json.loads(out)
    assert got["peak_index"] == 4 and abs(got["peak"] - 4) < 0.3
    assert_kept(before, tmp_path)


def test_stitch_of_float_tiffs_writes_a_float_tiff_and_refuses_a_png(tmp_path, capsys):
    full = (_photo16(seed=6) / 65535).astype(np.float32)
    left, right = _write(tmp_path / "left.tif", full[:, :200]), _write(tmp_path / "right.tif", full[:, 150:])
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["stitch", left, right, "-o", tmp_path / "mosaic.png"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "mosaic.png", "float32", ".tif")
    assert_kept(before, tmp_path)
    code, _, err = run_main("microcal", ["stitch", left, right, "-o", tmp_path / "mosaic.tif"], capsys)
    assert code == 0, err
    mosaic = _read(tmp_path / "mosaic.tif")
    # float kept: the sub-pixel resampling moves a value by ~2e-4 at most; an 8-bit detour would err by 2e-3
    assert mosaic.dtype == np.float32 and np.abs(mosaic - full).max() < 5e-4
    assert_kept(before, tmp_path, exactly=False)
