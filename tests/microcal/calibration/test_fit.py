"""fit_camera on synthetic views with known truth and on the opencv-doc photos against cv2.calibrateCamera."""
import numpy as np
import pytest

from microcal.calibration.fit import check_views, fit_camera, fit_pose, leave_one_view_out, repeat_camera
from microcal.calibration.targets import detect_target, read_view
from microcal.synth.camera import synthetic_views
from swarmfit.errors import UserInputError


def _split(views):
    return [v.object_points for v in views], [v.image_points for v in views]


@pytest.fixture(scope="module")
def photos(opencv_chessboards):
    dets = [detect_target(read_view(f), "chessboard", 6, 9) for f in opencv_chessboards]
    assert all(d is not None for d in dets)
    return [d.object_points for d in dets], [d.image_points for d in dets]


def test_the_truth_lies_within_the_standard_errors():
    views = synthetic_views(n_views=8, seed=21, noise_px=0.2)
    fit = fit_camera(*_split(views), views[0].size)
    se = fit.standard_errors
    z = [(fit.intrinsics_dict()[n] - views[0].intrinsics[i]) / se[n] for i, n in enumerate(("fx", "fy", "cx", "cy"))]
    assert np.all(np.abs(z) < 4), z
    # 0.2 px per coordinate: the rms distance is about 0.2 sqrt(2) sqrt((2 n - p) / 2 n) = 0.27 px
    assert 0.24 < fit.rms_px < 0.30
    assert "k4" not in se


def test_held_intrinsics_have_no_standard_error_and_keep_their_value():
    views = synthetic_views(n_views=4, seed=22, noise_px=0.1)
    fit = fit_camera(*_split(views), views[0].size, fix=["principal-point", "tangential"])
    assert fit.standard_errors["cx"] is None and fit.standard_errors["p1"] is None
    assert fit.intrinsics[2:4].tolist() == [319.5, 239.5] and fit.intrinsics[6:8].tolist() == [0.0, 0.0]


def test_leave_one_view_out_is_above_the_fitted_error():
    views = synthetic_views(n_views=5, seed=23, noise_px=0.3)
    objects, images = _split(views)
    fit = fit_camera(objects, images, views[0].size)
    lovo = leave_one_view_out(fit, objects, images)
    assert lovo.shape == (5,) and np.all(lovo > fit.view_rms_px * 0.99)
    assert np.all(np.isnan(leave_one_view_out(fit_camera(objects[:2], images[:2], (640, 480)),
                                              objects[:2], images[:2])))


def test_pose_of_a_view_for_a_known_camera():
    v = synthetic_views(n_views=1, seed=24, noise_px=0.0)[0]
    rvec, tvec, res = fit_pose(v.intrinsics, v.object_points, v.image_points)
    assert np.allclose(rvec, v.rvec, atol=1e-7) and np.abs(res).max() < 1e-6


def test_repeated_runs_from_seeded_starts_reach_one_optimum():
    views = synthetic_views(n_views=4, seed=25)
    fits = repeat_camera(*_split(views), (640, 480), runs=3, seed=7)
    assert len({f.seed for f in fits}) == 3
    assert np.ptp([f.rms_px for f in fits]) < 1e-9 and np.ptp([f.intrinsics[0] for f in fits]) < 1e-5
    again = repeat_camera(*_split(views), (640, 480), runs=3, seed=7)
    assert [f.seed for f in again] == [f.seed for f in fits]
    with pytest.raises(UserInputError, match="runs"):
        repeat_camera(*_split(views), (640, 480), runs=0)


@pytest.mark.parametrize("objects, images, message", [
    ([np.zeros((5, 3))], [np.zeros((4, 2))], r"views\[0\]: 5 target points for 4 image points"),
    ([np.zeros((3, 3))], [np.zeros((3, 2))], r"views\[0\]: 3 points; a view needs at least 4"),
    ([np.full((4, 3), np.nan)], [np.zeros((4, 2))], r"views\[0\]: non-finite"),
    ([], [], "views: 0 target point sets"),
])
def test_bad_views_are_one_line_naming_the_view(objects, images, message):
    with pytest.raises(UserInputError, match=message):
        check_views(objects, images)


def test_the_photos_calibrate_as_opencv_does(photos):
    cv2 = pytest.importorskip("cv2")
    objects, images = photos
    fit = fit_camera(objects, images, (640, 480))
    rms, K, dist, _, _ = cv2.calibrateCamera([o.astype(np.float32) for o in objects],
                                             [q.astype(np.float32) for q in images], (640, 480), None, None)
    assert fit.rms_px <= 1.0001 * rms
    assert np.abs(fit.camera_matrix - K).max() < 0.05 and np.abs(fit.dist_coeffs - dist.ravel()).max() < 1e-3
    assert fit.converged and 0.15 < fit.rms_px < 0.25


def test_one_photo_alone_fits_as_well_as_opencv(photos):
    cv2 = pytest.importorskip("cv2")
    (o, *_), (q, *_) = photos
    fit = fit_camera([o], [q], (640, 480))
    rms = cv2.calibrateCamera([o.astype(np.float32)], [q.astype(np.float32)], (640, 480), None, None)[0]
    assert fit.rms_px <= 1.01 * rms
