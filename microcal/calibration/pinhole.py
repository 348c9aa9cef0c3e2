"""The pinhole camera with Brown-Conrady and rational distortion, and its analytic Jacobian.

A point ``X`` of the target (its own frame, ``Z = 0`` for a planar target) seen in a view with
rotation ``R`` (a Rodrigues vector ``rvec``) and translation ``t`` is at ``Y = R X + t`` in the
camera frame, at ``(x, y) = (Y0 / Y2, Y1 / Y2)`` on the normalised image plane, and, with
``r^2 = x^2 + y^2``, distorted to::

    s  = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
    xd = x s + 2 p1 x y + p2 (r^2 + 2 x^2)
    yd = y s + p1 (r^2 + 2 y^2) + 2 p2 x y
    u  = fx xd + cx,   v = fy yd + cy

the model of Brown (1966, *Photogrammetric Engineering* 32, 444-462; decentring terms p1, p2),
Conrady (1919) and the rational radial term of Claus & Fitzgibbon (2005), in OpenCV's
conventions (its ``calib3d`` documentation, "Detailed Description": the same symbols and the
coefficient order ``k1, k2, p1, p2, k3, k4, k5, k6`` of ``distCoeffs``; pixel centres at integer
coordinates). The intrinsic vector is :data:`INTRINSIC_NAMES`.

The Jacobian of the pixel coordinates with respect to the intrinsics is exact, and with respect
to a pose it is taken for a small rotation ``w`` applied on the left (``R <- exp([w]x) R``) and
for ``t``: the local coordinates the Levenberg-Marquardt steps move in (:mod:`.lm`).

Examples
--------
>>> K = np.array([500.0, 500.0, 320.0, 240.0] + [0.0] * 8)
>>> project(K, np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([[0.1, 0.0, 0.0]])).round(3).tolist()
[[370.0, 240.0]]
"""
from __future__ import annotations

import numpy as np

__all__ = ["INTRINSIC_NAMES", "DIST_NAMES", "rodrigues", "as_rotation", "rotation_vector", "project",
           "project_jacobian", "camera_matrix", "dist_coeffs"]

#: the intrinsic parameters, in the order of every intrinsic vector
INTRINSIC_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
#: the distortion coefficients in OpenCV's ``distCoeffs`` order
DIST_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")


