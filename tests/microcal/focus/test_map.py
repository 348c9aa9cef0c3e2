import numpy as np
import pytest
import tifffile
from scipy import ndimage

from microcal.choices import FOCUS_MEASURES
from microcal.focus.map import MAP_DEFAULT_MEASURE, focus_map, focus_map_file, iter_stack, pixel_focus
from microcal.images import write_raw
from microcal.synth.focus import natural_image, render_depth_stack
from swarmfit.errors import UserInputError


def _photo(name="brick", size=96):
    from skimage import data, transform

    return transform.resize(getattr(data, name)() / 255.0, (size, size), anti_aliasing=True)


def _blocks(size=96):
    """Four blocks at known sub-step depths."""
    depth = np.empty((size, size))
    h = size // 2
    depth[:h, :h], depth[:h, h:], depth[h:, :h], depth[h:, h:] = 2.3, 4.6, 6.8, 8.2
    return depth


def _block_errors(depth_map, truth, margin=8):
    h = truth.shape[0] // 2
    errs = []
    for ys in (slice(margin, h - margin), slice(h + margin, -margin)):
        for xs in (slice(margin, h - margin), slice(h + margin, -margin)):
            errs.append(abs(float(np.median(depth_map[ys, xs])) - float(truth[ys, xs][0, 0])))
    return np.array(errs)


@pytest.mark.parametrize("photo", ["brick", "gravel"])
def test_the_default_map_finds_every_blocks_depth_on_a_real_photo(photo):
    truth = _blocks()
    fm = focus_map(render_depth_stack(_photo(photo), truth, 11, seed=3))
    assert fm.measure == MAP_DEFAULT_MEASURE
    assert _block_errors(fm.depth, truth).max() < 0.25


def test_a_smooth_depth_ramp_is_followed_between_steps():
    truth = np.tile(np.linspace(2.0, 8.0, 96), (96, 1))
    fm = focus_map(render_depth_stack(_photo("gravel"), truth, 11, seed=4), window=9)
    inner = (slice(10, -10), slice(10, -10))
    assert np.median(np.abs(fm.depth[inner] - truth[inner])) < 0.3
    assert len(np.unique(np.round(fm.depth[inner], 1))) > 20    # sub-step values, not whole indices


def test_all_in_focus_is_sharper_than_every_frame_and_keeps_colour():
    from skimage import data, transform

    scene = transform.resize(data.astronaut()[100:300, 150:350] / 255.0, (80, 80, 3), anti_aliasing=True)
    truth = np.full((80, 80), 2.0)
    truth[:, 40:] = 6.0
    stack = render_depth_stack(scene, truth, 9, seed=5)
    fm = focus_map(stack, window=7)
    assert fm.all_in_focus.shape == (80, 80, 3)
    sharp = pixel_focus(fm.all_in_focus.mean(axis=2) / 255.0).mean()
    assert all(sharp > pixel_focus(f.mean(axis=2) / 255.0).mean() for f in stack)


def test_confidence_is_low_where_there_is_no_texture():
    scene = _photo("brick", 64)
    scene[:, :32] = 0.5                             # flat half: no focus to judge
    stack = render_depth_stack(scene, np.full((64, 64), 4.0), 9, seed=6)
    conf = focus_map(stack).confidence                # seeds 0-3: 0.73-0.74 textured, 0.22-0.25 flat
    assert np.median(conf[:, 40:]) > 2.5 * np.median(conf[:, :24])


def test_streaming_matches_a_volume_held_in_memory():
    """The three-score tracker gives the argmax and Gaussian peak of the full focus volume."""
    stack = render_depth_stack(natural_image(48), np.tile(np.linspace(1, 6, 48), (48, 1)), 8, seed=7)
    vol = np.stack([pixel_focus(f / 255.0, "tenengrad", 7).astype(float) for f in stack])
    i = np.clip(vol.argmax(0), 1, len(stack) - 2)
    a, b, c = (np.log(np.take_along_axis(vol, (i + d)[None], 0)[0]) for d in (-1, 0, 1))
    expected = np.where(vol.argmax(0) == i, i + np.clip(0.5 * (a - c) / (a - 2 * b + c), -0.5, 0.5), vol.argmax(0))
    got = focus_map(iter(stack), "tenengrad", 7).depth
    assert np.allclose(got, expected, atol=1e-3)


@pytest.mark.parametrize("measure", FOCUS_MEASURES)
def test_every_measure_prefers_the_sharp_image(measure):
    rng = np.random.default_rng(0)
    sharp = ndimage.gaussian_filter(rng.random((32, 32)), 0.7) + 0.2
    blurred = ndimage.gaussian_filter(sharp, 2.5)
    assert pixel_focus(sharp, measure, 7)[4:-4, 4:-4].mean() > pixel_focus(blurred, measure, 7)[4:-4, 4:-4].mean()


def test_a_folder_and_a_tiff_give_the_same_map(tmp_path):
    stack = render_depth_stack(natural_image(32), np.full((32, 32), 3.3), 6, seed=8)
    (tmp_path / "dir").mkdir()
    for k, f in enumerate(stack):
        write_raw(tmp_path / "dir" / f"z{k:02d}.png", f)
    tifffile.imwrite(tmp_path / "s.tif", np.stack(stack))
    a, b = focus_map_file(tmp_path / "dir"), focus_map_file(tmp_path / "s.tif")
    assert np.array_equal(a.depth, b.depth) and a.files[0] == "z00.png" and b.files[0] == "s.tif[0]"


def test_bad_stacks_and_settings_are_refused(tmp_path):
    with pytest.raises(UserInputError, match="at least two"):
        focus_map([np.zeros((8, 8))])
    with pytest.raises(UserInputError, match="different sizes"):
        focus_map([np.zeros((8, 8)), np.zeros((8, 9))], names=["a.png", "b.png"])
    with pytest.raises(UserInputError, match="window"):
        focus_map([np.zeros((8, 8))] * 2, window=4)
    with pytest.raises(UserInputError, match="measure"):
        pixel_focus(np.zeros((8, 8)), "sharpness")
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserInputError, match="empty focus stack"):
        iter_stack(tmp_path / "empty")
