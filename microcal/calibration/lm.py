"""Levenberg-Marquardt bundle adjustment of a camera: shared intrinsics, one pose per view.

Minimises the sum of squared reprojection errors (pixels) over every detected target point of
every view (Zhang 2000, *A flexible new technique for camera calibration*, IEEE TPAMI 22(11),
section 3.2, equation 10, with the distortion of section 3.3 refined jointly) by the damped
Gauss-Newton iteration of Levenberg (1944) and Marquardt (1963): the step solves
``(J^T J + mu diag(J^T J)) dx = -J^T r`` and ``mu`` follows the gain ratio of each step
(Nielsen 1999, *Damping parameter in Marquardt's method*, IMM-REP-1999-05, the update
``mu *= max(1/3, 1 - (2 rho - 1)^3)``). The Jacobian is analytic (:mod:`.pinhole`); each
view's rotation moves by a small left rotation, so no step meets the singularity of a
rotation-vector parametrisation.

Bounds only where physics needs them: a step giving a focal length that is not positive, a
target point behind the camera or a rational denominator that is not positive is refused
(treated as a failed step), so the optimum never sits on an artificial box.

The intrinsics that move are chosen by a *layout* (:func:`intrinsic_layout`): the rational
terms k4-k6 only with ``rational``, and ``fix`` holding the aspect ratio ``fx / fy``, the
principal point, the tangential terms ``p1, p2`` or ``k3`` at their start values (OpenCV's
``CALIB_FIX_ASPECT_RATIO``, ``CALIB_FIX_PRINCIPAL_POINT``, ``CALIB_ZERO_TANGENT_DIST``,
``CALIB_FIX_K3``).

Examples
--------
>>> from microcal.synth.camera import synthetic_views
>>> views = synthetic_views(n_views=4, seed=1, noise_px=0.0)
>>> start = views[0].intrinsics.copy(); start[4:] = 0; start[:2] *= 1.02
>>> out = bundle_adjust(start, [(v.rvec, v.tvec) for v in views], [v.object_points for v in views],
...                     [v.image_points for v in views], intrinsic_layout(start))
>>> bool(np.abs(out.intrinsics - views[0].intrinsics).max() < 1e-6)
True
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..choices import CAMERA_FIX
from .pinhole import INTRINSIC_NAMES, as_rotation, project_jacobian, rodrigues, rotation_vector

__all__ = ["FIX_CHOICES", "Layout", "intrinsic_layout", "bundle_adjust", "Adjustment"]

#: what ``fix`` may hold: the aspect ratio, the principal point, the tangential terms, k3
FIX_CHOICES = CAMERA_FIX


@dataclass(frozen=True)
class Layout:
    """Which intrinsics move: ``T`` maps the free vector's step to the 12 intrinsics' step.

    Attributes
    ----------
    T : ndarray, shape (12, k)
    names : tuple of str
        The free parameters (``fy`` carries ``fx`` with a fixed aspect ratio).
    fixed : tuple of str
        What ``fix`` held, and the rational terms when not ``rational``.
    """

    T: np.ndarray
    names: tuple
    fixed: tuple


def intrinsic_layout(start: np.ndarray, *, rational: bool = False, fix: Sequence[str] = ()) -> Layout:
    """The free intrinsics of a fit.

    Parameters
    ----------
    start : ndarray, shape (12,)
        The start (its ``fx / fy`` is the ratio kept by ``fix=("aspect",)``).
    rational : bool
        Free k4, k5, k6.
    fix : sequence of str
        From :data:`FIX_CHOICES`.

    Returns
    -------
    Layout

    Examples
    --------
    >>> intrinsic_layout(np.ones(12), fix=["aspect", "tangential"]).names
    ('fy', 'cx', 'cy', 'k1', 'k2', 'k3')
    """
    unknown = sorted(set(fix) - set(FIX_CHOICES))
    if unknown:
        from swarmfit.errors import UserInputError

        raise UserInputError(f"fix: unknown {', '.join(unknown)}; known: {', '.join(FIX_CHOICES)}")
    held = set()
    if "principal-point" in fix:
        held |= {"cx", "cy"}
    if "tangential" in fix:
        held |= {"p1", "p2"}
    if "k3" in fix:
        held.add("k3")
    if not rational:
        held |= {"k4", "k5", "k6"}
    columns, names = [], []
    for i, name in enumerate(INTRINSIC_NAMES):
        if name in held or (name == "fx" and "aspect" in fix):
            continue
        col = np.zeros(12)
        col[i] = 1.0
        if name == "fy" and "aspect" in fix:
            col[0] = start[0] / start[1]
        columns.append(col)
        names.append(name)
    fixed = tuple(n for n in INTRINSIC_NAMES if n in held) + (("fx/fy",) if "aspect" in fix else ())
    return Layout(np.array(columns).T.reshape(12, len(columns)), tuple(names), fixed)


@dataclass
class Adjustment:
    """The outcome of :func:`bundle_adjust`.

    Attributes
    ----------
    intrinsics : ndarray, shape (12,)
    poses : list of (rvec, tvec)
    residuals : list of ndarray (n_i, 2)
        Projected minus detected, pixels, per view.
    jacobian : ndarray, shape (2 n, k + 6 v)
        At the optimum (free intrinsics, then each pose's left rotation and translation).
    n_iter : int
    converged : bool
    message : str
    """

    intrinsics: np.ndarray
    poses: list
    residuals: list
    jacobian: np.ndarray
    n_iter: int
    converged: bool
    message: str

    @property
    def cost(self) -> float:
        """Sum of squared reprojection errors (pixels squared)."""
        return float(sum((r ** 2).sum() for r in self.residuals))


def _evaluate(intr, poses, points: "_Points", layout: Layout, need_jacobian: bool = True):
    """Residuals (per view) and the stacked Jacobian; None when the parameters are not physical."""
    if intr[0] <= 0 or intr[1] <= 0:
        return None
    R = np.stack([p[0] for p in poses])[points.view]
    t = np.stack([p[1] for p in poses])[points.view]
    if np.min(np.einsum("nj,nj->n", R[:, 2], points.X) + t[:, 2]) <= 0:
        return None
    uv, Ji, Jp = project_jacobian(intr, R, t, points.X)
    if not np.all(np.isfinite(uv)):
        return None
    res = uv - points.q
    residuals = np.split(res, points.splits)
    if not need_jacobian:
        return residuals, None
    k, n = layout.T.shape[1], len(uv)
    J = np.zeros((2 * n, k + 6 * len(poses)))
    J[:, :k] = Ji.reshape(-1, 12) @ layout.T
    rows = np.arange(2 * n).reshape(n, 2, 1)
    cols = k + 6 * points.view[:, None, None] + np.arange(6)
    J[rows, cols] = Jp
    return residuals, J


@dataclass
class _Points:
    """Every view's points stacked: target points, detections, the view of each point."""

    X: np.ndarray
    q: np.ndarray
    view: np.ndarray
    splits: np.ndarray

    @classmethod
    def of(cls, objects, images) -> "_Points":
        counts = [len(q) for q in images]
        return cls(np.vstack(objects), np.vstack(images), np.repeat(np.arange(len(counts)), counts),
                   np.cumsum(counts)[:-1])


def _rational_ok(intr, points: _Points, poses) -> bool:
    if not np.any(intr[9:12]):
        return True
    R = np.stack([p[0] for p in poses])[points.view]
    Y = np.einsum("nij,nj->ni", R, points.X) + np.stack([p[1] for p in poses])[points.view]
    r2 = (Y[:, 0] ** 2 + Y[:, 1] ** 2) / Y[:, 2] ** 2
    return bool(np.min(1 + r2 * (intr[9] + r2 * (intr[10] + r2 * intr[11]))) > 0)


def _step(intr, poses, dx, layout: Layout):
    k = layout.T.shape[1]
    new_intr = intr + layout.T @ dx[:k]
    new_poses = []
    for i, (R, tvec) in enumerate(poses):
        w, dt = dx[k + 6 * i:k + 6 * i + 3], dx[k + 6 * i + 3:k + 6 * i + 6]
        new_poses.append((rodrigues(w) @ R, tvec + dt))
    return new_intr, new_poses


def bundle_adjust(intrinsics: np.ndarray, poses: Sequence[tuple[np.ndarray, np.ndarray]],
                  object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], layout: Layout, *,
                  max_iter: int = 200, tol: float = 1e-12) -> Adjustment:
    """Refine the free intrinsics and every pose by Levenberg-Marquardt (module docstring).

    Parameters
    ----------
    intrinsics : ndarray, shape (12,)
        The start (:data:`~microcal.calibration.pinhole.INTRINSIC_NAMES`).
    poses : sequence of (rvec, tvec)
        Each view's start.
    object_points, image_points : sequences of ndarray
        Each view's target points ``(n_i, 3)`` and their detections ``(n_i, 2)``.
    layout : Layout
        The free intrinsics (:func:`intrinsic_layout`; no column: poses only).
    max_iter : int
        Iterations at most.
    tol : float
        Stop when a step changes the cost by less than ``tol`` relative, or moves the
        parameters by less than ``tol`` relative.

    Returns
    -------
    Adjustment
    """
    objects = [np.column_stack([o, np.zeros(len(o))]) if o.shape[1] == 2 else np.asarray(o, float)
               for o in map(np.asarray, object_points)]
    images = [np.asarray(q, dtype=float) for q in image_points]
    intr = np.asarray(intrinsics, dtype=float).copy()
    poses = [(as_rotation(r).copy(), np.asarray(t, float).copy()) for r, t in poses]
    points = _Points.of(objects, images)
    current = _evaluate(intr, poses, points, layout)
    if current is None:
        raise ValueError("bundle_adjust: the start is not physical (a focal length <= 0 or a point behind the camera)")
    mu, nu, message, converged, it = None, 2.0, "iteration limit", False, 0
    for it in range(1, max_iter + 1):
        res, J = current
        r = np.concatenate([q.ravel() for q in res])
        cost = float(r @ r)
        A, g = J.T @ J, J.T @ r
        d = np.maximum(np.diag(A), 1e-12 * max(np.diag(A).max(), 1.0))
        mu = 1e-3 if mu is None else mu
        accepted = False
        while not accepted and mu < 1e16:
            try:
                dx = np.linalg.solve(A + mu * np.diag(d), -g)
            except np.linalg.LinAlgError:
                mu, nu = mu * nu, nu * 2
                continue
            trial_intr, trial_poses = _step(intr, poses, dx, layout)
            trial = _evaluate(trial_intr, trial_poses, points, layout) \
                if _rational_ok(trial_intr, points, trial_poses) else None
            new_cost = np.inf if trial is None else float(sum((q ** 2).sum() for q in trial[0]))
            predicted = float(dx @ (mu * d * dx - g))
            rho = (cost - new_cost) / predicted if predicted > 0 else -1.0
            if rho > 0:
                accepted = True
                intr, poses, current = trial_intr, trial_poses, trial
                mu, nu = mu * max(1 / 3, 1 - (2 * rho - 1) ** 3), 2.0
            else:
                mu, nu = mu * nu, nu * 2
        if not accepted:
            message, converged = "no step lowers the cost (a minimum at working precision)", True
            break
        scale = np.linalg.norm(np.concatenate([intr, *[t for _, t in poses]]))
        if cost - new_cost <= tol * cost or np.linalg.norm(dx) <= tol * (scale + tol):
            message, converged = "converged: the cost and the parameters no longer change", True
            break
    res, J = current
    poses = [(rotation_vector(R), t) for R, t in poses]
    return Adjustment(intr, poses, res, J, it, converged, message)
