"""The paper's model on calibration views (microcal.calibration.paper)."""
import numpy as np
import pytest

from microcal.calibration.paper import fit_paper, paper_leave_one_view_out, similar_reference
from microcal.distortion.fit import fit_distortion
from microcal.synth.camera import synthetic_views


def test_similar_reference_is_the_least_squares_similarity():
    rng = np.random.default_rng(0)
    plane = rng.uniform(0, 10, (20, 2))
    th, s, t = 0.3, 4.0, np.array([50.0, 60.0])
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    image = s * plane @ R.T + t
    assert np.allclose(similar_reference(plane, image), image)


def test_one_view_is_microcal_distortions_fit():
    """One view: the same optimum as ``fit_distortion`` on the same reference."""
    v = synthetic_views(n_views=1, seed=3, noise_px=0.1)[0]
    fit = fit_paper([v.object_points], [v.image_points], (640, 480))
    alone = fit_distortion(v.image_points, fit.references[0], (640, 480))
    assert fit.lens.loss == pytest.approx(alone.loss, rel=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_pinhole_views_fit_to_about_the_noise(seed):
    """Views of a pinhole camera with Brown-Conrady distortion and 0.1 px noise: the paper's model
    (radial about a centre, then a homography per view) reaches about the noise in image pixels,
    and leaving a view out costs little."""
    vs = synthetic_views(n_views=5, seed=20 + seed, noise_px=0.1)
    fit = fit_paper([v.object_points for v in vs], [v.image_points for v in vs], (640, 480))
    assert 0.05 < fit.rms_px < 0.2
    lovo = paper_leave_one_view_out(fit, [v.image_points for v in vs])
    assert np.all(lovo >= fit.view_rms_px * (1 - 1e-6)) and np.all(lovo < 2 * fit.view_rms_px + 0.05)


def test_a_folding_lens_is_a_warning_of_the_result():
    from microcal.calibration.paper import paper_json

    vs = synthetic_views(n_views=3, seed=2, noise_px=0.1)
    fit = fit_paper([v.object_points for v in vs], [v.image_points for v in vs], (640, 480))
    fit.lens.lens[:4] = [0.05, 0.0, 0.0, 0.0]   # monotonic everywhere
    assert paper_json(fit, [])["warnings"] == []
    fit.lens.lens[0] = -0.8                     # d(R S)/dR = 1 - 2.4 s: zero at 0.65 of the normalising radius
    (warning,) = paper_json(fit, [])["warnings"]
    assert "folds over" in warning and "\n" not in warning
