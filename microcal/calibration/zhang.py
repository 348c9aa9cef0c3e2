"""The closed-form start of a calibration: Zhang's method for a planar target.

Zhang, Z. (2000), *A flexible new technique for camera calibration*, IEEE TPAMI 22(11),
1330-1334: section 2 (the homography of a plane, its two constraints on the image of the
absolute conic ``B = K^-T K^-1``), section 3.1 (the closed-form solution, Appendix A for the
homography and Appendix B for ``K`` from ``B``). Each view's homography is estimated by the
normalised direct linear transform (Hartley 1997, *In defense of the eight-point algorithm*,
IEEE TPAMI 19(6), the point normalisation). With three views or more ``B`` is solved with zero
skew; with one or two views the principal point is held at the image centre and only the
focal lengths are solved from the same constraints (Zhang section 3.1, "If n = 2, we can
impose the skewless constraint"; with n = 1 two intrinsics at most). Distortion starts at zero:
the Levenberg-Marquardt refinement (:mod:`.lm`, Zhang section 3.2-3.3) estimates it.

Examples
--------
>>> from microcal.synth.camera import synthetic_views
>>> views = synthetic_views(n_views=5, seed=0, noise_px=0.0, distortion=False)
>>> K, poses = zhang_start([v.object_points for v in views], [v.image_points for v in views], views[0].size)
>>> bool(abs(K[0, 0] - views[0].intrinsics[0]) < 1e-3 * K[0, 0])
True
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError

from .pinhole import rotation_vector

__all__ = ["homography", "intrinsics_from_homographies", "pose_from_homography", "zhang_start"]


def _normaliser(points: np.ndarray) -> np.ndarray:
    """The similarity moving ``points`` to their centroid with mean distance sqrt(2) (Hartley)."""
    c = points.mean(0)
    d = np.sqrt(((points - c) ** 2).sum(1)).mean()
    s = np.sqrt(2) / d if d > 0 else 1.0
    return np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1]])


def homography(plane: np.ndarray, image: np.ndarray) -> np.ndarray:
    """The homography ``H`` with ``image ~ H (plane, 1)`` by the normalised DLT.

    Parameters
    ----------
    plane : ndarray, shape (n, 2)
        Target coordinates (``X, Y``), n >= 4.
    image : ndarray, shape (n, 2)
        Their pixels.

    Returns
    -------
    ndarray, shape (3, 3)
        Scaled so that ``H[2, 2] = 1`` (or unit norm when that entry vanishes).

    Examples
    --------
    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    >>> (homography(sq, 2 * sq + 3).round(6) + 0.0).tolist()
    [[2.0, 0.0, 3.0], [0.0, 2.0, 3.0], [0.0, 0.0, 1.0]]
    """
    plane, image = np.asarray(plane, dtype=float), np.asarray(image, dtype=float)
    Tp, Ti = _normaliser(plane), _normaliser(image)
    p = np.column_stack([plane, np.ones(len(plane))]) @ Tp.T
    q = np.column_stack([image, np.ones(len(image))]) @ Ti.T
    zeros = np.zeros_like(p)
    rows_u = np.hstack([p, zeros, -q[:, :1] * p])
    rows_v = np.hstack([zeros, p, -q[:, 1:2] * p])
    _, _, vt = np.linalg.svd(np.vstack([rows_u, rows_v]))
    H = np.linalg.inv(Ti) @ vt[-1].reshape(3, 3) @ Tp
    return H / H[2, 2] if abs(H[2, 2]) > 1e-12 else H / np.linalg.norm(H)


def _v(H: np.ndarray, i: int, j: int) -> np.ndarray:
    """Zhang's ``v_ij`` (equation 8): ``h_i^T B h_j = v_ij^T b``."""
    hi, hj = H[:, i], H[:, j]
    return np.array([hi[0] * hj[0], hi[0] * hj[1] + hi[1] * hj[0], hi[1] * hj[1],
                     hi[2] * hj[0] + hi[0] * hj[2], hi[2] * hj[1] + hi[1] * hj[2], hi[2] * hj[2]])


def _focal_only(Hs: Sequence[np.ndarray], centre: np.ndarray) -> np.ndarray:
    """fx, fy with the principal point at ``centre`` (one or two views, or a failed full solve)."""
    T = np.array([[1.0, 0, -centre[0]], [0, 1.0, -centre[1]], [0, 0, 1.0]])
    rows, rhs = [], []
    for H in Hs:
        G = T @ H                                        # centred pixels; B = diag(a, b, 1)
        h1, h2 = G[:, 0], G[:, 1]
        rows.append([h1[0] * h2[0], h1[1] * h2[1]])
        rhs.append(-h1[2] * h2[2])
        rows.append([h1[0] ** 2 - h2[0] ** 2, h1[1] ** 2 - h2[1] ** 2])
        rhs.append(-(h1[2] ** 2 - h2[2] ** 2))
    a, b = np.abs(np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0])
    if not (a > 0 or b > 0) or not np.isfinite(a + b):
        raise UserInputError("views: the target's views do not determine a focal length (the target is "
                             "seen face-on in every view: tilt it between views)")
    # a sign the noise flipped is taken as its size (a start only); a vanished one copies the other
    a, b = (a if a > 0 else b), (b if b > 0 else a)
    fx, fy = 1 / np.sqrt(a), 1 / np.sqrt(b)
    return np.array([[fx, 0, centre[0]], [0, fy, centre[1]], [0, 0, 1.0]])


