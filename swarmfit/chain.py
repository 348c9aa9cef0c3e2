"""Running an emcee ensemble to convergence: the :class:`Schedule` (where the run starts,
how it grows, when it stops), a chain run in stages (:class:`ChainRun`), the
autocorrelation time, :func:`run_to_convergence`, and ArviZ's convergence diagnostics of
the draws computed for many quantities at once (:func:`rank_diagnostics`). The rule is
described in ``docs/swarmfit.md``.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import numpy as np

from .errors import UserInputError
from .moves import AdaptiveMoves, named_moves

__all__ = ["Schedule", "ChainRun", "Outcome", "integrated_time", "run_to_convergence", "check_positive_int",
           "n_walkers_keyword", "rank_diagnostics"]


def check_positive_int(name: str, value: Any, minimum: int = 1) -> int:
    """``value`` as an int, or a :class:`UserInputError` naming ``name``.

    Parameters
    ----------
    name : str
        The option's name (for the message).
    value : object
    minimum : int
        Smallest accepted value.

    Returns
    -------
    int

    Examples
    --------
    >>> check_positive_int("chunk", 20, 10)
    20
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise UserInputError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class Schedule:
    """The sampling schedule and its convergence rule.

    The walkers start from the swarm's population near the optimum and a ball around it
    (:func:`~swarmfit.walkers.initial_ensemble`); the kept stage runs in chunks, and after
    each chunk the integrated autocorrelation time ``tau`` of every sampled coordinate is
    estimated after a burn-in of ``2 max(tau)`` steps into the stage. The run has
    converged when the stage's chain after burn-in is longer than ``tau_factor * max(tau)``
    (and the whole run at least ``min_steps``); it stops unconverged when ``max_steps`` or
    ``max_time`` is spent.

    Parameters
    ----------
    tau_factor : float
        Converged when the kept chain is longer than ``tau_factor * max(tau)``.
    min_steps : int
        Fewest steps of a converged run (all stages).
    max_steps : int
        The step budget (raised to ``min_steps`` if below).
    max_time : float or None
        Wall-time budget (s) of the whole sampling, the start included, only when asked for.
        None (the default): the step budget alone, so the same seed gives the same draws on
        any machine, whatever its speed or load.
    chunk : int
        The longest single run between checks.
    min_stage : int
        Steps of an adaptive stage before its first check; a quarter of it (10 to
        ``chunk``) is also the smallest extension.
    ball_scale : float
        Spread of the initial ball in units of the Laplace standard deviations.
    use_population : bool
        Whether walkers start from ``result.population``.
    sigma_bounds : (float, float), optional
        ``mode="full"``: support of the flat-in-``log sigma`` prior, the box the walkers'
        noise coordinate moves in (default ``sigma_hat * [e^-10, e^10]``: in practice no
        constraint).
    n_walkers : int, optional
        The ensemble's size (default ``max(24, 4 k)`` rounded up to even, ``k`` the sampled
        dimension; at least ``2 k``). Formerly ``sample_posterior(n_walkers=...)``.

    Examples
    --------
    >>> Schedule(min_steps=500, max_steps=100).checked().max_steps
    500
    """

    tau_factor: float = 50.0
    min_steps: int = 300
    max_steps: int = 20000
    max_time: float | None = None
    chunk: int = 300
    min_stage: int = 100
    ball_scale: float = 0.5
    use_population: bool = True
    sigma_bounds: tuple[float, float] | None = None
    n_walkers: int | None = None

    def checked(self) -> "Schedule":
        """The schedule validated (one-line errors naming the field), ``max_steps`` at
        least ``min_steps``.

        Returns
        -------
        Schedule
        """
        if not (np.isfinite(self.tau_factor) and self.tau_factor > 0):
            raise UserInputError(f"tau_factor: expected a positive number, got {self.tau_factor!r}")
        min_steps = check_positive_int("min_steps", self.min_steps, 10)
        chunk = check_positive_int("chunk", self.chunk, 10)
        max_steps = max(check_positive_int("max_steps", self.max_steps, 10), min_steps)
        max_time = self.max_time
        if max_time is not None:
            if isinstance(max_time, bool) or not isinstance(max_time, (int, float, np.integer, np.floating)) \
                    or not (np.isfinite(max_time) and max_time > 0):
                raise UserInputError(f"max_time: expected a positive number of seconds, got {max_time!r}")
            max_time = float(max_time)
        return Schedule(float(self.tau_factor), min_steps, max_steps, max_time, chunk, int(self.min_stage),
                        float(self.ball_scale), bool(self.use_population), self.sigma_bounds, self.n_walkers)

    def log_sigma_bounds(self, sigma_hat: float) -> tuple[float, float]:
        """The ``log sigma`` box of ``mode="full"`` around the fitted noise ``sigma_hat``.

        Parameters
        ----------
        sigma_hat : float

        Returns
        -------
        (float, float)
        """
        if self.sigma_bounds is None:
            return (math.log(sigma_hat) - 10.0, math.log(sigma_hat) + 10.0)
        try:
            lo_s, hi_s = (float(v) for v in self.sigma_bounds)
        except (TypeError, ValueError):
            raise UserInputError(f"sigma_bounds: expected (low, high), got {self.sigma_bounds!r}") from None
        if not (0 < lo_s < hi_s and np.isfinite(hi_s)):
            raise UserInputError(f"sigma_bounds: expected 0 < low < high, got {self.sigma_bounds!r}")
        return (math.log(lo_s), math.log(hi_s))


