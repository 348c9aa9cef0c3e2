"""Camera calibration from several views of a planar target: the fit, its errors, repeated runs.

:func:`fit_camera` starts from Zhang's closed form (:mod:`.zhang`) and refines the intrinsics
and every view's pose by Levenberg-Marquardt with the analytic Jacobian (:mod:`.lm`). The
standard errors are those of the linearised least-squares problem at the optimum:
``cov = s^2 (J^T J)^-1`` with ``s^2`` the residual sum of squares over its degrees of freedom
(Zhang 2000, section 3.2 notes the same; Hartley & Zisserman 2004, *Multiple View Geometry*,
section 5.2, the covariance of an ML estimate). :func:`leave_one_view_out` refits without each
view and measures that view with its pose fitted to the refitted camera: an error the view did
not help to fit. :func:`repeat_camera` repeats the fit from seeded starts through
:func:`swarmfit.runner.run_units` (the same optimum from every start is the check).

Examples
--------
>>> from microcal.synth.camera import synthetic_views
>>> views = synthetic_views(n_views=6, seed=2, noise_px=0.1)
>>> fit = fit_camera([v.object_points for v in views], [v.image_points for v in views], views[0].size)
>>> bool(abs(fit.intrinsics[0] - views[0].intrinsics[0]) < 5 * fit.standard_errors["fx"]), fit.n_views
(True, 6)
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from swarmfit.errors import UserInputError

from .lm import Adjustment, Layout, bundle_adjust, intrinsic_layout
from .pinhole import INTRINSIC_NAMES, camera_matrix, dist_coeffs
from .zhang import zhang_start

__all__ = ["CameraFit", "fit_camera", "fit_pose", "leave_one_view_out", "repeat_camera", "check_views"]



def one_blas_thread(func):
    """Run ``func`` with BLAS limited to one thread (:func:`swarmfit.runner.blas_one_thread`).

    Every product of a calibration is small (a view's 108 x 16 block, a 9 x 9 solve): a
    multi-threaded BLAS only spins, and on a loaded machine it made the 13 opencv-doc views take
    5.3 s instead of 1.3 s (wall clock, load average 14 on 2 cores; CPU 952 ms against 122 ms).

    Parameters
    ----------
    func : callable

    Returns
    -------
    callable
        ``func`` wrapped (its name and docstring kept).

    Examples
    --------
    >>> one_blas_thread(sum)([1, 2])
    3
    """
    from swarmfit.runner import blas_one_thread

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with blas_one_thread():
            return func(*args, **kwargs)

    return wrapper


#: the first damping of a refit that starts at or next to its optimum (:func:`leave_one_view_out`,
#: :func:`fit_pose` from a given pose): nearly a Gauss-Newton step (``bundle_adjust``'s ``damping``)
WARM_DAMPING = 1e-7


@dataclass
class CameraFit:
    """A calibrated camera.

    Attributes
    ----------
    intrinsics : ndarray, shape (12,)
        :data:`~microcal.calibration.pinhole.INTRINSIC_NAMES` order (k4-k6 zero unless ``rational``).
    poses : list of (rvec, tvec)
        One per view fitted.
    residuals : list of ndarray (n_i, 2)
        Projected minus detected, pixels.
    image_size : (int, int)
    rational : bool
    free : tuple of str
        The intrinsics fitted.
    fixed : tuple of str
        The intrinsics held.
    covariance : ndarray, shape (12, 12)
        Of the intrinsics (zero rows for those held).
    n_iter : int
    converged : bool
    message : str
    time_s : float
        Closed-form start and refinement.
    seed : int or None
        The start's seed (:func:`repeat_camera`), None for Zhang's start.
    """

    intrinsics: np.ndarray
    poses: list
    residuals: list
    image_size: tuple[int, int]
    rational: bool
    free: tuple
    fixed: tuple
    covariance: np.ndarray
    n_iter: int
    converged: bool
    message: str
    time_s: float
    seed: int | None = None
    extra: dict = field(default_factory=dict, repr=False)

    @property
    def n_views(self) -> int:
        """Views fitted."""
        return len(self.poses)

    @property
    def n_points(self) -> int:
        """Target points fitted, every view."""
        return int(sum(len(r) for r in self.residuals))

    @property
    def rms_px(self) -> float:
        """Root-mean-square reprojection error over every point, pixels (OpenCV's ``rms``)."""
        return float(np.sqrt(sum((r ** 2).sum() for r in self.residuals) / self.n_points))

    @property
    def view_rms_px(self) -> np.ndarray:
        """Each view's root-mean-square reprojection error, pixels."""
        return np.array([np.sqrt((r ** 2).sum(1).mean()) for r in self.residuals])

    @property
    def camera_matrix(self) -> np.ndarray:
        """``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return camera_matrix(self.intrinsics)

    @property
    def dist_coeffs(self) -> np.ndarray:
        """OpenCV's ``distCoeffs`` (5, or 8 with ``rational``)."""
        return dist_coeffs(self.intrinsics, self.rational)

    @property
    def standard_errors(self) -> dict[str, float | None]:
        """Standard error of each intrinsic (None for those held), from ``J^T J``."""
        names = INTRINSIC_NAMES[:12 if self.rational else 9]
        se = np.sqrt(np.clip(np.diag(self.covariance), 0, None))
        held = set(self.fixed)
        return {n: (None if n in held else float(se[i])) for i, n in enumerate(names)}

    def estimate(self):
        """The fit for :func:`swarmfit.fit_report.fit_report` (``microcal calibrate --report``): the
        intrinsics with their standard errors (undetermined for those ``fixed``) and covariance.

        Returns
        -------
        swarmfit.fit_report.Estimate
        """
        from swarmfit.fit_report import Estimate

        names = list(self.intrinsics_dict())
        info = [("model", "pinhole (rational)" if self.rational else "pinhole"),
                ("converged", f"{self.converged} ({self.message})" if self.message else self.converged),
                ("iterations", self.n_iter), ("views", self.n_views), ("points", self.n_points),
                ("rms", f"{self.rms_px:.6g} px"), ("fixed", ", ".join(self.fixed) or "none")]
        se = [self.standard_errors[n] for n in names]
        return Estimate(names, self.intrinsics[:len(names)], se, self.covariance[:len(names), :len(names)], info)

    def intrinsics_dict(self) -> dict[str, float]:
        """The intrinsics by name.

        Returns
        -------
        dict of str to float
            k4-k6 only with ``rational``.
        """
        names = INTRINSIC_NAMES[:12 if self.rational else 9]
        return {n: float(v) for n, v in zip(names, self.intrinsics)}


def check_views(object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray]) -> tuple[list, list]:
    """The views as float arrays; one-line errors naming the view.

    Parameters
    ----------
    object_points, image_points : sequences of array_like
        Per view, ``(n_i, 3)`` (or ``(n_i, 2)``, ``Z = 0``) and ``(n_i, 2)``.

    Returns
    -------
    objects : list of ndarray (n_i, 3)
    images : list of ndarray (n_i, 2)

    Examples
    --------
    >>> check_views([np.zeros((3, 2))], [np.zeros((4, 2))])
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: views[0]: 3 target points for 4 image points
    """
    if len(object_points) != len(image_points) or not len(image_points):
        raise UserInputError(f"views: {len(object_points)} target point sets for {len(image_points)} image point sets")
    objects, images = [], []
    for i, (o, q) in enumerate(zip(object_points, image_points)):
        o, q = np.asarray(o, dtype=float), np.asarray(q, dtype=float)
        if o.ndim != 2 or o.shape[1] not in (2, 3) or q.ndim != 2 or q.shape[1] != 2:
            raise UserInputError(f"views[{i}]: expected target points (n, 3) and image points (n, 2)")
        if len(o) != len(q):
            raise UserInputError(f"views[{i}]: {len(o)} target points for {len(q)} image points")
        if len(q) < 4:
            raise UserInputError(f"views[{i}]: {len(q)} points; a view needs at least 4")
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(q))):
            raise UserInputError(f"views[{i}]: non-finite coordinates")
        objects.append(np.column_stack([o, np.zeros(len(o))]) if o.shape[1] == 2 else o)
        images.append(q)
    return objects, images


