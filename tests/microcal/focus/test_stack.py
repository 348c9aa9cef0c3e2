import numpy as np
import pytest
import tifffile
from scipy import ndimage

from microcal.focus import (
    MEASURES,
    check_focus_variation,
    focus_measure,
    focus_stack,
    parse_roi,
    peak_position,
    read_stack,
    stack_scores,
    to_grey,
)
from microcal.synth.focus import render_stack
from swarmfit.errors import UserInputError


@pytest.mark.parametrize("measure", MEASURES)
def test_every_measure_prefers_the_sharper_image(measure):
    rng = np.random.default_rng(0)
    img = rng.random((40, 50))
    scores = [focus_measure(ndimage.gaussian_filter(img, s), measure) for s in (0.3, 1.0, 2.5)]
    assert scores[0] > scores[1] > scores[2]


def test_colour_and_16_bit_images_score_like_grey():
    rng = np.random.default_rng(1)
    grey = rng.random((30, 30))
    rgb = np.repeat(grey[..., None], 3, axis=2)
    g16 = np.round(grey * 65535).astype(np.uint16)
    assert focus_measure(rgb) == pytest.approx(focus_measure(grey), rel=1e-6)
    assert focus_measure(g16) == pytest.approx(focus_measure(grey), rel=1e-3)
    assert to_grey(g16).max() <= 1.0


def test_roi_limits_the_measure_to_the_region():
    img = np.zeros((20, 20))
    img[:, 10:] = np.random.default_rng(2).random((20, 10))
    assert focus_measure(img, "tenengrad", (0, 0, 8, 20)) == 0.0
    assert focus_measure(img, "tenengrad", (10, 0, 20, 20)) > 0.0
    with pytest.raises(UserInputError, match="exceeds the image"):
        focus_measure(img, roi=(0, 0, 30, 5))
    with pytest.raises(UserInputError, match="^roi: "):
        parse_roi("1,2,3")


def test_gaussian_peak_is_exact_for_a_gaussian_curve_and_ends_are_not_extrapolated():
    z = np.arange(11.0)
    assert peak_position(np.exp(-(z - 6.37) ** 2 / 5.0))[1] == pytest.approx(6.37, abs=1e-9)
    idx, peak = peak_position(np.exp(-(z - 6.37) ** 2 / 5.0), "parabolic")
    assert idx == 6 and abs(peak - 6.37) < 0.1
    assert peak_position(np.arange(5.0)) == (4, 4.0)


@pytest.mark.parametrize("measure", ["laplacian", "tenengrad", "brenner"])
def test_sub_step_peak_within_0_3_steps_on_rendered_stacks(measure):
    rng = np.random.default_rng(11)
    errors = []
    for seed in range(6):
        truth = rng.uniform(3.0, 11.0)
        stack = render_stack(15, truth, seed=seed, size=80, noise=0.01)
        errors.append(peak_position(stack_scores(stack, measure))[1] - truth)
    assert np.max(np.abs(errors)) < 0.3


def test_stack_from_folder_and_multipage_tiff_agree(tmp_path):
    import imageio.v3 as iio

    stack = render_stack(9, 4.4, seed=3, size=48, bit_depth=16)
    folder = tmp_path / "stack"
    folder.mkdir()
    for i, img in enumerate(stack):
        iio.imwrite(folder / f"z{i:02d}.png", img)
    tifffile.imwrite(tmp_path / "stack.tif", np.stack(stack))
    a = focus_stack(folder)
    b = focus_stack(tmp_path / "stack.tif")
    assert a.files[0] == "z00.png" and len(b.files) == 9
    np.testing.assert_allclose(a.scores, b.scores)
    assert abs(a.peak - 4.4) < 0.3


def test_bad_stacks_are_one_line_user_errors(tmp_path):
    import imageio.v3 as iio

    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(UserInputError, match="empty focus stack"):
        read_stack(empty)
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    iio.imwrite(mixed / "a.png", np.zeros((10, 10), np.uint8))
    iio.imwrite(mixed / "b.png", np.zeros((12, 10), np.uint8))
    with pytest.raises(UserInputError, match="different sizes"):
        read_stack(mixed)
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "x.png").write_bytes(b"not a png")
    with pytest.raises(UserInputError, match="unreadable or truncated image"):
        read_stack(bad)


def _stack_error(images, **kw):
    with pytest.raises(UserInputError) as exc:
        check_focus_variation(images, stack_scores(images), "stack", **kw)
    return str(exc.value)


def test_a_stack_without_focus_variation_is_refused_not_peaked():
    rng = np.random.default_rng(3)
    img = rng.random((24, 24))
    assert "the same laplacian score" in _stack_error([img] * 3)
    assert "the same laplacian score (0)" in _stack_error([np.full((24, 24), 0.3)] * 3)
    assert "within" in _stack_error([img, img * (1 + 1e-12), img + 1e-13])
    eight = (img * 200).astype(np.uint8)
    one_level = [eight, eight + 1, eight + rng.integers(0, 2, eight.shape, dtype=np.uint8)]
    assert "at most one grey level" in _stack_error(one_level)
    assert "1 image" in _stack_error([img])


def test_a_stack_that_varies_passes_even_when_only_its_region_is_compared():
    rng = np.random.default_rng(4)
    img = rng.random((24, 24))
    stack = [ndimage.gaussian_filter(img, s) for s in (2.0, 0.5, 2.0)]
    check_focus_variation(stack, stack_scores(stack), "stack")
    eight = (img * 255).astype(np.uint8)
    other = eight.copy()
    other[20:, 20:] = 0                          # differs only outside the region
    with pytest.raises(UserInputError, match="one grey level"):
        check_focus_variation([eight, other], stack_scores([eight, other], roi=(0, 0, 12, 12)), "s", roi=(0, 0, 12, 12))
    check_focus_variation([eight, other], stack_scores([eight, other]), "s")


def test_two_links_to_one_image_in_a_stack_folder_are_refused(tmp_path):
    import imageio.v3 as iio

    rng = np.random.default_rng(5)
    for k in range(3):
        iio.imwrite(tmp_path / f"img_{k}.png", (rng.random((16, 16)) * 255).astype(np.uint8))
    (tmp_path / "img_3.png").symlink_to("img_0.png")
    with pytest.raises(UserInputError, match=r"img_3.png: given twice as images of the focus stack \(the same file as .*img_0.png\)"):
        read_stack(tmp_path)
