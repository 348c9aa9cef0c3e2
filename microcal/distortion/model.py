"""Lens-distortion correction: the microscope paper's 15-parameter model and its fits.

The model (Ryan, Kuhn, Colreavy-Donnelly & Caraffini 2022, *Particle Swarm Optimisation in
Practice: Multiple Applications in a Digital Microscope System*, Appl. Sci. 12, 7827,
section 6, equations (11)-(20), Table 10) maps a point ``p`` detected in the distorted
image to its corrected position ``q``:

1. radial correction about the optical centre ``c = z + (ox, oy)`` (``z`` the image centre,
   ``((W - 1) / 2, (H - 1) / 2)`` with pixel centres at integer coordinates)::

       d = p - c,   r = |d| / rho,   u = c + d (1 + k1 r^2 + k2 r^4 + k3 r^6 + k4 r^8)

   with ``rho = 1100.1`` for a 1920x1080 image as in the paper and, for other sizes, 1100.1
   scaled by the ratio of the half-diagonals (:func:`norm_radius`, stated in the model file);
2. a homography ``H = [[h11, h12, h13], [h21, h22, h23], [h31, h32, h33]]`` acting on
   coordinates relative to the image centre: ``(a, b, w) = H (u - z, 1)``,
   ``q = z + (a, b) / w``. Centred coordinates make Table 10's ranges (h13, h23 within
   +-20 px, h11, h22 within 0.9..1.1) allow scaling and rotating the field about its centre.

A homography is defined up to scale, so ``h33`` is redundant: the least-squares fits
(``"lm"``, ``"lm-fd"``) and the posterior hold it at 1 (the corrected points are exactly
the same), while PSO and CMA-ES search all 15 parameters as the paper does.

Fits minimise the paper's loss (equation (21)): the sum over points of the squared distance
between corrected detected points and reference points.

The fits are in :mod:`microcal.distortion.fit`.

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid
>>> g = synthetic_grid(rows=5, cols=5, pitch=100.0, seed=0, noise_px=0.0)
>>> bool(np.abs(apply_model(g.params, g.detected, g.size) - g.reference).max() < 1e-9)
True
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.problem import Problem

__all__ = ["PARAM_NAMES", "TABLE10_BOUNDS", "LSQ_BOUNDS", "PAPER_SIZE", "PAPER_RADIUS", "norm_radius",
           "identity_params", "homography_start", "apply_model", "model_jacobian", "invert_model", "distortion_problem",
           "point_errors", "image_centre", "check_points", "fold_over"]

#: the 15 parameters, in the order of every parameter vector
PARAM_NAMES = ["h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32", "h33",
               "k1", "k2", "k3", "k4", "ox", "oy"]
#: the paper's Table 10 search space (initial ranges), one ``(low, high)`` per parameter
TABLE10_BOUNDS = np.array([
    (0.9, 1.1), (-0.3, 0.3), (-20.0, 20.0),
    (-0.3, 0.3), (0.9, 1.1), (-20.0, 20.0),
    (-5e-6, 5e-6), (-5e-6, 5e-6), (0.95, 1.05),
    (-0.05, 0.05), (-5e-4, 5e-4), (-5e-5, 5e-5), (-5e-6, 5e-6),
    (-5.0, 5.0), (-5.0, 5.0)])
#: where the least-squares fits' random starts are drawn (``repeat_distortion``): Table 10's ranges
#: widened tenfold about their centres. It is no bound of the fit: the least-squares fits are
#: unbounded (issue 20: a box there held k2-k4 and the perspective terms of real views on its faces;
#: the paper's ranges are initial values, "no bounds checking", section 6.3.3)
LSQ_BOUNDS = np.column_stack([TABLE10_BOUNDS.mean(1) - 5 * np.ptp(TABLE10_BOUNDS, 1),
                              TABLE10_BOUNDS.mean(1) + 5 * np.ptp(TABLE10_BOUNDS, 1)])
PAPER_SIZE = (1920, 1080)
PAPER_RADIUS = 1100.1
_H33 = PARAM_NAMES.index("h33")


def norm_radius(width: int, height: int) -> float:
    """The radius ``rho`` that normalises ``r = R / rho``: 1100.1 for 1920x1080 (the paper),
    scaled by the ratio of half-diagonals for other sizes.

    Parameters
    ----------
    width, height : int
        Image size in pixels.

    Returns
    -------
    float
        The normalising radius in pixels.

    Examples
    --------
    >>> norm_radius(1920, 1080), round(norm_radius(960, 540), 3)
    (1100.1, 550.05)
    """
    return PAPER_RADIUS * math.hypot(width, height) / math.hypot(*PAPER_SIZE)


def image_centre(size: Sequence[int]) -> np.ndarray:
    """``((W - 1) / 2, (H - 1) / 2)`` for ``size = (W, H)`` (pixel centres at integers).

    Parameters
    ----------
    size : (int, int)
        Image width and height in pixels.

    Returns
    -------
    ndarray, shape (2,)
        The centre ``(x, y)`` in pixels.
    """
    return np.array([(size[0] - 1) / 2.0, (size[1] - 1) / 2.0])


def identity_params() -> np.ndarray:
    """The parameter vector of the identity model (no correction).

    Returns
    -------
    ndarray, shape (15,)
        Zero radial terms and offsets, identity homography (in :data:`PARAM_NAMES` order).

    Examples
    --------
    >>> identity_params()[[0, 4, 8]].tolist()
    [1.0, 1.0, 1.0]
    """
    x = np.zeros(15)
    x[[0, 4, 8]] = 1.0
    return x


def homography_start(detected: np.ndarray, reference: np.ndarray, size: Sequence[int]) -> np.ndarray:
    """The closed-form start of the least-squares fits: no radial terms, centre at the image centre
    and the homography (normalised DLT, ``h33 = 1``) taking the detected points to the reference.

    A reference in other units or far from the detections (an ideal square grid in millimetres)
    needs it: from the identity the fit would first have to find that homography.

    Parameters
    ----------
    detected, reference : ndarray, shape (m, 2)
        At least 4 point pairs, pixels (the reference in any units).
    size : (int, int)
        Image width and height.

    Returns
    -------
    ndarray, shape (15,)
        In :data:`PARAM_NAMES` order.

    Examples
    --------
    >>> p = np.array([[0.0, 0], [100, 0], [100, 50], [0, 50], [50, 20]])
    >>> x = homography_start(p, 2 * p + 7, (101, 51))
    >>> bool(np.allclose(apply_model(x, p, (101, 51)), 2 * p + 7))
    True
    """
    from ..calibration.zhang import homography  # the normalised DLT

    z = image_centre(size)
    H = homography(np.asarray(detected, dtype=float) - z, np.asarray(reference, dtype=float) - z)
    x = identity_params()
    x[:9] = (H / H[2, 2]).ravel()
    return x


def _radial(P: np.ndarray, points: np.ndarray, size, rho: float):
    """Batched radial step on components: ``dx, dy, s = r^2, S`` (n, m) and ``ux, uy``."""
    z = image_centre(size)
    cx, cy = z[0] + P[:, 13:14], z[1] + P[:, 14:15]          # (n, 1)
    dx = points[:, 0] - cx                                   # (n, m)
    dy = points[:, 1] - cy
    s = (dx * dx + dy * dy) * (1.0 / rho ** 2)
    S = 1.0 + s * (P[:, 9:10] + s * (P[:, 10:11] + s * (P[:, 11:12] + s * P[:, 12:13])))
    return dx, dy, s, S, cx + dx * S, cy + dy * S


def _homography(P: np.ndarray, ux: np.ndarray, uy: np.ndarray, size):
    z = image_centre(size)
    vx, vy = ux - z[0], uy - z[1]
    a = P[:, 0:1] * vx + P[:, 1:2] * vy + P[:, 2:3]
    b = P[:, 3:4] * vx + P[:, 4:5] * vy + P[:, 5:6]
    w = P[:, 6:7] * vx + P[:, 7:8] * vy + P[:, 8:9]
    return vx, vy, a, b, w


def apply_model(params: np.ndarray, points: np.ndarray, size: Sequence[int],
                rho: float | None = None) -> np.ndarray:
    """Corrected positions of distorted ``points`` (the model of the module docstring).

    Parameters
    ----------
    params : ndarray, shape (15,) or (n, 15)
        One parameter vector or a batch (in :data:`PARAM_NAMES` order).
    points : ndarray, shape (m, 2)
        Points ``(x, y)`` in the distorted image, pixels.
    size : (int, int)
        Image ``(width, height)``.
    rho : float, optional
        Normalising radius (default :func:`norm_radius` of ``size``).

    Returns
    -------
    ndarray, shape (m, 2) or (n, m, 2)

    Examples
    --------
    >>> apply_model(identity_params(), np.array([[10.0, 20.0]]), (1920, 1080)).tolist()
    [[10.0, 20.0]]
    """
    qx, qy = _corrected_components(params, points, size, rho)
    q = np.stack([qx, qy], axis=-1)
    return q[0] if np.ndim(params) == 1 else q


def _corrected_components(params, points, size, rho=None):
    """``qx, qy`` of shape (n, m) for a batch of parameters."""
    P = np.atleast_2d(np.asarray(params, dtype=float))
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rho = norm_radius(*size) if rho is None else rho
    *_, ux, uy = _radial(P, pts, size, rho)
    _, _, a, b, w = _homography(P, ux, uy, size)
    z = image_centre(size)
    inv = 1.0 / w
    return z[0] + a * inv, z[1] + b * inv


def model_jacobian(params: np.ndarray, points: np.ndarray, size: Sequence[int],
                   rho: float | None = None) -> np.ndarray:
    """Analytic Jacobian of the corrected points with respect to the 15 parameters.

    Parameters
    ----------
    params : ndarray, shape (15,)
    points : ndarray, shape (m, 2)
    size : (int, int)
    rho : float, optional

    Returns
    -------
    ndarray, shape (2 m, 15)
        Rows ``x0, y0, x1, y1, ...``.

    Examples
    --------
    >>> J = model_jacobian(identity_params(), np.array([[0.0, 0.0]]), (1920, 1080))
    >>> J.shape, float(J[0, 2]), float(J[1, 5])
    ((2, 15), 1.0, 1.0)
    """
    x = np.asarray(params, dtype=float)[None, :]
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rho = norm_radius(*size) if rho is None else rho
    dx, dy, s, S, ux, uy = (t[0] for t in _radial(x, pts, size, rho))
    vx, vy, a, b, w = (t[0] for t in _homography(x, ux[None], uy[None], size))
    d = np.column_stack([dx, dy])
    h = x[0]
    qx, qy = a / w, b / w
    m = pts.shape[0]
    J = np.zeros((m, 2, 15))
    J[:, 0, 0], J[:, 0, 1], J[:, 0, 2] = vx / w, vy / w, 1.0 / w
    J[:, 1, 3], J[:, 1, 4], J[:, 1, 5] = vx / w, vy / w, 1.0 / w
    for row, q in ((0, qx), (1, qy)):
        J[:, row, 6], J[:, row, 7], J[:, row, 8] = -q * vx / w, -q * vy / w, -q / w
    # dq/dv (m, 2, 2)
    dq = np.empty((m, 2, 2))
    dq[:, 0, 0] = (h[0] - qx * h[6]) / w
    dq[:, 0, 1] = (h[1] - qx * h[7]) / w
    dq[:, 1, 0] = (h[3] - qy * h[6]) / w
    dq[:, 1, 1] = (h[4] - qy * h[7]) / w
    # du/dk_i = d s^i ; du/do = (1 - S) I - (2 S'(s) / rho^2) d d^T
    powers = np.stack([s, s ** 2, s ** 3, s ** 4], axis=1)            # (m, 4)
    du_dk = d[:, :, None] * powers[:, None, :]                           # (m, 2, 4)
    k = h[9:13]
    dS = k[0] + s * (2 * k[1] + s * (3 * k[2] + s * 4 * k[3]))
    du_do = (1.0 - S)[:, None, None] * np.eye(2)[None] \
        - (2.0 * dS / rho ** 2)[:, None, None] * d[:, :, None] * d[:, None, :]
    J[:, :, 9:13] = dq @ du_dk
    J[:, :, 13:15] = dq @ du_do
    return J.reshape(2 * m, 15)


def invert_model(params: np.ndarray, corrected: np.ndarray, size: Sequence[int],
                 rho: float | None = None, iterations: int = 30) -> np.ndarray:
    """The distorted positions whose correction is ``corrected`` (the model's inverse).

    The homography is inverted exactly, the radial polynomial by Newton steps on the radius.

    Parameters
    ----------
    params : ndarray, shape (15,)
    corrected : ndarray, shape (m, 2)
    size : (int, int)
    rho : float, optional
    iterations : int
        Most Newton steps (they stop once no radius moves by 1e-10 px; a few suffice for
        Table 10's ranges).

    Returns
    -------
    ndarray, shape (m, 2)

    Examples
    --------
    >>> x = identity_params(); x[9] = 0.05; x[13] = 4.0
    >>> p = np.array([[100.0, 50.0], [1500.0, 900.0]])
    >>> bool(np.allclose(apply_model(x, invert_model(x, p, (1920, 1080)), (1920, 1080)), p))
    True
    """
    x = np.asarray(params, dtype=float)
    q = np.asarray(corrected, dtype=float).reshape(-1, 2)
    rho = norm_radius(*size) if rho is None else rho
    z = image_centre(size)
    H = x[:9].reshape(3, 3)
    v = np.linalg.solve(H, np.column_stack([q - z, np.ones(len(q))]).T).T
    u = z + v[:, :2] / v[:, 2:3]
    c = z + x[13:15]
    e = u - c
    target = np.hypot(e[:, 0], e[:, 1])
    k = x[9:13]
    R = target.copy()
    for _ in range(iterations):
        s = (R / rho) ** 2
        S = 1.0 + s * (k[0] + s * (k[1] + s * (k[2] + s * k[3])))
        dS = (2 * R / rho ** 2) * (k[0] + s * (2 * k[1] + s * (3 * k[2] + s * 4 * k[3])))
        step = (R * S - target) / (S + R * dS)
        R = R - step
        if np.max(np.abs(step), initial=0.0) < 1e-10:
            break
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(target > 0, R / target, 1.0)
    return c + e * ratio[:, None]


def fold_over(params: np.ndarray, size: Sequence[int], rho: float | None = None) -> str | None:
    """A warning when the radial correction is not monotonic over the image (it folds over), else None.

    The correction moves a point at radius ``R`` from the optical centre to ``R S(s)``,
    ``s = (R / rho)^2``; it is one-to-one only while ``d(R S)/dR = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3
    + 9 k4 s^4`` stays positive. Past the first radius where it is not, two distorted radii map to
    one corrected radius: not a physical lens, and the inverse (:func:`invert_model`) is ambiguous.
    The radii checked run to the image corner farthest from the optical centre.

    Parameters
    ----------
    params : ndarray, shape (15,)
    size : (int, int)
    rho : float, optional

    Returns
    -------
    str or None
        One line naming the radius where the correction folds over and the farthest corner's.

    Examples
    --------
    >>> x = identity_params(); x[9] = -0.5       # 1 - 1.5 s = 0 at s = 2/3: R = 1100.1 sqrt(2/3)
    >>> print(fold_over(x, (1920, 1080))[:96])
    non-physical distortion: the radial correction folds over (is not monotonic) beyond 898.2 px fro
    >>> fold_over(identity_params(), (1920, 1080)) is None
    True
    """
    x = np.asarray(params, dtype=float)
    rho = norm_radius(*size) if rho is None else rho
    c = image_centre(size) + x[13:15]
    corners = np.array([[0.0, 0.0], [size[0] - 1, 0.0], [0.0, size[1] - 1], [size[0] - 1, size[1] - 1]])
    r_max = float(np.hypot(*(corners - c).T).max())
    k1, k2, k3, k4 = x[9:13]
    coeffs = np.array([9 * k4, 7 * k3, 5 * k2, 3 * k1, 1.0])      # in s, highest power first
    s_max = (r_max / rho) ** 2
    roots = np.roots(np.trim_zeros(coeffs, "f"))
    real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots.real))].real
    inside = np.sort(real[(real > 0) & (real <= s_max)])
    # a double root only touches zero; the derivative must change sign to fold
    for s_f in inside:
        if np.polyval(coeffs, min(s_f * (1 + 1e-6), s_max)) < 0 or np.polyval(coeffs, s_max) < 0:
            return (f"non-physical distortion: the radial correction folds over (is not monotonic) beyond "
                    f"{rho * np.sqrt(s_f):.1f} px from the optical centre, inside the image (its farthest corner is "
                    f"{r_max:.1f} px away); points past it are ambiguous")
    return None


def check_points(detected, reference) -> tuple[np.ndarray, np.ndarray]:
    """Detected and reference points as two ``(m, 2)`` float arrays of the same length (at least
    8 pairs, finite).

    Parameters
    ----------
    detected, reference : array_like, shape (m, 2)

    Returns
    -------
    detected, reference : ndarray, shape (m, 2)

    Examples
    --------
    >>> check_points(np.zeros((8, 2)), np.ones((8, 2)))[1].shape
    (8, 2)
    """
    det = np.asarray(detected, dtype=float).reshape(-1, 2)
    ref = np.asarray(reference, dtype=float).reshape(-1, 2)
    if det.shape != ref.shape:
        raise UserInputError(f"points: {len(det)} detected points but {len(ref)} reference points")
    if len(det) < 8:
        raise UserInputError(f"points: {len(det)} point pairs; the 15-parameter model needs at least 8")
    if not (np.all(np.isfinite(det)) and np.all(np.isfinite(ref))):
        raise UserInputError("points: non-finite coordinates")
    return det, ref


def distortion_problem(detected: np.ndarray, reference: np.ndarray, size: Sequence[int], *,
                       fix_h33: bool = False, jacobian: bool = True,
                       bounds: np.ndarray | None = None) -> Problem:
    """The paper's loss (eq. 21) as a least-squares :class:`swarmfit.Problem`.

    Parameters
    ----------
    detected, reference : ndarray, shape (m, 2)
        Distorted detections and their reference positions, pixels.
    size : (int, int)
        Image ``(width, height)``.
    fix_h33 : bool
        Hold ``h33`` at 1 (14 free parameters, the well-posed form for least squares and
        the posterior); ``problem.extra["to_full"]`` maps free vectors to all 15.
    jacobian : bool
        Attach the analytic Jacobian.
    bounds : ndarray, shape (15, 2), optional
        Default: Table 10.

    Returns
    -------
    Problem
        Residuals ``corrected - reference`` (``x0, y0, x1, ...``), objective their sum of
        squares (``scale=1``: the paper's loss), vectorised over particles.

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> g = synthetic_grid(rows=5, cols=5, pitch=100.0, seed=0, noise_px=0.0)
    >>> p = distortion_problem(g.detected, g.reference, g.size)
    >>> float(p.fun(g.params[None])[0]) < 1e-16
    True
    """
    det, ref = check_points(detected, reference)
    size = (int(size[0]), int(size[1]))
    rho = norm_radius(*size)
    b = np.array(TABLE10_BOUNDS if bounds is None else bounds, dtype=float)
    free = np.array([i for i in range(15) if not (fix_h33 and i == _H33)])

    def to_full(X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        full = np.ones((X.shape[0], 15))
        full[:, free] = X
        return full

    def batch_residuals(X: np.ndarray) -> np.ndarray:
        qx, qy = _corrected_components(to_full(X), det, size, rho)
        out = np.empty((qx.shape[0], 2 * qx.shape[1]))
        out[:, 0::2] = qx - ref[:, 0]
        out[:, 1::2] = qy - ref[:, 1]
        return out

    def residuals(x: np.ndarray) -> np.ndarray:
        return batch_residuals(np.asarray(x)[None])[0]

    jac = None
    if jacobian:
        def jac(x: np.ndarray) -> np.ndarray:
            return model_jacobian(to_full(x)[0], det, size, rho)[:, free]

    problem = Problem.from_residuals(residuals, b[free], jacobian=jac, batch_residuals=batch_residuals,
                                     scale=1.0, names=[PARAM_NAMES[i] for i in free],
                                     name="distortion")
    problem.extra.update({"to_full": to_full, "size": size, "rho": rho, "free": free})
    return problem


def point_errors(params: np.ndarray, detected: np.ndarray, reference: np.ndarray,
                 size: Sequence[int]) -> np.ndarray:
    """Distance (pixels) between each corrected detected point and its reference point.

    Parameters
    ----------
    params : ndarray, shape (15,)
        Model parameters (:data:`PARAM_NAMES` order).
    detected : ndarray, shape (m, 2)
        Points seen in the distorted image.
    reference : ndarray, shape (m, 2)
        Where they should be.
    size : (int, int)
        Image width and height.

    Returns
    -------
    ndarray, shape (m,)
        Euclidean distance per point, pixels.

    Examples
    --------
    >>> point_errors(identity_params(), np.zeros((1, 2)), np.array([[3.0, 4.0]]), (1920, 1080)).tolist()
    [5.0]
    """
    q = apply_model(params, detected, size)
    diff = q - np.asarray(reference, dtype=float).reshape(-1, 2)
    return np.hypot(diff[:, 0], diff[:, 1])