def _start_vector(K: np.ndarray) -> np.ndarray:
    start = np.zeros(12)
    start[:4] = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    return start


def _covariance(adj: Adjustment, layout: Layout) -> np.ndarray:
    """``s^2 (J^T J)^-1`` of the intrinsics (12 x 12), zero where held."""
    J = adj.jacobian
    dof = J.shape[0] - J.shape[1]
    s2 = adj.cost / dof if dof > 0 else np.nan
    cov_free = s2 * np.linalg.pinv(J.T @ J)[:layout.T.shape[1], :layout.T.shape[1]]
    return layout.T @ cov_free @ layout.T.T


def _jittered(start: np.ndarray, size, rng: np.random.Generator) -> np.ndarray:
    """A start near ``start``: focal lengths within +-5 %, the principal point within 2 % of the size."""
    out = start.copy()
    out[:2] *= 1 + rng.uniform(-0.05, 0.05, 2)
    out[2:4] += rng.uniform(-0.02, 0.02, 2) * np.asarray(size, dtype=float)
    return out


@one_blas_thread
def fit_camera(object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], image_size: Sequence[int], *,
               rational: bool = False, fix: Sequence[str] = (), seed: int | None = None,
               max_iter: int = 200) -> CameraFit:
    """Calibrate a pinhole camera with Brown-Conrady distortion from views of a planar target.

    Parameters
    ----------
    object_points : sequence of ndarray (n_i, 3) or (n_i, 2)
        Each view's target points (``Z = 0``).
    image_points : sequence of ndarray (n_i, 2)
        Their detections, pixels.
    image_size : (int, int)
        Width and height.
    rational : bool
        Fit k4-k6 too (OpenCV's ``CALIB_RATIONAL_MODEL``).
    fix : sequence of str
        From :data:`~microcal.calibration.lm.FIX_CHOICES`.
    seed : int, optional
        Start from Zhang's solution with the focal lengths and principal point jittered by this
        seed (:func:`repeat_camera`); None: Zhang's solution itself.
    max_iter : int
        Levenberg-Marquardt iterations at most.

    Returns
    -------
    CameraFit

    Examples
    --------
    >>> from microcal.synth.camera import synthetic_views
    >>> vs = synthetic_views(n_views=4, seed=5, noise_px=0.0)
    >>> fit = fit_camera([v.object_points for v in vs], [v.image_points for v in vs], (640, 480), fix=["k3"])
    >>> fit.fixed, bool(fit.rms_px < 0.05)
    (('k3', 'k4', 'k5', 'k6'), True)
    """
    objects, images = check_views(object_points, image_points)
    size = (int(image_size[0]), int(image_size[1]))
    t0 = time.perf_counter()
    K, poses = zhang_start(objects, images, size)
    start = _start_vector(K)
    if seed is not None:
        start = _jittered(start, size, np.random.default_rng(seed))
    if "principal-point" in fix:
        start[2:4] = (np.asarray(size, dtype=float) - 1) / 2
    layout = intrinsic_layout(start, rational=rational, fix=fix)
    adj = bundle_adjust(start, poses, objects, images, layout, max_iter=max_iter)
    return CameraFit(adj.intrinsics, adj.poses, adj.residuals, size, bool(rational), layout.names, layout.fixed,
                     _covariance(adj, layout), adj.n_iter, adj.converged, adj.message,
                     time.perf_counter() - t0, seed, {"fix": tuple(fix)})


