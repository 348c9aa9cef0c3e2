"""camera_posterior's mechanism on a small synthetic set (the coverage check is benchmarks/bench_calibration.py)."""
import numpy as np
import pytest

from microcal.calibration.fit import fit_camera
from microcal.calibration.posterior import camera_posterior, camera_problem
from microcal.synth.camera import synthetic_views
from swarmfit.errors import UserInputError


@pytest.fixture(scope="module")
def small():
    views = synthetic_views(n_views=3, seed=51, rows=4, cols=5, noise_px=0.2)
    objects, images = [v.object_points for v in views], [v.image_points for v in views]
    return fit_camera(objects, images, (640, 480), fix=["tangential", "k3"]), objects, images


def test_the_problem_reproduces_the_fits_residuals_for_every_walker(small):
    fit, objects, images = small
    problem, x_hat = camera_problem(fit, objects, images)
    assert problem.dim == 6 + 3 * 6 and problem.names[:2] == ["fx", "fy"]
    R = problem.batch_residuals(np.repeat(x_hat[None], 3, 0)) if hasattr(problem, "batch_residuals") else None
    r = problem.residuals(x_hat)
    assert np.allclose(r, np.concatenate([q.ravel() for q in fit.residuals]), atol=1e-9)
    assert R is None or np.allclose(R, r)
    assert np.all(problem.lower < x_hat) and np.all(x_hat < problem.upper)


def test_intervals_hold_the_fit_and_are_about_the_laplace_width(small):
    fit, objects, images = small
    post = camera_posterior(fit, objects, images, seed=2, max_time=None, max_steps=150)  # a few seconds: rough
    assert post.names == ("fx", "fy", "cx", "cy", "k1", "k2") and post.draws.shape[1] == 6
    se = fit.standard_errors
    for i, n in enumerate(post.names):
        lo, hi = post.intervals[n]
        assert lo < fit.intrinsics[i] < hi, n
        assert 0.3 < (hi - lo) / (2 * 1.645 * se[n]) < 3, n
    assert 0.1 < post.sigma_px < 0.35 and post.as_json()["level"] == 0.9


def test_level_must_be_a_probability(small):
    with pytest.raises(UserInputError, match="level"):
        camera_posterior(*small, level=1.5)
