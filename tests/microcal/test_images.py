"""Image reading and writing, channel stacks (microcal.images)."""
import struct
import zlib

import imageio.v3 as iio
import numpy as np
import pytest
import tifffile

from microcal.images import (
    as_float_image,
    channel_stack,
    check_output_format,
    read_image,
    read_raw,
    write_image,
    write_raw,
)
from swarmfit.errors import InputFileNotFound, UserInputError


def test_16_bit_and_alpha_and_grey_round_trip(tmp_path):
    rgba = np.zeros((4, 5, 4), np.uint16)
    rgba[..., 0] = 65535
    iio.imwrite(tmp_path / "a.tif", rgba)
    image, bits = read_image(tmp_path / "a.tif", with_bits=True)
    assert image.shape == (4, 5, 3) and bits == 16 and image[..., 0].min() == 1.0
    grey = np.linspace(0, 1, 20, dtype=np.float32).reshape(4, 5)
    write_image(tmp_path / "g.tif", grey, bits=16)
    back, bits = read_image(tmp_path / "g.tif", with_bits=True)
    assert bits == 16 and np.abs(back - grey).max() < 1e-4


@pytest.mark.parametrize("case", ["missing", "empty", "garbage", "folder"])
def test_unreadable_files_are_one_line_errors_naming_the_file(tmp_path, case):
    path = tmp_path / "x.png"
    if case == "empty":
        path.write_bytes(b"")
    elif case == "garbage":
        path.write_bytes(b"not an image at all" * 10)
    elif case == "folder":
        path.mkdir()
    error = InputFileNotFound if case == "missing" else UserInputError
    with pytest.raises(error) as exc:
        read_image(path)
    assert str(path) in str(exc.value) and "\n" not in str(exc.value)


def test_float_images_out_of_range_or_nan_are_refused():
    with pytest.raises(UserInputError, match=r"\[0, 1\]"):
        as_float_image(np.array([[0.0, 2.0]]))
    with pytest.raises(UserInputError, match="NaN"):
        as_float_image(np.array([[0.0, np.nan]]))


def test_channel_stacks_use_scikit_image_conversions():
    from skimage.color import rgb2gray, rgb2hsv

    rgb = np.random.default_rng(0).random((6, 7, 3)).astype(np.float32)
    np.testing.assert_allclose(channel_stack(rgb, "hsv"), rgb2hsv(rgb), atol=1e-6)
    np.testing.assert_allclose(channel_stack(rgb, "grey")[..., 0], rgb2gray(rgb), atol=1e-6)
    np.testing.assert_allclose(channel_stack(rgb, "saturation")[..., 0], rgb2hsv(rgb)[..., 1], atol=1e-6)
    with pytest.raises(UserInputError, match="unknown channel"):
        channel_stack(rgb, "red")


def test_write_refuses_formats_that_cannot_hold_the_image(tmp_path):
    with pytest.raises(UserInputError, match=r"a\.jpg: output must be a \.png or \.tif"):
        write_image(tmp_path / "a.jpg", np.zeros((2, 2)))
    with pytest.raises(UserInputError, match=r"b\.jpg: a \.jpg file cannot hold 16-bit pixels.*keep 16 bits"):
        write_image(tmp_path / "b.jpg", np.zeros((2, 2, 3)), bits=16)
    with pytest.raises(UserInputError, match=r"c\.png: float32 pixels need a \.tif"):
        write_raw(tmp_path / "c.png", np.zeros((2, 2, 3), np.float32))
    with pytest.raises(UserInputError, match="without a .png or .tif suffix"):
        check_output_format(tmp_path / "noext", np.uint16)
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------- depth kept (issue 24)
def _png_by_hand(array: np.ndarray) -> bytes:
    """A PNG written from the specification (zlib, big-endian samples, filter 0), not by any
    image library: what a camera's 16-bit file holds."""
    a = np.asarray(array)
    channels = 1 if a.ndim == 2 else a.shape[2]
    colour_type = {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    bits = 8 * a.dtype.itemsize
    rows = a.astype(a.dtype.newbyteorder(">")).reshape(a.shape[0], -1).view(np.uint8)
    raw = b"".join(b"\x00" + row.tobytes() for row in rows)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", a.shape[1], a.shape[0], bits, colour_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw))
            + chunk(b"IEND", b""))


def _deep(shape, seed=0) -> np.ndarray:
    """16-bit values far above 255, odd ones included, and both ends of the range."""
    a = np.random.default_rng(seed).integers(256, 65535, shape, dtype=np.uint16) | 1
    a.flat[0], a.flat[-1] = 0, 65535
    return a


SHAPES = {"grey": (5, 7), "grey+alpha": (5, 7, 2), "rgb": (5, 7, 3), "rgba": (5, 7, 4)}


@pytest.mark.parametrize("kind", SHAPES)
def test_a_16_bit_png_reads_with_every_value(tmp_path, kind):
    deep = _deep(SHAPES[kind])
    (tmp_path / "deep.png").write_bytes(_png_by_hand(deep))
    raw = read_raw(tmp_path / "deep.png")
    assert raw.dtype == np.uint16 and np.array_equal(raw, deep)
    image, bits = read_image(tmp_path / "deep.png", with_bits=True)
    expected = deep if deep.ndim == 2 else deep[..., 0] if deep.shape[2] == 2 else deep[..., :3]
    assert bits == 16 and np.array_equal(image, (expected / 65535).astype(np.float32))


