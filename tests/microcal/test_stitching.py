"""Stitching (microcal.stitching): real photographs reassembled at their exact offsets."""
from dataclasses import replace

import numpy as np
import pytest

from microcal.stitching import PairOffset, place, place_robust, stitch
from microcal.synth.matching import grid_case, photo, tiles_case
from swarmfit.errors import UserInputError


@pytest.mark.parametrize("name,n,seed", [("coffee", 2, 0), ("coffee", 3, 1), ("rocket", 3, 2),
                                         ("astronaut", 3, 3)])
def test_tiles_are_placed_at_their_exact_offsets(name, n, seed):
    tiles, truth = tiles_case(name, n=n, seed=seed)
    result = stitch(tiles)
    assert [(o.x, o.y) for o in result.offsets] == truth
    assert max(abs(t.x - x) + abs(t.y - y) for t, (x, y) in zip(result.tiles, truth)) < 0.05
    assert result.residual_px < 0.05
    # the mosaic reproduces the photograph wherever a tile covers it (each tile resampled by its
    # few-thousandths-of-a-pixel fraction: a difference of at most a few 8-bit levels)
    for tile, (x, y) in zip(tiles, truth):
        np.testing.assert_allclose(result.mosaic[y:y + tile.shape[0], x:x + tile.shape[1]], tile, atol=0.02)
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
    assert positions[1, 0] in (10, 11) and positions[2, 0] in (20, 21)
    assert 0.2 < residual < 1.0    # no pair can be singled out in one loop: the misfit is shared


def _grid_errors(result, truth):
    """Per-tile position errors (px) with the common translation removed (the gauge)."""
    est = np.array([(t.x, t.y) for t in result.tiles])
    err = (est - est.mean(axis=0)) - (truth - truth.mean(axis=0))
    return np.hypot(err[:, 0], err[:, 1])


@pytest.mark.parametrize("name,overlap,seed", [("camera", 0.1, 0), ("astronaut", 0.15, 1), ("camera", 0.2, 2),
                                               ("astronaut", 0.1, 3),
                                               ("astronaut", 0.15, 0)])  # a corner tile hangs on two edges
def test_a_three_by_three_grid_is_placed_to_a_tenth_of_a_pixel(name, overlap, seed):
    tiles, truth = grid_case(name, overlap=overlap, seed=seed)
    result = stitch(tiles, grid=(3, 3), overlap=overlap)
    d = _grid_errors(result, truth)
    # measured on 36 such grids (bench_match: six photographs, 10-20 %, two seeds): RMS at most
    # 0.048 px; the last case was 0.112 px before the refinement followed weak curvature along edges
    assert np.sqrt(np.mean(d ** 2)) <= 0.1 and d.max() <= 0.5
    assert len(result.pairs) == 12 and len(result.tiles) == 9
    assert all(t.residual_px < 0.5 for t in result.tiles)


def test_a_bad_pair_is_cut_from_the_placement():
    tiles, truth = grid_case("camera", overlap=0.15, seed=4)
    result = stitch(tiles, grid=(3, 3), overlap=0.15)
    pairs = list(result.pairs)
    pairs[5] = replace(pairs[5], dx=pairs[5].dx + 6.0)          # one pair 6 px off
    positions, residuals, weights = place_robust(9, pairs)
    assert weights[5] == 0.0 and residuals[5] > 5
    est = positions - positions.mean(axis=0)
    err = np.hypot(*((est - (truth - truth.mean(axis=0))).T))
    assert err.max() <= 0.1


def test_a_tile_without_detail_is_named_and_nothing_is_placed():
    tiles, _ = grid_case("camera", overlap=0.15, seed=5)
    tiles[4] = np.full_like(tiles[4], 0.5)                         # the centre tile: flat grey
    tiles[8] = np.random.default_rng(0).random(tiles[8].shape).astype(np.float32)   # noise: no match
    with pytest.raises(UserInputError, match="image 9: no overlap found"):
        stitch(tiles, grid=(3, 3), overlap=0.15)


def test_a_grid_that_does_not_fit_the_tiles_is_an_error():
    tiles, _ = grid_case("camera", overlap=0.15, seed=6)
    with pytest.raises(UserInputError, match=r"^grid: 2x4 needs 8 tiles, got 9"):
        stitch(tiles, grid=(2, 4), overlap=0.15)
    with pytest.raises(UserInputError, match="^overlap: expected a fraction"):
        stitch(tiles, grid=(3, 3), overlap=0.95)
    with pytest.raises(UserInputError, match="^overlap: needs --grid"):
        stitch(tiles, overlap=0.15)