def _skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrices of vectors ``v`` (..., 3) -> (..., 3, 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def as_rotation(rotation: np.ndarray) -> np.ndarray:
    """A rotation matrix from a rotation vector or a matrix (returned as it is).

    Parameters
    ----------
    rotation : ndarray, shape (3,) or (3, 3)

    Returns
    -------
    ndarray, shape (3, 3)
    """
    rotation = np.asarray(rotation, dtype=float)
    return rotation if rotation.shape == (3, 3) else rodrigues(rotation)


def rodrigues(rvec: np.ndarray) -> np.ndarray:
    """The rotation matrix of a rotation vector (axis times angle, radians).

    Parameters
    ----------
    rvec : ndarray, shape (3,)

    Returns
    -------
    ndarray, shape (3, 3)

    Examples
    --------
    >>> rodrigues(np.array([0.0, 0.0, np.pi / 2])).round(6).tolist()[0]
    [0.0, -1.0, 0.0]
    """
    rvec = np.asarray(rvec, dtype=float)
    theta = float(np.linalg.norm(rvec))
    K = _skew(rvec)
    if theta < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(theta) / theta * K + (1 - np.cos(theta)) / theta ** 2 * (K @ K)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix (the inverse of :func:`rodrigues`).

    Parameters
    ----------
    R : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    >>> v = np.array([0.1, -0.2, 0.3])
    >>> bool(np.allclose(rotation_vector(rodrigues(v)), v))
    True
    """
    R = np.asarray(R, dtype=float)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    s, c = np.linalg.norm(w), (np.trace(R) - 1) / 2
    theta = np.arctan2(s, c)
    if s > 1e-7:
        return w * (theta / s)
    if c > 0:                                       # near the identity
        return w
    # near a half turn: the axis from R + I (its largest column)
    B = (R + np.eye(3)) / 2
    axis = B[:, int(np.argmax(np.diag(B)))]
    axis = axis / np.linalg.norm(axis)
    if w @ axis < 0:
        axis = -axis
    return axis * theta


def camera_matrix(intrinsics: np.ndarray) -> np.ndarray:
    """The 3x3 camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``.

    Parameters
    ----------
    intrinsics : ndarray, shape (12,)
        :data:`INTRINSIC_NAMES` order.

    Returns
    -------
    ndarray, shape (3, 3)

    Examples
    --------
    >>> camera_matrix(np.array([5.0, 6.0, 1.0, 2.0] + [0.0] * 8)).tolist()
    [[5.0, 0.0, 1.0], [0.0, 6.0, 2.0], [0.0, 0.0, 1.0]]
    """
    fx, fy, cx, cy = np.asarray(intrinsics, dtype=float)[:4]
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def dist_coeffs(intrinsics: np.ndarray, rational: bool = False) -> np.ndarray:
    """OpenCV's ``distCoeffs``: ``k1, k2, p1, p2, k3`` (and ``k4, k5, k6`` when ``rational``).

    Parameters
    ----------
    intrinsics : ndarray, shape (12,)
    rational : bool

    Returns
    -------
    ndarray, shape (5,) or (8,)

    Examples
    --------
    >>> dist_coeffs(np.arange(12.0)).tolist()
    [4.0, 5.0, 6.0, 7.0, 8.0]
    """
    return np.asarray(intrinsics, dtype=float)[4:12 if rational else 9].copy()


def _camera_frame(rvec, tvec, points) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    return pts @ as_rotation(rvec).T + np.asarray(tvec, dtype=float)


def _distort(intr: np.ndarray, x: np.ndarray, y: np.ndarray):
    k1, k2, p1, p2, k3, k4, k5, k6 = intr[4:12]
    r2 = x * x + y * y
    num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    s = num / den
    xd = x * s + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * s + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd, r2, num, den, s


def project(intrinsics: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixel positions ``(u, v)`` of target points seen in one view.

    Parameters
    ----------
    intrinsics : ndarray, shape (12,)
        :data:`INTRINSIC_NAMES` order.
    rvec, tvec : ndarray, shape (3,)
        The view's pose (target frame -> camera frame); ``rvec`` may be a rotation matrix.
    points : ndarray, shape (n, 3) or (n, 2)
        Target points (``Z = 0`` when 2 columns).

    Returns
    -------
    ndarray, shape (n, 2)

    Examples
    --------
    >>> K = np.array([100.0, 100.0, 50.0, 50.0, 0.1] + [0.0] * 7)
    >>> project(K, np.zeros(3), np.array([0, 0, 1.0]), np.array([[1.0, 0.0]])).tolist()
    [[160.0, 50.0]]
    """
    intr = np.asarray(intrinsics, dtype=float)
    Y = _camera_frame(rvec, tvec, points)
    x, y = Y[:, 0] / Y[:, 2], Y[:, 1] / Y[:, 2]
    xd, yd = _distort(intr, x, y)[:2]
    return np.column_stack([intr[0] * xd + intr[2], intr[1] * yd + intr[3]])


def _intrinsic_block(intr, x, y, xd, yd, r2, num, den) -> np.ndarray:
    """d(u, v) / d(intrinsics): (n, 2, 12)."""
    fx, fy = intr[0], intr[1]
    n = len(x)
    J = np.zeros((n, 2, 12))
    J[:, 0, 0], J[:, 1, 1], J[:, 0, 2], J[:, 1, 3] = xd, yd, 1.0, 1.0
    r4, r6 = r2 * r2, r2 * r2 * r2
    for col, power in ((4, r2), (5, r4), (8, r6)):           # k1, k2, k3 in the numerator
        J[:, 0, col], J[:, 1, col] = fx * x * power / den, fy * y * power / den
    for col, power in ((9, r2), (10, r4), (11, r6)):         # k4, k5, k6 in the denominator
        g = -num * power / den ** 2
        J[:, 0, col], J[:, 1, col] = fx * x * g, fy * y * g
    J[:, 0, 6], J[:, 1, 6] = fx * 2 * x * y, fy * (r2 + 2 * y * y)          # p1
    J[:, 0, 7], J[:, 1, 7] = fx * (r2 + 2 * x * x), fy * 2 * x * y          # p2
    return J


def _plane_block(intr, x, y, r2, num, den, s) -> np.ndarray:
    """d(u, v) / d(x, y) on the normalised plane: (n, 2, 2)."""
    k1, k2, p1, p2, k3, k4, k5, k6 = intr[4:12]
    dnum = k1 + r2 * (2 * k2 + 3 * k3 * r2)
    dden = k4 + r2 * (2 * k5 + 3 * k6 * r2)
    ds = (dnum * den - num * dden) / den ** 2                  # d s / d r^2
    D = np.empty((len(x), 2, 2))
    D[:, 0, 0] = s + 2 * x * x * ds + 2 * p1 * y + 6 * p2 * x
    D[:, 0, 1] = 2 * x * y * ds + 2 * p1 * x + 2 * p2 * y
    D[:, 1, 0] = 2 * x * y * ds + 2 * p1 * x + 2 * p2 * y
    D[:, 1, 1] = s + 2 * y * y * ds + 6 * p1 * y + 2 * p2 * x
    D[:, 0, :] *= intr[0]
    D[:, 1, :] *= intr[1]
    return D


def project_jacobian(intrinsics: np.ndarray, rvec: np.ndarray, tvec: np.ndarray,
                     points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`project` and its analytic Jacobian.

    Parameters
    ----------
    intrinsics, rvec, tvec, points
        As :func:`project`; ``rvec`` may also be one rotation matrix per point ``(n, 3, 3)``
        with ``tvec`` ``(n, 3)`` (several views at once).

    Returns
    -------
    uv : ndarray, shape (n, 2)
    J_intrinsics : ndarray, shape (n, 2, 12)
        With respect to :data:`INTRINSIC_NAMES`.
    J_pose : ndarray, shape (n, 2, 6)
        With respect to a small left rotation ``w`` (``R <- exp([w]x) R``) and ``t``.

    Examples
    --------
    >>> K = np.array([100.0, 100.0, 50.0, 50.0] + [0.0] * 8)
    >>> uv, Ji, Jp = project_jacobian(K, np.zeros(3), np.array([0, 0, 2.0]), np.array([[1.0, 0.0]]))
    >>> Ji.shape, Jp.shape, float(Jp[0, 0, 3])
    ((1, 2, 12), (1, 2, 6), 50.0)
    """
    intr = np.asarray(intrinsics, dtype=float)
    pts = np.asarray(points, dtype=float)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    R = np.asarray(rvec, dtype=float)
    RX = np.einsum("nij,nj->ni", R, pts) if R.ndim == 3 else pts @ as_rotation(R).T
    Y = RX + np.asarray(tvec, dtype=float)
    iz = 1.0 / Y[:, 2]
    x, y = Y[:, 0] * iz, Y[:, 1] * iz
    xd, yd, r2, num, den, s = _distort(intr, x, y)
    uv = np.column_stack([intr[0] * xd + intr[2], intr[1] * yd + intr[3]])
    J_intr = _intrinsic_block(intr, x, y, xd, yd, r2, num, den)
    # d(u, v) / dY = D P with P = d(x, y) / dY = [[1, 0, -x], [0, 1, -y]] / Y2; a small left rotation w
    # moves Y by w x RX, so d(u, v) / dw is each row of d(u, v) / dY crossed into RX (RX x row)
    D = _plane_block(intr, x, y, r2, num, den, s) * iz[:, None, None]
    J_pose = np.empty((len(x), 2, 6))
    J_pose[:, :, 3:5] = D
    J_pose[:, :, 5] = -(D[:, :, 0] * x[:, None] + D[:, :, 1] * y[:, None])
    a, b = RX[:, None, :], J_pose[:, :, 3:]
    J_pose[:, :, 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    J_pose[:, :, 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    J_pose[:, :, 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return uv, J_intr, J_pose