@pytest.mark.parametrize("kind", SHAPES)
def test_a_16_bit_tiff_reads_with_every_value(tmp_path, kind):
    deep = _deep(SHAPES[kind], seed=1)
    extra = {} if deep.ndim == 2 else {"planarconfig": "contig"}
    tifffile.imwrite(tmp_path / "deep.tif", deep, photometric="rgb" if deep.ndim == 3 and deep.shape[2] >= 3
                     else "minisblack", **extra)
    raw = read_raw(tmp_path / "deep.tif")
    assert raw.dtype == np.uint16 and np.array_equal(raw, deep)


@pytest.mark.parametrize("kind", SHAPES)
def test_an_8_bit_png_still_reads_as_8_bits(tmp_path, kind):
    small = np.random.default_rng(2).integers(0, 256, SHAPES[kind], dtype=np.uint8)
    (tmp_path / "small.png").write_bytes(_png_by_hand(small))
    raw = read_raw(tmp_path / "small.png")
    assert raw.dtype == np.uint8 and np.array_equal(raw, small)
    assert read_image(tmp_path / "small.png", with_bits=True)[1] == 8
    assert np.array_equal(raw, iio.imread(tmp_path / "small.png"))   # what Pillow reads, too


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
@pytest.mark.parametrize("kind", SHAPES)
def test_write_raw_round_trips_at_both_depths(tmp_path, suffix, dtype, kind):
    data = _deep(SHAPES[kind], seed=3) if dtype == np.uint16 else \
        np.random.default_rng(3).integers(0, 256, SHAPES[kind], dtype=np.uint8)
    write_raw(tmp_path / f"out{suffix}", data)
    back = read_raw(tmp_path / f"out{suffix}")
    assert back.dtype == dtype and np.array_equal(back, data)
    assert [p.name for p in tmp_path.iterdir()] == [f"out{suffix}"]   # no temporary left


def test_a_16_bit_png_written_is_read_by_other_readers_at_16_bits(tmp_path):
    deep = _deep((4, 6, 3), seed=4)
    write_raw(tmp_path / "rgb16.png", deep)
    with open(tmp_path / "rgb16.png", "rb") as f:
        header = f.read(26)
    assert header[24] == 16 and header[25] == 2          # IHDR: 16 bits per sample, truecolour
    grey = deep[..., 1]
    write_raw(tmp_path / "grey16.png", grey)
    assert np.array_equal(iio.imread(tmp_path / "grey16.png"), grey)   # Pillow keeps 16-bit grey


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("shape", [(6, 9), (6, 9, 3)])
def test_write_image_rounds_floats_to_the_nearest_level_at_16_bits(tmp_path, suffix, shape):
    image = np.random.default_rng(5).random(shape)
    write_image(tmp_path / f"f{suffix}", image, bits=16)
    raw = read_raw(tmp_path / f"f{suffix}")
    assert raw.dtype == np.uint16 and np.array_equal(raw, np.rint(image * 65535).astype(np.uint16))
    write_image(tmp_path / f"e{suffix}", image, bits=8)
    assert np.array_equal(read_raw(tmp_path / f"e{suffix}"), np.rint(image * 255).astype(np.uint8))


def test_a_png_is_recognised_by_its_signature_whatever_its_suffix(tmp_path):
    deep = _deep((3, 4, 3), seed=6)
    (tmp_path / "mislabelled.jpg").write_bytes(_png_by_hand(deep))
    assert np.array_equal(read_raw(tmp_path / "mislabelled.jpg"), deep)


def test_a_truncated_16_bit_png_is_one_line_naming_the_file(tmp_path):
    (tmp_path / "cut.png").write_bytes(_png_by_hand(_deep((40, 50, 3)))[:120])
    with pytest.raises(UserInputError, match=r"cut\.png: unreadable or truncated image") as exc:
        read_raw(tmp_path / "cut.png")
    assert "\n" not in str(exc.value)


def test_a_grey_and_alpha_image_is_grey():
    la = np.array([[[0, 255], [255, 0]]], np.uint8)
    assert as_float_image(la).tolist() == [[0.0, 1.0]]


def test_read_image_tells_the_depth_and_write_image_writes_it(tmp_path):
    for dtype, bits in ((np.uint8, 8), (np.uint16, 16), (np.float32, 32)):
        tifffile.imwrite(tmp_path / f"{bits}.tif", np.zeros((3, 4), dtype))
        assert read_image(tmp_path / f"{bits}.tif", with_bits=True)[1] == bits
    image = np.random.default_rng(7).random((3, 4, 3)).astype(np.float32)
    write_image(tmp_path / "f.tif", image, bits=32)
    assert np.array_equal(tifffile.imread(tmp_path / "f.tif"), image)
    with pytest.raises(UserInputError, match=r"f\.png: float32 pixels need a \.tif"):
        write_image(tmp_path / "f.png", image, bits=32)
    with pytest.raises(ValueError, match="bits must be 8, 16 or 32"):
        write_image(tmp_path / "x.png", image, bits=12)


@pytest.mark.parametrize("compression", ["lzw", "zlib"])
def test_a_compressed_16_bit_tiff_reads_with_every_value(tmp_path, compression):
    """Cameras and ImageJ write LZW or deflate TIFFs; tifffile decodes them with imagecodecs."""
    deep = _deep((6, 8, 3), seed=8)
    tifffile.imwrite(tmp_path / "c.tif", deep, photometric="rgb", compression=compression)
    assert np.array_equal(read_raw(tmp_path / "c.tif"), deep)
