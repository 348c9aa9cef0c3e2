"""Particle swarm optimisation: the golf paper's PSO, the microscope paper's settings, CLPSO.

Methods
-------
``"pso"``
    Equations (1)-(2) of the golf paper (Couceiro et al., *golf putting detection and
    estimation*, section 5.1): inertia ``w``, global best ``rho1``, personal best
    ``rho2``, neighbourhood best ``rho3`` (ring topology), random vectors per particle and
    dimension, velocity clamp, absorbing walls. Presets for the settings of the golf
    paper (section 6.1) and the microscope paper (*PSO for a digital microscope*,
    section 4.3, Tables 7 and 9).
``"clpso"``
    Comprehensive-learning PSO (Liang, Qin, Suganthan & Baskar 2006, *IEEE Trans. Evol.
    Comput.* 10(3):281-295), the strong swarm variant for multimodal problems such as
    Rastrigin (see :func:`run_clpso`).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import UserInputError
from . import merge_options
from ._swarm import WALLS, check_fraction, check_positive, evaluate_swarm, move, ring_best, velocity_limit

__all__ = ["run", "run_clpso", "check_algorithm", "DEFAULTS", "PRESETS", "CLPSO_DEFAULTS",
           "social_coefficient", "linear_inertia", "clpso_learning_probability", "run_length"]

#: Default ``"pso"`` options: inertia-weight form of the Clerc-Kennedy constriction
#: setting (w = 0.7298, c1 = c2 = 1.49618), a common general-purpose choice; the papers'
#: settings are presets.
DEFAULTS: dict[str, Any] = {
    "particles": 40,          # swarm size
    "w": 0.7298,              # inertia (start value if w_end is set)
    "w_end": None,            # linearly decreasing inertia to this value over the run
    "rho1": 1.49618,          # global-best coefficient (the "social" c2 of the microscope paper)
    "rho2": 1.49618,          # personal-best coefficient (the "cognitive" c1)
    "rho3": 0.0,              # neighbourhood-best coefficient (ring topology)
    "neighbours": 3,          # ring neighbourhood size (self included) for rho3
    "vmax": None,             # absolute velocity clamp (+-vmax per component)
    "vmax_frac": 0.5,         # velocity clamp as a fraction of each dimension's range
    "walls": "absorb",        # absorb | reflect | random | fly
    "max_iter": None,         # swarm generations (evaluated swarms); stop reason "max_iter"
    "stall_iters": None,      # stop after this many generations without a new best ("stagnation")
    "social_schedule": "constant",  # or "ramp": the microscope paper's section 4.3 schedule
    "social_start": 0.1,      # ramp: rho1 for the first half of the run ...
    "social_end": 5.0,        # ... then rising linearly to this value at the end
}

_GOLF = {"particles": 500, "w": 0.85, "rho1": 1.0, "rho2": 1.0, "rho3": 0.0,
         "vmax": 0.5, "vmax_frac": None}
# Microscope paper: r1 ~ U[0, c1] multiplies the personal best and r2 ~ U[0, c2] the
# global best (section 2.2), so c1 -> rho2 and c2 -> rho1.
_MICRO_COLOUR = {"particles": 50, "vmax": 0.3, "vmax_frac": None, "rho2": 0.9, "rho1": 0.5,
                 "rho3": 0.0, "w": 0.9, "stall_iters": 100}
_MICRO_DISTORTION = {"particles": 50, "vmax": None, "vmax_frac": 0.2, "rho2": 2.0, "rho1": 0.2,
                     "rho3": 0.0, "w": 0.9, "max_iter": 25_000, "walls": "fly"}
# Microscope paper section 3.1.1 (height-from-focus polynomial): NP = 50, c1 = 1.5,
# c2 = 0.3, w = 0.92, velocity components clamped within +-0.05, I_max = 5000. The
# coefficients' ranges span 1e-6 to 800 (section 3.1.2), so the clamp is read as 5 % of
# each dimension's range (an absolute 0.05 could not cross the constant's range in 5000 steps).
_MICRO_FOCUS = {"particles": 50, "rho2": 1.5, "rho1": 0.3, "rho3": 0.0, "w": 0.92,
                "vmax": None, "vmax_frac": 0.05, "max_iter": 5000}
_MICRO_MATCHING = {"particles": 50, "rho2": 0.9, "social_schedule": "ramp", "social_start": 0.1,
                   "social_end": 5.0, "rho3": 0.0, "w": 0.9, "vmax": 0.3, "vmax_frac": None,
                   "max_iter": 5000}

#: Named published settings (``options={"preset": name}``).
PRESETS: dict[str, dict[str, Any]] = {
    # golf paper, section 6.1: 500 particles, w = 0.85, rho1 = rho2 = 1, rho3 = 0, |v| <= 0.5
    "golf": _GOLF,
    # microscope paper Table 7 (colour-correction matrix search, section 5; the table's
    # caption repeats "distortion correction" but the text cites it for the CCM):
    # NP = 50, velocity in [-0.3, 0.3], c1 = 0.9, c2 = 0.5, w = 0.9, stop when the loss
    # has not changed for 100 cycles. Its initial values U(-2.5, 2.5) are the bounds to pass.
    "microscope-colour": _MICRO_COLOUR,
    "microscope-table7": _MICRO_COLOUR,
    # microscope paper Table 9 (distortion correction, section 6.3): 50 particles, velocity
    # clamped at 20 % of the range of D, c1 = 2.0, c2 = 0.2, w = 0.9, 25,000 cycles; "no
    # bounds checking" (6.3.3) becomes walls="fly" (never evaluated outside the box).
    "microscope-distortion": _MICRO_DISTORTION,
    "microscope-table9": _MICRO_DISTORTION,
    # microscope paper section 4.3 (template matching): NP = 50, c1 = 0.9, c2 = 0.1 for the
    # first half of the cycles then linear to 5, w = 0.9, velocity in [-0.3, 0.3], I_max = 5000.
    "microscope-matching": _MICRO_MATCHING,
    # microscope paper section 3.1.1 (height-from-focus calibration polynomial), see above
    "microscope-focus": _MICRO_FOCUS,
    # local-best ring with constriction coefficients (Bratton & Kennedy 2007, "Defining a
    # standard for particle swarm optimization"): no global term, ring of 3.
    "lbest-ring": {"particles": 40, "w": 0.7298, "rho1": 0.0, "rho2": 1.49618, "rho3": 1.49618,
                   "neighbours": 3, "vmax": None, "vmax_frac": 0.5},
}

#: Default ``"clpso"`` options (Liang et al. 2006, section III / table of parameters).
CLPSO_DEFAULTS: dict[str, Any] = {
    "particles": 40,          # 30-D experiments of Liang et al. used 40 particles
    "w": 0.9,                 # inertia, decreasing linearly ...
    "w_end": 0.4,             # ... to 0.4 over the run
    "c": 1.49445,             # acceleration coefficient
    "refresh_gap": 7,         # m: re-pick exemplars after m generations without pbest improvement
    "pc_min": 0.05,           # learning probability of the first particle ...
    "pc_max": 0.5,            # ... rising to this for the last (eq. (6) of the paper)
    "vmax": None,
    "vmax_frac": 0.2,         # Vmax = 0.2 * range
    "walls": "fly",           # CLPSO evaluates and learns only from particles inside the box
    "max_iter": None,
}

_DEFAULT_MAX_ITER = 1000  # when the run has no other way to end


def check_algorithm(algorithm: str | None) -> None:
    """Accept ``None`` (plain PSO) and ``"clpso"``.

    Parameters
    ----------
    algorithm : str | None
        The algorithm after the family prefix, if any.
    """
    if algorithm not in (None, "clpso"):
        raise UserInputError(f"method: pso has no variant {algorithm!r}; known: clpso")


# ----------------------------------------------------------------- schedules
def social_coefficient(progress: float, start: float = 0.1, end: float = 5.0) -> float:
    """Social (global-best) coefficient of the microscope paper's schedule (section 4.3).

    ``start`` for the first half of the run, then rising linearly to ``end`` at the end.

    Parameters
    ----------
    progress : float
        Fraction of the run done, in [0, 1].

    Returns
    -------
    float

    Examples
    --------
    >>> [round(social_coefficient(p), 3) for p in (0.0, 0.49, 0.5, 0.75, 1.0)]
    [0.1, 0.1, 0.1, 2.55, 5.0]
    """
    p = min(max(float(progress), 0.0), 1.0)
    if p <= 0.5:
        return float(start)
    return float(start + (end - start) * (p - 0.5) / 0.5)


def linear_inertia(progress: float, w: float, w_end: float | None) -> float:
    """Inertia decreasing linearly from ``w`` to ``w_end`` (constant when ``w_end`` is None).

    Parameters
    ----------
    progress : float
    w : float
    w_end : float | None

    Returns
    -------
    float

    Examples
    --------
    >>> linear_inertia(0.5, 0.9, 0.4)
    0.65
    """
    if w_end is None:
        return float(w)
    p = min(max(float(progress), 0.0), 1.0)
    return float(w + (w_end - w) * p)


def run_length(ev, max_iter: int | None, particles: int) -> tuple[int | None, float | None]:
    """``(max_iter, max_evals)`` that define the run's progress (for schedules).

    Progress after ``t`` generations is the larger of ``t / max_iter`` and
    ``nfev / max_evals`` (whichever limit is nearer). Without either, ``max_iter``
    defaults to 1000 so that every run ends.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (every evaluation goes through it).
    max_iter : int | None
    particles : int

    Returns
    -------
    tuple[int | None, float | None]
    """
    budget = None if ev.max_evals is None else float(ev.max_evals)
    if max_iter is None and budget is None:
        max_iter = _DEFAULT_MAX_ITER
    return max_iter, budget


def _progress(ev, t: int, max_iter: int | None, budget: float | None, nfev0: int, n: int) -> float:
    """Fraction of the run done at move ``t`` (0 at the first move, 1 at the last).

    With ``max_iter`` generations there are ``max_iter - 1`` moves; with a budget of
    ``max_evals`` the last move happens one swarm (``n`` evaluations) before its end.
    """
    p = 0.0
    if max_iter is not None:
        p = max(p, t / (max_iter - 2) if max_iter > 2 else 1.0)
    if budget is not None:
        span = budget - nfev0 - 2 * n
        p = max(p, (ev.nfev - nfev0 - n) / span if span > 0 else 1.0)
    return min(max(p, 0.0), 1.0)


# ------------------------------------------------------------------ checking
def _check_common(opts: dict[str, Any], name: str) -> None:
    check_positive("particles", opts["particles"], integer=True)
    if opts["walls"] not in WALLS:
        raise UserInputError(f"options.walls: expected one of {', '.join(WALLS)}, got {opts['walls']!r}")
    for key in ("max_iter",):
        if opts.get(key) is not None:
            check_positive(key, opts[key], integer=True)
    check_positive("w", opts["w"], allow_zero=True)
    if opts.get("w_end") is not None:
        check_positive("w_end", opts["w_end"], allow_zero=True)


def _check_pso(opts: dict[str, Any]) -> None:
    _check_common(opts, "pso")
    for key in ("rho1", "rho2", "rho3", "social_start", "social_end"):
        check_positive(key, opts[key], allow_zero=True)
    check_positive("neighbours", opts["neighbours"], integer=True)
    if opts["stall_iters"] is not None:
        check_positive("stall_iters", opts["stall_iters"], integer=True)
    if opts["social_schedule"] not in ("constant", "ramp"):
        raise UserInputError(f"options.social_schedule: expected 'constant' or 'ramp', "
                             f"got {opts['social_schedule']!r}")


def _initial_swarm(ev, rng: np.random.Generator, n: int, x0) -> np.ndarray:
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    X = lo + (hi - lo) * rng.random((n, ev.dim))
    if x0 is not None:
        X[0] = x0
    return X


# ----------------------------------------------------------------------- PSO
def run(ev, *, rng: np.random.Generator, x0=None, options=None, algorithm=None) -> str | None:
    """Particle swarm optimisation, golf paper eqs (1)-(2) (section 5.1).

    Velocities start at zero and positions uniform in the bounds (golf paper, section
    5.1; ``x0``, when given, replaces the first particle). Every generation evaluates the
    whole swarm in ONE call to the evaluator, updates the personal, neighbourhood and
    global bests, then moves every particle::

        v = w v + rho1 r1 (g - x) + rho2 r2 (p - x) + rho3 r3 (n - x);   x = x + v

    with ``r1, r2, r3 ~ U[0, 1]`` drawn per particle and per dimension, ``n`` the best
    personal best in the particle's ring neighbourhood of ``neighbours`` particles, the
    velocity clipped per component to the clamp, and the walls applied.

    Options (``options=`` of :func:`swarmfit.minimize`; ``{"preset": name}`` first
    applies one of :data:`PRESETS`):

    particles, w, rho1, rho2, rho3, neighbours
        As in eq. (1); defaults are the Clerc-Kennedy constriction values in inertia form
        (w = 0.7298, rho1 = rho2 = 1.49618, rho3 = 0).
    w_end
        If set, the inertia falls linearly from ``w`` to ``w_end`` over the run.
    vmax, vmax_frac
        Velocity clamp: ``vmax`` is ABSOLUTE (each component in ``[-vmax, vmax]``, the
        golf paper's +-0.5), ``vmax_frac`` a fraction of each dimension's range (default
        0.5; the microscope Table 9's 20 %). Give one of them (``None`` for the other);
        both ``None`` means no clamp.
    walls
        ``"absorb"`` (default: saturate the position, zero that velocity component, as in
        the microscope paper section 2.2), ``"reflect"``, ``"random"`` or ``"fly"`` (see
        :mod:`swarmfit.optimisers._swarm`).
    max_iter
        Maximum generations (evaluated swarms, the first included); stop reason
        ``"max_iter"``. Without ``max_iter`` and without ``max_evals`` it is 1000.
    stall_iters
        Stop (reason ``"stagnation"``) after this many generations without a new best
        (microscope Table 7: 100).
    social_schedule, social_start, social_end
        ``"ramp"``: rho1 (the microscope paper's social c2) is ``social_start`` = 0.1 for
        the first half of the run, then rises linearly to ``social_end`` = 5 (microscope
        paper, section 4.3). The run's length is ``max_iter`` generations or ``max_evals``
        evaluations, whichever is nearer; ``ev.info["rho1"]`` records the value used
        at each step.

    Presets: ``"golf"`` (golf paper section 6.1: 500 particles, w = 0.85,
    rho1 = rho2 = 1, rho3 = 0, clamp +-0.5 absolute), ``"microscope-colour"`` =
    ``"microscope-table7"``, ``"microscope-distortion"`` = ``"microscope-table9"``,
    ``"microscope-matching"`` (section 4.3, with the ramp), ``"lbest-ring"`` (ring of 3 with
    constriction coefficients, Bratton & Kennedy 2007). The microscope paper's c1 (personal)
    is our rho2 and its c2 (social) our rho1.

    Records ``ev.nit`` (generations) and ``ev.set_population(X, F)`` each generation.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (every evaluation goes through it).
    rng : np.random.Generator
        The run's randomness.
    x0 : ndarray or None
        Optional start point.
    options : dict or None
        Method options (see the module's ``DEFAULTS``).
    algorithm : str or None
        The algorithm after the family prefix, if any.

    Returns
    -------
    str | None

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: (X ** 2).sum(1), [(-5, 5)] * 3, method="pso",
    ...                       seed=1, max_evals=4000)
    >>> r.nfev, bool(r.fun < 1e-6)
    (4000, True)
    >>> r = swarmfit.minimize(lambda X: (X ** 2).sum(1), [(-5, 5)] * 3, method="pso",
    ...                       seed=1, options={"preset": "golf", "max_iter": 3})
    >>> r.nfev, r.nit, r.stop_reason
    (1500, 3, 'max_iter')
    """
    if algorithm == "clpso":
        return run_clpso(ev, rng=rng, x0=x0, options=options)
    check_algorithm(algorithm)
    opts = merge_options(DEFAULTS, options, "pso", PRESETS)
    _check_pso(opts)
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    n, walls = int(opts["particles"]), opts["walls"]
    vlim = velocity_limit(lo, hi, opts["vmax"], opts["vmax_frac"])
    max_iter, budget = run_length(ev, opts["max_iter"], n)
    ramp = opts["social_schedule"] == "ramp"
    stall = opts["stall_iters"]
    use_ring = opts["rho3"] != 0
    nfev0 = ev.nfev
    if ramp:
        ev.info["rho1"] = []

    X = _initial_swarm(ev, rng, n, x0)
    V = np.zeros_like(X)
    F = evaluate_swarm(ev, X, walls)
    ev.nit += 1
    ev.set_population(X, F)
    P, Pf = X.copy(), F.copy()
    g = int(np.argmin(Pf))
    since_best = 0
    while True:
        if max_iter is not None and ev.nit >= max_iter:
            return "max_iter"
        if stall is not None and since_best >= stall:
            return "stagnation"
        p = _progress(ev, ev.nit - 1, max_iter, budget, nfev0, n)
        rho1 = social_coefficient(p, opts["social_start"], opts["social_end"]) if ramp else opts["rho1"]
        if ramp:
            ev.info["rho1"].append(rho1)
        terms = [(rho1, P[g]), (opts["rho2"], P)]
        if use_ring:
            terms.append((opts["rho3"], ring_best(P, Pf, opts["neighbours"])))
        X, V = move(X, V, linear_inertia(p, opts["w"], opts["w_end"]), terms, rng, vlim, lo, hi, walls)
        F = evaluate_swarm(ev, X, walls)
        ev.nit += 1
        ev.set_population(X, F)
        better = F < Pf
        P[better], Pf[better] = X[better], F[better]
        g_new = int(np.argmin(Pf))
        since_best = 0 if Pf[g_new] < Pf[g] else since_best + 1
        g = g_new


# --------------------------------------------------------------------- CLPSO
def clpso_learning_probability(n: int, pc_min: float = 0.05, pc_max: float = 0.5) -> np.ndarray:
    """Per-particle learning probabilities ``Pc_i`` of CLPSO (Liang et al. 2006, eq. (6)).

    ``Pc_i = pc_min + (pc_max - pc_min) (exp(10 i / (n - 1)) - 1) / (exp(10) - 1)``.

    Parameters
    ----------
    n : int
        Number of points.
    pc_min : float
    pc_max : float

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> clpso_learning_probability(3).round(4).tolist()
    [0.05, 0.053, 0.5]
    """
    if n == 1:
        return np.array([pc_min])
    i = np.arange(n)
    return pc_min + (pc_max - pc_min) * (np.exp(10.0 * i / (n - 1)) - 1.0) / (math.exp(10.0) - 1.0)


def _clpso_exemplars(rows: np.ndarray, Pf: np.ndarray, pc: np.ndarray, d: int,
                     rng: np.random.Generator) -> np.ndarray:
    """Exemplar particle index per dimension for the particles ``rows`` (Liang et al. III-A).

    For each dimension: with probability ``Pc_i`` the better (lower pbest) of two other
    particles picked at random, otherwise the particle itself; a particle that would learn
    only from itself learns one random dimension from a tournament winner.
    """
    n = Pf.size
    k = rows.size
    own = np.repeat(rows[:, None], d, axis=1)
    if n == 1:
        return own
    a, b = (rows[:, None] + 1 + rng.integers(0, n - 1, size=(2, k, d))) % n  # never itself
    winner = np.where(Pf[a] <= Pf[b], a, b)
    learn = rng.random((k, d)) < pc[rows, None]
    none = ~learn.any(axis=1)
    if none.any():
        learn[np.flatnonzero(none), rng.integers(0, d, size=int(none.sum()))] = True
    return np.where(learn, winner, own)


def run_clpso(ev, *, rng: np.random.Generator, x0=None, options=None) -> str | None:
    """Comprehensive-learning PSO (``method="clpso"``; Liang et al. 2006).

    Each particle learns, dimension by dimension, from the personal best of an
    *exemplar*: itself or (with probability ``Pc_i``, eq. (6)) the winner of a two-particle
    tournament on personal-best value. There is no global-best term::

        v_id = w v_id + c r_id (pbest_{f_i(d), d} - x_id)

    Exemplars are re-picked when a particle's personal best has not improved for
    ``refresh_gap`` (m = 7) generations. The inertia falls linearly from 0.9 to 0.4 over
    the run (``max_iter`` generations or ``max_evals`` evaluations), c = 1.49445,
    Vmax = 0.2 x range, 40 particles (the paper's 30-D setting). As in the paper a
    particle outside the box is not evaluated and cannot update its personal best
    (``walls="fly"``; the other walls of :mod:`swarmfit.optimisers._swarm` are
    selectable). All particles are evaluated in one evaluator call per generation.

    Options: ``particles``, ``w``, ``w_end``, ``c``, ``refresh_gap``, ``pc_min``,
    ``pc_max``, ``vmax``, ``vmax_frac``, ``walls``, ``max_iter`` (see
    :data:`CLPSO_DEFAULTS`).

    Liang et al. report a mean of about 5e-10 on 30-D Rastrigin after 2e5 evaluations;
    ``benchmarks/bench_engine.py`` measures ours.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (every evaluation goes through it).
    rng : np.random.Generator
        The run's randomness.
    x0 : ndarray or None
        Optional start point.
    options : dict or None
        Method options (see the module's ``DEFAULTS``).

    Returns
    -------
    str | None

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: (X ** 2).sum(1), [(-5, 5)] * 3, method="clpso",
    ...                       seed=2, max_evals=6000)
    >>> r.nfev, bool(r.fun < 1e-3)
    (6000, True)
    """
    opts = merge_options(CLPSO_DEFAULTS, options, "clpso")
    _check_common(opts, "clpso")
    check_positive("c", opts["c"])
    check_positive("refresh_gap", opts["refresh_gap"], integer=True)
    check_fraction("pc_max", opts["pc_max"])
    check_positive("pc_min", opts["pc_min"], allow_zero=True)
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    n, d, walls = int(opts["particles"]), ev.dim, opts["walls"]
    vlim = velocity_limit(lo, hi, opts["vmax"], opts["vmax_frac"])
    max_iter, budget = run_length(ev, opts["max_iter"], n)
    pc = clpso_learning_probability(n, opts["pc_min"], opts["pc_max"])
    gap, c = int(opts["refresh_gap"]), float(opts["c"])
    nfev0 = ev.nfev
    cols = np.arange(d)[None, :]

    X = _initial_swarm(ev, rng, n, x0)
    V = np.zeros_like(X)
    F = evaluate_swarm(ev, X, walls)
    ev.nit += 1
    ev.set_population(X, F)
    P, Pf = X.copy(), F.copy()
    stale = np.zeros(n, dtype=np.int64)
    E = _clpso_exemplars(np.arange(n), Pf, pc, d, rng)
    while True:
        if max_iter is not None and ev.nit >= max_iter:
            return "max_iter"
        refresh = np.flatnonzero(stale >= gap)
        if refresh.size:
            E[refresh] = _clpso_exemplars(refresh, Pf, pc, d, rng)
            stale[refresh] = 0
        p = _progress(ev, ev.nit - 1, max_iter, budget, nfev0, n)
        w = linear_inertia(p, opts["w"], opts["w_end"])
        X, V = move(X, V, w, [(c, P[E, cols])], rng, vlim, lo, hi, walls)
        F = evaluate_swarm(ev, X, walls)
        ev.nit += 1
        ev.set_population(X, F)
        better = F < Pf
        P[better], Pf[better] = X[better], F[better]
        stale = np.where(better, 0, stale + 1)
