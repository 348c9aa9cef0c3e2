"""The paper's model on the image-pixel error, and with decentring terms (beyond the paper)."""
import numpy as np

from microcal.calibration.beyond_paper import correct, fit_image_error, image_of


def _view(p1, p2, seed=0, noise=0.05):
    rng = np.random.default_rng(seed)
    X = np.stack(np.meshgrid(np.arange(9.0), np.arange(6.0)), -1).reshape(-1, 2) * 60 + [80, 90]
    theta = np.r_[1.0, 0.02, 3.0, -0.01, 0.98, -2.0, 2e-5, -1e-5, -0.25, 0.05, 0.0, 0.0, 6.0, -4.0, p1, p2]
    return X, image_of(theta, X, (640, 480)) + rng.normal(0, noise, X.shape), theta


def test_image_of_inverts_the_correction_with_decentring_terms():
    X, _, theta = _view(2e-3, -3e-3)
    q = image_of(theta, X, (640, 480))
    np.testing.assert_allclose(correct(theta, q, (640, 480)), X, atol=1e-8)


def test_decentring_terms_fit_what_the_paper_model_cannot():
    X, q, _ = _view(4e-3, -3e-3, noise=0.05)
    plain = fit_image_error(X, q, (640, 480), n_starts=2, seed=1)
    tang = fit_image_error(X, q, (640, 480), tangential=True, n_starts=2, seed=1)
    assert tang.rms_px < 0.07 < plain.rms_px            # noise 0.05 px per coordinate: 0.07 px RMS
    assert plain.rms_px <= plain.from_paper_rms_px + 1e-9 and plain.theta.shape == (14,)
    assert plain.from_paper_rms_px <= plain.paper_rms_px + 1e-6   # the image error is what it minimises


def test_without_decentring_both_reach_the_noise():
    X, q, _ = _view(0.0, 0.0, seed=2, noise=0.05)
    plain = fit_image_error(X, q, (640, 480), n_starts=1)
    assert plain.rms_px < 0.075 and np.isfinite(plain.start_rms_px).all()
