"""Synthetic multi-view calibration sets with a known camera: planar targets seen from random poses.

A chessboard-like planar target (``rows x cols`` points, ``square`` apart, ``Z = 0``) is placed
in front of a known pinhole camera with Brown-Conrady distortion (:mod:`microcal.calibration.pinhole`)
at random tilts (up to ``max_tilt_deg`` about the x and y axes), turns and distances such that
every point falls inside the image; the detections carry Gaussian noise of ``noise_px`` per
coordinate. The default camera resembles the 640x480 camera of OpenCV's ``left*.jpg`` sample.

Examples
--------
>>> views = synthetic_views(n_views=3, seed=0)
>>> len(views), views[0].image_points.shape, views[0].size
(3, (54, 2), (640, 480))
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..calibration.pinhole import project, rodrigues, rotation_vector

__all__ = ["DEFAULT_CAMERA", "SyntheticView", "target_points", "synthetic_views"]

#: fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6 of the default camera
DEFAULT_CAMERA = np.array([535.0, 538.0, 322.0, 244.0, -0.28, 0.09, 1.2e-3, -4e-4, -0.02, 0.0, 0.0, 0.0])


@dataclass
class SyntheticView:
    """One view with known truth.

    Attributes
    ----------
    object_points : ndarray, shape (n, 3)
    image_points : ndarray, shape (n, 2)
        Detections (with noise).
    exact : ndarray, shape (n, 2)
        The noise-free projections.
    rvec, tvec : ndarray, shape (3,)
        The true pose.
    intrinsics : ndarray, shape (12,)
        The true camera.
    size : (int, int)
    noise_px : float
    """

    object_points: np.ndarray
    image_points: np.ndarray
    exact: np.ndarray
    rvec: np.ndarray
    tvec: np.ndarray
    intrinsics: np.ndarray
    size: tuple[int, int]
    noise_px: float


def target_points(rows: int, cols: int, square: float = 1.0) -> np.ndarray:
    """A planar grid, row-major from the origin: point ``(i, j)`` at ``(j square, i square, 0)``.

    Parameters
    ----------
    rows, cols : int
    square : float

    Returns
    -------
    ndarray, shape (rows * cols, 3)

    Examples
    --------
    >>> target_points(2, 3)[:4].tolist()
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    jj, ii = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    return np.column_stack([jj.ravel() * square, ii.ravel() * square, np.zeros(rows * cols)])


def _random_pose(rng, intr, X, size, max_tilt_deg, tries: int = 200):
    """A pose with the whole target inside the image (and a 5 % margin)."""
    centre = X.mean(0)
    extent = np.ptp(X[:, :2], 0).max()
    for _ in range(tries):
        tilt = np.deg2rad(rng.uniform(-max_tilt_deg, max_tilt_deg, 2))
        turn = rng.uniform(-np.pi / 6, np.pi / 6)
        R = rodrigues(np.array([tilt[0], 0, 0])) @ rodrigues(np.array([0, tilt[1], 0])) \
            @ rodrigues(np.array([0, 0, turn]))
        distance = extent * intr[0] / (rng.uniform(0.45, 0.85) * size[0])
        offset = rng.uniform(-0.25, 0.25, 2) * distance * np.array(size) / intr[:2]
        tvec = np.array([offset[0], offset[1], distance]) - R @ centre
        uv = project(intr, rotation_vector(R), tvec, X)
        margin = 0.05 * np.array(size)
        if np.all((uv > margin) & (uv < np.array(size) - 1 - margin)):
            return rotation_vector(R), tvec, uv
    raise RuntimeError("synthetic_views: no pose keeps the target inside the image")


def synthetic_views(n_views: int = 10, *, seed=None, rows: int = 6, cols: int = 9, square: float = 1.0,
                    size: tuple[int, int] = (640, 480), intrinsics: np.ndarray | None = None,
                    noise_px: float = 0.2, distortion: bool = True, max_tilt_deg: float = 35.0) -> list[SyntheticView]:
    """``n_views`` views of a planar target by a known camera.

    Parameters
    ----------
    n_views : int
    seed : int or Generator, optional
    rows, cols : int
        Target points per column and per row.
    square : float
        Their spacing (the unit of the poses' translations).
    size : (int, int)
        Image width and height.
    intrinsics : ndarray, shape (12,), optional
        Default :data:`DEFAULT_CAMERA`.
    noise_px : float
        Standard deviation of the detection noise per coordinate, pixels.
    distortion : bool
        False: the same camera without distortion.
    max_tilt_deg : float
        Largest tilt of the target about the image axes.

    Returns
    -------
    list of SyntheticView
    """
    rng = np.random.default_rng(seed)
    intr = (DEFAULT_CAMERA if intrinsics is None else np.asarray(intrinsics, dtype=float)).copy()
    if not distortion:
        intr[4:] = 0.0
    X = target_points(rows, cols, square)
    views = []
    for _ in range(n_views):
        rvec, tvec, uv = _random_pose(rng, intr, X, size, max_tilt_deg)
        noisy = uv + rng.normal(0.0, noise_px, uv.shape)
        views.append(SyntheticView(X.copy(), noisy, uv, rvec, tvec, intr.copy(), tuple(size), float(noise_px)))
    return views


