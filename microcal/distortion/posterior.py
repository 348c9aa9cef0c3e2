"""The posterior of the 15-parameter distortion model (:mod:`microcal.distortion.model`), seeded from
a fit (:func:`microcal.distortion.fit.fit_distortion`): its draws go into model files and give the
rulers' intervals (the microscope paper's Table 13 validation, section 6.4.2).

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid
>>> g = synthetic_grid(7, 7, 120.0, seed=0)
>>> f = fit_distortion(g.detected, g.reference, g.size)
>>> draws, post = distortion_posterior(g.detected, g.reference, g.size, f, seed=1, max_time=5, n_keep=20)
>>> draws.shape
(20, 15)
"""
from __future__ import annotations

import numpy as np

from swarmfit.posterior import Schedule, sample_posterior
from swarmfit.runner import blas_one_thread

from .fit import DistortionFit, fit_distortion  # noqa: F401 (the examples use fit_distortion)
from .model import apply_model, distortion_problem, model_jacobian

__all__ = ["distortion_posterior", "prior_box"]


def prior_box(detected: np.ndarray, reference: np.ndarray, size, params: np.ndarray,
              width: float = 50.0) -> np.ndarray:
    """The flat prior's box: ``params +- width`` standard errors (``s^2 (J^T J)^-1`` at ``params``).

    Parameters
    ----------
    detected, reference, size
        As :func:`fit_distortion`.
    params : ndarray, shape (15,)
        The fit, ``h33 = 1``.
    width : float
        Half-width in standard errors.

    Returns
    -------
    ndarray, shape (15, 2)
        ``h33``'s row is (0.5, 1.5) (held at 1 by the posterior).

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> g = synthetic_grid(7, 7, 120.0, seed=0)
    >>> f = fit_distortion(g.detected, g.reference, g.size)
    >>> box = prior_box(g.detected, g.reference, g.size, f.params)
    >>> bool(np.all((box[:, 0] < f.params) & (f.params < box[:, 1])))
    True
    """
    free = [i for i in range(15) if i != 8]
    J = model_jacobian(params, detected, size)[:, free]
    r = (apply_model(params, detected, size) - np.asarray(reference, dtype=float).reshape(-1, 2)).ravel()
    dof = max(len(r) - len(free), 1)
    s2 = max(float(r @ r) / dof, 1e-12)
    se = np.sqrt(np.clip(np.diag(np.linalg.pinv(J.T @ J)) * s2, 1e-30, None))
    box = np.tile(np.asarray(params, dtype=float)[:, None], (1, 2))
    box[free, 0] -= width * se
    box[free, 1] += width * se
    box[8] = (0.5, 1.5)
    return box


def distortion_posterior(detected: np.ndarray, reference: np.ndarray, size,
                         fit: DistortionFit, *, seed=None, max_time: float | None = None,
                         max_steps: int = 20000, max_draws: int = 2000, n_keep: int = 400):
    """emcee posterior of the model seeded from a fit (flat prior in +-50 standard errors about the
    fit, from its Jacobian: the fit itself is unbounded; Gaussian detection noise of unknown sigma,
    ``h33`` held at 1: the homography's scale).

    Parameters
    ----------
    detected, reference, size
        As :func:`fit_distortion`.
    fit : DistortionFit
        The optimum (any method); its homography is rescaled to ``h33 = 1``.
    seed : int or Generator
    max_time : float or None
        Sampling time budget, seconds (None: only ``max_steps``, so the draws depend on the
        seed alone, not on the machine's load).
    max_steps : int
        Step budget of the sampler.
    max_draws : int
        Kept draws of the sampler.
    n_keep : int
        Draws returned (evenly thinned), for model files.

    Returns
    -------
    draws : ndarray, shape (n_keep, 15)
    posterior : swarmfit.posterior.Posterior

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> g = synthetic_grid(7, 7, 120.0, seed=0)
    >>> f = fit_distortion(g.detected, g.reference, g.size)
    >>> draws, post = distortion_posterior(g.detected, g.reference, g.size, f, seed=1, max_time=5,
    ...                                    n_keep=50)
    >>> draws.shape
    (50, 15)
    """
    x = np.asarray(fit.params, dtype=float).copy()
    x[:9] /= x[8]
    problem = distortion_problem(detected, reference, size, fix_h33=True,
                                 bounds=prior_box(detected, reference, size, x))
    start = x[problem.extra["free"]]
    with blas_one_thread():
        post = sample_posterior(problem, x0=start, seed=seed, mode="full", max_draws=max_draws,
                                schedule=Schedule(max_steps=max_steps, max_time=max_time))
    flat = post.samples.reshape(-1, problem.dim)
    pick = np.linspace(0, len(flat) - 1, min(n_keep, len(flat))).round().astype(int)
    return problem.extra["to_full"](flat[pick]), post