def _sokal_tau(x: np.ndarray, c: float) -> np.ndarray:
    """Sokal's windowed integrated autocorrelation time of ``x (n_steps, n_walkers, k)``,
    the walkers' normalised autocorrelation functions averaged (Goodman & Weare's ensemble
    estimator, the one emcee's ``integrated_time`` computes).

    One real FFT per coordinate covers all walkers (emcee loops over walkers and coordinates
    in Python with complex FFTs): 3-9x faster on the chains of our posteriors, equal to
    emcee's to rounding (relative differences below 1e-15).
    """
    n, walkers, k = x.shape
    size = 2 * (1 << max(0, (n - 1).bit_length()))                  # zero-padded: no wrap-around
    lags = np.arange(n)
    tau = np.empty(k)
    for d in range(k):
        series = np.ascontiguousarray(x[:, :, d].T)                 # (n_walkers, n_steps)
        spectrum = np.fft.rfft(series - series.mean(axis=1, keepdims=True), n=size, axis=1)
        acf = np.fft.irfft(spectrum.real ** 2 + spectrum.imag ** 2, n=size, axis=1)[:, :n]
        acf /= acf[:, :1]
        taus = 2.0 * np.cumsum(np.add.reduce(acf, axis=0) / walkers) - 1.0
        inside = lags < c * taus                                    # the window: M < c tau(M)
        tau[d] = taus[int(np.argmin(inside)) if inside.any() else n - 1]
    return tau


def integrated_time(chain: np.ndarray, c: float = 5.0) -> np.ndarray:
    """Integrated autocorrelation time of every coordinate of a chain (emcee's estimator,
    ``tol=0``: always returns an estimate; computed by :func:`_sokal_tau`). A constant
    coordinate has ``tau = 1``.

    Parameters
    ----------
    chain : ndarray, shape (n_steps, n_walkers, k) or (n_steps, n_walkers)
    c : float
        emcee's window factor.

    Returns
    -------
    ndarray, shape (k,)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> float(integrated_time(rng.standard_normal((2000, 8, 1)))[0]) < 1.5
    True
    """
    chain = np.asarray(chain, dtype=float)
    if chain.ndim == 2:
        chain = chain[:, :, None]
    out = np.ones(chain.shape[-1])
    if chain.shape[0] < 2:
        return out
    varying = chain.reshape(-1, chain.shape[-1]).std(axis=0) > 0
    if varying.any():
        with np.errstate(invalid="ignore", divide="ignore"):     # a stuck walker: NaN, as emcee
            tau = _sokal_tau(chain[..., varying], c)
        out[varying] = np.where(np.isfinite(tau), np.maximum(tau, 1.0), float(chain.shape[0]))
    return out




