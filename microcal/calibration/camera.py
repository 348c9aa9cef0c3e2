"""The calibrated camera as data: ``camera.json`` and OpenCV's FileStorage YAML.

``camera.json`` (and ``microcal calibrate --json``) holds ``model``, ``rms_px``, ``camera_matrix``
(3x3), ``dist_coeffs`` (OpenCV's order ``k1, k2, p1, p2, k3[, k4, k5, k6]``, named in
``dist_names``), ``image_size`` ``[w, h]``, ``intrinsics`` and ``standard_errors`` by name
(None for the intrinsics held, listed in ``fixed``), ``at_bounds`` (always empty: the fit has
no box), ``leave_one_view_out_rms_px`` and ``views``: one per input image, in the order given,
with ``file``, ``used``, ``reason`` (why it was left out), ``rms_px``, ``lovo_rms_px``, ``rvec``,
``tvec``, ``n_points``, ``grid`` and ``detector``.

:func:`write_opencv_yaml` writes the file OpenCV's own calibration sample writes and
``cv2.FileStorage`` reads: ``image_width``, ``image_height``, ``camera_matrix``,
``distortion_coefficients``, ``avg_reprojection_error``, ``per_view_reprojection_errors``,
``nr_of_frames`` (written by OpenCV's writer into a temporary file renamed when complete).

Examples
--------
>>> cam = {"image_size": [640, 480], "camera_matrix": [[500, 0, 320], [0, 500, 240], [0, 0, 1]],
...        "dist_coeffs": [0.1, 0, 0, 0, 0], "rms_px": 0.2, "views": []}
>>> K, d, size = camera_arrays(cam, "camera.json")
>>> float(K[0, 0]), d.tolist(), size
(500.0, [0.1, 0.0, 0.0, 0.0, 0.0], (640, 480))
"""
from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

import numpy as np

from swarmfit.errors import UserInputError

from .fit import CameraFit
from .pinhole import DIST_NAMES
from .targets import ViewRecord

__all__ = ["camera_json", "camera_arrays", "write_opencv_yaml", "lovo_summary", "PinholeModel"]


def lovo_summary(lovo: np.ndarray, counts: Sequence[int]) -> float | None:
    """The RMS over every point of the left-out views' errors (None when not computed).

    Parameters
    ----------
    lovo : ndarray
        Each view's RMS when left out.
    counts : sequence of int
        Each view's points.

    Returns
    -------
    float or None

    Examples
    --------
    >>> lovo_summary(np.array([1.0, 2.0]), [10, 30])
    1.8027756377319946
    """
    lovo = np.asarray(lovo, dtype=float)
    if not lovo.size or not np.all(np.isfinite(lovo)):
        return None
    w = np.asarray(counts, dtype=float)
    return float(np.sqrt((w * lovo ** 2).sum() / w.sum()))


def _view_json(record: ViewRecord, fit: CameraFit | None, k: int | None, lovo) -> dict:
    out: dict[str, Any] = {"file": record.file, "used": record.used, "reason": record.reason}
    det = record.detection
    if det is not None:
        out.update({"n_points": int(len(det.image_points)), "grid": [det.rows, det.cols], "detector": det.detector})
    if k is not None and fit is not None:
        rvec, tvec = fit.poses[k]
        out.update({"rms_px": float(fit.view_rms_px[k]), "lovo_rms_px": None if lovo is None or
                    not np.isfinite(lovo[k]) else float(lovo[k]), "rvec": rvec.tolist(), "tvec": tvec.tolist()})
    return out


def camera_json(fit: CameraFit, records: Sequence[ViewRecord], *, lovo: np.ndarray | None = None,
                extra: Mapping[str, Any] | None = None) -> dict:
    """The ``camera.json`` object of a fit (module docstring).

    Parameters
    ----------
    fit : CameraFit
    records : sequence of ViewRecord
        Every input image, in order; the used ones in the order they were fitted.
    lovo : ndarray, optional
        :func:`~microcal.calibration.fit.leave_one_view_out` of the used views.
    extra : mapping, optional
        More keys (target, timings, runs).

    Returns
    -------
    dict
    """
    used = iter(range(fit.n_views))
    views = [_view_json(r, fit, next(used) if r.used else None, lovo) for r in records]
    counts = [len(r) for r in fit.residuals]
    out = {"model": "pinhole", "rational": fit.rational, "rms_px": fit.rms_px,
           "camera_matrix": fit.camera_matrix.tolist(), "dist_coeffs": fit.dist_coeffs.tolist(),
           "dist_names": list(DIST_NAMES[:8 if fit.rational else 5]), "image_size": list(fit.image_size),
           "intrinsics": fit.intrinsics_dict(), "standard_errors": fit.standard_errors, "fixed": list(fit.fixed),
           "at_bounds": [], "leave_one_view_out_rms_px": None if lovo is None else lovo_summary(lovo, counts),
           "n_views_used": fit.n_views, "n_points": fit.n_points, "converged": fit.converged,
           "n_iter": fit.n_iter, "message": fit.message, "fit_time_s": fit.time_s, "views": views}
    out.update(extra or {})
    return out