def intrinsics_from_homographies(Hs: Sequence[np.ndarray], size: Sequence[int]) -> np.ndarray:
    """The camera matrix from the views' homographies (Zhang 2000, section 3.1, Appendix B).

    Parameters
    ----------
    Hs : sequence of ndarray (3, 3)
        One homography per view.
    size : (int, int)
        Image width and height (the principal point's start with fewer than three views).

    Returns
    -------
    ndarray, shape (3, 3)
        Zero skew.

    Examples
    --------
    >>> K = np.array([[800.0, 0, 320], [0, 780, 240], [0, 0, 1]])
    >>> from microcal.calibration.pinhole import rodrigues
    >>> Hs = [K @ np.column_stack([rodrigues(r)[:, :2], [0.1, 0, 2.0]]) for r in
    ...       (np.array([0.3, 0, 0]), np.array([0, 0.4, 0.1]), np.array([0.2, 0.2, 0]))]
    >>> intrinsics_from_homographies(Hs, (640, 480)).round(3).tolist()[0]
    [800.0, 0.0, 320.0]
    """
    Hs = [H / np.linalg.norm(H) for H in Hs]
    centre = (np.asarray(size, dtype=float) - 1) / 2
    if len(Hs) < 3:
        return _focal_only(Hs, centre)
    V = np.array([row for H in Hs for row in (_v(H, 0, 1), _v(H, 0, 0) - _v(H, 1, 1))] + [[0, 1, 0, 0, 0, 0]])
    b = np.linalg.svd(V)[2][-1]
    B11, B12, B22, B13, B23, B33 = b if b[0] > 0 else -b
    den = B11 * B22 - B12 ** 2
    if not (B11 > 0 and den > 0):
        return _focal_only(Hs, centre)
    v0 = (B12 * B13 - B11 * B23) / den
    lam = B33 - (B13 ** 2 + v0 * (B12 * B13 - B11 * B23)) / B11
    if not lam / B11 > 0 or not lam * B11 / den > 0:
        return _focal_only(Hs, centre)
    alpha, beta = np.sqrt(lam / B11), np.sqrt(lam * B11 / den)
    u0 = -B13 * alpha ** 2 / lam
    return np.array([[alpha, 0, u0], [0, beta, v0], [0, 0, 1.0]])


def pose_from_homography(K: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The view's rotation vector and translation from its homography (Zhang, section 3.1).

    Parameters
    ----------
    K : ndarray, shape (3, 3)
    H : ndarray, shape (3, 3)

    Returns
    -------
    rvec, tvec : ndarray, shape (3,)
        The target in front of the camera (``tvec[2] > 0``); the rotation is the nearest one
        to Zhang's estimate (SVD).

    Examples
    --------
    >>> K = np.diag([500.0, 500.0, 1.0])
    >>> r, t = pose_from_homography(K, K @ np.column_stack([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 3.0]]))
    >>> r.round(6).tolist(), t.round(6).tolist()
    ([0.0, 0.0, 0.0], [0.0, 0.0, 3.0])
    """
    M = np.linalg.solve(K, H)
    lam = 1.0 / np.linalg.norm(M[:, 0])
    if M[2, 2] * lam < 0:
        lam = -lam
    r1, r2, t = lam * M[:, 0], lam * M[:, 1], lam * M[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    return rotation_vector(R), t


def zhang_start(object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray],
                size: Sequence[int]) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """Camera matrix and poses of every view in closed form, distortion zero.

    Parameters
    ----------
    object_points : sequence of ndarray (n_i, 3) or (n_i, 2)
        Each view's target points (a plane, ``Z = 0``).
    image_points : sequence of ndarray (n_i, 2)
        Their pixels.
    size : (int, int)
        Image width and height.

    Returns
    -------
    K : ndarray, shape (3, 3)
    poses : list of (rvec, tvec)
    """
    planes = [np.asarray(p, dtype=float)[:, :2] for p in object_points]
    for p, o in zip(planes, object_points):
        if np.asarray(o).shape[1] == 3 and np.abs(np.asarray(o)[:, 2]).max() > 0:
            raise UserInputError("object_points: the closed-form start needs a planar target (Z = 0)")
    Hs = [homography(p, np.asarray(q, dtype=float)) for p, q in zip(planes, image_points)]
    K = intrinsics_from_homographies(Hs, size)
    return K, [pose_from_homography(K, H) for H in Hs]
