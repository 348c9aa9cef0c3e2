"""The pinhole model: OpenCV's projection, the analytic Jacobian against finite differences."""
import numpy as np
import pytest

from microcal.calibration.pinhole import (
    as_rotation,
    camera_matrix,
    dist_coeffs,
    project,
    project_jacobian,
    rodrigues,
    rotation_vector,
)

CAMERA = np.array([520.0, 530.0, 320.0, 240.0, -0.3, 0.1, 1e-3, -2e-3, 0.05, 0.01, 0.02, 0.003])
RVEC, TVEC = np.array([0.2, -0.1, 0.3]), np.array([-0.1, 0.05, 0.8])
POINTS = np.random.default_rng(0).uniform(-0.2, 0.2, (12, 2))


def test_projection_is_opencvs():
    cv2 = pytest.importorskip("cv2")
    ours = project(CAMERA, RVEC, TVEC, POINTS)
    theirs = cv2.projectPoints(np.column_stack([POINTS, np.zeros(len(POINTS))]), RVEC, TVEC,
                               camera_matrix(CAMERA), dist_coeffs(CAMERA, rational=True))[0][:, 0]
    assert np.abs(ours - theirs).max() < 1e-9


def test_intrinsic_jacobian_matches_finite_differences():
    _, Ji, _ = project_jacobian(CAMERA, RVEC, TVEC, POINTS)
    for j in range(12):
        h = 1e-6 * max(1.0, abs(CAMERA[j]))
        d = np.zeros(12)
        d[j] = h
        fd = (project(CAMERA + d, RVEC, TVEC, POINTS) - project(CAMERA - d, RVEC, TVEC, POINTS)) / (2 * h)
        assert np.allclose(Ji[:, :, j], fd, rtol=1e-5, atol=1e-5), j


def test_pose_jacobian_is_a_left_rotation_and_the_translation():
    _, _, Jp = project_jacobian(CAMERA, RVEC, TVEC, POINTS)
    R, h = rodrigues(RVEC), 1e-6
    for j in range(6):
        d = np.zeros(6)
        d[j] = h
        plus = project(CAMERA, rodrigues(d[:3]) @ R, TVEC + d[3:], POINTS)
        minus = project(CAMERA, rodrigues(-d[:3]) @ R, TVEC - d[3:], POINTS)
        assert np.allclose(Jp[:, :, j], (plus - minus) / (2 * h), rtol=1e-5, atol=1e-4), j


def test_per_point_rotations_give_the_same_projection():
    R = np.repeat(rodrigues(RVEC)[None], len(POINTS), 0)
    uv = project_jacobian(CAMERA, R, np.repeat(TVEC[None], len(POINTS), 0), POINTS)[0]
    assert np.allclose(uv, project(CAMERA, RVEC, TVEC, POINTS))


@pytest.mark.parametrize("v", [[0.1, -2.0, 0.3], [np.pi - 1e-9, 0, 0], [0, 0, 1e-10], [3.1, 0.2, -0.1], [0, 0, 0]])
def test_rotation_vector_inverts_rodrigues(v):
    v = np.array(v, dtype=float)
    assert np.allclose(rotation_vector(rodrigues(v)), v, atol=1e-9)
    assert np.allclose(as_rotation(rodrigues(v)), rodrigues(v))
