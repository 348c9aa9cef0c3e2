"""Levenberg-Marquardt bundle adjustment of a camera: shared intrinsics, one pose per view.

Minimises the sum of squared reprojection errors (pixels) over every detected target point of
every view (Zhang 2000, *A flexible new technique for camera calibration*, IEEE TPAMI 22(11),
section 3.2, equation 10, with the distortion of section 3.3 refined jointly) by the damped
Gauss-Newton iteration of Levenberg (1944) and Marquardt (1963): the step solves
``(J^T J + mu diag(J^T J)) dx = -J^T r`` and ``mu`` follows the gain ratio of each step
(Nielsen 1999, *Damping parameter in Marquardt's method*, IMM-REP-1999-05, the update
``mu *= max(1/3, 1 - (2 rho - 1)^3)``). The Jacobian is analytic (:mod:`.pinhole`); each
view's rotation moves by a small left rotation, so no step meets the singularity of a
rotation-vector parametrisation. ``J^T J`` is never formed whole: it is built in blocks (the
free intrinsics, each pose, and their cross terms; one small product per view) and the step
is solved through the Schur complement of the pose blocks (Triggs, McLauchlan, Hartley &
Fitzgibbon 2000, *Bundle adjustment - a modern synthesis*, section 6.1), so an iteration
costs one 6x6 solve per view and one solve in the intrinsics. The fit stops when a step
changes the cost by less than ``tol`` relative, or when even the quadratic model of the cost
promises less than that.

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

from dataclasses import dataclass, field
from functools import cached_property
from typing import Sequence

import numpy as np

from ..choices import CAMERA_FIX
from .pinhole import INTRINSIC_NAMES, _distort, _skew, as_rotation, project_jacobian, rotation_vector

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
    n_iter : int
    converged : bool
    message : str
    jacobian : ndarray, shape (2 n, k + 6 v)
        At the optimum (free intrinsics, then each pose's left rotation and translation), built
        when first asked for.
    """

    intrinsics: np.ndarray
    poses: list
    residuals: list
    n_iter: int
    converged: bool
    message: str
    _final: tuple = field(repr=False, compare=False, default=())

    @cached_property
    def jacobian(self) -> np.ndarray:
        """The stacked Jacobian at the optimum (class docstring)."""
        state, points, layout = self._final
        return _dense_jacobian(_with_jacobian(state, points, layout), points)

    @property
    def cost(self) -> float:
        """Sum of squared reprojection errors (pixels squared)."""
        return float(sum((r ** 2).sum() for r in self.residuals))


def _rodrigues_many(W: np.ndarray) -> np.ndarray:
    """:func:`~.pinhole.rodrigues` of every row of ``W`` (v, 3) -> (v, 3, 3)."""
    theta = np.linalg.norm(W, axis=1)
    K = _skew(W)
    small = theta < 1e-12
    t = np.where(small, 1.0, theta)
    a = np.where(small, 1.0, np.sin(t) / t)
    b = np.where(small, 0.0, (1 - np.cos(t)) / t ** 2)
    return np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)


@dataclass
class _Points:
    """Every view's points stacked: target points, detections, the view of each point."""

    X: np.ndarray
    q: np.ndarray
    view: np.ndarray
    splits: np.ndarray
    starts: np.ndarray

    @classmethod
    def of(cls, objects, images) -> "_Points":
        counts = [len(q) for q in images]
        splits = np.cumsum(counts)[:-1]
        return cls(np.vstack(objects), np.vstack(images), np.repeat(np.arange(len(counts)), counts), splits,
                   np.concatenate([[0], splits]).astype(int))


@dataclass
class _State:
    """Parameters and what was evaluated at them: residuals ``r`` (2 n) and, once asked for,
    the point Jacobians ``Ji`` (n, 2, k) and ``Jp`` (n, 2, 6)."""

    intr: np.ndarray
    R: np.ndarray
    t: np.ndarray
    r: np.ndarray
    Ji: np.ndarray | None = None
    Jp: np.ndarray | None = None

    @property
    def cost(self) -> float:
        return float(self.r @ self.r)