def fit_pose(intrinsics: np.ndarray, object_points: np.ndarray, image_points: np.ndarray,
             start: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pose of one view for a known camera (its intrinsics held).

    Parameters
    ----------
    intrinsics : ndarray, shape (12,)
    object_points : ndarray, shape (n, 3) or (n, 2)
    image_points : ndarray, shape (n, 2)
    start : (rvec, tvec), optional
        Default: from the view's homography with the distortion ignored. A given start is taken
        to be near the optimum (its first step nearly Gauss-Newton's, :data:`WARM_DAMPING`).

    Returns
    -------
    rvec, tvec : ndarray, shape (3,)
    residuals : ndarray, shape (n, 2)
    """
    from .zhang import homography, pose_from_homography

    (X,), (q,) = check_views([object_points], [image_points])
    damping = WARM_DAMPING
    if start is None:
        start, damping = pose_from_homography(camera_matrix(intrinsics), homography(X[:, :2], q)), 1e-3
    layout = Layout(np.zeros((12, 0)), (), INTRINSIC_NAMES)
    adj = bundle_adjust(intrinsics, [start], [X], [q], layout, damping=damping)
    return adj.poses[0][0], adj.poses[0][1], adj.residuals[0]


@one_blas_thread
def leave_one_view_out(fit: CameraFit, object_points: Sequence[np.ndarray],
                       image_points: Sequence[np.ndarray]) -> np.ndarray:
    """Each view's RMS error (pixels) for the camera fitted without it (its pose fitted alone).

    Parameters
    ----------
    fit : CameraFit
        The fit of every view (its options are reused).
    object_points, image_points : sequences of ndarray
        The same views, in the same order.

    Returns
    -------
    ndarray, shape (n_views,)
        NaN when fewer than two views remain to fit (the camera without the view is not determined).
    """
    objects, images = check_views(object_points, image_points)
    out = np.full(len(objects), np.nan)
    if len(objects) < 3:
        return out
    for i in range(len(objects)):
        keep = [j for j in range(len(objects)) if j != i]
        layout = intrinsic_layout(fit.intrinsics, rational=fit.rational, fix=fit.extra.get("fix", ()))
        adj = bundle_adjust(fit.intrinsics, [fit.poses[j] for j in keep], [objects[j] for j in keep],
                            [images[j] for j in keep], layout, damping=WARM_DAMPING)
        _, _, res = fit_pose(adj.intrinsics, objects[i], images[i], start=fit.poses[i])
        out[i] = np.sqrt((res ** 2).sum(1).mean())
    return out


def _one_run(objects, images, size, rational, fix, seed) -> CameraFit:
    return fit_camera(objects, images, size, rational=rational, fix=fix, seed=seed)


def repeat_camera(object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], image_size: Sequence[int],
                  *, runs: int = 10, seed: int = 0, rational: bool = False, fix: Sequence[str] = (),
                  execution: Any = None, checkpoint: Any = None) -> list[CameraFit]:
    """``runs`` fits from seeded starts near Zhang's (:func:`fit_camera` with ``seed``).

    Parameters
    ----------
    object_points, image_points, image_size, rational, fix
        As :func:`fit_camera`.
    runs : int
    seed : int
        Study seed; run ``k``'s start seed is :func:`swarmfit.rng.spawn_seeds` ``(seed, runs)[k]``.
    execution : swarmfit.execution.Execution or mapping, optional
        Where the runs go (executor, workers, scheduler, progress; with a ``checkpoint`` folder each
        finished run is saved there, signed by the points, seed and options).
    checkpoint : swarmfit.runner.Checkpoint, optional
        An open checkpoint instead (the command line's ``--save DIR/calibrate.runs``).

    Returns
    -------
    list of CameraFit
        In run order.

    Examples
    --------
    >>> from microcal.synth.camera import synthetic_views
    >>> vs = synthetic_views(n_views=4, seed=6)
    >>> fits = repeat_camera([v.object_points for v in vs], [v.image_points for v in vs], (640, 480), runs=2)
    >>> bool(abs(fits[0].rms_px - fits[1].rms_px) < 1e-9)       # the same minimum from both starts
    True
    >>> bool(abs(fits[0].intrinsics[0] - fits[1].intrinsics[0]) < 1e-3)   # fx within 1e-3 px (its SE: 1.3 px)
    True
    """
    from swarmfit.execution import as_execution
    from swarmfit.rng import spawn_seeds
    from swarmfit.runner import Unit, run_units

    objects, images = check_views(object_points, image_points)
    if int(runs) < 1:
        raise UserInputError(f"runs: expected a positive integer, got {runs}")
    ex = as_execution(execution)
    size = (int(image_size[0]), int(image_size[1]))
    units = [Unit(f"run{k:04d}", (objects, images, size, bool(rational), tuple(fix), s))
             for k, s in enumerate(spawn_seeds(seed, int(runs)))]
    signature = None
    if checkpoint is None and ex.checkpoint is not None:   # a checkpoint folder: what changes the results
        import hashlib

        digest = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in (*objects, *images)))
        signature = {"task": "calibrate", "seed": int(seed), "runs": int(runs), "size": list(size),
                     "rational": bool(rational), "fix": list(fix), "points_sha256": digest.hexdigest()}
    return run_units(_one_run, units, execution=ex, checkpoint=checkpoint, signature=signature,
                     desc="calibrate runs")
