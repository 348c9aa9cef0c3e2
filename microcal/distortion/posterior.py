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
from .model import LSQ_BOUNDS, distortion_problem

__all__ = ["distortion_posterior"]


def distortion_posterior(detected: np.ndarray, reference: np.ndarray, size,
                         fit: DistortionFit, *, seed=None, max_time: float | None = 30.0,
                         max_steps: int = 20000, max_draws: int = 2000, n_keep: int = 400):
    """emcee posterior of the model seeded from a fit (flat prior in :data:`LSQ_BOUNDS`,
    Gaussian detection noise of unknown sigma, ``h33`` held at 1: the homography's scale).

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
    problem = distortion_problem(detected, reference, size, fix_h33=True, bounds=LSQ_BOUNDS)
    x = np.asarray(fit.params, dtype=float).copy()
    x[:9] /= x[8]
    start = np.clip(x[problem.extra["free"]], problem.lower, problem.upper)
    with blas_one_thread():
        post = sample_posterior(problem, x0=start, seed=seed, mode="full", max_draws=max_draws,
                                schedule=Schedule(max_steps=max_steps, max_time=max_time))
    flat = post.samples.reshape(-1, problem.dim)
    pick = np.linspace(0, len(flat) - 1, min(n_keep, len(flat))).round().astype(int)
    return problem.extra["to_full"](flat[pick]), post
