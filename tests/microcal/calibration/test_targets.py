"""Target detection: rendered chessboards with known corners, the opencv-doc photos, bad images."""
import numpy as np
import pytest

from microcal.calibration.targets import detect_target, find_targets, object_grid, read_view
from microcal.synth.camera import render_chessboard, synthetic_views
from swarmfit.errors import UserInputError


@pytest.fixture(scope="module")
def rendered():
    view = synthetic_views(n_views=1, seed=31, noise_px=0.0)[0]
    return view, render_chessboard(view, supersample=2, seed=31)


def test_rendered_corners_are_found_to_a_fraction_of_a_pixel(rendered):
    view, image = rendered
    det = detect_target(image, "chessboard", 6, 9)
    assert (det.rows, det.cols) == (6, 9) and det.image_points.shape == (54, 2)
    assert np.abs(det.image_points - view.exact).max() < 0.5
    assert np.sqrt(((det.image_points - view.exact) ** 2).sum(1).mean()) < 0.25


def test_the_grid_given_turned_finds_the_same_corners(rendered):
    view, image = rendered
    det = detect_target(image, "chessboard", 9, 6)
    assert det is not None and det.rows * det.cols == 54
    nearest = np.sqrt(((det.image_points[:, None] - view.exact[None]) ** 2).sum(-1)).min(1)
    assert nearest.max() < 0.5


def test_no_target_is_none():
    assert detect_target(np.full((120, 160), 200, np.uint8), "circles", 4, 5) is None


def test_asymmetric_grid_points():
    assert object_grid("asymmetric-circles", 3, 2, 2.0)[:, :2].tolist() == [[0, 0], [4, 0], [2, 2], [6, 2], [0, 4],
                                                                             [4, 4]]
    with pytest.raises(UserInputError, match="unknown 'ring'"):
        object_grid("ring", 2, 2)


def test_corrupt_missing_and_mismatched_images(tmp_path, rendered):
    cv2 = pytest.importorskip("cv2")
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8\xff\xe0 truncated")
    with pytest.raises(UserInputError, match="bad.jpg: not an image that can be read"):
        read_view(bad)
    with pytest.raises(UserInputError, match="nope.png: no such file"):
        read_view(tmp_path / "nope.png")
    _, image = rendered
    cv2.imwrite(str(tmp_path / "a.png"), image)
    cv2.imwrite(str(tmp_path / "b.png"), image[:400])
    with pytest.raises(UserInputError, match="b.png: image of 640x400 pixels, but .*a.png has 640x480"):
        find_targets([tmp_path / "a.png", tmp_path / "b.png"], "chessboard", 6, 9)


def test_every_opencv_photo_holds_its_chessboard(opencv_chessboards):
    records, size = find_targets(opencv_chessboards, "chessboard", 6, 9, square=25.0)
    assert size == (640, 480) and all(r.used for r in records)
    assert records[0].detection.object_points[1, 0] == 25.0


def test_the_papers_dot_chart_is_a_target():
    from microcal.synth.distortion import render_grid_image, synthetic_grid

    g = synthetic_grid(5, 7, 60.0, size=(640, 480), seed=0)
    det = detect_target(render_grid_image(g, seed=0), "dots", 5, 7, square=2.0)
    assert det.detector == "microcal.distortion.dots.detect_grid" and det.object_points[1, 0] == 2.0
    assert np.abs(det.image_points - g.exact).max() < 0.2
