"""Image reading and writing, channel stacks (microcal.images)."""
import imageio.v3 as iio
import numpy as np
import pytest

from microcal.images import as_float_image, channel_stack, read_image, write_image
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


def test_write_refuses_other_formats(tmp_path):
    with pytest.raises(UserInputError, match=".png or .tif"):
        write_image(tmp_path / "a.jpg", np.zeros((2, 2)))
    with pytest.raises(UserInputError, match="needs a .tif"):
        write_image(tmp_path / "a.png", np.zeros((2, 2, 3)), bits=16)
    assert not list(tmp_path.iterdir())