class ChainRun:
    """An emcee chain run in stages, each with its own (fixed) moves; the stages' chains
    are concatenated. Counts acceptances of the current stage only.

    Parameters
    ----------
    model : callable
        Batched log-probability of the walkers' positions.
    n_walkers, ndim : int
    Z0 : ndarray, shape (n_walkers, ndim)
        The initial walkers.
    rs : numpy.random.RandomState
        emcee's random state.
    chunk : int
        The longest single ``run_mcmc`` call (the time budget is checked between them).
    t_start : float
        ``time.perf_counter()`` at the start of the sampling.
    max_time : float or None
        Wall-time budget (s) from ``t_start``.
    """

    def __init__(self, model, n_walkers: int, ndim: int, Z0: np.ndarray,
                 rs: np.random.RandomState, *, chunk: int, t_start: float, max_time: float | None):
        import emcee  # ~1 s to import: only when a chain runs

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
        """Start a new stage with ``moves`` (the previous stage's chain is kept).

        Parameters
        ----------
        moves : emcee moves or None
        """
        self._flush()
        self.sampler = _vectorised_sampler(self.emcee)(self.n_walkers, self.ndim, self.model,
                                                       vectorize=True, moves=moves)

    def _flush(self) -> None:
        if self.sampler is not None and self.sampler.iteration:
            self.parts.append(self.sampler.get_chain())
            self.lp_parts.append(self.sampler.get_log_prob())
            self.sampler.reset()

    def time_left(self) -> float:
        """Seconds left of the time budget.

        Returns
        -------
        float
            ``inf`` without a budget.
        """
        return math.inf if self.max_time is None else self.max_time - (time.perf_counter() - self.t_start)

    def advance(self, steps: int) -> None:
        """Run ``steps`` more steps in chunks, stopping early when the time budget is spent.

        Parameters
        ----------
        steps : int
        """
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
        """The whole chain so far, every stage.

        Returns
        -------
        ndarray, shape (n_steps, n_walkers, ndim)
        """
        if self._cache is None:
            cur = [self.sampler.get_chain()] if self.sampler.iteration else []
            parts = self.parts + cur
            self._cache = (np.concatenate(parts, axis=0) if parts
                           else np.empty((0, self.n_walkers, self.ndim)))
        return self._cache

    def log_prob(self) -> np.ndarray:
        """The log-probabilities of :meth:`chain`.

        Returns
        -------
        ndarray, shape (n_steps, n_walkers)
        """
        cur = [self.sampler.get_log_prob()] if self.sampler.iteration else []
        parts = self.lp_parts + cur
        return np.concatenate(parts, axis=0) if parts else np.empty((0, self.n_walkers))

    def acceptance(self) -> float:
        """Mean acceptance fraction of the walkers in the current stage.

        Returns
        -------
        float
            NaN before the stage's first step.
        """
        if not self.sampler.iteration:
            return float("nan")
        return float(np.mean(self.sampler.acceptance_fraction))



@functools.lru_cache(maxsize=None)
def _vectorised_sampler(emcee):
    """emcee's ``EnsembleSampler`` whose log-probability step takes a vectorised model's batch
    of values as one float array (emcee's own converts each walker's value to a Python float
    in a loop, a tenth of a posterior's time); any other return goes through emcee's."""

    class VectorisedSampler(emcee.EnsembleSampler):
        def compute_log_prob(self, coords):
            if not np.all(np.isfinite(coords)):
                return super().compute_log_prob(coords)         # emcee's error
            log_prob = self.log_prob_fn(coords)
            if not (isinstance(log_prob, np.ndarray) and log_prob.shape == (coords.shape[0],)):
                return super().compute_log_prob(coords)
            log_prob = log_prob.astype(float)
            if np.isnan(log_prob).any():
                raise ValueError("Probability function returned NaN")
            return log_prob, None

    return VectorisedSampler


class Outcome(NamedTuple):
    """How :func:`run_to_convergence` ended."""

    converged: bool
    burn: int             #: first kept step (the stage's start plus its burn-in)
    tau: np.ndarray       #: integrated autocorrelation time of each sampled coordinate
    stage_start: int      #: first step of the kept stage
    readaptations: int    #: stages replaced by the adaptive scheme


