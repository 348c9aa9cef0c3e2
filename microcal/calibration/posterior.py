"""The posterior of a camera calibration: emcee intervals for every intrinsic, seeded from the fit.

The walkers move in the free intrinsics, each view's pose (a small rotation ``w`` applied on the
left of the fitted rotation, and the translation) and the noise level: the likelihood is
Gaussian, the same ``sigma`` (pixels, per coordinate) for every detection, the prior flat
(uniform in a box of +-50 standard errors about the fit, far beyond any draw, and flat in
``log sigma``). The sampling is :func:`swarmfit.posterior.sample_posterior` in ``"full"`` mode,
started from the fit and its Laplace covariance (``J^T J``), with every walker's residuals
computed at once (:func:`camera_problem`'s ``batch_residuals``). Intervals are equal-tailed.

Examples
--------
>>> from microcal.calibration.fit import fit_camera
>>> from microcal.synth.camera import synthetic_views
>>> vs = synthetic_views(n_views=3, seed=8, rows=4, cols=5)
>>> objects, images = [v.object_points for v in vs], [v.image_points for v in vs]
>>> fit = fit_camera(objects, images, (640, 480), fix=["tangential", "k3"])
>>> post = camera_posterior(fit, objects, images, seed=1, max_time=None, max_steps=60)
>>> sorted(post.intervals)[:2], post.level
(['cx', 'cy'], 0.9)
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .fit import CameraFit, check_views
from .lm import intrinsic_layout
from .pinhole import as_rotation

__all__ = ["CameraPosterior", "camera_problem", "camera_posterior"]


@dataclass
class CameraPosterior:
    """Posterior draws of the intrinsics and their intervals.

    Attributes
    ----------
    names : tuple of str
        The free intrinsics.
    draws : ndarray, shape (n, len(names))
    intervals : dict of str to (float, float)
        Equal-tailed intervals at ``level``.
    medians : dict of str to float
    level : float
    sigma_px : float
        Median noise level per coordinate.
    converged : bool
    tau_max : float
    n_draws : int
    message : str
    time_s : float
    posterior : swarmfit.posterior.Posterior
    """

    names: tuple
    draws: np.ndarray
    intervals: dict
    medians: dict
    level: float
    sigma_px: float
    converged: bool
    tau_max: float
    n_draws: int
    message: str
    time_s: float
    posterior: Any = None

    def as_json(self) -> dict:
        """The ``posterior`` object of ``camera.json``.

        Returns
        -------
        dict
            ``level``, ``intervals`` (name -> [lo, hi]), ``medians``, ``sigma_px``, ``n_draws``,
            ``converged``, ``tau_max``, ``message``, ``sampling_time_s`` and ArviZ's ``r_hat``, ``ess_bulk``,
            ``ess_tail`` of every interval's parameter.
        """
        return {"level": self.level, "intervals": {n: list(v) for n, v in self.intervals.items()},
                "medians": self.medians, "sigma_px": self.sigma_px, "n_draws": self.n_draws,
                "converged": self.converged, "tau_max": self.tau_max, "message": self.message,
                "sampling_time_s": self.time_s, **self.posterior.convergence_json(self.intervals)}


def _rotations(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for rotation vectors ``w`` (..., 3) -> (..., 3, 3)."""
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0, np.sin(safe) / safe)
    b = np.where(small, 0.5, (1 - np.cos(safe)) / safe ** 2)
    return np.eye(3) + a * K + b * (K @ K)


def _batch_project(intr: np.ndarray, R: np.ndarray, t: np.ndarray, X: Sequence[np.ndarray]) -> np.ndarray:
    """Pixels of every point for every walker: intr (n, 12), R (n, V, 3, 3), t (n, V, 3), X per view -> (n, N, 2)."""
    Y = np.concatenate([np.einsum("nij,pj->npi", R[:, v], Xv) + t[:, v, None] for v, Xv in enumerate(X)], axis=1)
    z = Y[..., 2]
    x, y = Y[..., 0] / z, Y[..., 1] / z
    k1, k2, p1, p2, k3, k4, k5, k6 = (intr[:, i:i + 1] for i in range(4, 12))
    r2 = x * x + y * y
    s = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * s + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * s + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([intr[:, :1] * xd + intr[:, 2:3], intr[:, 1:2] * yd + intr[:, 3:4]], -1)


