"""Zhang's closed form: exact homographies and intrinsics on noise-free views."""
import numpy as np
import pytest

from microcal.calibration.zhang import homography, intrinsics_from_homographies, pose_from_homography, zhang_start
from microcal.synth.camera import synthetic_views
from swarmfit.errors import UserInputError


def test_homography_maps_the_plane_exactly():
    H = np.array([[1.2, 0.1, 30.0], [-0.05, 0.9, 12.0], [1e-3, -2e-3, 1.0]])
    plane = np.random.default_rng(1).uniform(-5, 5, (20, 2))
    image = np.column_stack([plane, np.ones(20)]) @ H.T
    image = image[:, :2] / image[:, 2:]
    assert np.allclose(homography(plane, image), H, atol=1e-9)


def test_zhang_recovers_a_distortion_free_camera_and_its_poses():
    views = synthetic_views(n_views=5, seed=3, noise_px=0.0, distortion=False)
    K, poses = zhang_start([v.object_points for v in views], [v.image_points for v in views], views[0].size)
    truth = views[0].intrinsics
    assert np.allclose([K[0, 0], K[1, 1], K[0, 2], K[1, 2]], truth[:4], rtol=1e-6)
    for (rvec, tvec), v in zip(poses, views):
        assert np.allclose(rvec, v.rvec, atol=1e-6) and np.allclose(tvec, v.tvec, rtol=1e-6)


def test_one_view_holds_the_principal_point_at_the_centre():
    views = synthetic_views(n_views=1, seed=4, noise_px=0.0, distortion=False,
                            intrinsics=[500.0, 500.0, 319.5, 239.5] + [0.0] * 8)
    H = homography(views[0].object_points[:, :2], views[0].image_points)
    K = intrinsics_from_homographies([H], (640, 480))
    assert np.allclose(np.diag(K)[:2], 500.0, rtol=1e-6) and np.allclose(K[:2, 2], [319.5, 239.5])


def test_pose_is_in_front_of_the_camera():
    K = np.diag([500.0, 500.0, 1.0])
    rvec, tvec = pose_from_homography(K, -(K @ np.column_stack([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 3.0]])))
    assert tvec[2] > 0


def test_face_on_views_alone_are_refused():
    plane = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0], [0.5, 0.5]])
    with pytest.raises(UserInputError, match="face-on"):
        zhang_start([plane], [plane * 100 + 50], (640, 480))
