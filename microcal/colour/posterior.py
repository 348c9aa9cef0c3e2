"""Uncertainty of a colour-correction matrix: an emcee posterior and a patch bootstrap.

The model is linear: every kept patch gives three residuals ``ccm @ m - r`` with one
Gaussian noise level. :func:`colour_posterior` samples the nine entries and the noise with
:func:`swarmfit.posterior.sample_posterior` (``mode="full"``), seeded from the fit, and
reports 90 % intervals of every entry and of the mean CIEDE2000 over the chart (a
derived quantity of every draw). :func:`ccm_bootstrap` resamples the kept patches for a
comparison.

Examples
--------
>>> from microcal.synth.colour import colour_chart
>>> from microcal.colour import fit_colour
>>> chart = colour_chart(seed=0)
>>> fit = fit_colour(chart.measured, chart.reference, "pinv")
>>> s = colour_posterior(chart.measured, chart.reference, fit, seed=1, max_time=20)
>>> np.shape(s["ccm_lo"]), bool(np.all(np.array(s["ccm_lo"]) < fit.ccm))
((3, 3), True)
"""
from __future__ import annotations

import numpy as np

from swarmfit import Problem
from swarmfit.errors import UserInputError
from swarmfit.likelihood import StudentT
from swarmfit.posterior import Schedule, sample_posterior
from swarmfit.rng import make_rng

from ..aliases import renamed
from .fit import CCMFit, mean_delta_e

__all__ = ["colour_posterior", "sample_colour_posterior", "colour_summary", "ccm_bootstrap", "posterior_problem"]

__getattr__ = renamed(__name__, {"ccm_posterior": "colour_posterior"})

PROB = 0.9


def _kept(M, R, fit: CCMFit):
    keep = np.setdiff1d(np.arange(M.shape[0]), fit.dropped)
    return M[keep], R[keep]


def posterior_problem(Mk: np.ndarray, Rk: np.ndarray, centre: np.ndarray, width: float = 40.0,
                      bounds: np.ndarray | None = None) -> Problem:
    """The CCM's least-squares problem for the posterior: residuals ``ccm @ m - r`` of the patches.

    Parameters
    ----------
    Mk, Rk : ndarray, shape (n, 3)
        Linear measured and reference values of the kept patches.
    centre : ndarray, shape (9,)
        The fitted matrix (row-major), the centre of the box.
    width : float
        Half-width of the box in standard errors (a flat prior far wider than the posterior).
    bounds : ndarray, shape (9, 2), optional
        The box itself (instead of ``width``).

    Returns
    -------
    Problem
        With residuals, their Jacobian and batch residuals.

    Examples
    --------
    >>> from microcal.synth.colour import colour_chart
    >>> c = colour_chart(seed=0)
    >>> posterior_problem(c.measured, c.reference, np.eye(3).ravel()).jacobian(np.zeros(9)).shape
    (72, 9)
    """
    dof = max(Rk.size - 9, 1)
    r = (Mk @ centre.reshape(3, 3).T - Rk).ravel()
    sigma = np.sqrt(r @ r / dof)
    sd = sigma * np.sqrt(np.diag(np.linalg.inv(Mk.T @ Mk)))      # per column of the CCM
    half = width * np.tile(sd, 3)
    if bounds is None:
        bounds = np.column_stack([centre - half, centre + half])

    def batch(X):
        return (np.einsum("nij,pj->npi", X.reshape(-1, 3, 3), Mk) - Rk[None]).reshape(X.shape[0], -1)

    jac = np.einsum("ij,pk->pijk", np.eye(3), Mk).reshape(-1, 9)   # d(ccm @ m_p)_i / d c_jk
    problem = Problem.from_residuals(lambda x: batch(x[None])[0], bounds, batch_residuals=batch,
                                     jacobian=lambda x: jac, name="ccm-posterior",
                                     names=[f"c{i}{j}" for i in range(3) for j in range(3)])
    problem.extra["batch_residuals"] = batch   # fast pointwise likelihood
    return problem


def _interval_summary(draws: np.ndarray, de: np.ndarray, prob: float) -> dict:
    q = [0.5 - prob / 2.0, 0.5 + prob / 2.0]
    lo, hi = np.quantile(draws, q, axis=0)
    dlo, dmed, dhi = np.quantile(de, [q[0], 0.5, q[1]])
    return {"ccm_lo": lo.reshape(3, 3).tolist(), "ccm_hi": hi.reshape(3, 3).tolist(),
            "delta_e00_mean": {"median": float(dmed), "lo": float(dlo), "hi": float(dhi)}}


