"""Dot-grid detection and ordering (microcal.distortion.dots)."""
import numpy as np
import pytest

from microcal.distortion.dots import detect_dots, detect_grid, fit_reference_grid, order_grid, read_grey_image
from microcal.synth.distortion import render_grid_image, synthetic_grid
from swarmfit.errors import InputFileNotFound, UserInputError


@pytest.fixture(scope="module")
def chart():
    g = synthetic_grid(19, 19, 50.0, seed=21)
    return g, render_grid_image(g, seed=21)


def test_all_361_dots_of_a_rendered_1920x1080_chart_are_found_and_ordered(chart):
    g, image = chart
    assert image.shape == (1080, 1920)
    grid = detect_grid(image, 19, 19)
    err = np.hypot(*(grid.reshape(-1, 2) - g.exact).T)
    assert grid.shape == (19, 19, 2) and err.max() < 0.15 and err.mean() < 0.05


@pytest.mark.parametrize("k1, dark", [(0.2, True), (-0.2, False)])
def test_ordering_survives_strong_pincushion_and_barrel_and_light_dots(k1, dark):
    """k1 = +-0.2 is four times Table 10's range: corner dots move by ~40 px (an eighth of
    them by more than a third of the pitch), and the lattice still orders row by row."""
    g = synthetic_grid(13, 17, 50.0, size=(1280, 960), seed=22, k1=k1)
    image = render_grid_image(g, dark=dark, seed=22)
    grid = detect_grid(image, 13, 17)
    # every dot in its place (a wrong order would be off by a pitch); near the corners the
    # centroid of a strongly stretched dot differs from its distorted centre by a few tenths
    err = np.hypot(*(grid.reshape(-1, 2) - g.exact).T)
    assert err.max() < 0.5 and np.median(err) < 0.1


def test_rotated_chart_keeps_rows_along_y():
    g = synthetic_grid(9, 12, 70.0, size=(1280, 960), seed=23, noise_px=0.0)
    centre = g.reference.mean(0)
    a = np.deg2rad(20)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    pts = (g.exact - centre) @ R.T + centre
    grid = order_grid(np.random.default_rng(0).permutation(pts), 9, 12)
    assert np.allclose(grid.reshape(-1, 2), pts)


def test_fewer_dots_than_asked_is_an_error_saying_how_many(chart):
    _, image = chart
    with pytest.raises(UserInputError, match=r"found 361 dots, fewer than the 19x20 = 380"):
        detect_grid(image, 19, 20, source="chart.png")
    covered = image.copy()
    covered[:, :700] = 220                                    # hide the left columns
    with pytest.raises(UserInputError, match=r"chart.png: found \d+ dots") as exc:
        detect_grid(covered, 19, 19, source="chart.png")
    assert "\n" not in str(exc.value)


def test_wrong_grid_shape_is_an_error(chart):
    _, image = chart
    with pytest.raises(UserInputError, match="lattice of 19x19"):
        detect_grid(image, 17, 19)


def test_reference_grid_is_the_fitted_similarity():
    ii, jj = np.mgrid[0:4, 0:5]
    a = np.deg2rad(3)
    ideal = np.stack([jj, ii], -1).reshape(-1, 2) * 40.0
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    grid = (ideal @ R.T + [300.0, 200.0]).reshape(4, 5, 2)
    assert np.allclose(fit_reference_grid(grid), grid)
    fixed = fit_reference_grid(grid, pitch=20.0)
    assert np.hypot(*(fixed[0, 1] - fixed[0, 0])) == pytest.approx(20.0)


def test_blank_image_has_no_dots():
    assert detect_dots(np.full((50, 60), 128.0)).shape == (0, 2)


def test_unreadable_truncated_and_missing_images(tmp_path, chart):
    import imageio.v3 as iio

    _, image = chart
    good = tmp_path / "g.png"
    iio.imwrite(good, image)
    cut = tmp_path / "cut.png"
    cut.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 3])
    junk = tmp_path / "junk.png"
    junk.write_text("hello")
    for path in (cut, junk):
        with pytest.raises(UserInputError, match="unreadable or truncated image") as exc:
            read_grey_image(path)
        assert str(path) in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(InputFileNotFound):
        read_grey_image(tmp_path / "none.png")
    assert read_grey_image(good).shape == (1080, 1920)