def camera_problem(fit: CameraFit, object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], *,
                   box_se: float = 50.0):
    """The calibration's least squares as a :class:`swarmfit.Problem` about the fit.

    Parameters
    ----------
    fit : CameraFit
    object_points, image_points : sequences of ndarray
        The views fitted, in order.
    box_se : float
        Half-width of the flat prior's box, in standard errors of the fit.

    Returns
    -------
    problem : swarmfit.Problem
        Coordinates: the free intrinsics, then per view ``w`` (3) and ``t`` (3); residuals
        projected minus detected (pixels), vectorised over walkers.
    x_hat : ndarray
        The fit in these coordinates.
    """
    from swarmfit.problem import Problem

    objects, images = check_views(object_points, image_points)
    layout = intrinsic_layout(fit.intrinsics, rational=fit.rational, fix=fit.extra.get("fix", ()))
    k, V = layout.T.shape[1], fit.n_views
    q = np.vstack(images)
    R_hat = np.stack([as_rotation(r) for r, _ in fit.poses])
    free_hat = np.linalg.lstsq(layout.T, fit.intrinsics, rcond=None)[0] if k else np.zeros(0)
    x_hat = np.concatenate([free_hat, *[np.concatenate([np.zeros(3), t]) for _, t in fit.poses]])

    def batch_residuals(P: np.ndarray) -> np.ndarray:
        P = np.atleast_2d(P)
        intr = fit.intrinsics + (P[:, :k] - free_hat) @ layout.T.T
        poses = P[:, k:].reshape(len(P), V, 6)
        R = _rotations(poses[..., :3]) @ R_hat
        return (_batch_project(intr, R, poses[..., 3:], objects) - q).reshape(len(P), -1)

    J = _adjustment_jacobian(fit, objects, images, layout)
    dof = max(J.shape[0] - J.shape[1], 1)
    cov = (sum((r ** 2).sum() for r in fit.residuals) / dof) * np.linalg.pinv(J.T @ J)
    half = box_se * np.sqrt(np.clip(np.diag(cov), 1e-24, None))
    names = list(layout.names) + [f"view{v}_{c}" for v in range(V) for c in ("wx", "wy", "wz", "tx", "ty", "tz")]
    problem = Problem.from_residuals(lambda p: batch_residuals(p[None])[0], np.column_stack([x_hat - half,
                                     x_hat + half]), batch_residuals=batch_residuals, scale=1.0, names=names,
                                     name="camera")
    problem.extra["batch_residuals"] = batch_residuals    # the posterior engine's batched residuals
    return problem, x_hat


def _adjustment_jacobian(fit, objects, images, layout) -> np.ndarray:
    from .lm import bundle_adjust

    return bundle_adjust(fit.intrinsics, fit.poses, objects, images, layout, max_iter=1).jacobian


def camera_posterior(fit: CameraFit, object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], *,
                     seed=None, level: float = 0.9, max_time: float | None = None, max_steps: int = 20000,
                     max_draws: int = 4000) -> CameraPosterior:
    """emcee intervals for every free intrinsic (module docstring).

    Parameters
    ----------
    fit : CameraFit
        The optimum (:func:`~microcal.calibration.fit.fit_camera`).
    object_points, image_points : sequences of ndarray
        The views it fitted, in order.
    seed : int or Generator, optional
    level : float
        Interval probability.
    max_time : float or None
        Sampling time budget, seconds (None: the step budget alone, so the draws depend on the
        seed only).
    max_steps : int
        Step budget of the sampler.
    max_draws : int
        Kept draws.

    Returns
    -------
    CameraPosterior
    """
    from swarmfit.chain import Schedule
    from swarmfit.posterior import sample_posterior
    from swarmfit.runner import blas_one_thread

    if not 0 < level < 1:
        from swarmfit.errors import UserInputError

        raise UserInputError(f"level: expected a probability in (0, 1), got {level}")
    problem, x_hat = camera_problem(fit, object_points, image_points)
    with blas_one_thread():
        post = sample_posterior(problem, x0=x_hat, seed=seed, mode="full", max_draws=max_draws,
                                schedule=Schedule(max_steps=max_steps, max_time=max_time, chunk=100,
                                                  min_steps=min(max_steps, Schedule().min_steps)))
    names = tuple(n for n in problem.names if not n.startswith("view"))
    draws = post.samples.reshape(-1, problem.dim)[:, :len(names)]
    lo, hi = np.percentile(draws, [50 * (1 - level), 50 * (1 + level)], axis=0)
    return CameraPosterior(names, draws, {n: (float(a), float(b)) for n, a, b in zip(names, lo, hi)},
                           {n: float(v) for n, v in zip(names, np.median(draws, 0))}, float(level),
                           float(np.median(post.sigma)), bool(post.converged), float(np.max(post.tau)),
                           int(len(draws)), post.message, float(post.time_s), post)