def colour_posterior(M: np.ndarray, R: np.ndarray, fit: CCMFit, *, seed=None, max_time: float | None = None,
                     max_draws: int = 2000, max_steps: int = 20000, prob: float = PROB,
                     likelihood: str = "gaussian", df: float = 4.0) -> dict:
    """Posterior 90 % intervals of the CCM entries and of the mean CIEDE2000:
    :func:`colour_summary` of :func:`sample_colour_posterior`.

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values (all patches; the fit's dropped ones are
        left out of the likelihood).
    fit : CCMFit
        The fit that seeds the walkers.
    seed : int or Generator, optional
    max_time : float or None
        Sampling budget in seconds (None: only ``max_steps``, so the draws depend on the
        seed alone, not on the machine's load).
    max_steps : int
        Step budget of the sampler.
    likelihood : {"gaussian", "student-t"}
        Gaussian on the kept patches, or Student-t (heavy tails, ``df`` degrees of
        freedom) on every patch, the dropped ones included.
    df : float
    max_draws : int
    prob : float

    Returns
    -------
    dict
        ``ccm_lo, ccm_hi`` (3x3 lists), ``delta_e00_mean`` ``{median, lo, hi}`` (over all
        patches), ``converged``, ``tau_max``, ``n_draws`` and ArviZ's ``r_hat``, ``ess_bulk``,
        ``ess_tail`` of each matrix entry.
    """
    post = sample_colour_posterior(M, R, fit, seed=seed, max_time=max_time, max_draws=max_draws,
                                   max_steps=max_steps, likelihood=likelihood, df=df)
    return colour_summary(post, M, R, prob)


def sample_colour_posterior(M: np.ndarray, R: np.ndarray, fit: CCMFit, *, seed=None, max_time: float | None = None,
                            max_draws: int = 2000, max_steps: int = 20000, likelihood: str = "gaussian",
                            df: float = 4.0):
    """The emcee posterior of the 3x3 CCM's entries ``c00 .. c22`` (:func:`colour_posterior`'s
    parameters, which see), as a :class:`swarmfit.posterior.Posterior` (``microcal colour --report``).

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
    fit : CCMFit
    seed : int or Generator, optional
    max_time : float or None
    max_draws, max_steps : int
    likelihood : {"gaussian", "student-t"}
    df : float

    Returns
    -------
    swarmfit.posterior.Posterior
    """
    if likelihood not in ("gaussian", "student-t"):
        raise UserInputError(f"likelihood: unknown {likelihood!r} (gaussian or student-t)", parameter="likelihood")
    Mk, Rk = _kept(M, R, fit)
    centre = np.asarray(fit.ccm, float).ravel()
    problem = posterior_problem(Mk, Rk, centre)
    if likelihood == "student-t":   # every patch; the box stays the kept patches' one
        problem = posterior_problem(M, R, centre, bounds=problem.bounds)
    return sample_posterior(problem, x0=centre, seed=seed, mode="full", max_draws=max_draws,
                            schedule=Schedule(max_steps=max_steps, max_time=max_time),
                            likelihood=StudentT(df) if likelihood == "student-t" else "gaussian")


def colour_summary(post, M: np.ndarray, R: np.ndarray, prob: float = PROB) -> dict:
    """The JSON summary of a CCM posterior (:func:`colour_posterior`'s return value).

    Parameters
    ----------
    post : swarmfit.posterior.Posterior
        From :func:`sample_colour_posterior`.
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values (all patches, for the CIEDE2000).
    prob : float

    Returns
    -------
    dict
    """
    draws = post.samples.reshape(-1, 9)
    take = np.linspace(0, draws.shape[0] - 1, min(1000, draws.shape[0])).astype(int)
    de = mean_delta_e(draws[take].reshape(-1, 3, 3), M, R)
    out = _interval_summary(draws, de, prob)
    out.update(converged=bool(post.converged), tau_max=float(np.max(post.tau)), n_draws=int(draws.shape[0]),
               **post.convergence_json())
    return out


def ccm_bootstrap(M: np.ndarray, R: np.ndarray, fit: CCMFit, *, n_boot: int = 1000, seed=None,
                  prob: float = PROB) -> dict:
    """Bootstrap over the kept patches: percentile intervals of the entries and mean CIEDE2000.

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
    fit : CCMFit
    n_boot : int
    seed : int or Generator, optional
    prob : float

    Returns
    -------
    dict
        As :func:`colour_posterior` (without the sampler's diagnostics).

    Examples
    --------
    >>> from microcal.synth.colour import colour_chart
    >>> from microcal.colour import fit_colour
    >>> c = colour_chart(seed=2)
    >>> b = ccm_bootstrap(c.measured, c.reference, fit_colour(c.measured, c.reference), n_boot=200, seed=0)
    >>> sorted(b)
    ['ccm_hi', 'ccm_lo', 'delta_e00_mean']
    """
    _, rng = make_rng(seed)
    Mk, Rk = _kept(M, R, fit)
    idx = rng.integers(0, Mk.shape[0], size=(n_boot, Mk.shape[0]))
    Mb, Rb = Mk[idx], Rk[idx]
    G = np.swapaxes(Mb, 1, 2) @ Mb + 1e-12 * np.eye(3)
    X = np.linalg.solve(G, np.swapaxes(Mb, 1, 2) @ Rb)         # C^T per resample
    draws = np.swapaxes(X, 1, 2).reshape(n_boot, 9)
    de = mean_delta_e(draws.reshape(-1, 3, 3), M, R)
    return _interval_summary(draws, de, prob)