def undistort_normalised(intrinsics: np.ndarray, pixels: np.ndarray, iterations: int = 20) -> np.ndarray:
    """Normalised image-plane points ``(x, y)`` whose projection is ``pixels`` (fixed-point inversion).

    Parameters
    ----------
    intrinsics : ndarray, shape (12,)
    pixels : ndarray, shape (n, 2)
    iterations : int

    Returns
    -------
    ndarray, shape (n, 2)

    Examples
    --------
    >>> uv = project(DEFAULT_CAMERA, np.zeros(3), np.array([0, 0, 1.0]), np.array([[0.2, -0.1]]))
    >>> undistort_normalised(DEFAULT_CAMERA, uv).round(6).tolist()
    [[0.2, -0.1]]
    """
    k1, k2, p1, p2, k3, k4, k5, k6 = intrinsics[4:12]
    xd = (pixels[:, 0] - intrinsics[2]) / intrinsics[0]
    yd = (pixels[:, 1] - intrinsics[3]) / intrinsics[1]
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        s = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        x = (xd - 2 * p1 * x * y - p2 * (r2 + 2 * x * x)) / s
        y = (yd - p1 * (r2 + 2 * y * y) - 2 * p2 * x * y) / s
    return np.column_stack([x, y])


def _plane_map(view: SyntheticView, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Target-plane coordinates ``X, Y`` seen at every ``step``-th pixel (one row and column past the edges)."""
    w, h = view.size
    vv, uu = np.mgrid[-step:h + 2 * step:step, -step:w + 2 * step:step].astype(float)
    pix = np.column_stack([uu.ravel(), vv.ravel()])
    R = rodrigues(view.rvec)
    ray = np.column_stack([undistort_normalised(view.intrinsics, pix), np.ones(len(pix))]) @ R  # R^T ray
    origin = -R.T @ view.tvec
    lam = -origin[2] / ray[:, 2]
    return (origin[0] + lam * ray[:, 0]).reshape(uu.shape), (origin[1] + lam * ray[:, 1]).reshape(uu.shape)


def render_chessboard(view: SyntheticView, rows: int = 6, cols: int = 9, *, supersample: int = 3,
                      noise: float = 2.0, seed=None, step: int = 4) -> np.ndarray:
    """An 8-bit grey photo of a chessboard whose inner corners are ``view``'s target points.

    The board has ``(rows + 1) x (cols + 1)`` squares of side ``square`` (the spacing of the
    view's target points) on a white card one square wider on every side, in front of a grey
    background. The target-plane point seen by a pixel is computed exactly every ``step``
    pixels (the distortion inverted by fixed-point iteration) and interpolated bilinearly in
    between (the map is smooth); each pixel averages ``supersample^2`` samples, then Gaussian
    noise of ``noise`` grey levels is added.

    Parameters
    ----------
    view : SyntheticView
        A view of :func:`synthetic_views` with the same ``rows`` and ``cols``.
    rows, cols : int
    supersample : int
    noise : float
    seed : int or Generator, optional
    step : int

    Returns
    -------
    ndarray, shape (H, W), uint8
    """
    from scipy.ndimage import map_coordinates

    w, h = view.size
    square = float(np.linalg.norm(view.object_points[1] - view.object_points[0]))
    PX, PY = _plane_map(view, step)
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    vv, uu = np.mgrid[0:h, 0:w].astype(float)
    total = np.zeros((h, w))
    for du in offsets:
        for dv in offsets:
            at = np.array([(vv + dv + step) / step, (uu + du + step) / step])
            X, Y = (map_coordinates(P, at, order=1) for P in (PX, PY))
            i, j = np.floor(Y / square), np.floor(X / square)
            on_board = (i >= -1) & (i <= rows - 1) & (j >= -1) & (j <= cols - 1)
            on_card = (i >= -2) & (i <= rows) & (j >= -2) & (j <= cols)
            value = np.where(on_card, 235.0, 120.0)
            total += np.where(on_board & ((i + j) % 2 == 0), 25.0, value)
    image = total / supersample ** 2 + np.random.default_rng(seed).normal(0.0, noise, (h, w))
    return np.clip(np.round(image), 0, 255).astype(np.uint8)
