import numpy as np
import pytest
from scipy import ndimage

from microcal.synth.focus import natural_image, render_depth_stack, render_stack


def test_a_constant_depth_is_the_one_depth_stack():
    depth = np.full((32, 32), 2.6)
    a = render_depth_stack(natural_image(32), depth, 5, seed=0)
    b = render_stack(5, 2.6, seed=0, size=32)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_each_pixel_is_blurred_by_its_own_depth():
    scene = natural_image(48)
    depth = np.tile(np.linspace(0.0, 6.0, 48), (48, 1))        # 48 distinct depths: exact levels
    frame = render_depth_stack(scene, depth, 1, seed=0, noise=0.0, bit_depth=16)[0] / 65535.0
    for col in (5, 24, 40):
        sigma = np.hypot(0.5, 0.6 * (0 - depth[0, col]))
        expected = ndimage.gaussian_filter(scene, sigma, mode="reflect")[:, col]
        assert np.allclose(frame[:, col], expected, atol=2e-5)


def test_a_smooth_map_is_blended_between_levels_and_a_bad_shape_refused():
    depth = np.add.outer(np.linspace(0, 3, 40), np.linspace(0, 3, 40))  # more than 48 levels
    frames = render_depth_stack(natural_image(40), depth, 3, seed=1)
    assert len(frames) == 3 and frames[0].dtype == np.uint8
    with pytest.raises(ValueError, match="depth"):
        render_depth_stack(natural_image(40), depth[:10], 3)
