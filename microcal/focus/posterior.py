"""An emcee posterior of the height-from-focus calibration and its bands.

The calibration polynomial is linear in its coefficients; the walkers sample the
coefficients (in the height scaled to [-1, 1], for conditioning) and the noise with
:func:`swarmfit.posterior.sample_posterior` (``mode="full"``), seeded from the fit. The
Gaussian likelihood uses the fit's inliers (the flagged outliers are excluded, as by
the fit); the Student-t option (``likelihood="student-t"``, heavy tails) uses every point,
the flagged outliers included, and lets the likelihood discount them. The 90 % credible
band of the curve and the 90 % prediction band of a new measurement are quantiles of the
draws.

Examples
--------
>>> from microcal.synth.focus import calibration_table
>>> from microcal.focus.fit import fit_focus
>>> cal = calibration_table(80, seed=3)
>>> fit = fit_focus(cal.table, order=3)
>>> post = focus_posterior(cal.table, fit, seed=1, max_time=10)
>>> b = posterior_bands(post, fit, np.array([5.0, 20.0]), seed=0)
>>> bool(np.all(b["lo"] < b["focus_steps"])) and bool(np.all(b["pred_hi"] > b["hi"]))
True
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from swarmfit import Problem
from swarmfit.errors import UserInputError
from swarmfit.likelihood import StudentT
from swarmfit.posterior import Posterior, Schedule, sample_posterior
from swarmfit.rng import make_rng

from ..aliases import renamed
from .fit import PROB, Calibration, design_matrix, scaled_to_raw

__all__ = ["focus_posterior", "posterior_bands", "raw_coefficients", "LIKELIHOODS", "STUDENT_DF"]

__getattr__ = renamed(__name__, {"calibration_posterior": "focus_posterior"})

LIKELIHOODS = ("gaussian", "student-t")
#: Student-t degrees of freedom of the heavy-tailed option
STUDENT_DF = 4.0


def _scaled_problem(h, y, fit: Calibration, width: float = 40.0) -> tuple[Problem, np.ndarray]:
    """The posterior's problem on ``(h, y)`` in the scaled basis, boxed around the fit.

    The box is ``width`` standard errors (from the fit's inliers) either side of the fit's
    coefficients: a flat prior far wider than the posterior.
    """
    A = design_matrix(h, fit.order, fit.height_range)
    T = scaled_to_raw(fit.order, fit.height_range)
    b_fit = np.linalg.solve(T, fit.coefficients)
    sd = np.sqrt(np.diag(np.linalg.solve(T, np.linalg.solve(T, fit.cov).T)))
    bounds = np.column_stack([b_fit - width * sd, b_fit + width * sd])

    def batch(B):
        return y[None, :] - B @ A.T

    problem = Problem.from_residuals(lambda b: y - A @ b, bounds, jacobian=lambda b: -A, batch_residuals=batch,
                                     names=[f"b{i}" for i in range(A.shape[1])], name="focus-posterior")
    problem.extra["batch_residuals"] = batch   # fast pointwise likelihood
    return problem, b_fit


def focus_posterior(table: pd.DataFrame, fit: Calibration, *, seed=None,
                    likelihood: str = "gaussian", df: float = STUDENT_DF, max_time: float | None = None,
                    max_draws: int = 2000, max_steps: int = 20000) -> Posterior:
    """Sample the calibration's posterior (coefficients in the scaled height, noise).

    Parameters
    ----------
    table : DataFrame
        The calibration table the fit came from.
    fit : Calibration
        Its fit (inliers, order, range).
    seed : int or Generator, optional
    likelihood : {"gaussian", "student-t"}
        Noise model: Gaussian on the fit's inliers, or Student-t (heavy tails) on every
        point, flagged outliers included (:mod:`swarmfit.likelihood`).
    df : float
        Student-t degrees of freedom.
    max_time : float or None
        Sampling budget in seconds (None: only ``max_steps``, so the draws depend on the
        seed alone, not on the machine's load).
    max_draws : int
        Kept draws.
    max_steps : int
        Step budget of the sampler.

    Returns
    -------
    Posterior
        ``samples`` are scaled-basis coefficients; ``info["df"]`` the Student-t degrees
        of freedom (None for Gaussian); see :func:`posterior_bands`.
    """
    if likelihood not in LIKELIHOODS:
        raise UserInputError(f"likelihood: unknown {likelihood!r} (choose {', '.join(LIKELIHOODS)})",
                             parameter="likelihood")
    keep = fit.inliers if likelihood == "gaussian" else np.ones(fit.inliers.size, dtype=bool)
    h = table["height_mm"].to_numpy(float)[keep]
    y = table["focus_steps"].to_numpy(float)[keep]
    problem, b_fit = _scaled_problem(h, y, fit)
    post = sample_posterior(problem, x0=b_fit, seed=seed, mode="full", max_draws=max_draws,
                            schedule=Schedule(max_steps=max_steps, max_time=max_time),
                            likelihood=StudentT(df) if likelihood == "student-t" else "gaussian")
    post.info["df"] = float(df) if likelihood == "student-t" else None
    return post


def posterior_bands(post: Posterior, fit: Calibration, grid: np.ndarray, *, seed=None,
                    prob: float = PROB, max_draws: int = 2000) -> dict[str, np.ndarray]:
    """The credible band of the curve and the prediction band from posterior draws.

    Parameters
    ----------
    post : Posterior
        From :func:`focus_posterior`.
    fit : Calibration
    grid : ndarray
        Heights (mm).
    seed : int or Generator, optional
        For the simulated new measurements of the prediction band.
    prob : float
        Credible level.
    max_draws : int
        Draws used (thinned evenly).

    Returns
    -------
    dict
        ``focus_steps`` (the posterior median curve), ``lo, hi, pred_lo, pred_hi``.
    """
    _, rng = make_rng(seed)
    B = post.samples.reshape(-1, post.samples.shape[-1])
    sigma = post.sigma.reshape(-1)
    take = np.linspace(0, B.shape[0] - 1, min(max_draws, B.shape[0])).astype(int)
    B, sigma = B[take], sigma[take]
    A = design_matrix(np.asarray(grid, float), fit.order, fit.height_range)
    curves = B @ A.T
    df = post.info.get("df")
    unit = rng.standard_normal(curves.shape) if df is None else rng.standard_t(df, size=curves.shape)
    noise = sigma[:, None] * unit
    q = [0.5 - prob / 2.0, 0.5 + prob / 2.0]
    lo, hi = np.quantile(curves, q, axis=0)
    plo, phi = np.quantile(curves + noise, q, axis=0)
    return {"focus_steps": np.median(curves, axis=0), "lo": lo, "hi": hi, "pred_lo": plo, "pred_hi": phi}


def raw_coefficients(post: Posterior, fit: Calibration) -> np.ndarray:
    """Posterior draws of the raw coefficients (height in mm), shape ``(n, order + 1)``.

    Parameters
    ----------
    post : swarmfit.posterior.Posterior
        Posterior of the scaled coefficients.
    fit : Calibration
        The calibration it belongs to (order and height range).

    Returns
    -------
    ndarray, shape (n, order + 1)
        One row of raw coefficients per draw, constant term first.
    """
    B = post.samples.reshape(-1, post.samples.shape[-1])
    return B @ scaled_to_raw(fit.order, fit.height_range).T