def camera_arrays(camera: Mapping[str, Any], where: str) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Camera matrix, distortion coefficients and image size of a ``camera.json`` object.

    Parameters
    ----------
    camera : mapping
    where : str
        The file (error messages).

    Returns
    -------
    K : ndarray, shape (3, 3)
    dist : ndarray, shape (5,) or (8,)
    size : (int, int)
    """
    try:
        K = np.asarray(camera["camera_matrix"], dtype=float)
        dist = np.asarray(camera["dist_coeffs"], dtype=float).ravel()
        size = tuple(int(v) for v in camera["image_size"])
    except (KeyError, TypeError, ValueError) as exc:
        raise UserInputError(f"{where}: not a camera file (camera_matrix, dist_coeffs, image_size): {exc}") from None
    if K.shape != (3, 3) or dist.size not in (4, 5, 8) or len(size) != 2 or not np.all(np.isfinite(K)):
        raise UserInputError(f"{where}: camera_matrix must be 3x3 and dist_coeffs hold 4, 5 or 8 numbers")
    return K, dist, (size[0], size[1])


class PinholeModel:
    """A calibrated pinhole camera used as ``undistort``'s and ``measure``'s model: corrected
    positions are the undistorted pixels with the same camera matrix (as ``cv2.undistortPoints``
    with ``P = K``).

    Parameters
    ----------
    camera_matrix : ndarray, shape (3, 3)
    dist_coeffs : ndarray, shape (4,), (5,) or (8,)
        OpenCV's order.
    size : (int, int)

    Examples
    --------
    >>> m = PinholeModel(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), np.array([-0.2, 0, 0, 0, 0]),
    ...                  (640, 480))
    >>> p = np.array([[600.0, 400.0], [320.0, 240.0]])
    >>> bool(np.allclose(m.distort(m.correct(p)), p)), m.correct(p)[1].tolist()
    (True, [320.0, 240.0])
    """

    draws = None  # no posterior draws: no intervals

    def __init__(self, camera_matrix: np.ndarray, dist_coeffs: np.ndarray, size) -> None:
        K = np.asarray(camera_matrix, dtype=float)
        d = np.asarray(dist_coeffs, dtype=float).ravel()
        self.intrinsics = np.zeros(12)
        self.intrinsics[:4] = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
        self.intrinsics[4:4 + d.size] = d
        self.size = (int(size[0]), int(size[1]))

    def distort(self, points: np.ndarray) -> np.ndarray:
        """Distorted pixels of undistorted pixels.

        Parameters
        ----------
        points : ndarray, shape (m, 2)
            Undistorted pixels (the same camera matrix).

        Returns
        -------
        ndarray, shape (m, 2)
            Where the camera sees them.
        """
        from .pinhole import _distort

        f, c = self.intrinsics[:2], self.intrinsics[2:4]
        n = (np.asarray(points, dtype=float).reshape(-1, 2) - c) / f
        xd, yd = _distort(self.intrinsics, n[:, 0], n[:, 1])[:2]
        return np.column_stack([xd, yd]) * f + c

    def correct(self, points: np.ndarray, iterations: int = 100) -> np.ndarray:
        """Undistorted pixels of distorted pixels (Newton steps on the distortion with a
        finite-difference 2x2 Jacobian, from the distorted point; they stop below 1e-12 px).

        Parameters
        ----------
        points : ndarray, shape (m, 2)
            Pixels of the photo.
        iterations : int
            Most Newton steps.

        Returns
        -------
        ndarray, shape (m, 2)
            The undistorted pixels with the same camera matrix.
        """
        from .pinhole import _distort

        f, c = self.intrinsics[:2], self.intrinsics[2:4]
        target = (np.asarray(points, dtype=float).reshape(-1, 2) - c) / f
        x = target.copy()
        h = 1e-7
        for _ in range(iterations):
            fx = np.column_stack(_distort(self.intrinsics, x[:, 0], x[:, 1])[:2])
            gx = np.column_stack(_distort(self.intrinsics, x[:, 0] + h, x[:, 1])[:2])
            gy = np.column_stack(_distort(self.intrinsics, x[:, 0], x[:, 1] + h)[:2])
            J = np.stack([(gx - fx) / h, (gy - fx) / h], axis=2)               # (m, 2, 2)
            step = np.linalg.solve(J, (fx - target)[:, :, None])[:, :, 0]
            x = x - step
            if np.max(np.abs(step * f), initial=0.0) < 1e-12:
                break
        return x * f + c

    def correct_interval(self, points: np.ndarray, level: float = 0.9):
        """No intervals: a camera file carries no posterior draws.

        Parameters
        ----------
        points : ndarray, shape (m, 2)
        level : float

        Raises
        ------
        UserInputError
            Always.
        """
        raise UserInputError("the camera file has no posterior draws: no intervals")


def write_opencv_yaml(path: str | os.PathLike, camera: Mapping[str, Any]) -> None:
    """OpenCV's FileStorage YAML of a ``camera.json`` object, written atomically.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.yml``/``.yaml`` file.
    camera : mapping
        :func:`camera_json`'s object.
    """
    import cv2

    from swarmfit.atomic import atomic_path

    K, dist, size = camera_arrays(camera, os.fspath(path))
    errors = [v["rms_px"] for v in camera.get("views", []) if v.get("used")]
    with atomic_path(path) as tmp:
        fs = cv2.FileStorage(os.fspath(tmp), cv2.FILE_STORAGE_WRITE)
        try:
            fs.write("image_width", int(size[0]))
            fs.write("image_height", int(size[1]))
            fs.write("nr_of_frames", len(errors))
            fs.write("camera_matrix", K)
            fs.write("distortion_coefficients", dist.reshape(-1, 1))
            fs.write("avg_reprojection_error", float(camera["rms_px"]))
            if errors:
                fs.write("per_view_reprojection_errors", np.asarray(errors, dtype=float).reshape(-1, 1))
        finally:
            fs.release()