def run_to_convergence(run: ChainRun, schedule: Schedule, moves: Any, rng: np.random.Generator) -> Outcome:
    """Run ``run`` under ``schedule`` until it converges or its budget is spent.

    With :class:`~swarmfit.moves.AdaptiveMoves` the adaptation runs first and only the
    last stage is kept; other ``moves`` (emcee moves or a name) run one stage from the
    start. After each check the kept stage is extended to aim at
    ``1.1 tau_factor max(tau)`` kept steps (at least ``min_stage // 4`` more, between 10
    and ``chunk``; at most doubling the stage or ``chunk`` steps, whichever is more, before
    the next check): an early, noisy ``tau`` must not commit the run to thousands of steps
    before it is estimated again.

    Parameters
    ----------
    run : ChainRun
    schedule : Schedule
        A :meth:`Schedule.checked` schedule.
    moves : AdaptiveMoves or emcee moves or str
    rng : Generator
        Draws of the adaptive proposals.

    Returns
    -------
    Outcome
    """
    adaptive = moves if isinstance(moves, AdaptiveMoves) else None
    stage_start, n_adapt = 0, 0
    if adaptive is not None:
        stage_start, fit_points = adaptive.adapt(run, schedule.max_steps, rng)
        target = stage_start + schedule.min_stage
    else:
        run.new_sampler(named_moves(moves))
        target = schedule.min_steps
    with np.errstate(over="ignore", invalid="ignore"):
        while True:
            run.advance(min(target, schedule.max_steps) - run.n_done)
            n_done = run.n_done
            tau0 = integrated_time(run.chain()[stage_start:])
            burn = stage_start + int(min(math.ceil(2 * tau0.max()), (n_done - stage_start) // 2))
            tau = integrated_time(run.chain()[burn:])
            if n_done - burn >= schedule.tau_factor * tau.max() and n_done >= schedule.min_steps:
                return Outcome(True, burn, tau, stage_start, n_adapt)
            if run.out_of_budget or n_done >= schedule.max_steps:
                return Outcome(False, burn, tau, stage_start, n_adapt)
            if adaptive is not None and n_adapt < adaptive.max_readapt and tau.max() > adaptive.readapt_tau:
                fit_points = adaptive.refit(run, fit_points, burn, rng)
                stage_start, n_adapt, target = n_done, n_adapt + 1, n_done + schedule.min_stage
                continue
            target = _next_target(schedule, n_done, burn, stage_start, tau)


def _next_target(schedule: Schedule, n_done: int, burn: int, stage_start: int, tau: np.ndarray) -> int:
    """The step count of the next check (see :func:`run_to_convergence`)."""
    needed = max(burn + int(math.ceil(1.1 * schedule.tau_factor * tau.max())), schedule.min_steps)
    grow = max(schedule.chunk, n_done - stage_start)
    step = min(needed - n_done, grow)
    smallest = min(schedule.chunk, max(10, schedule.min_stage // 4))
    return min(schedule.max_steps, n_done + max(step, smallest))


def n_walkers_keyword(func: Callable[..., Any]) -> Callable[..., Any]:
    """``func`` taking, for one release, the old ``n_walkers=`` keyword that moved into
    ``schedule=Schedule(n_walkers=...)``, with a :class:`DeprecationWarning` naming the new spelling.

    Parameters
    ----------
    func : callable
        A function with a ``schedule`` keyword (:func:`swarmfit.posterior.sample_posterior`).

    Returns
    -------
    callable

    Examples
    --------
    >>> import warnings
    >>> f = n_walkers_keyword(lambda *, schedule=None: schedule.n_walkers)
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     f(n_walkers=8)
    8
    """
    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if "n_walkers" in kwargs:
            n_walkers = kwargs.pop("n_walkers")
            schedule = kwargs.get("schedule") or Schedule()
            if not isinstance(schedule, Schedule):
                raise UserInputError(f"schedule: expected a swarmfit.posterior.Schedule, got {type(schedule).__name__}")
            if n_walkers is not None and schedule.n_walkers is not None:
                raise UserInputError("n_walkers: give schedule=Schedule(n_walkers=...) alone, not also n_walkers=")
            warnings.warn(f"{func.__name__}: n_walkers= is deprecated; pass schedule=Schedule(n_walkers=...)",
                          DeprecationWarning, stacklevel=2)
            if n_walkers is not None:
                kwargs["schedule"] = dataclasses.replace(schedule, n_walkers=n_walkers)
        return func(*args, **kwargs)
    return wrapper


# --------------------------------------------------------------------------- ArviZ's diagnostics, batched
def rank_diagnostics(draws: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ArviZ's ``ess(method="bulk")``, ``ess(method="tail")`` and ``rhat`` (rank-normalised split
    R-hat; Vehtari et al. 2021, Bayesian Analysis 16, 667-718) of many quantities at once.

    The same formulas and operations as ArviZ (rank-normalised split chains, Geyer's initial
    monotone sequence on FFT autocovariances, the tail ESS at the 5 % and 95 % quantiles), so
    the numbers agree with ArviZ's to rounding, but vectorised over the quantities: one FFT,
    one ranking and one normal quantile call for all of them instead of some thirty calls
    per quantity.

    Parameters
    ----------
    draws : ndarray, shape (q, n_chains, n_draws)
        Finite draws of ``q`` quantities; ``n_draws >= 4`` and ``n_chains >= 1`` (R-hat needs
        two chains: NaN with one).

    Returns
    -------
    ess_bulk, ess_tail, r_hat : ndarray, shape (q,)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> bulk, tail, rhat = rank_diagnostics(rng.standard_normal((2, 8, 100)))
    >>> bool(np.all(bulk > 400)), bool(np.all(np.abs(rhat - 1) < 0.05))
    (True, True)
    """
    v = np.asarray(draws, dtype=float)
    split = _split_chains(v)
    bulk = _geyer_ess(_z_scale(split))
    tails = [_geyer_ess(_split_chains((v <= q[:, None, None]).astype(float)))
             for q in np.quantile(v.reshape(v.shape[0], -1), [0.05, 0.95], axis=1)]
    tail = np.minimum(*tails)
    if v.shape[1] < 2:
        return bulk, tail, np.full(v.shape[0], np.nan)
    folded = np.abs(split - np.median(split.reshape(v.shape[0], -1), axis=1)[:, None, None])
    with np.errstate(invalid="ignore", divide="ignore"):      # constant draws: NaN, as ArviZ
        rhat = np.maximum(_split_rhat(_z_scale(split)), _split_rhat(_z_scale(folded)))
    return bulk, tail, rhat


def _split_chains(v: np.ndarray) -> np.ndarray:
    """``(q, c, n) -> (q, 2c, n // 2)``: first halves, then last halves (the middle draw of an odd
    ``n`` dropped)."""
    half = v.shape[2] // 2
    return np.concatenate([v[:, :, :half], v[:, :, v.shape[2] - half:]], axis=1)


def _z_scale(v: np.ndarray) -> np.ndarray:
    """Rank-normalised values: average ranks over each quantity's draws, Blom's offset 3/8,
    the standard normal quantile."""
    from scipy.special import ndtri
    from scipy.stats import rankdata

    flat = v.reshape(v.shape[0], -1)
    rank = rankdata(flat, method="average", axis=1)
    return ndtri((rank - 3 / 8) / (flat.shape[1] - 2 * 3 / 8 + 1)).reshape(v.shape)


def _split_rhat(z: np.ndarray) -> np.ndarray:
    """Gelman-Rubin R-hat of each quantity of ``z (q, c, n)`` (the chains as given)."""
    n = z.shape[2]
    between = n * np.var(np.mean(z, axis=2), axis=1, ddof=1)
    within = np.mean(np.var(z, axis=2, ddof=1), axis=1)
    return np.sqrt((between / within + n - 1) / n)


def _autocov(v: np.ndarray) -> np.ndarray:
    """Autocovariances at every lag along the last axis (FFT, zero-padded to a fast length)."""
    from scipy.fft import next_fast_len

    n = v.shape[-1]
    size = next_fast_len(2 * n)
    spectrum = np.fft.rfft(v - v.mean(axis=-1, keepdims=True), n=size, axis=-1)
    spectrum *= np.conjugate(spectrum)
    return np.fft.irfft(spectrum, n=size, axis=-1)[..., :n] / n


def _geyer_ess(z: np.ndarray) -> np.ndarray:
    """Effective sample size of each quantity of ``z (q, c, n)`` (its chains as given)."""
    q, c, n = z.shape
    acov_mean = np.ascontiguousarray(np.swapaxes(_autocov(z), 1, 2)).mean(axis=2)   # (q, n): mean over chains
    chain_var = np.var(z.mean(axis=2), axis=1, ddof=1) if c > 1 else np.zeros(q)
    constant = (z.max(axis=(1, 2)) - z.min(axis=(1, 2))) < np.finfo(float).resolution
    return np.array([float(c * n) if constant[i] else _geyer_one(acov_mean[i].tolist(), chain_var[i], c, n)
                     for i in range(q)])


def _geyer_one(acov: list, chain_var: float, c: int, n: int) -> float:
    """Geyer's initial positive, then monotone sequence on one quantity's mean autocovariances."""
    mean_var = acov[0] * n / (n - 1.0)
    var_plus = mean_var * (n - 1.0) / n + (chain_var if c > 1 else 0.0)
    rho = np.zeros(n)
    rho_even, rho_odd = 1.0, 1.0 - (mean_var - acov[1]) / var_plus
    rho[0], rho[1] = rho_even, rho_odd
    t = 1
    while t < n - 3 and rho_even + rho_odd > 0.0:
        rho_even = 1.0 - (mean_var - acov[t + 1]) / var_plus
        rho_odd = 1.0 - (mean_var - acov[t + 2]) / var_plus
        if rho_even + rho_odd >= 0:
            rho[t + 1], rho[t + 2] = rho_even, rho_odd
        t += 2
    max_t = t - 2
    if rho_even > 0:
        rho[max_t + 1] = rho_even
    t = 1
    while t <= max_t - 2:
        if rho[t + 1] + rho[t + 2] > rho[t - 1] + rho[t]:
            rho[t + 1] = rho[t + 2] = (rho[t - 1] + rho[t]) / 2.0
        t += 2
    tau = -1.0 + 2.0 * np.sum(rho[: max_t + 1]) + np.sum(rho[max_t + 1: max_t + 2])
    tau = max(tau, 1 / np.log10(c * n))
    return float("nan") if np.isnan(rho).any() else c * n / tau
