"""One view fitted with the paper's model on the image-pixel error, and with decentring terms
added: the evidence of why ``--model paper`` stays above OpenCV's one-view RMS on some views.

BEYOND THE PAPER. The microscope paper's model (:mod:`microcal.distortion.model`: radial
k1..k4 about an optical centre, then a homography; Ryan et al. 2022, section 6) is fitted by
``--model paper`` on the paper's loss (equation 21, in the corrected frame) and compared in image
pixels. This module separates what limits it:

* :func:`fit_image_error` fits the *same* 14 free parameters (``h33 = 1``) on the image-pixel
  error that the comparison measures, from the paper fit's optimum and from seeded random
  starts, so an optimiser that stops short or a loss in another frame shows up as a lower RMS;
* with ``tangential=True`` the correction also has Brown's decentring terms (Brown 1966) in the
  paper's normalised radius ``r = R / rho``: with ``x, y = (p - c) / rho`` and ``s = x^2 + y^2``::

      u = c + rho (x S + 2 p1 x y + p2 (s + 2 x^2),  y S + p1 (s + 2 y^2) + 2 p2 x y)

  which the paper does not have (16 parameters). Nothing else in microcal uses it.

The image of a reference point is found by inverting the homography exactly and the lens
correction by Newton steps with its analytic 2x2 Jacobian.

Examples
--------
>>> from microcal.synth.camera import synthetic_views
>>> v = synthetic_views(n_views=1, seed=2, noise_px=0.1)[0]
>>> fit = fit_image_error(v.object_points, v.image_points, (640, 480), n_starts=2, seed=0)
>>> bool(fit.rms_px < 0.3), fit.theta.shape
(True, (14,))
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..distortion.model import image_centre, norm_radius
from .paper import fit_paper

__all__ = ["ImageErrorFit", "correct", "image_of", "fit_image_error"]


def _lens(theta: np.ndarray, p: np.ndarray, z: np.ndarray, rho: float, jacobian: bool = False):
    """The lens correction ``u`` of points ``p`` (m, 2) and, with ``jacobian``, ``du/dp`` (m, 2, 2)."""
    k, c = theta[8:12], z + theta[12:14]
    p1, p2 = (theta[14], theta[15]) if len(theta) > 14 else (0.0, 0.0)
    x, y = (p[:, 0] - c[0]) / rho, (p[:, 1] - c[1]) / rho
    s = x * x + y * y
    S = 1.0 + s * (k[0] + s * (k[1] + s * (k[2] + s * k[3])))
    u = c + rho * np.column_stack([x * S + 2 * p1 * x * y + p2 * (s + 2 * x * x),
                                   y * S + p1 * (s + 2 * y * y) + 2 * p2 * x * y])
    if not jacobian:
        return u
    dS = k[0] + s * (2 * k[1] + s * (3 * k[2] + s * 4 * k[3]))
    J = np.empty((len(p), 2, 2))
    J[:, 0, 0] = S + 2 * x * x * dS + 2 * p1 * y + 6 * p2 * x
    J[:, 0, 1] = J[:, 1, 0] = 2 * x * y * dS + 2 * p1 * x + 2 * p2 * y
    J[:, 1, 1] = S + 2 * y * y * dS + 6 * p1 * y + 2 * p2 * x
    return u, J


def _homography(theta: np.ndarray) -> np.ndarray:
    return np.append(theta[:8], 1.0).reshape(3, 3)


def correct(theta: np.ndarray, points: np.ndarray, size: Sequence[int]) -> np.ndarray:
    """The corrected positions of detected ``points``: lens correction, then the homography.

    Parameters
    ----------
    theta : ndarray, shape (14,) or (16,)
        h11..h32 (``h33 = 1``), k1..k4, ox, oy (the paper's order without h33) and optionally
        p1, p2 (beyond the paper).
    points : ndarray, shape (m, 2)
    size : (int, int)

    Returns
    -------
    ndarray, shape (m, 2)

    Examples
    --------
    >>> theta = np.r_[1.0, 0, 0, 0, 1, 0, 0, 0, np.zeros(6)]
    >>> correct(theta, np.array([[10.0, 20.0]]), (640, 480)).tolist()
    [[10.0, 20.0]]
    """
    z, rho = image_centre(size), norm_radius(*size)
    u = _lens(np.asarray(theta, float), np.asarray(points, float), z, rho)
    v = np.column_stack([u - z, np.ones(len(u))]) @ _homography(theta).T
    return z + v[:, :2] / v[:, 2:3]


def image_of(theta: np.ndarray, reference: np.ndarray, size: Sequence[int], iterations: int = 30) -> np.ndarray:
    """The image points whose correction is ``reference`` (the inverse of :func:`correct`).

    Parameters
    ----------
    theta : ndarray, shape (14,) or (16,)
    reference : ndarray, shape (m, 2)
    size : (int, int)
    iterations : int
        Newton steps at most (they stop once no point moves by 1e-10 px).

    Returns
    -------
    ndarray, shape (m, 2)

    Examples
    --------
    >>> theta = np.r_[1.0, 0, 0, 0, 1, 0, 0, 0, 0.05, 0, 0, 0, 3.0, -2.0, 1e-3, 2e-3]
    >>> q = np.array([[100.0, 50.0], [600.0, 400.0]])
    >>> bool(np.allclose(correct(theta, image_of(theta, q, (640, 480)), (640, 480)), q))
    True
    """
    theta = np.asarray(theta, float)
    z, rho = image_centre(size), norm_radius(*size)
    w = np.linalg.solve(_homography(theta), np.column_stack([np.asarray(reference, float) - z,
                                                             np.ones(len(reference))]).T).T
    target = z + w[:, :2] / w[:, 2:3]
    p = target.copy()
    for _ in range(iterations):
        u, J = _lens(theta, p, z, rho, jacobian=True)
        step = np.linalg.solve(J, (u - target)[:, :, None])[:, :, 0]
        p = p - step
        if not np.all(np.isfinite(p)) or np.abs(step).max() < 1e-10:
            break
    return p


@dataclass
class ImageErrorFit:
    """:func:`fit_image_error`'s outcome.

    Attributes
    ----------
    theta : ndarray, shape (14,) or (16,)
        The best fit (:func:`correct`'s order).
    rms_px : float
        Its image-pixel RMS (the comparison's error).
    paper_rms_px : float
        The paper fit's image-pixel RMS (``--model paper``, the paper's loss).
    from_paper_rms_px : float
        The image-pixel fit started at the paper fit's optimum.
    start_rms_px : ndarray, shape (n_starts,)
        Every start's final RMS (NaN where a start failed).
    gradient : float
        Largest ``|J^T r|`` at the best fit, relative to its ``|J| |r|``.
    """

    theta: np.ndarray
    rms_px: float
    paper_rms_px: float
    from_paper_rms_px: float
    start_rms_px: np.ndarray
    gradient: float


def _rms(theta, reference, detected, size) -> float:
    e = image_of(theta, reference, size) - detected
    return float(np.sqrt(np.mean((e ** 2).sum(1))))


def fit_image_error(object_points: np.ndarray, image_points: np.ndarray, image_size: Sequence[int], *,
                    tangential: bool = False, n_starts: int = 10, seed: int = 0) -> ImageErrorFit:
    """Fit one view's image-pixel error with the paper's model (or it plus p1, p2).

    The first start is the paper fit's optimum (:func:`microcal.calibration.paper.fit_paper`, with
    ``p1 = p2 = 0``); with ``tangential`` the second is the 16 parameters fitted on the paper's
    loss from there; the others move the first's k1..k4 and centre at random (seeded), the
    homography kept. Each start runs ``scipy.optimize.least_squares`` (Levenberg-Marquardt, a 2-point
    Jacobian).

    Parameters
    ----------
    object_points : ndarray, shape (m, 2) or (m, 3)
    image_points : ndarray, shape (m, 2)
    image_size : (int, int)
    tangential : bool
        Add the decentring terms p1, p2 (beyond the paper).
    n_starts : int
        Starts, the paper fit's optimum included.
    seed : int
        Seed of the random starts.

    Returns
    -------
    ImageErrorFit
    """
    from scipy.optimize import least_squares

    q = np.asarray(image_points, float)
    size = (int(image_size[0]), int(image_size[1]))
    paper = fit_paper([object_points], [q], size)
    ref = paper.references[0]
    x = paper.lens.view_params(0)
    base = np.r_[x[:8], x[9:15], np.zeros(2 if tangential else 0)]

    def residuals(theta):
        r = (image_of(theta, ref, size) - q).ravel()
        return np.where(np.isfinite(r), r, 1e6)

    starts = [base]
    if tangential:                  # p1, p2 on the paper's loss first: a start near the image-error optimum
        starts.append(least_squares(lambda t: (correct(t, q, size) - ref).ravel(), base, method="lm",
                                    x_scale="jac").x)
    rng = np.random.default_rng(seed)
    finals, best = np.full(n_starts, np.nan), None
    for s in range(n_starts):
        theta0 = starts[s].copy() if s < len(starts) else base.copy()
        if s >= len(starts):
            theta0[8:12] += rng.normal(0.0, [0.1, 0.05, 0.02, 0.01])
            theta0[12:14] += rng.normal(0.0, 20.0, 2)
        try:
            res = least_squares(residuals, theta0, method="lm", x_scale="jac", ftol=1e-14, xtol=1e-14, gtol=1e-14)
        except (ValueError, np.linalg.LinAlgError):
            continue
        finals[s] = np.sqrt(2 * res.cost / len(q))
        if best is None or res.cost < best.cost:
            best = res
    g = np.abs(best.jac.T @ best.fun).max() / max(np.linalg.norm(best.jac) * np.linalg.norm(best.fun), 1e-300)
    return ImageErrorFit(best.x, _rms(best.x, ref, q, size), paper.rms_px, float(finals[0]), finals, float(g))