def _evaluate(intr, R, t, points: _Points, layout: Layout, need_jacobian: bool = True,
              check_rational: bool = True) -> _State | None:
    """The state at ``intr`` and the poses ``R`` (v, 3, 3), ``t`` (v, 3); None when not physical
    (a focal length <= 0, a point behind the camera, with ``check_rational`` a rational denominator
    <= 0: a step may not make one, a start may hold one)."""
    if intr[0] <= 0 or intr[1] <= 0:
        return None
    Rn, tn = R[points.view], t[points.view]
    Y = np.einsum("nij,nj->ni", Rn, points.X) + tn
    if np.min(Y[:, 2]) <= 0:
        return None
    if check_rational and np.any(intr[9:12]):
        r2 = (Y[:, 0] ** 2 + Y[:, 1] ** 2) / Y[:, 2] ** 2
        if np.min(1 + r2 * (intr[9] + r2 * (intr[10] + r2 * intr[11]))) <= 0:
            return None
    if not need_jacobian:
        uv = _project_camera_frame(intr, Y)
        Ji = Jp = None
    else:
        uv, Ji12, Jp = project_jacobian(intr, Rn, tn, points.X)
        Ji = (Ji12.reshape(-1, 12) @ layout.T).reshape(len(uv), 2, -1)
    if not np.all(np.isfinite(uv)):
        return None
    return _State(intr, R, t, (uv - points.q).ravel(), Ji, Jp)


def _with_jacobian(state: _State, points: _Points, layout: Layout) -> _State:
    if state.Ji is None:
        state = _evaluate(state.intr, state.R, state.t, points, layout, check_rational=False)
    return state


def _dense_jacobian(state: _State, points: _Points) -> np.ndarray:
    """The stacked Jacobian ``(2 n, k + 6 v)``: free intrinsics, then each pose's 6 columns."""
    n, k, v = len(points.q), state.Ji.shape[2], len(state.R)
    J = np.zeros((2 * n, k + 6 * v))
    J[:, :k] = state.Ji.reshape(2 * n, k)
    rows = np.arange(2 * n).reshape(n, 2, 1)
    J[rows, k + 6 * points.view[:, None, None] + np.arange(6)] = state.Jp
    return J


@dataclass
class _Normal:
    """The normal equations ``J^T J``, ``J^T r`` in blocks: intrinsics (k), each pose (6)."""

    A_ii: np.ndarray   # (k, k)
    A_ip: np.ndarray   # (v, k, 6)
    A_pp: np.ndarray   # (v, 6, 6)
    g_i: np.ndarray    # (k,)
    g_p: np.ndarray    # (v, 6)

    @classmethod
    def of(cls, state: _State, points: _Points) -> "_Normal":
        """The blocks from one product ``[Ji Jp r]^T [Ji Jp r]`` per view (rows of that view only)."""
        n, k = len(points.q), state.Ji.shape[2]
        M = np.concatenate([state.Ji, state.Jp, state.r.reshape(n, 2, 1)], axis=2).reshape(2 * n, k + 7)
        bounds = np.append(2 * points.starts, 2 * n)
        B = np.stack([M[a:b].T @ M[a:b] for a, b in zip(bounds[:-1], bounds[1:])])  # (v, k + 7, k + 7)
        return cls(B[:, :k, :k].sum(0), B[:, :k, k:k + 6], B[:, k:k + 6, k:k + 6], B[:, :k, -1].sum(0),
                   B[:, k:k + 6, -1])

    @property
    def gradient(self) -> np.ndarray:
        return np.concatenate([self.g_i, self.g_p.ravel()])

    def scales(self) -> np.ndarray:
        """The diagonal of ``J^T J`` (Marquardt's scaling), floored at 1e-12 of its largest."""
        diag = np.concatenate([np.diag(self.A_ii), np.einsum("vii->vi", self.A_pp).ravel()])
        return np.maximum(diag, 1e-12 * max(diag.max(), 1.0))

    def solve(self, mu: float, d: np.ndarray) -> np.ndarray:
        """``(J^T J + mu diag(d)) dx = -J^T r`` through the Schur complement of the pose blocks."""
        k, v = len(self.g_i), len(self.g_p)
        P = self.A_pp + mu * d[k:].reshape(v, 6)[:, :, None] * np.eye(6)
        rhs = np.concatenate([-self.g_p[:, :, None], np.transpose(self.A_ip, (0, 2, 1))], axis=2)
        sol = np.linalg.solve(P, rhs)                              # (v, 6, 1 + k)
        Pg, PC = sol[:, :, 0], sol[:, :, 1:]
        if k:
            S = self.A_ii + np.diag(mu * d[:k]) - np.einsum("vkj,vjl->kl", self.A_ip, PC)
            di = np.linalg.solve(S, -self.g_i - np.einsum("vkj,vj->k", self.A_ip, Pg))
        else:
            di = np.zeros(0)
        dp = Pg - np.einsum("vjl,l->vj", PC, di)
        return np.concatenate([di, dp.ravel()])


