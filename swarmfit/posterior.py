"""Posteriors of least-squares problems with emcee, seeded from a swarmfit :class:`Result`.

The data are the problem's model plus independent Gaussian noise of unknown standard
deviation ``sigma``; the parameters have flat priors inside the bounds, the noise
``p(sigma) ~ 1/sigma``. ``mode="full"`` samples ``(x, log sigma)``; ``mode="marginal"``
(default for a problem with a :class:`~swarmfit.problem.LinearPart`) integrates the linear
coefficients and the noise out analytically (Bretthorst), samples only the nonlinear
parameters and draws the rest from their exact conditionals. The model, the priors, the
moves and the convergence rule are described in ``docs/swarmfit.md``.

The pieces, emcee's way: :mod:`swarmfit.densities` (the densities),
:mod:`swarmfit.walkers` (the initial ensemble), :mod:`swarmfit.moves` (the moves and
:class:`~swarmfit.moves.AdaptiveMoves`), :mod:`swarmfit.chain` (:class:`Schedule`,
the run to convergence); :func:`sample_posterior` strings them together.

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
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np
import pandas as pd

from .chain import (
    ChainRun,
    Outcome,
    Schedule,
    check_positive_int,
    integrated_time,
    n_walkers_keyword,
    run_to_convergence,
)
from .densities import (
    FullTarget,
    MarginalTarget,
    always_inside,
    box_inside,
    conditional_draws,
    from_full_theta,
    prior_scale,
    residual_batch,
)
from .errors import UserInputError
from .likelihood import StudentT, check_likelihood, pointwise_loglik
from .moves import MOVE_NAMES, AdaptiveMoves, ensemble_independence_move
from .problem import Problem
from .result import Result
from .rng import RandomSource, integer_repeats, make_rng, seed_or_rng
from .walkers import initial_ensemble, laplace_cov, numeric_jacobian, population_points, walkers_independent

__all__ = ["Posterior", "Derived", "sample_posterior", "Schedule", "AdaptiveMoves", "initial_ensemble",
           "walkers_independent", "integrated_time", "ensemble_independence_move", "DEFAULT_PROB"]

#: the credible level of the reported intervals
DEFAULT_PROB = 0.9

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
        ArviZ's bulk effective sample size (``arviz.ess(method="bulk")``, rank-normalised, the
        walkers as chains) of every parameter, ``sigma`` and derived quantity.
    prior : str
        The priors used, in words.
    seed : int or None
        The integer seed of the run: ``sample_posterior(..., seed=post.seed)`` repeats it.
        ``None`` when a :class:`numpy.random.Generator` was passed (only the same generator
        state repeats the run, and no integer can).
    time_s : float
    info : dict
        Extras: initialisation source, redraw counts, evaluation counts; ``adaptive``,
        ``stage_start`` (first step of the kept stage) and ``readaptations``.
    ess_tail : dict of str to float
        ArviZ's tail effective sample size (of the 5 % and 95 % quantiles) of every quantity.
    r_hat : dict of str to float
        ArviZ's rank-normalised split R-hat of every quantity (the walkers as chains; near 1
        when the walkers agree).
    stats : dict of str to ndarray (n_chains, n_draws)
        Per-draw statistics that are no parameters (:attr:`Derived.stats`, e.g. a status code):
        ArviZ's ``sample_stats``, not in :meth:`summary`.

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.problem import Problem
    >>> y = 0.5 + 0.1 * np.sin(7 * np.linspace(0, 1, 20))
    >>> p = Problem.from_residuals(lambda x: x[0] - y, [(0, 1)], batch_residuals=lambda X: X[:, :1] - y)
    >>> post = sample_posterior(p, x0=[0.5], seed=0, mode="full",
    ...                         schedule=Schedule(min_steps=200, max_steps=400))
    >>> post.values("sigma").shape == (post.n_draws,), list(post.summary().columns)
    (True, ['median', 'lo', 'hi', 'mean', 'sd', 'ess_bulk', 'ess_tail', 'r_hat'])
    >>> sorted(post.to_inference_data().groups())[:2]
    ['log_likelihood', 'observed_data']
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
    seed: int | None
    time_s: float
    info: dict[str, Any] = field(default_factory=dict)
    ess_tail: dict[str, float] = field(default_factory=dict)
    r_hat: dict[str, float] = field(default_factory=dict)
    stats: dict[str, np.ndarray] = field(default_factory=dict)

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

        Parameters
        ----------
        name : str
            A parameter name, ``"sigma"`` or a derived quantity.

        Returns
        -------
        ndarray, shape (n_draws,)
        """
        return self._grid(name).reshape(-1)

    def _grid(self, name: str) -> np.ndarray:
        if name == "sigma":
            return self.sigma
        if name in self.derived:
            return self.derived[name]
        if name in self.names:
            return self.samples[..., self.names.index(name)]
        if name in self.stats:
            return self.stats[name]
        raise KeyError(f"{name!r}: not a parameter, 'sigma' or derived quantity "
                       f"(have {', '.join(self.quantity_names)})")

    def draws(self) -> np.ndarray:
        """All parameter draws.

        Returns
        -------
        ndarray, shape (n_draws, d)
        """
        return self.samples.reshape(-1, self.samples.shape[-1])

    def summary(self, prob: float = DEFAULT_PROB) -> pd.DataFrame:
        """Median, central ``prob`` interval (``lo``, ``hi``), mean, sd and ArviZ's ``ess_bulk``,
        ``ess_tail`` and ``r_hat`` per quantity.

        Parameters
        ----------
        prob : float
            Credible level of the interval.

        Returns
        -------
        DataFrame
            One row per quantity (parameters, ``sigma``, derived).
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
                          "sd": sd, "ess_bulk": float(self.ess.get(name, float("nan"))),
                          "ess_tail": float(self.ess_tail.get(name, float("nan"))),
                          "r_hat": float(self.r_hat.get(name, float("nan")))}
        return pd.DataFrame.from_dict(rows, orient="index")

    def diagnostics(self) -> dict[str, Any]:
        """Plain-Python diagnostics (JSON-friendly).

        Returns
        -------
        dict
            ``mode``, ``converged``, ``message``, ``tau`` (per sampled coordinate),
            ``tau_max``, ``acceptance``, step and draw counts, ``ess_min`` (the smallest
            ``ess_bulk``), ``ess_tail_min``, ``r_hat_max``, ``sampling_time_s``, ``seed``.
        """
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
            "ess_min": _extreme(self.ess, min),
            "ess_tail_min": _extreme(self.ess_tail, min),
            "r_hat_max": _extreme(self.r_hat, max),
            "sampling_time_s": float(self.time_s),
            "seed": None if self.seed is None else int(self.seed),
        }

    def convergence_json(self, names=None) -> dict[str, dict[str, float | None]]:
        """ArviZ's ``r_hat``, ``ess_bulk`` and ``ess_tail`` per quantity, for a ``--json`` output
        (None where ArviZ gives no number).

        Parameters
        ----------
        names : iterable of str, optional
            The quantities (default every parameter, ``sigma`` and derived quantity); names
            the posterior does not have are left out.

        Returns
        -------
        dict
            ``{"r_hat": {name: value}, "ess_bulk": {...}, "ess_tail": {...}}``.
        """
        names = self.quantity_names if names is None else [n for n in names if n in self.ess]
        tables = {"r_hat": self.r_hat, "ess_bulk": self.ess, "ess_tail": self.ess_tail}
        return {key: {n: _json_number(table.get(n, float("nan"))) for n in names}
                for key, table in tables.items()}

    def to_inference_data(self):
        """ArviZ ``InferenceData``: ``posterior`` (parameters, ``sigma``, derived; walkers as
        chains), ``log_likelihood`` (variable ``y``, shape chain x draw x point),
        ``sample_stats`` (``lp`` and the :attr:`stats`, e.g. a status code) and ``observed_data``.

        Returns
        -------
        arviz.InferenceData
        """
        import arviz as az  # arviz (and xarray) take seconds to import: only for this export

        post = {name: self._grid(name) for name in self.quantity_names}
        n_chains, n_draws = self.sigma.shape
        lp = self.info.get("kept_log_prob")
        stats = {"lp": lp} if lp is not None and lp.shape == (n_chains, n_draws) else {}
        stats.update(self.stats)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            warnings.simplefilter("ignore", UserWarning)
            return az.from_dict(
                posterior=post,
                log_likelihood={"y": self.log_likelihood},
                observed_data={"y": self.observed},
                sample_stats=stats or None,
                dims={"y": ["point"]},
                attrs={"mode": self.mode, "prior": self.prior, "converged": int(self.converged)},
            )


@dataclass(frozen=True)
class Derived:
    """A ``derived`` hook of :func:`sample_posterior` that names its per-draw statistics.

    Parameters
    ----------
    fun : callable
        ``fun(X[n, d]) -> {name: values[n]}`` on transformed draws.
    stats : tuple of str
        Outputs of ``fun`` that are statistics of a draw (a status code, a flag), not quantities:
        :attr:`Posterior.stats` and ArviZ's ``sample_stats`` hold them, the summary does not.

    Examples
    --------
    >>> import numpy as np
    >>> d = Derived(lambda X: {"double": 2 * X[:, 0], "ok": (X[:, 0] > 0).astype(float)}, stats=("ok",))
    >>> sorted(d(np.ones((3, 1)))), d.stats
    (['double', 'ok'], ('ok',))
    """

    fun: Callable[[np.ndarray], Mapping[str, np.ndarray]]
    stats: tuple[str, ...] = ()

    def __call__(self, X: np.ndarray) -> Mapping[str, np.ndarray]:
        return self.fun(X)


# --------------------------------------------------------------------------- sampler
@n_walkers_keyword
def sample_posterior(
    problem: Problem,
    result: Result | None = None,
    *,
    x0: Any = None,
    seed: RandomSource = None,
    rng: RandomSource = None,
    mode: str = "auto",
    linear_prior: Any = "flat",
    log_prior: ArrayFun | None = None,
    transform: ArrayFun | None = None,
    derived: Callable[[np.ndarray], Mapping[str, np.ndarray]] | None = None,
    max_draws: int = 4000,
    moves: Any = "auto",
    schedule: Schedule | None = None,
    likelihood: str | StudentT = "gaussian",
) -> Posterior:
    """Sample the posterior of a least-squares ``problem`` with emcee, seeded from ``result``.

    The steps: the noise scale at the optimum, the target density (:mod:`swarmfit.densities`)
    and its local covariance, the initial walkers (:func:`~swarmfit.walkers.initial_ensemble`),
    the run to convergence (:func:`~swarmfit.chain.run_to_convergence`), the draws (thinned;
    in ``"marginal"`` mode completed by conditional draws of the noise and the linear part)
    and the assembly of the :class:`Posterior`.

    Parameters
    ----------
    problem : Problem
        With residuals (``Problem.from_residuals``); a ``linear`` part enables
        ``mode="marginal"``, and its ``inside_bounds``, ``bounded`` and
        ``truncation_draws`` say how the box truncates the linear part's prior.
    result : Result, optional
        The optimum (``result.x``) and the swarm's final ``population``: distinct
        population points whose log-likelihood is within the 99 % chi-square range of
        the optimum's become walkers, the rest start in a ball scaled by the local
        Laplace covariance.
    x0 : array_like, optional
        The optimum when no ``result`` is given.
    seed : int, Generator or SeedSequence, optional
        All randomness (initial ball, emcee's moves, conditional draws).
    rng : int, Generator or SeedSequence, optional
        The same as ``seed`` (SciPy's and :func:`~swarmfit.api.minimize`'s name); give one of the two.
    mode : {"auto", "marginal", "full"}
        ``"auto"`` is ``"marginal"`` when ``problem.linear``.
    linear_prior : "flat" or float or array
        Prior on the linear coefficients in ``"marginal"`` mode: flat (exact Bretthorst)
        or the conjugate Gaussian with standard deviations ``s`` at the fitted noise level.
    log_prior : callable, optional
        Extra log-prior on the sampled *parameter* coordinates (``theta`` in marginal
        mode, ``x`` in full mode), batched ``(n, k) -> (n,)``; ``-inf`` excludes (e.g. an
        ordering of exchangeable components).
    transform : callable, optional
        Batched map of full parameter draws to their canonical form.
    derived : callable or Derived, optional
        ``derived(X[n, d]) -> {name: values[n]}`` on transformed draws; a :class:`Derived`
        also names the outputs that are per-draw statistics, no quantities (a status code):
        they go to :attr:`Posterior.stats` (ArviZ's ``sample_stats``), not to the summary.
    max_draws : int
        Kept draws after thinning (all walkers together).
    moves : "auto", AdaptiveMoves, "ensemble", "de", "de-snooker", "stretch" or emcee moves
        ``"auto"`` (default): ``AdaptiveMoves()``, the staged adaptive scheme, up to its
        ``max_dim`` sampled coordinates (beyond: ``"ensemble"``); ``"ensemble"``: 80 %
        :func:`~swarmfit.moves.ensemble_independence_move`, 20 % differential evolution;
        ``"de"``: emcee's differential-evolution move; ``"de-snooker"``: mixed with the
        snooker move (0.8 / 0.2) for multimodal posteriors; ``"stretch"``: emcee's
        default; anything else is passed to :class:`emcee.EnsembleSampler`.
    schedule : Schedule, optional
        The start (``n_walkers``: the ensemble's size, formerly a keyword of its own, still
        taken for one release with a ``DeprecationWarning``), the stage lengths, the step and
        time budgets and the convergence rule
        (default ``Schedule()``: converged at 50 autocorrelation times, at most 20000
        steps, no wall-clock limit, so the same seed gives the same draws on any machine;
        ``Schedule(max_time=30)`` adds one).
    likelihood : {"gaussian", "student-t"} or StudentT
        Noise model (:mod:`swarmfit.likelihood`). ``"student-t"`` (heavy tails, for data
        with outliers; ``StudentT(df)`` for other degrees of freedom than 4) samples
        ``mode="full"`` with ``sigma`` the t scale; the pointwise ``log_likelihood``
        follows the model.

    Returns
    -------
    Posterior

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.problem import Problem
    >>> y = 1.0 + 0.05 * np.random.default_rng(2).standard_normal(30)
    >>> p = Problem.from_residuals(lambda x: x[0] - y, [(0, 2)])
    >>> post = sample_posterior(p, x0=[1.0], seed=0, mode="full")
    >>> post.mode, post.samples.shape[-1]
    ('full', 1)
    """
    t_start = time.perf_counter()
    df = check_likelihood(likelihood)
    if df is not None and mode == "marginal":
        raise UserInputError("likelihood: 'student-t' needs mode 'full' (the marginal mode integrates a Gaussian)")
    mode, schedule = _checked_options(problem, "full" if df is not None else mode, schedule, max_draws)
    x_hat = _optimum(problem, result, x0)
    seed = seed_or_rng(seed, rng)
    seed_int, rng = make_rng(seed)
    noise = _noise_scale(problem, x_hat, schedule)
    target = _target(problem, mode, x_hat, noise, linear_prior, log_prior, rng, df)
    ndim = target.center.size
    n_walkers = _walker_count(schedule.n_walkers, ndim)
    if not np.isfinite(target.model(target.center[None, :])[0]):
        raise UserInputError(f"{problem.name}: the optimum has zero posterior probability "
                             "(outside the bounds or excluded by log_prior)")
    Z0, source = _start(problem, result, target, noise, schedule, n_walkers, rng)
    run = ChainRun(target.model, n_walkers, ndim, Z0, np.random.RandomState(_as_seed_int(rng)),
                   chunk=schedule.chunk, t_start=t_start, max_time=schedule.max_time)
    moves = _resolved_moves(moves, ndim)
    outcome = run_to_convergence(run, schedule, moves, rng)
    noise_model = "gaussian" if df is None else f"student-t (df {df:g})"
    info: dict[str, Any] = {"likelihood": noise_model, "init": source, "n_walkers": n_walkers,
                            "nfev": target.model.nfev,
                            "sigma_hat": noise.sigma_hat, "stage_start": int(outcome.stage_start),
                            "adaptive": isinstance(moves, AdaptiveMoves),
                            "readaptations": int(outcome.readaptations)}
    draw = (_marginal_draws if mode == "marginal" else _full_draws)(problem, target, run, outcome,
                                                                    max_draws, rng, info)
    repeatable_seed = seed_int if integer_repeats(seed) else None  # not from a Generator or a spawned sequence
    post = _assemble(problem, target, noise, run, outcome, draw, transform, derived, schedule,
                     repeatable_seed, t_start, info)
    return _split_stats(post, getattr(derived, "stats", ()))


class _Noise(NamedTuple):
    """The noise scale at the optimum."""

    r_hat: np.ndarray             #: residuals at the optimum
    sigma_hat: float              #: their standard deviation (``m - d`` degrees of freedom)
    logs_bounds: tuple[float, float]  #: the ``log sigma`` box (full mode)


class _Target(NamedTuple):
    """The density the walkers sample and its neighbourhood of the optimum."""

    model: Any                    #: MarginalTarget or FullTarget
    mode: str
    center: np.ndarray            #: the optimum in sampled coordinates
    cov: np.ndarray               #: local (Laplace) covariance there
    lo: np.ndarray                #: the sampled coordinates' box
    hi: np.ndarray
    names: list[str]              #: the sampled coordinates' names
    s0: np.ndarray | None         #: prior standard deviations of the linear part (marginal)


class _Draws(NamedTuple):
    """Kept draws in full parameters, before ``transform``."""

    X: np.ndarray
    resid: np.ndarray
    sigma: np.ndarray
    thin: int
    n_draws: int                  #: per walker


def _checked_options(problem, mode, schedule, max_draws) -> tuple[str, Schedule]:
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
    if schedule is None:
        schedule = Schedule()
    elif not isinstance(schedule, Schedule):
        raise UserInputError(f"schedule: expected a swarmfit.posterior.Schedule, got {type(schedule).__name__}")
    schedule = schedule.checked()
    check_positive_int("max_draws", max_draws, 10)
    return mode, schedule


def _optimum(problem: Problem, result: Result | None, x0: Any) -> np.ndarray:
    if result is None and x0 is None:
        raise UserInputError("posterior: give the optimum as a Result or x0")
    x_hat = np.asarray(result.x if result is not None else x0, dtype=float)
    if x_hat.shape != (problem.dim,) or not np.all(np.isfinite(x_hat)):
        raise UserInputError(f"x0: expected {problem.dim} finite values, got shape {x_hat.shape}")
    return np.clip(x_hat, problem.lower, problem.upper)


def _noise_scale(problem: Problem, x_hat: np.ndarray, schedule: Schedule) -> _Noise:
    r_hat = np.asarray(problem.residuals(x_hat), dtype=float)
    m, d = r_hat.size, problem.dim
    dof = m - d if m > d else m
    sigma_hat = math.sqrt(max(float(r_hat @ r_hat) / dof, 1e-300))
    return _Noise(r_hat, sigma_hat, schedule.log_sigma_bounds(sigma_hat))


def _target(problem, mode, x_hat, noise, linear_prior, log_prior, rng, df=None) -> _Target:
    if mode == "marginal":
        return _marginal_target(problem, x_hat, noise, linear_prior, log_prior, rng)
    d, m = problem.dim, noise.r_hat.size
    widths = problem.upper - problem.lower
    model = FullTarget(problem, m, noise.logs_bounds, log_prior, df)
    lo = np.append(problem.lower, noise.logs_bounds[0])
    hi = np.append(problem.upper, noise.logs_bounds[1])
    if problem.jacobian is not None:
        J = np.asarray(problem.jacobian(x_hat), dtype=float)
    else:
        J = numeric_jacobian(residual_batch(problem), x_hat, widths, problem.lower, problem.upper)
    cov = np.zeros((d + 1, d + 1))
    cov[:d, :d] = laplace_cov(J, noise.sigma_hat ** 2, widths)
    cov[d, d] = 1.0 / (2.0 * max(m - d, 1))
    logs_hat = float(np.clip(math.log(noise.sigma_hat), *noise.logs_bounds))
    return _Target(model, "full", np.append(x_hat, logs_hat), cov, lo, hi,
                   list(problem.names) + ["log_sigma"], None)


def _marginal_target(problem, x_hat, noise, linear_prior, log_prior, rng) -> _Target:
    lin = problem.linear
    mid = lin.theta_bounds.mean(axis=1)
    p_cols = np.asarray(lin.design(mid[None, :] if lin.batched else mid)).shape[-1]
    s0 = prior_scale(linear_prior, p_cols)
    lam = None if s0 is None else (noise.sigma_hat / s0) ** 2
    if not lin.bounded:
        inside = always_inside
    else:
        inside = lin.inside_bounds if lin.inside_bounds is not None else box_inside(lin, problem)
    model = MarginalTarget(lin, lam, log_prior, inside=inside,
                           n_trunc=lin.truncation_draws if lin.bounded else 0, rng=rng)
    k = model.k
    theta_hat = from_full_theta(lin, x_hat[None, :], k)[0]
    theta_hat = np.clip(theta_hat, lin.theta_bounds[:, 0], lin.theta_bounds[:, 1])
    lo, hi = lin.theta_bounds[:, 0].copy(), lin.theta_bounds[:, 1].copy()
    J = numeric_jacobian(lambda T: model.solve(T).residuals, theta_hat, hi - lo, lo, hi)
    cov = laplace_cov(J, noise.sigma_hat ** 2, hi - lo)
    return _Target(model, "marginal", theta_hat, cov, lo, hi, [f"theta{i}" for i in range(k)], s0)


def _walker_count(n_walkers: int | None, ndim: int) -> int:
    if n_walkers is None:
        n_walkers = max(24, 4 * ndim)
        n_walkers += n_walkers % 2
    return check_positive_int("n_walkers", n_walkers, 2 * ndim)


def _start(problem, result, target: _Target, noise: _Noise, schedule: Schedule, n_walkers: int, rng):
    points = None
    if schedule.use_population and result is not None and result.population is not None:
        lin = problem.linear if target.mode == "marginal" else None
        points = population_points(result, problem, target.center, target.cov, noise.sigma_hat,
                                   target.mode, lin, target.center.size if lin is not None else problem.dim,
                                   rng)
    return initial_ensemble(target.center, target.cov, target.lo, target.hi, n_walkers, rng, target.model,
                            scale=schedule.ball_scale, points=points)


def _resolved_moves(moves: Any, ndim: int):
    """``"auto"`` is ``AdaptiveMoves()`` where it applies; an AdaptiveMoves beyond its
    ``max_dim`` runs the ``"ensemble"`` moves."""
    if isinstance(moves, str) and moves == "auto":
        moves = AdaptiveMoves()
    if isinstance(moves, AdaptiveMoves):
        return moves if moves.applies(ndim) else "ensemble"
    if isinstance(moves, str) and moves not in MOVE_NAMES:
        raise UserInputError(f"moves: expected 'auto', 'ensemble', 'de', 'de-snooker', 'stretch' or emcee moves, "
                             f"got {moves!r}")
    return moves


def _as_seed_int(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**32 - 1))


def _marginal_draws(problem, target: _Target, run: ChainRun, outcome: Outcome, max_draws: int, rng,
                    info: dict) -> _Draws:
    """Thinned ``theta`` states completed by conditional draws of the noise and the linear
    part; the chain is oversampled where draws outside the bounds are rejected."""
    model, burn, n_walkers = target.model, outcome.burn, run.n_walkers
    kept = run.n_done - burn
    n_states = max_draws if model.inside is always_inside else (4 if not model.n_trunc else 2) * max_draws
    thin = max(1, int(math.ceil(kept * n_walkers / n_states)))
    flatZ = run.chain()[burn::thin].transpose(1, 0, 2).reshape(-1, run.ndim)       # walker-major
    flat_lp = run.log_prob()[burn::thin].T.reshape(-1)
    idx, X, resid, sigma, cinfo = conditional_draws(model, problem.linear, problem, flatZ, rng, model.inside,
                                                    need=max_draws, until_inside=bool(model.n_trunc))
    info.update(cinfo)
    flat_lp = flat_lp[idx]
    if len(X) < 2 * n_walkers:
        raise UserInputError(f"{problem.name}: almost every posterior draw falls outside the bounds "
                             f"({cinfo['n_conditional_draws']} draws, {len(X)} inside); "
                             "use mode='full' or wider bounds")
    n_d = min(len(X), max_draws) // n_walkers
    sel = np.round(np.linspace(0, len(X) - 1, n_d * n_walkers)).astype(int)
    info["kept_log_prob"] = flat_lp[sel].reshape(n_walkers, n_d)
    return _Draws(X[sel], resid[sel], sigma[sel], thin, n_d)


def _full_draws(problem, target: _Target, run: ChainRun, outcome: Outcome, max_draws: int, rng,
                info: dict) -> _Draws:
    """Thinned ``(x, log sigma)`` states."""
    burn, n_walkers, d = outcome.burn, run.n_walkers, problem.dim
    thin = max(1, int(math.ceil((run.n_done - burn) * n_walkers / max_draws)))
    Zk = run.chain()[burn::thin]
    flatZ = Zk.transpose(1, 0, 2).reshape(-1, run.ndim)
    info["kept_log_prob"] = run.log_prob()[burn::thin].T.reshape(-1).reshape(n_walkers, Zk.shape[0])
    X = flatZ[:, :d].copy()
    return _Draws(X, residual_batch(problem)(X), np.exp(flatZ[:, d]), thin, Zk.shape[0])


def _assemble(problem, target: _Target, noise: _Noise, run: ChainRun, outcome: Outcome, draw: _Draws,
              transform, derived, schedule: Schedule, seed_int: int | None, t_start: float,
              info: dict) -> Posterior:
    X, d, grid = draw.X, problem.dim, (run.n_walkers, draw.n_draws)
    if transform is not None:
        X = np.asarray(transform(X), dtype=float)
        if X.shape != (draw.X.shape[0], d):
            raise UserInputError(f"transform: returned shape {X.shape}, expected {(draw.X.shape[0], d)}")
    df = getattr(target.model, "df", None)
    if df is None:
        s2 = draw.sigma[:, None] ** 2
        ll = -0.5 * np.log(2 * math.pi * s2) - draw.resid ** 2 / (2 * s2)
    else:
        ll = pointwise_loglik(draw.resid, np.log(draw.sigma), df)
    derived_grid = _derived(derived, X, grid)
    samples, sigma = X.reshape(grid + (d,)), draw.sigma.reshape(grid)
    grids = {name: samples[..., j] for j, name in enumerate(problem.names)}
    grids["sigma"] = sigma
    grids.update(derived_grid)
    ess, ess_tail, r_hat = _arviz_diagnostics(grids)
    message = _message(outcome.converged, run.n_done, outcome.burn, outcome.tau, schedule.tau_factor,
                       schedule.max_steps, run.out_of_budget, schedule.max_time)
    return Posterior(
        names=list(problem.names), samples=samples, sigma=sigma, derived=derived_grid,
        log_likelihood=ll.reshape(grid + (noise.r_hat.size,)), observed=_observed(problem, noise.r_hat),
        mode=target.mode, sampled_names=target.names, chain=run.chain(), log_prob=run.log_prob(),
        tau=outcome.tau, acceptance=run.acceptance(), converged=outcome.converged, message=message,
        burn=outcome.burn, thin=draw.thin, n_steps=run.n_done, tau_factor=float(schedule.tau_factor),
        ess=ess, prior=_prior_text(target.mode, target.s0, noise.logs_bounds), seed=seed_int,
        time_s=time.perf_counter() - t_start, info=info, ess_tail=ess_tail, r_hat=r_hat)


def _split_stats(post: Posterior, stat_names) -> Posterior:
    """Move the derived outputs named in ``stat_names`` from ``derived`` to ``stats``."""
    for name in stat_names:
        if name not in post.derived:
            raise UserInputError(f"derived.stats: {name!r} is not an output of derived "
                                 f"(have {', '.join(post.derived) or 'none'})")
        post.stats[name] = post.derived.pop(name)
        for table in (post.ess, post.ess_tail, post.r_hat):
            table.pop(name, None)
    return post


def _derived(derived, X: np.ndarray, grid: tuple[int, int]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    if derived is None:
        return out
    for name, v in dict(derived(X)).items():
        v = np.asarray(v, dtype=float)
        if v.shape != (X.shape[0],):
            raise UserInputError(f"derived: {name!r} has shape {v.shape}, expected ({X.shape[0]},)")
        out[str(name)] = v.reshape(grid)
    return out


def _observed(problem: Problem, r_hat: np.ndarray) -> np.ndarray:
    if problem.linear is not None:
        return np.asarray(problem.linear.y, dtype=float)
    y = problem.extra.get("y") if isinstance(problem.extra, dict) else None
    return np.asarray(y, dtype=float) if y is not None else np.asarray(r_hat, dtype=float)


def _arviz_diagnostics(grids: Mapping[str, np.ndarray]) -> tuple[dict, dict, dict]:
    """ArviZ's ``ess_bulk``, ``ess_tail`` and ``r_hat`` of each ``(n_chains, n_draws)`` grid (NaN
    for a grid with a non-finite draw or too few draws), computed for all grids at once by
    :func:`swarmfit.chain.rank_diagnostics` (ArviZ's formulas; ArviZ itself is not imported)."""
    from .chain import rank_diagnostics
    tables: tuple[dict, dict, dict] = ({}, {}, {})
    usable = {}
    for name, v in grids.items():
        v = np.asarray(v, dtype=float)
        if v.ndim == 2 and v.shape[1] >= 4 and bool(np.all(np.isfinite(v))):
            usable.setdefault(v.shape, []).append((name, v))
        else:
            for table in tables:
                table[name] = float("nan")
    with np.errstate(all="ignore"):
        for group in usable.values():
            values = rank_diagnostics(np.stack([v for _, v in group]))
            for table, column in zip(tables, values):
                table.update({name: float(x) for (name, _), x in zip(group, column)})
    return tuple({name: table[name] for name in grids} for table in tables)


def _json_number(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _extreme(table: Mapping[str, float], pick) -> float:
    """``pick`` (min or max) of the finite values of ``table``; NaN when there is none."""
    finite = [v for v in table.values() if np.isfinite(v)]
    return float(pick(finite)) if finite else float("nan")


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

