"""Stitching (microcal.stitching): real photographs reassembled at their exact offsets."""
import numpy as np
import pytest

from microcal.stitching import PairOffset, place, stitch
from microcal.synth.matching import photo, tiles_case
from swarmfit.errors import UserInputError


@pytest.mark.parametrize("name,n,seed", [("coffee", 2, 0), ("coffee", 3, 1), ("rocket", 3, 2),
                                         ("astronaut", 3, 3)])
def test_tiles_are_placed_at_their_exact_offsets(name, n, seed):
    tiles, truth = tiles_case(name, n=n, seed=seed)
    result = stitch(tiles)
    assert [(o.x, o.y) for o in result.offsets] == truth
    assert result.residual_px < 1e-6
    # the mosaic reproduces the photograph wherever a tile covers it
    for tile, (x, y) in zip(tiles, truth):
        np.testing.assert_allclose(result.mosaic[y:y + tile.shape[0], x:x + tile.shape[1]], tile, atol=1e-6)
    assert result.width == truth[-1][0] + tiles[-1].shape[1]
    assert result.mosaic.shape[2] == photo(name).shape[2]


def test_tiles_given_out_of_order_are_still_placed():
    tiles, truth = tiles_case("coffee", n=3, seed=4)
    order = [2, 0, 1]
    result = stitch([tiles[k] for k in order])
    got = [(o.x, o.y) for o in result.offsets]
    assert got == [truth[k] for k in order]


def test_grey_tiles_and_feathered_seams():
    tiles, truth = tiles_case("rocket", n=2, seed=5)
    grey = [t.mean(axis=2) for t in tiles]
    bright = [grey[0], np.clip(grey[1] * 1.1, 0, 1)]  # exposure differs: the seam is blended
    result = stitch(bright)
    assert [(o.x, o.y) for o in result.offsets] == truth
    x1 = truth[1][0]
    overlap = result.mosaic[truth[1][1]:truth[1][1] + 50, x1:tiles[0].shape[1]]
    ratio = overlap / np.maximum(grey[0][truth[1][1]:truth[1][1] + 50, x1:], 1e-3)
    # feathering: the left of the overlap follows tile 1, the right tile 2 (10 % brighter)
    assert np.median(ratio[:, :5]) < 1.03 and np.median(ratio[:, -5:]) > 1.07


def test_images_that_do_not_overlap_are_an_error_naming_them():
    rng = np.random.default_rng(0)
    a, b = rng.random((60, 80)), rng.random((60, 80))
    with pytest.raises(UserInputError, match="b.png: no overlap found"):
        stitch([a, b], names=["a.png", "b.png"])


def test_mixed_grey_and_colour_and_a_single_image_are_errors():
    with pytest.raises(UserInputError, match="grey image among colour"):
        stitch([np.zeros((10, 10, 3)), np.zeros((10, 10))], names=["a.png", "b.png"])
    with pytest.raises(UserInputError, match="at least two"):
        stitch([np.zeros((10, 10))])


def test_place_spreads_a_loop_that_does_not_close():
    pairs = [PairOffset(0, 1, 10, 0, 3, 1.0), PairOffset(1, 2, 10, 0, 3, 1.0), PairOffset(0, 2, 21, 0, 3, 1.0)]
    positions, residual = place(3, pairs)
    assert positions.tolist() == [[0, 0], [10, 0], [21, 0]] or positions[2, 0] in (20, 21)
    assert 0.2 < residual < 1.0
