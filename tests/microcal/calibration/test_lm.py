"""Levenberg-Marquardt: the true camera from a wrong start, the layouts of --fix and --rational."""
import numpy as np
import pytest

from microcal.calibration.lm import bundle_adjust, intrinsic_layout
from microcal.synth.camera import synthetic_views
from swarmfit.errors import UserInputError


def _views(**kw):
    views = synthetic_views(n_views=5, seed=11, noise_px=0.0, **kw)
    return views, [(v.rvec, v.tvec) for v in views], [v.object_points for v in views], [v.image_points for v in views]


def test_the_true_camera_from_a_start_without_distortion():
    views, poses, objects, images = _views()
    start = views[0].intrinsics.copy()
    start[4:], start[:2] = 0.0, start[:2] * 1.03
    out = bundle_adjust(start, poses, objects, images, intrinsic_layout(start))
    assert out.converged and np.abs(out.intrinsics - views[0].intrinsics).max() < 1e-6
    assert np.sqrt(out.cost / (54 * 5)) < 1e-6


def test_rational_terms_are_fitted_only_when_asked():
    truth = np.array([535.0, 538.0, 322.0, 244.0, -0.1, 0.05, 1e-3, -4e-4, 0.0, 0.2, 0.05, 0.0])
    views, poses, objects, images = _views(intrinsics=truth)
    start = truth.copy()
    start[4:] = 0.0
    rational = bundle_adjust(start, poses, objects, images, intrinsic_layout(start, rational=True))
    plain = bundle_adjust(start, poses, objects, images, intrinsic_layout(start))
    assert rational.cost < 1e-10 < plain.cost and np.all(plain.intrinsics[9:] == 0)


def test_fix_holds_what_it_names():
    layout = intrinsic_layout(np.array([500.0, 400.0] + [0.0] * 10), fix=["aspect", "principal-point", "tangential"])
    assert layout.names == ("fy", "k1", "k2", "k3")
    assert set(layout.fixed) == {"cx", "cy", "p1", "p2", "k4", "k5", "k6", "fx/fy"}
    assert layout.T[0, 0] == pytest.approx(1.25)   # fx moves with fy at the start's ratio
    with pytest.raises(UserInputError, match="unknown skew"):
        intrinsic_layout(np.ones(12), fix=["skew"])


def test_a_start_behind_the_camera_is_refused():
    views, poses, objects, images = _views()
    poses[0] = (poses[0][0], -poses[0][1])
    with pytest.raises(ValueError, match="not physical"):
        bundle_adjust(views[0].intrinsics, poses, objects, images, intrinsic_layout(views[0].intrinsics))


def test_the_block_solve_is_the_dense_solve():
    from microcal.calibration.lm import _dense_jacobian, _evaluate, _Normal, _Points
    from microcal.calibration.pinhole import as_rotation

    views, poses, objects, images = _views()
    start = views[0].intrinsics.copy()
    start[4], start[:2] = 0.02, start[:2] * 1.01
    layout = intrinsic_layout(start, fix=["aspect"])
    points = _Points.of([np.asarray(o, float) for o in objects], images)
    state = _evaluate(start, np.stack([as_rotation(r) for r, _ in poses]), np.stack([t for _, t in poses]),
                      points, layout)
    J = _dense_jacobian(state, points)
    normal = _Normal.of(state, points)
    A, g = J.T @ J, J.T @ state.r
    d = normal.scales()
    np.testing.assert_allclose(normal.gradient, g, rtol=1e-10, atol=1e-9)
    for mu in (1e-7, 1e-2, 10.0):
        dense = np.linalg.solve(A + mu * np.diag(d), -g)
        np.testing.assert_allclose(normal.solve(mu, d), dense, rtol=1e-7, atol=1e-10 * np.abs(dense).max())


def test_a_warm_start_reaches_the_optimum_of_a_cold_one():
    views = synthetic_views(n_views=6, seed=4, noise_px=0.3)
    poses = [(v.rvec, v.tvec) for v in views]
    objects, images = [v.object_points for v in views], [v.image_points for v in views]
    start = views[0].intrinsics.copy()
    start[4:], start[:2] = 0.0, start[:2] * 1.03
    cold = bundle_adjust(start, poses, objects, images, intrinsic_layout(start))
    warm = bundle_adjust(cold.intrinsics, cold.poses[1:], objects[1:], images[1:], intrinsic_layout(start),
                         damping=1e-7)
    again = bundle_adjust(start, poses[1:], objects[1:], images[1:], intrinsic_layout(start))
    assert warm.converged and warm.n_iter < again.n_iter
    assert abs(warm.cost / again.cost - 1) < 1e-9
    np.testing.assert_allclose(warm.intrinsics[:4], again.intrinsics[:4], rtol=1e-7)
