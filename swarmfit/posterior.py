"""Posteriors of least-squares problems with emcee, seeded from a swarmfit :class:`Result`.

Model
-----
The data ``y`` (``m`` values) are the problem's model plus independent Gaussian noise
of unknown standard deviation ``sigma``: with residuals ``r(x)`` (``Problem.residuals``)

    log L(x, sigma) = -m/2 log(2 pi sigma^2) - sum(r(x)^2) / (2 sigma^2).

Priors (stated once):

* **parameters** ``x``: flat inside the problem's bounds (zero outside);
* **noise**: ``p(sigma) ~ 1/sigma`` (Jeffreys, flat in ``log sigma``). In ``"full"`` mode
  the walkers sample ``log sigma`` on ``sigma_bounds`` (default ``sigma_hat * [e^-10,
  e^10]``, ``sigma_hat`` the residual standard deviation at the optimum -- in practice no
  constraint); in ``"marginal"`` mode ``sigma`` is integrated out analytically.

Two samplers (``mode``)
-----------------------
``"full"``
    The walkers move in ``(x, log sigma)``: literally the model above.
``"marginal"`` (default when the problem has a :class:`~swarmfit.problem.LinearPart`)
    The model is ``y ~ A(theta) beta``: linear in ``beta`` for fixed ``theta``. The
    linear coefficients and the noise are integrated out analytically (Bretthorst 1988,
    *Bayesian Spectrum Analysis and Parameter Estimation*, ch. 3-4): the walkers move
    only in ``theta`` -- far better conditioned, e.g. 10-D -> the 3 frequencies for three
    sinusoids -- and for every kept ``theta`` the noise and the linear part are drawn
    from their exact conditionals, ``sigma^2 | theta ~ S / chi2(nu)`` and
    ``beta | theta, sigma ~ N(beta_hat, sigma^2 G^-1)``.

    The prior on ``beta`` is a prior on the *linear coefficients*, not on the problem's
    own parameters: ``linear_prior="flat"`` is flat in ``beta`` (improper; exact
    Bretthorst, ``nu = m - p``); a number or array ``s`` is the conjugate Gaussian
    ``beta_j | sigma ~ N(0, (s_j sigma / sigma_hat)^2)`` -- i.e. standard deviation
    ``s_j`` at the fitted noise level -- (``nu = m``): proper, so the posterior stays
    proper where two columns of ``A`` become collinear (two equal frequencies, a zero
    frequency), where the flat-prior marginal diverges. Neither is flat in the problem's
    parameters: for a sinusoid ``a sin(bt + c)`` with ``beta = (a cos c, a sin c)`` a
    flat prior on ``beta`` is ``p(a, c) ~ a``, and flat ``(a, c)`` is ``p(beta) ~
    1/|beta|`` per component. With strong data the difference is far below the
    posterior width; with weak data it is not, and ``mode="full"`` gives the
    flat-in-parameters posterior.

    Bounds on the full parameters: the prior is truncated to the box. By default
    (``truncation_draws=0``) a conditional draw whose full parameters
    ``to_full(theta, beta)`` fall outside the box is *rejected* -- exact rejection
    sampling, since the sampler's joint is the untruncated posterior and the truncated
    one is it times the box indicator; ``info["rejected_fraction"]`` reports the loss.
    When much of the untruncated mass lies outside (an optimum on a bound), that is both
    wasteful and badly conditioned; ``truncation_draws=N`` multiplies the ``theta``
    marginal by ``P(inside | theta, y)``, estimated with ``N`` common random draws (a
    deterministic function of ``theta`` with relative error ``~ sqrt((1-P)/(N P))``: an
    approximation, stated as such), and draws every kept ``theta``'s noise and linear
    part from the truncated conditional.

Moves (``moves="auto"``, up to :data:`ADAPTIVE_MAX_DIM` sampled coordinates)
-----------------------------------------------------------------------------
Adaptive in stages, with only the last stage kept. Adaptation (``adapt_steps``): the
first half runs ensemble moves (:func:`ensemble_independence_move` + differential
evolution) from the initial walkers; a proposal is fitted to their second half
(:class:`_MixtureProposal`: a kernel density estimate of the points plus a broad
Student-t) and, frozen, drives a pilot stage; it is refitted to all of those points and
frozen again for the next stage. A stage whose ``max(tau)`` exceeds ``readapt_tau`` at a
check is replaced (at most ``max_readapt`` times in a run) by a new stage with the
proposal refitted to everything so far. Within a stage nothing adapts: the kernel (90 % independence
Metropolis-Hastings with the frozen proposal, 10 % differential evolution) keeps the
posterior invariant, so the kept stage is an ordinary MCMC chain; all tau, burn-in,
acceptance and ESS figures are of it. Other ``moves`` run one stage from the start.

Convergence
-----------
The kept stage runs in chunks. After each chunk the integrated autocorrelation time
``tau`` of every sampled coordinate is estimated (:func:`emcee.autocorr.integrated_time`,
``tol=0``) after a burn-in of ``2 max(tau)`` steps into the stage; the run stops when the
stage's chain after burn-in is longer than ``tau_factor`` (50) times ``max(tau)`` (and the
whole run at least ``min_steps``), or when ``max_steps`` / ``max_time`` is spent -- then
``converged`` is False and ``message`` says how long it should have been. Extensions
aim at ``1.1 tau_factor max(tau)`` kept steps (at least ``min_stage // 4`` more, but
between 10 and ``chunk``; at most doubling the stage or ``chunk`` steps, whichever is
more, before the next check) -- for every ``moves``.
Kept draws are thinned to at most ``max_draws``; the effective sample size of every
reported quantity is ``n_draws / tau`` with ``tau`` estimated on the kept draws.

Examples
--------
>>> import numpy as np
>>> from swarmfit.problem import Problem
>>> t = np.linspace(0, 1, 40)
>>> y = 2.0 * t + 0.1 * np.random.default_rng(0).standard_normal(40)
>>> p = Problem.from_residuals(lambda x: x[0] * t - y, [(0, 5)], jacobian=lambda x: t[:, None],
...                            batch_residuals=lambda X: X[:, :1] * t - y)
>>> post = sample_posterior(p, x0=[2.0], seed=1)
>>> post.converged, bool(abs(post.summary().loc["x0", "median"] - 2.0) < 0.2)
(True, True)
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
import pandas as pd

from .errors import UserInputError
from .problem import LinearPart, Problem
from .result import Result
from .rng import make_rng

__all__ = ["Posterior", "sample_posterior", "initial_ensemble", "walkers_independent", "integrated_time",
           "DEFAULT_PROB"]

#: the credible level of the reported intervals
DEFAULT_PROB = 0.9
#: ``moves="auto"`` uses the adaptive scheme up to this sampled dimension
ADAPTIVE_MAX_DIM = 6

ArrayFun = Callable[[np.ndarray], np.ndarray]


# --------------------------------------------------------------------------- result
@dataclass
class Posterior:
    """Draws from the posterior and the sampler's diagnostics.

    Attributes
    ----------
    names : list of str
        Parameter names (the problem's), in the order of ``samples``'s last axis.
    samples : ndarray, shape (n_chains, n_draws, d)
        Parameter draws after ``transform``; chains are the emcee walkers.
    sigma : ndarray, shape (n_chains, n_draws)
        Noise standard deviation draws.
    derived : dict of str to ndarray (n_chains, n_draws)
        Quantities computed from each draw by the ``derived`` hook.
    log_likelihood : ndarray, shape (n_chains, n_draws, m)
        Pointwise Gaussian log-likelihood of every data point under every draw.
    observed : ndarray, shape (m,)
        The data (the linear part's ``y``, or the residuals at ``x = 0`` sign-free).
    mode : str
        ``"marginal"`` or ``"full"``.
    sampled_names : list of str
        Coordinates the walkers moved in.
    chain : ndarray, shape (n_steps, n_walkers, k)
        The whole chain of the sampled coordinates (burn-in included).
    log_prob : ndarray, shape (n_steps, n_walkers)
    tau : ndarray, shape (k,)
        Integrated autocorrelation time (steps) of each sampled coordinate.
    acceptance : float
        Mean acceptance fraction of the walkers.
    converged : bool
        Whether the kept chain is longer than ``tau_factor * max(tau)``.
    message : str
    burn, thin, n_steps : int
    tau_factor : float
    ess : dict of str to float
        Effective sample size of every parameter, ``sigma`` and derived quantity.
    prior : str
        The priors used, in words.
    seed : int
    time_s : float
    info : dict
        Extras: initialisation source, redraw counts, evaluation counts; ``adaptive``,
        ``stage_start`` (first step of the kept stage) and ``readaptations``.
    """

    names: list[str]
    samples: np.ndarray
    sigma: np.ndarray
    derived: dict[str, np.ndarray]
    log_likelihood: np.ndarray
    observed: np.ndarray
    mode: str
    sampled_names: list[str]
    chain: np.ndarray
    log_prob: np.ndarray
    tau: np.ndarray
    acceptance: float
    converged: bool
    message: str
    burn: int
    thin: int
    n_steps: int
    tau_factor: float
    ess: dict[str, float]
    prior: str
    seed: int
    time_s: float
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_draws(self) -> int:
        """Total kept draws (chains x draws)."""
        return int(self.sigma.size)

    @property
    def quantity_names(self) -> list[str]:
        """Every reported quantity: parameters, ``sigma``, derived."""
        return list(self.names) + ["sigma"] + list(self.derived)

    def values(self, name: str) -> np.ndarray:
        """Flat draws of one parameter, ``"sigma"`` or derived quantity.

        Examples
        --------
        >>> import numpy as np
        >>> p = _tiny_posterior()
        >>> p.values("sigma").shape == (p.n_draws,)
        True
        """
        return self._grid(name).reshape(-1)

    def _grid(self, name: str) -> np.ndarray:
        if name == "sigma":
            return self.sigma
        if name in self.derived:
            return self.derived[name]
        if name in self.names:
            return self.samples[..., self.names.index(name)]
        raise KeyError(f"{name!r}: not a parameter, 'sigma' or derived quantity "
                       f"(have {', '.join(self.quantity_names)})")

    def draws(self) -> np.ndarray:
        """All parameter draws, shape ``(n_draws, d)``."""
        return self.samples.reshape(-1, self.samples.shape[-1])

    def summary(self, prob: float = DEFAULT_PROB) -> pd.DataFrame:
        """Median, central ``prob`` interval (``lo``, ``hi``), mean, sd and ESS per quantity.

        Examples
        --------
        >>> s = _tiny_posterior().summary()
        >>> list(s.columns)
        ['median', 'lo', 'hi', 'mean', 'sd', 'ess']
        """
        if not 0 < prob < 1:
            raise UserInputError(f"prob: expected a probability in (0, 1), got {prob!r}")
        q = [(1 - prob) / 2, 0.5, (1 + prob) / 2]
        rows = {}
        for name in self.quantity_names:
            v = self.values(name)
            finite = v[np.isfinite(v)]
            if finite.size == 0:
                lo = med = hi = mean = sd = float("nan")
            else:
                lo, med, hi = np.quantile(finite, q)
                mean, sd = float(finite.mean()), float(finite.std(ddof=1)) if finite.size > 1 else 0.0
            rows[name] = {"median": float(med), "lo": float(lo), "hi": float(hi), "mean": mean,
                          "sd": sd, "ess": float(self.ess.get(name, float("nan")))}
        return pd.DataFrame.from_dict(rows, orient="index")

    def diagnostics(self) -> dict[str, Any]:
        """Plain-Python diagnostics (JSON-friendly)."""
        return {
            "mode": self.mode,
            "converged": bool(self.converged),
            "message": self.message,
            "tau": {n: float(t) for n, t in zip(self.sampled_names, self.tau)},
            "tau_max": float(np.max(self.tau)),
            "acceptance": float(self.acceptance),
            "n_steps": int(self.n_steps),
            "n_walkers": int(self.chain.shape[1]),
            "burn": int(self.burn),
            "thin": int(self.thin),
            "n_draws": self.n_draws,
            "ess_min": float(min(self.ess.values())) if self.ess else float("nan"),
            "time_s": float(self.time_s),
            "seed": int(self.seed),
        }

    def to_inference_data(self):
        """ArviZ ``InferenceData``: ``posterior`` (parameters, ``sigma``, derived; walkers as
        chains), ``log_likelihood`` (variable ``y``, shape chain x draw x point),
        ``sample_stats`` (``lp``) and ``observed_data``.

        Examples
        --------
        >>> idata = _tiny_posterior().to_inference_data()
        >>> sorted(idata.groups())[:2]
        ['log_likelihood', 'observed_data']
        """
        import arviz as az

        post = {name: self._grid(name) for name in self.quantity_names}
        n_chains, n_draws = self.sigma.shape
        lp = self.info.get("kept_log_prob")
        stats = {"lp": lp} if lp is not None and lp.shape == (n_chains, n_draws) else None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            warnings.simplefilter("ignore", UserWarning)
            return az.from_dict(
                posterior=post,
                log_likelihood={"y": self.log_likelihood},
                observed_data={"y": self.observed},
                sample_stats=stats,
                dims={"y": ["point"]},
                attrs={"mode": self.mode, "prior": self.prior, "converged": int(self.converged)},
            )


# --------------------------------------------------------------------------- tau
def integrated_time(chain: np.ndarray, c: float = 5.0) -> np.ndarray:
    """Integrated autocorrelation time of every coordinate of a ``(n_steps, n_walkers, k)``
    chain (emcee's estimator, ``tol=0``: always returns an estimate). A constant
    coordinate has ``tau = 1``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> float(integrated_time(rng.standard_normal((2000, 8, 1)))[0]) < 1.5
    True
    """
    from emcee.autocorr import integrated_time as _it

    chain = np.asarray(chain, dtype=float)
    if chain.ndim == 2:
        chain = chain[:, :, None]
    out = np.ones(chain.shape[-1])
    if chain.shape[0] < 2:
        return out
    varying = chain.reshape(-1, chain.shape[-1]).std(axis=0) > 0
    if varying.any():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tau = _it(chain[..., varying], c=c, tol=0, quiet=True)
        out[varying] = np.where(np.isfinite(tau), np.maximum(tau, 1.0), float(chain.shape[0]))
    return out


# --------------------------------------------------------------------------- likelihoods
def _prior_scale(linear_prior: Any, p: int) -> np.ndarray | None:
    if isinstance(linear_prior, str):
        if linear_prior != "flat":
            raise UserInputError(f"linear_prior: expected 'flat' or prior standard deviations, "
                                 f"got {linear_prior!r}")
        return None
    s = np.broadcast_to(np.asarray(linear_prior, dtype=float), (p,)).copy()
    if not np.all(np.isfinite(s) & (s > 0)):
        raise UserInputError("linear_prior: prior standard deviations must be positive and finite")
    return s


class _Marginal:
    """``log p(theta | y)`` with the linear coefficients and the noise integrated out.

    With ``lam`` the ridge (0 for the flat prior), ``G = A^T A + diag(lam)``,
    ``beta_hat = G^-1 A^T y`` and ``S = |y - A beta_hat|^2 + beta_hat^T diag(lam) beta_hat``:
    ``log p(theta | y) = -1/2 log|G| - nu/2 log S`` (+ const), ``nu = m - p`` (flat) or
    ``m`` (ridge); ``sigma^2 | theta, y ~ S / chi2(nu)`` and
    ``beta | theta, sigma, y ~ N(beta_hat, sigma^2 G^-1)``.
    """

    def __init__(self, lin: LinearPart, lam: np.ndarray | None, log_prior, *,
                 inside: Callable | None = None, n_trunc: int = 0, rng: np.random.Generator | None = None):
        self.lin = lin
        self.y = lin.y
        self.m = self.y.size
        self.theta_bounds = lin.theta_bounds
        self.k = lin.theta_bounds.shape[0]
        A = self.design(lin.theta_bounds.mean(axis=1)[None, :])
        self.p = A.shape[-1]
        self.lam = lam
        self.nu = self.m - self.p if lam is None else self.m
        self.log_prior = log_prior
        self.nfev = 0
        self.yy = float(self.y @ self.y)
        # truncation to the box: P(full parameters inside | theta) estimated with common
        # random numbers (fixed standard-normal and chi-square draws: a deterministic,
        # smooth-in-expectation estimate with Monte Carlo error ~ sqrt(P(1-P)/n_trunc))
        self.inside = inside
        self.n_trunc = int(n_trunc) if inside is not None else 0
        if self.n_trunc:
            self.crn_z = rng.standard_normal((self.p, self.n_trunc))
            self.crn_s = 1.0 / np.sqrt(rng.chisquare(self.nu, size=self.n_trunc))

    def design(self, theta: np.ndarray) -> np.ndarray:
        if self.lin.batched:
            A = np.asarray(self.lin.design(theta), dtype=float)
            if A.ndim == 3 and A.shape[0] == theta.shape[0]:
                return A
        return np.stack([np.asarray(self.lin.design(t), dtype=float) for t in theta])

    def solve(self, theta: np.ndarray):
        """Batched conditional solution: ``A, beta_hat, chol(G), logdet G, S, ok, residuals``."""
        A = self.design(theta)
        G = np.swapaxes(A, 1, 2) @ A
        if self.lam is not None:
            G = G + np.diag(self.lam)
        g = self.y @ A
        n = theta.shape[0]
        ok = np.ones(n, dtype=bool)
        try:
            L = np.linalg.cholesky(G)
        except np.linalg.LinAlgError:
            L = np.zeros_like(G)
            for i in range(n):
                try:
                    L[i] = np.linalg.cholesky(G[i])
                except np.linalg.LinAlgError:
                    ok[i] = False
                    L[i] = np.eye(self.p)
        diag = np.diagonal(L, axis1=1, axis2=2)
        ok &= np.all(diag > 0, axis=1)
        beta = np.zeros((n, self.p))
        if ok.any():
            Lk = L[ok]
            w = np.linalg.solve(Lk, g[ok][..., None])
            beta[ok] = np.linalg.solve(np.swapaxes(Lk, 1, 2), w)[..., 0]
        logdet = 2.0 * np.sum(np.log(np.where(diag > 0, diag, 1.0)), axis=1)
        r = self.y - (A @ beta[..., None])[..., 0]
        S = np.einsum("nm,nm->n", r, r)
        if self.lam is not None:
            S = S + (beta ** 2) @ self.lam
        return A, beta, L, logdet, S, ok & (S > 0), r

    def inside(self, T: np.ndarray) -> np.ndarray:
        tb = self.theta_bounds
        return np.all((T >= tb[:, 0]) & (T <= tb[:, 1]), axis=1)

    def __call__(self, T: np.ndarray) -> np.ndarray:
        T = np.atleast_2d(np.asarray(T, dtype=float))
        out = np.full(T.shape[0], -np.inf)
        tb = self.theta_bounds
        ok = ((T >= tb[:, 0]) & (T <= tb[:, 1])).all(axis=1)
        extra = 0.0
        if self.log_prior is not None and ok.any():
            e = np.full(T.shape[0], -np.inf)
            e[ok] = np.asarray(self.log_prior(T[ok]), dtype=float)
            ok &= np.isfinite(e)
            extra = e[ok]
        if not ok.any():
            return out
        self.nfev += int(ok.sum())
        out[ok] = self._log_marginal(T[ok]) + extra
        return out

    def _log_marginal(self, T: np.ndarray) -> np.ndarray:
        """``-1/2 log|G| - nu/2 log S`` with ``S = y^T y - |L^-1 g|^2`` (fewest array calls:
        the sampler's cost is dominated by per-call overhead)."""
        A = self.design(T)
        G = np.swapaxes(A, 1, 2) @ A
        if self.lam is not None:
            G += np.diag(self.lam)
        g = (self.y @ A)[..., None]
        try:
            L = np.linalg.cholesky(G)
        except np.linalg.LinAlgError:
            return np.array([self._log_marginal(t[None, :])[0] if self._spd(t) else -np.inf for t in T])
        w = np.linalg.solve(L, g)[..., 0]
        S = self.yy - np.einsum("np,np->n", w, w)
        logdet = 2.0 * np.log(np.diagonal(L, axis1=1, axis2=2)).sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            val = -0.5 * logdet - 0.5 * self.nu * np.log(S)
            if self.n_trunc:
                LT = np.swapaxes(L, 1, 2)
                beta_hat = np.linalg.solve(LT, w[..., None])            # (n, p, 1)
                dev = np.linalg.solve(LT, np.broadcast_to(self.crn_z, (T.shape[0],) + self.crn_z.shape))
                sig = np.sqrt(np.clip(S, 0, None))[:, None] * self.crn_s  # (n, N)
                B = np.swapaxes(beta_hat + dev * sig[:, None, :], 1, 2)   # (n, N, p)
                frac = np.asarray(self.inside(T, B), dtype=float).mean(axis=1)
                val = val + np.log(frac)
        return np.where(np.isfinite(val) & (S > 0), val, -np.inf)

    def _spd(self, t: np.ndarray) -> bool:
        A = self.design(t[None, :])[0]
        G = A.T @ A + (np.diag(self.lam) if self.lam is not None else 0.0)
        try:
            np.linalg.cholesky(G)
            return True
        except np.linalg.LinAlgError:
            return False


class _Full:
    """``log p(x, log sigma | y)`` with flat priors in the bounds."""

    def __init__(self, problem: Problem, m: int, logs_bounds, log_prior):
        self.problem = problem
        self.m = m
        self.d = problem.dim
        self.logs_bounds = logs_bounds
        self.log_prior = log_prior
        self.nfev = 0
        self.const = -0.5 * m * math.log(2 * math.pi)

    def inside(self, Z: np.ndarray) -> np.ndarray:
        x, logs = Z[:, : self.d], Z[:, self.d]
        ok = np.all((x >= self.problem.lower) & (x <= self.problem.upper), axis=1)
        ok &= (logs >= self.logs_bounds[0]) & (logs <= self.logs_bounds[1])
        return ok

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        out = np.full(Z.shape[0], -np.inf)
        ok = self.inside(Z)
        extra = np.zeros(Z.shape[0])
        if self.log_prior is not None and ok.any():
            extra[ok] = np.asarray(self.log_prior(Z[ok, : self.d]), dtype=float)
            ok &= np.isfinite(extra)
        if not ok.any():
            return out
        X, logs = Z[ok, : self.d], Z[ok, self.d]
        self.nfev += int(ok.sum())
        ss = np.asarray(self.problem.fun(X), dtype=float) / self.problem.scale
        val = self.const - self.m * logs - ss / (2 * np.exp(2 * logs)) + extra[ok]
        out[ok] = np.where(np.isfinite(val), val, -np.inf)
        return out


def _residual_batch(problem: Problem) -> Callable[[np.ndarray], np.ndarray]:
    """Residuals for a batch of full parameter vectors (sign-free: only squares are used)."""
    fn = problem.extra.get("batch_residuals") if isinstance(problem.extra, dict) else None
    if callable(fn):
        return lambda X: np.asarray(fn(X), dtype=float)
    if problem.residuals is None:
        raise UserInputError(f"{problem.name}: a posterior needs a least-squares problem (residuals)")
    return lambda X: np.stack([np.asarray(problem.residuals(x), dtype=float) for x in X])


def _to_full_batch(lin: LinearPart, theta: np.ndarray, beta: np.ndarray, d: int) -> np.ndarray:
    try:
        X = np.asarray(lin.to_full(theta, beta), dtype=float)
        if X.shape == (theta.shape[0], d):
            return X
    except Exception:  # noqa: BLE001 - a to_full for one point only; fall back to a loop
        pass
    return np.stack([np.asarray(lin.to_full(t, b), dtype=float) for t, b in zip(theta, beta)])


def _from_full_theta(lin: LinearPart, X: np.ndarray, k: int) -> np.ndarray:
    try:
        th, _ = lin.from_full(X)
        th = np.asarray(th, dtype=float)
        if th.shape == (X.shape[0], k):
            return th
    except Exception:  # noqa: BLE001
        pass
    return np.stack([np.asarray(lin.from_full(x)[0], dtype=float) for x in X])


# --------------------------------------------------------------------------- initial ensemble
def _reflect(Z: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    w = hi - lo
    y = np.mod(Z - lo, 2 * w)
    y = np.where(y > w, 2 * w - y, y)
    return lo + y


def _laplace_cov(J: np.ndarray, sigma2: float, widths: np.ndarray) -> np.ndarray:
    """Local posterior covariance ``(J^T J / sigma^2 + diag(1/w^2))^-1`` (the ridge keeps
    it finite when a parameter is unidentified, e.g. a phase at zero amplitude)."""
    H = J.T @ J / sigma2 + np.diag(1.0 / widths ** 2)
    try:
        cov = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        cov = np.diag(widths ** 2)
    cov = 0.5 * (cov + cov.T)
    evals, evecs = np.linalg.eigh(cov)
    return (evecs * np.clip(evals, 0, None)) @ evecs.T


def _numeric_jacobian(res: Callable[[np.ndarray], np.ndarray], x: np.ndarray, widths: np.ndarray,
                      lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Central differences of a batch residual function, one batch call."""
    d = x.size
    h = 1e-6 * widths
    P = np.repeat(x[None, :], 2 * d, axis=0)
    P[np.arange(d), np.arange(d)] += h
    P[d + np.arange(d), np.arange(d)] -= h
    P = np.clip(P, lo, hi)
    R = res(P)
    step = P[np.arange(d), np.arange(d)] - P[d + np.arange(d), np.arange(d)]
    return ((R[:d] - R[d:]) / step[:, None]).T


#: a population walker is moved by a Gaussian step of this size (in units of the ball's
#: spread): walkers taken from a grid-like population never share a coordinate value,
#: and the move is negligible against the posterior's width
POINT_JITTER = 0.1
#: a start is used only when the walkers' matrix (centred, each column scaled to unit
#: length) has a condition number below this (emcee refuses above 1e8)
MAX_CONDITION = 1e6
#: walkers start at least this fraction of a bound's width inside it
INTERIOR_MARGIN = 1e-9


def _ball_factor(cov: np.ndarray, widths: np.ndarray, scale: float) -> np.ndarray:
    """Cholesky factor of the initial ball: covariance ``scale^2 cov`` with every
    coordinate's spread kept between ``1e-6`` and ``0.25`` of its bound width, plus an
    independent jitter of 5 % of that spread (always full rank)."""
    k = widths.size
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    sd_target = np.clip(sd * scale, 1e-6 * widths, 0.25 * widths)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(sd > 0, sd_target / np.where(sd > 0, sd, 1.0), 1.0)
    C = cov * scale ** 2
    C = C * np.outer(ratio / scale, ratio / scale) * scale ** 2
    C = 0.5 * (C + C.T) + np.diag((0.05 * sd_target) ** 2)  # independent jitter: full rank
    return np.linalg.cholesky(C + 1e-300 * np.eye(k))


def walkers_independent(Z: np.ndarray, max_condition: float = MAX_CONDITION) -> bool:
    """Whether an ensemble ``Z[n, k]`` spans every coordinate: no constant column, and the
    centred matrix with unit-length columns has a condition number at most
    ``max_condition`` (emcee's test of an initial state, with a margin).

    Parameters
    ----------
    Z : ndarray, shape (n_walkers, k)
        Walker positions.
    max_condition : float
        Largest accepted condition number.

    Returns
    -------
    bool

    Examples
    --------
    >>> walkers_independent(np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]]))
    False
    >>> walkers_independent(np.random.default_rng(0).standard_normal((8, 3)))
    True
    """
    Z = np.asarray(Z, dtype=float)
    if Z.ndim != 2 or len(Z) <= Z.shape[1] or not np.all(np.isfinite(Z)):
        return False
    C = Z - Z.mean(axis=0)
    colmax = np.abs(C).max(axis=0)
    if np.any(colmax <= 1e-14 * np.maximum(np.abs(Z).max(axis=0), 1e-300)):
        return False
    C = C / colmax
    C = C / np.sqrt((C * C).sum(axis=0))
    return bool(np.linalg.cond(C) <= max_condition)


def initial_ensemble(center: np.ndarray, cov: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     n_walkers: int, rng: np.random.Generator, log_prob: ArrayFun, *,
                     scale: float = 0.5, points: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """Walkers around ``center``: given ``points`` first, then a Gaussian ball; always a
    usable start (linearly independent walkers strictly inside the support).

    The ball has covariance ``scale^2 cov``; every coordinate's spread is kept between
    ``1e-6`` and ``0.25`` of its bound width (never a degenerate ensemble, also when a
    parameter sits on a bound or at zero), draws are reflected into ``[lo, hi]``, kept
    :data:`INTERIOR_MARGIN` of the width inside it, and redrawn closer to ``center``
    while their log-probability is not finite. Each of ``points`` (at most
    ``n_walkers``, chosen at random) is moved by a small Gaussian step
    (:data:`POINT_JITTER` of the ball) the same way, so points on a bound or on a
    grid (many sharing a coordinate) still give independent walkers. Should the
    ensemble still fail :func:`walkers_independent`, it is replaced by a fresh ball.

    Parameters
    ----------
    center : ndarray, shape (k,)
        The optimum in the sampled coordinates (inside ``[lo, hi]``).
    cov : ndarray, shape (k, k)
        Local posterior covariance (Laplace).
    lo, hi : ndarray, shape (k,)
        The support's box.
    n_walkers : int
        Number of walkers (more than ``k``).
    rng : Generator
    log_prob : callable
        Batched log-probability; walkers must have a finite value.
    scale : float
        Spread of the ball in units of the Laplace standard deviations.
    points : ndarray, shape (n, k), optional
        Preferred starting points (a swarm's population near the optimum).

    Returns
    -------
    Z : ndarray, shape (n_walkers, k)
        Walker positions.
    source : str
        ``"population"``, ``"ball"`` or ``"population+ball"``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> Z, src = initial_ensemble(np.array([0.0, 1.0]), np.eye(2), np.array([0.0, 0.0]),
    ...                           np.array([1.0, 1.0]), 8, rng, lambda Z: np.zeros(len(Z)))
    >>> bool(((Z > 0) & (Z < 1)).all()), src, walkers_independent(Z)
    (True, 'ball', True)
    """
    center = np.asarray(center, dtype=float)
    k = center.size
    widths = hi - lo
    L = _ball_factor(cov, widths, scale)
    inner_lo, inner_hi = lo + INTERIOR_MARGIN * widths, hi - INTERIOR_MARGIN * widths

    def place(Z: np.ndarray) -> np.ndarray:
        return np.clip(_reflect(Z, lo, hi), inner_lo, inner_hi)

    def ball(n: int, shrink: float) -> np.ndarray:
        return place(center + shrink * rng.standard_normal((n, k)) @ L.T)

    chosen = np.empty((0, k))
    if points is not None and len(points):
        pts = np.asarray(points, dtype=float)
        pts = pts[np.isfinite(log_prob(pts))]
        if len(pts) > n_walkers:
            pts = pts[rng.choice(len(pts), n_walkers, replace=False)]
        pts = place(pts + POINT_JITTER * rng.standard_normal(pts.shape) @ L.T)
        chosen = pts[np.isfinite(log_prob(pts))] if len(pts) else pts
    source = "population" if len(chosen) == n_walkers else ("population+ball" if len(chosen) else "ball")
    Z = np.vstack([chosen, _finite_ball(ball, n_walkers - len(chosen), k, log_prob)])
    for _ in range(20):
        if walkers_independent(Z):
            return Z, source
        Z, source = _finite_ball(ball, n_walkers, k, log_prob), "ball"
    raise UserInputError("posterior: cannot place linearly independent walkers around the "
                         "optimum (is the posterior's support a single point?)")


def _finite_ball(ball: Callable[[int, float], np.ndarray], n: int, k: int, log_prob: ArrayFun) -> np.ndarray:
    """``n`` ball draws with finite ``log_prob``, redrawn ever closer to the centre."""
    fresh = ball(n, 1.0) if n else np.empty((0, k))
    shrink = 1.0
    for _ in range(40):
        bad = ~np.isfinite(log_prob(fresh)) if len(fresh) else np.zeros(0, bool)
        if not bad.any():
            return fresh
        shrink *= 0.7
        fresh[bad] = ball(int(bad.sum()), shrink)
    if len(fresh) and (~np.isfinite(log_prob(fresh))).any():
        raise UserInputError("posterior: cannot place walkers with finite probability around "
                             "the optimum (is it inside the bounds and the prior?)")
    return fresh


# --------------------------------------------------------------------------- moves
def _ensemble_move_class():
    from emcee.moves import RedBlueMove

    class EnsembleIndependenceMove(RedBlueMove):
        """Independence Metropolis-Hastings proposal fitted to the complementary ensemble.

        Each walker of one half proposes a point from a multivariate Student-t (``df``
        degrees of freedom) with the mean and ``scale^2`` times the covariance of the
        *other* half, accepted with the Hastings factor ``log q(old) - log q(new)``. The
        proposal depends only on the complementary half, which is fixed while this half
        moves, so the red-blue update keeps the posterior invariant (the same argument as
        emcee's ``KDEMove``; Foreman-Mackey et al. 2013, Sect. 3). On a near-Gaussian
        posterior it gives autocorrelation times of a few steps; mixed with the
        differential-evolution move it stays robust when the posterior is not Gaussian.
        """

        def __init__(self, scale: float = 1.3, df: float = 6.0, **kwargs):
            self.scale = float(scale)
            self.df = float(df)
            super().__init__(**kwargs)

        def get_proposal(self, s, c, random):
            c = np.concatenate(c, axis=0)
            ns, ndim = s.shape
            mu = c.mean(axis=0)
            C = np.atleast_2d(np.cov(c, rowvar=False)) * self.scale ** 2
            C = C + np.diag(1e-12 * np.maximum(np.abs(np.diag(C)), 1e-300))
            try:
                L = np.linalg.cholesky(C)
            except np.linalg.LinAlgError:
                return s.copy(), np.full(ns, -np.inf)  # degenerate half: propose nothing
            z = random.randn(ns, ndim)
            u = random.chisquare(self.df, size=ns) / self.df
            q = mu + (z / np.sqrt(u)[:, None]) @ L.T

            def logq(x):
                r = np.linalg.solve(L, (x - mu).T)
                return -0.5 * (self.df + ndim) * np.log1p((r * r).sum(axis=0) / self.df)

            return q, logq(s) - logq(q)

    return EnsembleIndependenceMove


def ensemble_independence_move(scale: float = 1.3, df: float = 6.0):
    """An :class:`emcee.moves.RedBlueMove` proposing from a Student-t fitted to the
    complementary half of the ensemble (see :func:`sample_posterior`'s ``moves``)."""
    return _ensemble_move_class()(scale=scale, df=df)


# --------------------------------------------------------------------------- sampler
def _as_seed_int(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**32 - 1))


def _check_positive_int(name: str, value: Any, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise UserInputError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def sample_posterior(
    problem: Problem,
    result: Result | None = None,
    *,
    x0: Any = None,
    seed: int | np.random.Generator | None = None,
    mode: str = "auto",
    n_walkers: int | None = None,
    linear_prior: Any = "flat",
    sigma_bounds: tuple[float, float] | None = None,
    log_prior: ArrayFun | None = None,
    transform: ArrayFun | None = None,
    derived: Callable[[np.ndarray], Mapping[str, np.ndarray]] | None = None,
    tau_factor: float = 50.0,
    min_steps: int = 300,
    chunk: int = 300,
    max_steps: int = 20000,
    max_time: float | None = 30.0,
    max_draws: int = 4000,
    ball_scale: float = 0.5,
    use_population: bool = True,
    moves: Any = "auto",
    truncation_draws: int = 0,
    linear_inside: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    linear_bounds: bool = True,
    adapt_steps: int = 100,
    min_stage: int = 100,
    max_readapt: int = 1,
    readapt_tau: float = 6.0,
) -> Posterior:
    """Sample the posterior of a least-squares ``problem`` with emcee, seeded from ``result``.

    Parameters
    ----------
    problem : Problem
        With residuals (``Problem.from_residuals``); a ``linear`` part enables
        ``mode="marginal"``.
    result : Result, optional
        The optimum (``result.x``) and the swarm's final ``population``: distinct
        population points whose log-likelihood is within the 99 % chi-square range of
        the optimum's become walkers, the rest start in a ball (:func:`initial_ensemble`)
        scaled by the local Laplace covariance.
    x0 : array_like, optional
        The optimum when no ``result`` is given.
    seed : int or Generator, optional
        All randomness (initial ball, emcee's moves, conditional draws).
    mode : {"auto", "marginal", "full"}
        See the module docstring; ``"auto"`` is ``"marginal"`` when ``problem.linear``.
    n_walkers : int, optional
        Default ``max(24, 4 k)`` rounded up to even, ``k`` the sampled dimension (the
        independence move fits a covariance to half of the ensemble).
    linear_prior : "flat" or float or array
        Prior on the linear coefficients in ``"marginal"`` mode.
    sigma_bounds : (float, float), optional
        Support of the flat-in-``log sigma`` prior.
    log_prior : callable, optional
        Extra log-prior on the sampled *parameter* coordinates (``theta`` in marginal
        mode, ``x`` in full mode), batched ``(n, k) -> (n,)``; ``-inf`` excludes (e.g. an
        ordering of exchangeable components).
    transform : callable, optional
        Batched map of full parameter draws to their canonical form.
    derived : callable, optional
        ``derived(X[n, d]) -> {name: values[n]}`` on transformed draws.
    tau_factor : float
        Converged when the kept chain is longer than ``tau_factor * max(tau)``.
    min_steps, chunk, max_steps : int
        Fewest steps of a converged run (all stages), the longest single run between
        checks, and the step budget.
    max_time : float or None
        Wall-time budget (s) of the sampling.
    max_draws : int
        Kept draws after thinning (all walkers together).
    ball_scale : float
        Initial ball spread in units of the Laplace standard deviations.
    use_population : bool
        Whether to start walkers from ``result.population``.
    moves : "auto", "ensemble", "de", "de-snooker", "stretch" or emcee moves
        ``"auto"`` (default): the adaptive scheme of the module docstring (for more than
        :data:`ADAPTIVE_MAX_DIM` sampled coordinates: ``"ensemble"``); ``"ensemble"``:
        80 % :func:`ensemble_independence_move` (a Student-t independence proposal fitted
        to the other half of the ensemble), 20 % differential evolution;
        ``"de"``: emcee's differential-evolution move -- about three times
        shorter autocorrelation times than the stretch move on the near-Gaussian
        posteriors of well-fitted least-squares problems; ``"de-snooker"``: mixed with
        the snooker move (0.8 / 0.2) for multimodal posteriors; ``"stretch"``: emcee's
        default; anything else is passed to :class:`emcee.EnsembleSampler`.

    truncation_draws : int
        ``"marginal"`` mode: 0 (default) samples the untruncated ``theta`` marginal and
        rejects conditional draws outside the bounds (exact, wasteful when much of the
        mass lies outside). ``N > 0`` multiplies the ``theta`` marginal by the estimated
        probability that the conditional draw is inside the bounds, ``N`` common random
        draws per evaluation (Monte Carlo error ``~ sqrt(P (1 - P) / N)`` of that factor),
        and draws each kept ``theta``'s linear part from the truncated conditional: far
        better conditioned when the optimum sits on a bound of the full parameters.
    linear_inside : callable, optional
        Fast ``inside(theta[n, k], beta[n, N, p]) -> bool[n, N]``: whether the full
        parameters of ``(theta, beta)`` are inside the bounds (default: ``to_full`` and
        the problem's bounds).
    linear_bounds : bool
        ``"marginal"`` mode: whether the prior of the linear part is truncated to the
        problem's bounds (default True). False treats those bounds as the optimiser's
        search box only: draws of the full parameters may then leave it (the bounds of
        the nonlinear parameters always hold).
    adapt_steps : int
        Steps of adaptation before the first stage with a frozen proposal (``"auto"``).
    min_stage : int
        Steps of a stage before its first convergence check; a quarter of it (10 to
        ``chunk``) is also the smallest extension.
    max_readapt, readapt_tau : int, float
        A stage with ``max(tau) > readapt_tau`` at a check is replaced by a refitted one,
        at most ``max_readapt`` times in a run.

    Returns
    -------
    Posterior

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.problem import Problem
    >>> t = np.linspace(0, 1, 30)
    >>> y = 1.0 + 0.05 * np.random.default_rng(2).standard_normal(30)
    >>> p = Problem.from_residuals(lambda x: x[0] - y, [(0, 2)])
    >>> post = sample_posterior(p, x0=[1.0], seed=0, mode="full")
    >>> post.mode, post.samples.shape[-1]
    ('full', 1)
    """
    import emcee

    t_start = time.perf_counter()

    if not isinstance(problem, Problem):
        raise UserInputError("problem: expected a swarmfit Problem")
    if problem.residuals is None:
        raise UserInputError(f"{problem.name}: a posterior needs a least-squares problem (residuals)")
    if mode not in ("auto", "marginal", "full"):
        raise UserInputError(f"mode: expected 'auto', 'marginal' or 'full', got {mode!r}")
    if mode == "auto":
        mode = "marginal" if problem.linear is not None else "full"
    if mode == "marginal" and problem.linear is None:
        raise UserInputError(f"{problem.name}: mode 'marginal' needs a problem with a linear part")
    if not (np.isfinite(tau_factor) and tau_factor > 0):
        raise UserInputError(f"tau_factor: expected a positive number, got {tau_factor!r}")
    min_steps = _check_positive_int("min_steps", min_steps, 10)
    chunk = _check_positive_int("chunk", chunk, 10)
    max_steps = max(_check_positive_int("max_steps", max_steps, 10), min_steps)
    max_draws = _check_positive_int("max_draws", max_draws, 10)
    if max_time is not None and not (np.isfinite(max_time) and max_time > 0):
        raise UserInputError(f"max_time: expected a positive number of seconds, got {max_time!r}")

    if result is None and x0 is None:
        raise UserInputError("posterior: give the optimum as a Result or x0")
    x_hat = np.asarray(result.x if result is not None else x0, dtype=float)
    if x_hat.shape != (problem.dim,) or not np.all(np.isfinite(x_hat)):
        raise UserInputError(f"x0: expected {problem.dim} finite values, got shape {x_hat.shape}")
    x_hat = np.clip(x_hat, problem.lower, problem.upper)
    seed_int, rng = make_rng(seed)

    r_hat = np.asarray(problem.residuals(x_hat), dtype=float)
    m = r_hat.size
    d = problem.dim
    ss_hat = float(r_hat @ r_hat)
    dof = m - d if m > d else m
    sigma_hat = math.sqrt(max(ss_hat / dof, 1e-300))
    if sigma_bounds is None:
        logs_bounds = (math.log(sigma_hat) - 10.0, math.log(sigma_hat) + 10.0)
    else:
        try:
            lo_s, hi_s = (float(v) for v in sigma_bounds)
        except (TypeError, ValueError):
            raise UserInputError(f"sigma_bounds: expected (low, high), got {sigma_bounds!r}") from None
        if not (0 < lo_s < hi_s and np.isfinite(hi_s)):
            raise UserInputError(f"sigma_bounds: expected 0 < low < high, got {sigma_bounds!r}")
        logs_bounds = (math.log(lo_s), math.log(hi_s))
    logs_hat = float(np.clip(math.log(sigma_hat), *logs_bounds))
    widths = problem.upper - problem.lower

    lin = problem.linear if mode == "marginal" else None
    lam = None
    if mode == "marginal":
        mid = lin.theta_bounds.mean(axis=1)
        p_cols = np.asarray(lin.design(mid[None, :] if lin.batched else mid)).shape[-1]
        s0 = _prior_scale(linear_prior, p_cols)
        lam = None if s0 is None else (sigma_hat / s0) ** 2
        if not linear_bounds:
            inside_fn = _always_inside
        else:
            inside_fn = linear_inside if linear_inside is not None else _box_inside(lin, problem)
        model: Any = _Marginal(lin, lam, log_prior, inside=inside_fn,
                               n_trunc=truncation_draws if linear_bounds else 0, rng=rng)
        k = model.k
        theta_hat = _from_full_theta(lin, x_hat[None, :], k)[0]
        theta_hat = np.clip(theta_hat, lin.theta_bounds[:, 0], lin.theta_bounds[:, 1])
        lo, hi = lin.theta_bounds[:, 0].copy(), lin.theta_bounds[:, 1].copy()

        def profile(T: np.ndarray) -> np.ndarray:
            return model.solve(T)[6]

        J = _numeric_jacobian(profile, theta_hat, hi - lo, lo, hi)
        cov = _laplace_cov(J, sigma_hat ** 2, hi - lo)
        center = theta_hat
        sampled_names = [f"theta{i}" for i in range(k)]
    else:
        s0 = None
        model = _Full(problem, m, logs_bounds, log_prior)
        k = d
        lo = np.append(problem.lower, logs_bounds[0])
        hi = np.append(problem.upper, logs_bounds[1])
        if problem.jacobian is not None:
            J = np.asarray(problem.jacobian(x_hat), dtype=float)
        else:
            J = _numeric_jacobian(_residual_batch(problem), x_hat, widths, problem.lower, problem.upper)
        cov = np.zeros((d + 1, d + 1))
        cov[:d, :d] = _laplace_cov(J, sigma_hat ** 2, widths)
        cov[d, d] = 1.0 / (2.0 * max(m - d, 1))
        center = np.append(x_hat, logs_hat)
        sampled_names = list(problem.names) + ["log_sigma"]
    ndim = center.size

    if n_walkers is None:
        n_walkers = max(24, 4 * ndim)
        n_walkers += n_walkers % 2
    n_walkers = _check_positive_int("n_walkers", n_walkers, 2 * ndim)

    if not np.isfinite(model(center[None, :])[0]):
        raise UserInputError(f"{problem.name}: the optimum has zero posterior probability "
                             "(outside the bounds or excluded by log_prior)")

    points = None
    if use_population and result is not None and result.population is not None:
        points = _population_points(result, problem, center, cov, sigma_hat, mode, lin, k, rng)
    Z0, source = initial_ensemble(center, cov, lo, hi, n_walkers, rng, model,
                                  scale=ball_scale, points=points)

    rs = np.random.RandomState(_as_seed_int(rng))
    adaptive = isinstance(moves, str) and moves == "auto" and ndim <= ADAPTIVE_MAX_DIM
    run = _ChainRun(emcee, model, n_walkers, ndim, Z0, rs, chunk=chunk, t_start=t_start,
                    max_time=max_time)
    stage_start = 0
    n_adapt = 0
    if adaptive:
        stage_start, fit_points = _adapt(run, max(min(adapt_steps, max_steps // 2), 4), ndim, rng)
    else:
        run.new_sampler(_moves(moves))
    target = stage_start + min_stage if adaptive else min_steps
    converged = False
    burn = 0
    tau = np.ones(ndim)
    with np.errstate(over="ignore", invalid="ignore"):
        while True:
            run.advance(min(target, max_steps) - run.n_done)
            n_done = run.n_done
            chain = run.chain()[stage_start:]
            tau0 = integrated_time(chain)
            burn = stage_start + int(min(math.ceil(2 * tau0.max()), (n_done - stage_start) // 2))
            tau = integrated_time(run.chain()[burn:])
            if n_done - burn >= tau_factor * tau.max() and n_done >= min_steps:
                converged = True
                break
            if run.out_of_budget or n_done >= max_steps:
                break
            if adaptive and n_adapt < max_readapt and tau.max() > readapt_tau:
                # the frozen proposal misses part of the posterior (sticky walkers): refit
                # it to the points so far and this stage's draws and start a new stage;
                # only the last stage is kept
                fit_points = np.concatenate([fit_points, run.chain()[burn:].reshape(-1, ndim)])
                proposal = _MixtureProposal(fit_points, rng)
                run.new_sampler(_frozen_moves(proposal))
                stage_start = n_done
                n_adapt += 1
                target = n_done + min_stage
                continue
            needed = max(burn + int(math.ceil(1.1 * tau_factor * tau.max())), min_steps)
            # at most double the stage per check: an early, noisy tau must not commit the
            # run to thousands of steps before it is estimated again
            grow = max(chunk, n_done - stage_start)
            step = min(needed - n_done, grow)
            target = min(max_steps, n_done + max(step, min(chunk, max(10, min_stage // 4))))

    chain = run.chain()
    log_prob_chain = run.log_prob()
    acceptance = run.acceptance()
    out_of_budget = run.out_of_budget
    kept = n_done - burn
    info: dict[str, Any] = {"init": source, "n_walkers": n_walkers, "nfev": model.nfev,
                            "sigma_hat": sigma_hat, "stage_start": int(stage_start),
                            "adaptive": bool(adaptive), "readaptations": int(n_adapt)}
    if mode == "marginal":
        # oversample the chain: draws outside the bounds are rejected
        n_states = max_draws if inside_fn is _always_inside else (4 if not model.n_trunc else 2) * max_draws
        thin = max(1, int(math.ceil(kept * n_walkers / n_states)))
        Zk = chain[burn::thin]
        lpk = log_prob_chain[burn::thin]
        flatZ = Zk.transpose(1, 0, 2).reshape(-1, ndim)       # walker-major
        flat_lp = lpk.T.reshape(-1)
        idx, X, resid, sigma_flat, cinfo = _conditional_draws(
            model, lin, problem, flatZ, rng, inside_fn, need=max_draws,
            until_inside=bool(model.n_trunc))
        info.update(cinfo)
        flat_lp = flat_lp[idx]
        if len(X) < 2 * n_walkers:
            raise UserInputError(f"{problem.name}: almost every posterior draw falls outside the bounds "
                                 f"({cinfo['n_conditional_draws']} draws, {len(X)} inside); "
                                 "use mode='full' or wider bounds")
        n_d = min(len(X), max_draws) // n_walkers
        sel = np.round(np.linspace(0, len(X) - 1, n_d * n_walkers)).astype(int)
        X, resid, sigma_flat, flat_lp = X[sel], resid[sel], sigma_flat[sel], flat_lp[sel]
    else:
        thin = max(1, int(math.ceil(kept * n_walkers / max_draws)))
        Zk = chain[burn::thin]
        n_d = Zk.shape[0]
        flatZ = Zk.transpose(1, 0, 2).reshape(-1, ndim)
        flat_lp = log_prob_chain[burn::thin].T.reshape(-1)
        X = flatZ[:, :d].copy()
        sigma_flat = np.exp(flatZ[:, d])
        resid = _residual_batch(problem)(X)
    info["kept_log_prob"] = flat_lp.reshape(n_walkers, n_d)
    if transform is not None:
        n_x = X.shape[0]
        X = np.asarray(transform(X), dtype=float)
        if X.shape != (n_x, d):
            raise UserInputError(f"transform: returned shape {X.shape}, expected {(n_x, d)}")
    s2 = sigma_flat[:, None] ** 2
    ll = -0.5 * np.log(2 * math.pi * s2) - resid ** 2 / (2 * s2)

    grid = (n_walkers, n_d)
    derived_grid: dict[str, np.ndarray] = {}
    if derived is not None:
        for name, v in dict(derived(X)).items():
            v = np.asarray(v, dtype=float)
            if v.shape != (X.shape[0],):
                raise UserInputError(f"derived: {name!r} has shape {v.shape}, expected ({X.shape[0]},)")
            derived_grid[str(name)] = v.reshape(grid)
    samples = X.reshape(grid + (d,))
    sigma = sigma_flat.reshape(grid)

    ess: dict[str, float] = {}
    for j, name in enumerate(problem.names):
        ess[name] = _ess(samples[..., j])
    ess["sigma"] = _ess(sigma)
    for name, v in derived_grid.items():
        ess[name] = _ess(v)

    message = _message(converged, n_done, burn, tau, tau_factor, max_steps, out_of_budget, max_time)
    prior = _prior_text(mode, s0, logs_bounds)
    return Posterior(
        names=list(problem.names), samples=samples, sigma=sigma, derived=derived_grid,
        log_likelihood=ll.reshape(grid + (m,)), observed=_observed(problem, x_hat, r_hat),
        mode=mode, sampled_names=sampled_names, chain=chain, log_prob=log_prob_chain, tau=tau,
        acceptance=acceptance, converged=converged,
        message=message, burn=burn, thin=thin, n_steps=n_done, tau_factor=float(tau_factor),
        ess=ess, prior=prior, seed=seed_int, time_s=time.perf_counter() - t_start, info=info)


def _moves(moves: Any):
    import emcee

    if isinstance(moves, str):
        if moves in ("auto", "ensemble"):
            return [(ensemble_independence_move(), 0.8), (emcee.moves.DEMove(), 0.2)]
        if moves == "de":
            return emcee.moves.DEMove()
        if moves == "de-snooker":
            return [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
        if moves == "stretch":
            return None
        raise UserInputError(f"moves: expected 'auto', 'ensemble', 'de', 'de-snooker', 'stretch' or emcee moves, "
                             f"got {moves!r}")
    return moves


def _frozen_moves(proposal: "_MixtureProposal"):
    """The kept-chain kernel of the adaptive scheme: 90 % independence Metropolis-Hastings
    from a fixed ``proposal``, 10 % differential evolution (robustness where the proposal
    is thin)."""
    import emcee

    return [(emcee.moves.MHMove(proposal), 0.9), (emcee.moves.DEMove(), 0.1)]


def _adapt(run: "_ChainRun", n_adapt_steps: int, ndim: int, rng) -> tuple[int, np.ndarray]:
    """Adaptation of ``moves="auto"``: ensemble moves for the first half, a proposal fitted
    to their second half; a pilot stage with it frozen, a refit on all of that (the pilot's
    frozen proposal reaches regions the ensemble moves had not yet), frozen for the kept
    chain. Returns the kept stage's first step and the points the proposal was fitted to;
    when the time budget runs out on the way, the chain so far is the stage (step 0)."""
    first = n_adapt_steps // 2
    run.new_sampler(_moves("ensemble"))
    run.advance(first)
    fit_points = run.chain()[first // 2:].reshape(-1, ndim)
    if run.out_of_budget:
        return 0, fit_points
    run.new_sampler(_frozen_moves(_MixtureProposal(fit_points, rng)))
    run.advance(n_adapt_steps - first)
    if run.out_of_budget:
        return 0, fit_points
    fit_points = np.concatenate([fit_points, run.chain()[first:].reshape(-1, ndim)])
    run.new_sampler(_frozen_moves(_MixtureProposal(fit_points, rng)))
    return run.n_done, fit_points


class _ChainRun:
    """An emcee chain run in stages, each with its own (fixed) moves; the stages' chains
    are concatenated. Counts acceptances of the current stage only."""

    def __init__(self, emcee, model, n_walkers: int, ndim: int, Z0: np.ndarray,
                 rs: np.random.RandomState, *, chunk: int, t_start: float, max_time: float | None):
        self.emcee = emcee
        self.model = model
        self.n_walkers, self.ndim = n_walkers, ndim
        self.state = emcee.State(Z0, random_state=rs.get_state())
        self.chunk = chunk
        self.t_start, self.max_time = t_start, max_time
        self.parts: list[np.ndarray] = []
        self.lp_parts: list[np.ndarray] = []
        self.sampler = None
        self.n_done = 0
        self.out_of_budget = False
        self._cache = None

    def new_sampler(self, moves) -> None:
        self._flush()
        self.sampler = self.emcee.EnsembleSampler(self.n_walkers, self.ndim, self.model,
                                                  vectorize=True, moves=moves)

    def _flush(self) -> None:
        if self.sampler is not None and self.sampler.iteration:
            self.parts.append(self.sampler.get_chain())
            self.lp_parts.append(self.sampler.get_log_prob())
            self.sampler.reset()

    def time_left(self) -> float:
        return math.inf if self.max_time is None else self.max_time - (time.perf_counter() - self.t_start)

    def advance(self, steps: int) -> None:
        """Run ``steps`` more steps in chunks, stopping early when the time budget is spent."""
        while steps > 0 and not self.out_of_budget:
            step = min(self.chunk, steps)
            self.state = self.sampler.run_mcmc(self.state, step, progress=False,
                                               skip_initial_state_check=self.n_done > 0)
            self.n_done += step
            steps -= step
            self._cache = None
            if self.time_left() <= 0:
                self.out_of_budget = True

    def chain(self) -> np.ndarray:
        if self._cache is None:
            cur = [self.sampler.get_chain()] if self.sampler.iteration else []
            parts = self.parts + cur
            self._cache = (np.concatenate(parts, axis=0) if parts
                           else np.empty((0, self.n_walkers, self.ndim)))
        return self._cache

    def log_prob(self) -> np.ndarray:
        cur = [self.sampler.get_log_prob()] if self.sampler.iteration else []
        parts = self.lp_parts + cur
        return np.concatenate(parts, axis=0) if parts else np.empty((0, self.n_walkers))

    def acceptance(self) -> float:
        """Mean acceptance fraction of the walkers in the current stage."""
        if not self.sampler.iteration:
            return float("nan")
        return float(np.mean(self.sampler.acceptance_fraction))


class _MixtureProposal:
    """A fixed independence proposal fitted to past draws ``points`` (the adaptive scheme).

    ``q(x) = (1 - w) KDE(x) + w t(x)``: a Gaussian kernel density estimate on up to
    ``max_centres`` of the points (kernel covariance ``h^2 Sigma``, ``Sigma`` the points'
    covariance, ``h`` Silverman's factor times ``bandwidth``) -- it follows skewed, curved
    or multi-modal posteriors -- plus, with weight ``w``, a Student-t (``df`` degrees of
    freedom, covariance ``broad^2 Sigma``) whose heavier tails bound the importance ratio
    ``pi / q`` far from the points. Used through :class:`emcee.moves.MHMove`: the
    Metropolis-Hastings ratio includes ``log q(old) - log q(new)``, and since the proposal
    never changes while the chain that is kept runs, that chain is an ordinary
    (non-adaptive) Metropolis-Hastings chain with the posterior as its invariant
    distribution (independence chains: Tierney 1994, Ann. Statist. 22, 1701-1762, Sect. 2.3.3).
    """

    def __init__(self, points: np.ndarray, rng: np.random.Generator, *, max_centres: int = 256,
                 bandwidth: float = 1.0, broad_weight: float = 0.1, broad: float = 1.5,
                 df: float = 4.0):
        P = np.asarray(points, dtype=float)
        P = P[np.all(np.isfinite(P), axis=1)]
        n, k = P.shape
        self.k = k
        mu = P.mean(axis=0)
        S = np.atleast_2d(np.cov(P, rowvar=False)) if n > 1 else np.zeros((k, k))
        scale = np.maximum(np.sqrt(np.clip(np.diag(S), 0, None)), 1e-12 * (1 + np.abs(mu)))
        S = S + np.diag((1e-6 * scale) ** 2)
        if n > max_centres:
            P = P[np.sort(rng.choice(n, max_centres, replace=False))]
        self.centres = P
        N = len(P)
        h = bandwidth * (4.0 / (k + 2)) ** (1.0 / (k + 4)) * N ** (-1.0 / (k + 4))
        self.LH = np.linalg.cholesky(h * h * S)
        self.Lt = np.linalg.cholesky(broad * broad * S)
        self.mu = mu
        self.w = float(broad_weight)
        self.df = float(df)
        self.Zc = np.linalg.solve(self.LH, P.T)                    # (k, N) whitened centres
        self.zc2 = np.einsum("kn,kn->n", self.Zc, self.Zc)
        self.log_kern0 = (-0.5 * k * math.log(2 * math.pi) - np.log(np.diag(self.LH)).sum()
                          - math.log(N))
        self.log_t0 = (math.lgamma(0.5 * (self.df + k)) - math.lgamma(0.5 * self.df)
                       - 0.5 * k * math.log(self.df * math.pi) - np.log(np.diag(self.Lt)).sum())

    def log_q(self, X: np.ndarray) -> np.ndarray:
        """Log-density of the proposal at ``X[n, k]``."""
        X = np.atleast_2d(X)
        Zx = np.linalg.solve(self.LH, X.T)
        e = (Zx.T @ self.Zc) - 0.5 * self.zc2[None, :]          # -d2/2 up to a row constant
        top = e.max(axis=1, keepdims=True)
        lk = (self.log_kern0 - 0.5 * np.einsum("kn,kn->n", Zx, Zx) + top[:, 0]
              + np.log(np.exp(e - top).sum(axis=1)))
        r = np.linalg.solve(self.Lt, (X - self.mu).T)
        lt = self.log_t0 - 0.5 * (self.df + self.k) * np.log1p(np.einsum("kn,kn->n", r, r) / self.df)
        return np.logaddexp(math.log1p(-self.w) + lk, math.log(self.w) + lt)

    def __call__(self, coords: np.ndarray, random) -> tuple[np.ndarray, np.ndarray]:
        """Proposals for every walker and ``log q(old) - log q(new)`` (emcee's MHMove)."""
        n, k = coords.shape
        z = random.randn(n, k)
        broad = random.rand(n) < self.w
        idx = random.randint(len(self.centres), size=n)
        u = random.chisquare(self.df, size=n) / self.df
        q = np.where(broad[:, None], self.mu + (z / np.sqrt(u)[:, None]) @ self.Lt.T,
                     self.centres[idx] + z @ self.LH.T)
        both = self.log_q(np.vstack([coords, q]))               # one call: old and new
        return q, both[:n] - both[n:]


def _observed(problem: Problem, x_hat: np.ndarray, r_hat: np.ndarray) -> np.ndarray:
    if problem.linear is not None:
        return np.asarray(problem.linear.y, dtype=float)
    y = problem.extra.get("y") if isinstance(problem.extra, dict) else None
    return np.asarray(y, dtype=float) if y is not None else np.asarray(r_hat, dtype=float)


def _ess(v: np.ndarray) -> float:
    """``n / tau`` of a ``(n_chains, n_draws)`` grid of draws."""
    n = v.size
    if v.shape[1] < 2:
        return float(n)
    tau = integrated_time(v.T[:, :, None])[0]
    return float(n / tau)


def _message(converged, n_done, burn, tau, tau_factor, max_steps, out_of_budget, max_time) -> str:
    tmax = float(tau.max())
    if converged:
        return (f"converged: {n_done - burn} kept steps >= {tau_factor:g} x tau "
                f"(tau max {tmax:.1f}, burn-in {burn})")
    need = int(math.ceil(tau_factor * tmax + burn))
    why = (f"the time budget of {max_time:g} s ran out" if out_of_budget
           else f"the step budget max_steps={max_steps} ran out")
    return (f"not converged: {n_done - burn} kept steps < {tau_factor:g} x tau "
            f"(tau max {tmax:.1f}; needs about {need} steps); {why} -- treat intervals as rough")


def _prior_text(mode: str, s0, logs_bounds) -> str:
    if mode == "full":
        return (f"flat in every parameter within the bounds; flat in log sigma on "
                f"[{math.exp(logs_bounds[0]):.3g}, {math.exp(logs_bounds[1]):.3g}]")
    lin = ("flat in the linear coefficients (Bretthorst marginal)" if s0 is None
           else "linear coefficients beta_j | sigma ~ N(0, (s_j sigma / sigma_hat)^2) with s = "
           + ", ".join(f"{v:g}" for v in np.unique(s0)))
    return (f"flat in the nonlinear parameters within their bounds; {lin}; p(sigma) ~ 1/sigma; "
            f"draws whose full parameters fall outside the bounds rejected (exact truncation)")


def _population_points(result, problem, center, cov, sigma_hat, mode, lin, k, rng):
    """Distinct population points near the optimum, in sampled coordinates."""
    from scipy.special import gammaincinv

    P = np.asarray(result.population, dtype=float)
    if P.ndim != 2 or P.shape[1] != problem.dim or len(P) == 0:
        return None
    F = result.population_fun
    F = np.asarray(F, dtype=float) if F is not None else np.asarray(problem.fun(P), dtype=float)
    if F.shape != (len(P),):
        return None
    ok = np.isfinite(F) & np.all(np.isfinite(P), axis=1)
    ok &= np.all((P >= problem.lower) & (P <= problem.upper), axis=1)
    drop = (F - float(result.fun)) / problem.scale / (2 * sigma_hat ** 2)
    ok &= drop <= gammaincinv(0.5 * k, 0.99)  # half the 99 % chi-square quantile
    P = P[ok]
    if len(P) == 0:
        return None
    T = _from_full_theta(lin, P, k) if mode == "marginal" else P
    # distinct in units of the Laplace standard deviations
    sd = np.sqrt(np.clip(np.diag(cov)[:k], 1e-300, None))
    key = np.round((T - center[:k]) / sd * 100).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    T = T[np.sort(first)]
    if len(T) < 2:
        return None
    if mode == "marginal":
        return T
    return np.column_stack([T, center[k] + rng.standard_normal(len(T)) * math.sqrt(cov[k, k])])


def _always_inside(T: np.ndarray, B: np.ndarray) -> np.ndarray:
    return np.ones(B.shape[:2], dtype=bool)


def _box_inside(lin: LinearPart, problem: Problem) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Generic test ``inside(theta[n, k], beta[n, N, p]) -> bool[n, N]`` via ``to_full``."""
    tol = 1e-9 * (problem.upper - problem.lower)

    def inside(T: np.ndarray, B: np.ndarray) -> np.ndarray:
        n, N, p = B.shape
        X = _to_full_batch(lin, np.repeat(T, N, axis=0), B.reshape(n * N, p), problem.dim)
        ok = np.all((X >= problem.lower - tol) & (X <= problem.upper + tol), axis=1)
        return ok.reshape(n, N)

    return inside


def _conditional_draws(model: _Marginal, lin: LinearPart, problem: Problem, theta: np.ndarray,
                       rng: np.random.Generator, inside_fn, *, need: int, until_inside: bool,
                       max_rounds: int = 64):
    """Draw ``sigma, beta | theta, y`` for kept ``theta`` states; keep full parameters in bounds.

    ``until_inside=False`` (exact rejection): rounds of one draw per state, draws outside
    the box discarded, until ``1.25 need`` are inside (or ``max_rounds``): the sampler's
    joint is the untruncated posterior and the truncated one is it times the box
    indicator. ``until_inside=True`` (the walkers already sampled the truncated marginal
    of ``theta``): each state gets its first inside draw, i.e. a draw from the truncated
    conditional; states with none in ``max_rounds`` tries are dropped.

    Returns the kept state indices, full parameters, residuals, sigma and counts.
    """
    n, d = theta.shape[0], problem.dim
    beta_hat = np.empty((n, model.p))
    LT = np.empty((n, model.p, model.p))
    S = np.empty(n)
    for start in range(0, n, 1000):
        sl = slice(start, min(n, start + 1000))
        _, bh, L, _, S_, _, _ = model.solve(theta[sl])
        beta_hat[sl], LT[sl], S[sl] = bh, np.swapaxes(L, 1, 2), S_
    S = np.clip(S, 1e-300, None)

    def draw(ix: np.ndarray):
        s = np.sqrt(S[ix] / rng.chisquare(model.nu, size=ix.size))
        z = rng.standard_normal((ix.size, model.p))
        b = beta_hat[ix] + s[:, None] * np.linalg.solve(LT[ix], z[..., None])[..., 0]
        ok = np.asarray(inside_fn(theta[ix], b[:, None, :]), dtype=bool)[:, 0]
        return s, b, ok

    got_i, got_s, got_b = [], [], []
    n_draws = 0
    pending = np.arange(n)
    for _ in range(max_rounds):
        if pending.size == 0:
            break
        s, b, ok = draw(pending)
        n_draws += pending.size
        got_i.append(pending[ok])
        got_s.append(s[ok])
        got_b.append(b[ok])
        if until_inside:
            pending = pending[~ok]
        elif sum(len(g) for g in got_i) >= 1.25 * need:
            break
    idx = np.concatenate(got_i)
    order = np.argsort(idx, kind="stable")                 # back to walker-major order
    idx = idx[order]
    sig = np.concatenate(got_s)[order]
    beta = np.concatenate(got_b)[order] if len(idx) else np.empty((0, model.p))
    X = _to_full_batch(lin, theta[idx], beta, d) if len(idx) else np.empty((0, d))
    if inside_fn is not _always_inside:
        X = np.clip(X, problem.lower, problem.upper)      # only the tolerance band moves
    resid = np.empty((len(idx), model.m))
    for start in range(0, len(idx), 1000):
        sl = slice(start, min(len(idx), start + 1000))
        A = model.design(theta[idx[sl]])
        resid[sl] = model.y - (A @ beta[sl][..., None])[..., 0]
    info = {"n_conditional_draws": int(n_draws),
            "rejected_fraction": float(1.0 - len(idx) / max(n_draws, 1)),
            "dropped_states": int(n - len(np.unique(idx))) if until_inside else 0}
    return idx, X, resid, sig, info


def _tiny_posterior() -> Posterior:
    """A small posterior for the docstring examples."""
    t = np.linspace(0, 1, 20)
    y = 0.5 + 0.1 * np.sin(7 * t)
    p = Problem.from_residuals(lambda x: x[0] - y, [(0, 1)], batch_residuals=lambda X: X[:, :1] - y)
    return sample_posterior(p, x0=[0.5], seed=0, mode="full", min_steps=200, max_steps=400)