def _step(state: _State, dx: np.ndarray, layout: Layout):
    k = layout.T.shape[1]
    D = dx[k:].reshape(-1, 6)
    return state.intr + layout.T @ dx[:k], _rodrigues_many(D[:, :3]) @ state.R, state.t + D[:, 3:]


def _project_camera_frame(intr: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Pixel coordinates of camera-frame points ``Y`` (n, 3)."""
    x, y = Y[:, 0] / Y[:, 2], Y[:, 1] / Y[:, 2]
    xd, yd = _distort(intr, x, y)[:2]
    return np.column_stack([intr[0] * xd + intr[2], intr[1] * yd + intr[3]])


def bundle_adjust(intrinsics: np.ndarray, poses: Sequence[tuple[np.ndarray, np.ndarray]],
                  object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], layout: Layout, *,
                  max_iter: int = 200, tol: float = 1e-12, damping: float = 1e-3) -> Adjustment:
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
    damping : float
        The first step's ``mu`` (relative to ``diag(J^T J)``): 1e-3 from a closed-form start; a
        start at or next to the optimum (a refit without one view) converges in fewer steps with
        a smaller one (1e-7), as the step is then close to Gauss-Newton's.

    Returns
    -------
    Adjustment
    """
    objects = [np.column_stack([o, np.zeros(len(o))]) if o.shape[1] == 2 else np.asarray(o, float)
               for o in map(np.asarray, object_points)]
    images = [np.asarray(q, dtype=float) for q in image_points]
    points = _Points.of(objects, images)
    current = _evaluate(np.asarray(intrinsics, dtype=float).copy(), np.stack([as_rotation(r) for r, _ in poses]),
                        np.stack([np.asarray(t, float) for _, t in poses]), points, layout, check_rational=False)
    if current is None:
        raise ValueError("bundle_adjust: the start is not physical (a focal length <= 0 or a point behind the camera)")
    mu, nu, message, converged, it = float(damping), 2.0, "iteration limit", False, 0
    for it in range(1, max_iter + 1):
        current = _with_jacobian(current, points, layout)
        normal = _Normal.of(current, points)
        cost, g, d = current.cost, normal.gradient, normal.scales()
        accepted = False
        while not accepted and mu < 1e16:
            try:
                dx = normal.solve(mu, d)
            except np.linalg.LinAlgError:
                mu, nu = mu * nu, nu * 2
                continue
            predicted = float(dx @ (mu * d * dx - g))
            if 0 <= predicted <= tol * cost:        # even the model of the cost gains nothing: at the minimum
                break
            trial = _evaluate(*_step(current, dx, layout), points, layout, need_jacobian=False)
            new_cost = np.inf if trial is None else trial.cost
            rho = (cost - new_cost) / predicted if predicted > 0 else -1.0
            if rho > 0:
                accepted, current = True, trial
                mu, nu = mu * max(1 / 3, 1 - (2 * rho - 1) ** 3), 2.0
            else:
                mu, nu = mu * nu, nu * 2
        if not accepted:
            message, converged = ("converged: a step would lower the cost by less than tol relative"
                                  if mu < 1e16 else "no step lowers the cost (a minimum at working precision)"), True
            break
        scale = np.linalg.norm(np.concatenate([current.intr, current.t.ravel()]))
        if cost - new_cost <= tol * cost or np.linalg.norm(dx) <= tol * (scale + tol):
            message, converged = "converged: the cost and the parameters no longer change", True
            break
    residuals = np.split(current.r.reshape(-1, 2), points.splits)
    poses = [(rotation_vector(R), t) for R, t in zip(current.R, current.t)]
    return Adjustment(current.intr, poses, residuals, it, converged, message, (current, points, layout))
