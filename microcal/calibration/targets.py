"""Calibration targets found in photos: chessboards, circle grids and the microscope paper's dots.

Each detection gives the target's points in pixels, with sub-pixel accuracy, and the same
points on the target (``Z = 0``, one ``square`` apart, in the order of the detections):

``"chessboard"``
    The inner corners of a chessboard (``rows x cols`` corners): OpenCV's
    ``findChessboardCorners`` (adaptive threshold, normalised image) refined by
    ``cornerSubPix`` (the saddle point of the grey levels in a window of half-width 11 px,
    or a fifth of the closest corners' distance when less), and OpenCV's
    sector-based ``findChessboardCornersSB`` (Duda & Frese 2018, BMVC) when the first fails.
``"circles"``, ``"asymmetric-circles"``
    Circle centres by OpenCV's ``findCirclesGrid`` (blob centres ordered into a symmetric grid,
    or the asymmetric grid whose odd rows are shifted by half a pitch: point ``(i, j)`` at
    ``((2 j + i mod 2) square, i square)``).
``"dots"``
    The microscope paper's dot chart (section 6.4.2: "detected with a blob detector"):
    :func:`microcal.distortion.dots.detect_grid` (intensity-weighted centroids ordered into the lattice).

A grid is tried as ``rows x cols`` and, when not found, as ``cols x rows`` (the target turned by
a quarter). OpenCV (``opencv-python-headless``) is imported only when an image is searched.

Examples
--------
>>> object_grid("asymmetric-circles", 2, 2, square=1.0)[:, :2].tolist()
[[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [3.0, 1.0]]
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from swarmfit.errors import UserInputError

from ..choices import CAMERA_TARGETS

__all__ = ["TARGETS", "Detection", "ViewRecord", "object_grid", "read_view", "detect_target", "find_targets"]

TARGETS = CAMERA_TARGETS


@dataclass
class Detection:
    """A target found in one image.

    Attributes
    ----------
    image_points : ndarray, shape (n, 2)
        Pixels (``x`` right, ``y`` down, pixel centres at integers).
    object_points : ndarray, shape (n, 3)
        The same points on the target.
    rows, cols : int
        The grid as found (``cols x rows`` when the target was turned).
    detector : str
        What found it.
    """

    image_points: np.ndarray
    object_points: np.ndarray
    rows: int
    cols: int
    detector: str


def _cv2():
    """OpenCV, imported on first use (it costs a tenth of a second)."""
    try:
        import cv2
    except ImportError as exc:  # pragma: no cover - a broken install
        raise RuntimeError("opencv-python-headless is needed to find calibration targets: "
                           f"pip install opencv-python-headless ({exc})") from None
    return cv2


def object_grid(target: str, rows: int, cols: int, square: float = 1.0) -> np.ndarray:
    """The target's points, row by row, in the order OpenCV's detectors return them.

    Parameters
    ----------
    target : str
        One of :data:`TARGETS`.
    rows, cols : int
        Points per column and per row.
    square : float
        Spacing of neighbouring points (the unit of the poses' translations).

    Returns
    -------
    ndarray, shape (rows * cols, 3)

    Examples
    --------
    >>> object_grid("chessboard", 2, 3, square=25.0)[:4, :2].tolist()
    [[0.0, 0.0], [25.0, 0.0], [50.0, 0.0], [0.0, 25.0]]
    """
    _check_target(target)
    jj, ii = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    if target == "asymmetric-circles":
        jj = 2 * jj + ii % 2
    return np.column_stack([jj.ravel() * square, ii.ravel() * square, np.zeros(rows * cols)])


def _check_target(target: str) -> None:
    if target not in TARGETS:
        raise UserInputError(f"target: unknown {target!r}; known: {', '.join(TARGETS)}")


def read_view(path: str | os.PathLike) -> np.ndarray:
    """An image file as 8-bit grey (OpenCV's reader); one-line errors.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    ndarray, shape (H, W), uint8

    Raises
    ------
    UserInputError
        Missing, not a file, or not an image OpenCV can decode (a corrupt or truncated file).

    Examples
    --------
    >>> import tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "bad.jpg")
    >>> _ = open(p, "wb").write(b"not an image")
    >>> read_view(p)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: ...bad.jpg: not an image that can be read (corrupt, truncated or ...)
    """
    if not os.path.exists(path):
        raise UserInputError(f"{path}: no such file")
    if not os.path.isfile(path):
        raise UserInputError(f"{path}: not a file")
    cv2 = _cv2()
    data = np.fromfile(path, dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data.size else None
    if image is None or image.ndim != 2 or min(image.shape) < 8:
        raise UserInputError(f"{path}: not an image that can be read (corrupt, truncated or not an image format)")
    return image


def _window(corners: np.ndarray) -> tuple[int, int]:
    """``cornerSubPix``'s half window: 11 px, less where the squares are small (a window reaching
    the next corner pulls the refinement onto it: 6 px off in OpenCV's left02.jpg with 11)."""
    from scipy.spatial import cKDTree

    nearest = cKDTree(corners).query(corners, k=2)[0][:, 1].min()
    half = int(np.clip(round(0.2 * nearest), 2, 11))
    return half, half


def _chessboard(cv2, image: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, str] | None:
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(image, (cols, rows), flags=flags)
    if found:
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
        corners = cv2.cornerSubPix(image, corners, _window(corners.reshape(-1, 2)), (-1, -1), criteria)
        return corners.reshape(-1, 2).astype(float), "findChessboardCorners+cornerSubPix"
    found, corners = cv2.findChessboardCornersSB(image, (cols, rows))
    if found:
        return corners.reshape(-1, 2).astype(float), "findChessboardCornersSB"
    return None


def _circles(cv2, image: np.ndarray, rows: int, cols: int, asymmetric: bool) -> tuple[np.ndarray, str] | None:
    flag = cv2.CALIB_CB_ASYMMETRIC_GRID if asymmetric else cv2.CALIB_CB_SYMMETRIC_GRID
    for grey in (image, 255 - image):                 # dark circles on light, or light on dark
        found, centres = cv2.findCirclesGrid(grey, (cols, rows), flags=flag)
        if found:
            return centres.reshape(-1, 2).astype(float), "findCirclesGrid"
    return None


def _dots(image: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, str] | None:
    from ..distortion.dots import detect_grid

    try:
        grid = detect_grid(image.astype(float), rows, cols)
    except UserInputError:
        return None
    return grid.reshape(-1, 2), "microcal.distortion.dots.detect_grid"


def _find(image: np.ndarray, target: str, rows: int, cols: int) -> tuple[np.ndarray, str] | None:
    if target == "dots":
        return _dots(image, rows, cols)
    cv2 = _cv2()
    if target == "chessboard":
        return _chessboard(cv2, image, rows, cols)
    return _circles(cv2, image, rows, cols, asymmetric=target == "asymmetric-circles")


def detect_target(image: np.ndarray, target: str, rows: int, cols: int, *,
                  square: float = 1.0) -> Detection | None:
    """Find a ``rows x cols`` target (or the same turned, ``cols x rows``) in a grey image.

    Parameters
    ----------
    image : ndarray, shape (H, W), uint8
        :func:`read_view`'s image.
    target : str
        One of :data:`TARGETS`.
    rows, cols : int
        Inner corners (chessboard) or circles and dots per column and per row.
    square : float
        The target's pitch (e.g. millimetres).

    Returns
    -------
    Detection or None
        None when the target is not found in either orientation.

    Examples
    --------
    >>> detect_target(np.full((64, 64), 128, np.uint8), "chessboard", 6, 9) is None
    True
    """
    _check_target(target)
    image = np.ascontiguousarray(image)
    for r, c in ((rows, cols), (cols, rows)) if rows != cols else ((rows, cols),):
        found = _find(image, target, r, c)
        if found is not None:
            points, detector = found
            return Detection(points, object_grid(target, r, c, square), r, c, detector)
    return None


@dataclass
class ViewRecord:
    """One input image of a calibration.

    Attributes
    ----------
    file : str
    detection : Detection or None
        None when the target was not found.
    reason : str or None
        Why the view is not used (target not found, trimmed).
    """

    file: str
    detection: Detection | None = None
    reason: str | None = None

    @property
    def used(self) -> bool:
        """Whether the view is fitted."""
        return self.detection is not None and self.reason is None


def find_targets(paths, target: str, rows: int, cols: int, *,
                 square: float = 1.0) -> tuple[list[ViewRecord], tuple[int, int]]:
    """Read every image and look for the target in each.

    Parameters
    ----------
    paths : sequence of path
        The images (all of one camera: one size).
    target, rows, cols, square
        As :func:`detect_target`.

    Returns
    -------
    records : list of ViewRecord
        One per image, in order (``reason`` says when the target was not found).
    size : (int, int)
        The images' width and height.

    Raises
    ------
    UserInputError
        An image that cannot be read, or images of different sizes (one line naming the file).
    """
    records, size, first = [], None, None
    for path in paths:
        image = read_view(path)
        shape = (int(image.shape[1]), int(image.shape[0]))
        if size is None:
            size, first = shape, path
        elif shape != size:
            raise UserInputError(f"{path}: image of {shape[0]}x{shape[1]} pixels, but {first} has "
                                 f"{size[0]}x{size[1]}: one camera's views have one size")
        det = detect_target(image, target, rows, cols, square=square)
        reason = None if det is not None else f"no {target} of {rows}x{cols} (or {cols}x{rows}) found"
        records.append(ViewRecord(os.fspath(path), det, reason))
    return records, size
