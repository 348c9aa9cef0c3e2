"""Variable projection ("varpro") for separable least-squares problems.

A problem with a :class:`~swarmfit.problem.LinearPart` has residuals
``A(theta) @ beta - y``: for fixed nonlinear parameters ``theta`` the best ``beta`` is a
linear least-squares solution (Golub & Pereyra, *SIAM J. Numer. Anal.* 10 (1973) 413-432).
The method searches only ``theta`` (a grid screened from normal equations, a
low-discrepancy design or our swarm), polishes the best distinct candidates in ``theta``
with ``beta`` exact (Levenberg-Marquardt with the Golub-Pereyra Jacobian; amplitude-like
norm bounds kept exactly by capping pairs on their circle), and finishes with a bounded
Levenberg-Marquardt polish in all parameters (across a phase wrap when the problem has
``canonical`` and ``polish_bounds``). Each projected ``theta`` counts as one evaluation.
The stages, the capping and the stop rules are described in ``docs/swarmfit.md``.

``Result.nit`` counts stages: the design or grid screening, each batched step of the
frequency polish (or the swarm search's own iterations), and each final polish; a stage
is counted when it starts, so a run stopped by ``target`` during the screening has 1.

Options (:data:`DEFAULTS`): ``search``, ``n_init``, ``n_polish``, ``min_separation``,
``ridge``, ``polish``, ``polisher``, ``theta_steps``, ``theta_tol``, ``polish_max_nfev``, ``n_final``,
``final_max_nfev``, ``polish_tol``, ``swarm_evals``, ``batch``.

Examples
--------
>>> import numpy as np
>>> from swarmfit.problem import LinearPart, Problem
>>> t = np.linspace(0, 1, 40); y = 2 * np.exp(-3 * t)
>>> design = lambda th: np.exp(-np.asarray(th)[..., :1, None] * t).swapaxes(-1, -2)
>>> lin = LinearPart(y=y, design=design, theta_bounds=[(0, 10)], batched=True,
...                  to_full=lambda th, be: np.concatenate([th, be], -1),
...                  from_full=lambda x: (x[..., :1], x[..., 1:]))
>>> res = lambda x: x[1] * np.exp(-x[0] * t) - y
>>> jac = lambda x: np.stack([-x[1] * t * np.exp(-x[0] * t), np.exp(-x[0] * t)], 1)
>>> p = Problem.from_residuals(res, [(0, 10), (0, 5)], jacobian=jac, linear=lin,
...                            batch_residuals=lambda X: X[:, 1:] * np.exp(-X[:, :1] * t) - y)
>>> import swarmfit
>>> r = swarmfit.minimize(p, method="varpro", seed=0)
>>> np.round(r.x, 6).tolist(), r.fun < 1e-15
([3.0, 2.0], True)
"""
from __future__ import annotations

import functools
import itertools
import math
from typing import Any

import numpy as np

from ..errors import StopSearch, UserInputError
from ..evaluation import Evaluator
from ..problem import Problem
from ..rng import make_rng
from . import merge_options, resolve
from .varpro_polish import polish, theta_polish
from .varpro_projection import (
    Projection,
    design_batch,
    evaluate,
    feasible_projection,
    full_points,
    make_feasible,
    over_bound,
    project,
    projected_points,
    sort_exchangeable,
)

__all__ = ["run", "DEFAULTS", "project", "check_algorithm", "kronecker_points", "grid_sizes", "grid_combinations"]

DEFAULTS: dict[str, Any] = {
    "search": "auto",          # auto (grid if column_owner, else kronecker) | grid | kronecker | sobol | pso | dpso
    "n_init": 512,             # design points over theta
    "n_polish": 4,             # distinct candidates polished
    "min_separation": 0.03,    # between candidates, in theta normalised to [0, 1]
    "ridge": 1e-10,            # relative ridge of the normal equations
    "polish": "theta",         # theta (LM over theta, beta exact, batched) | full (LM in all)
    "polisher": "lm",          # full polishes: lm (projected Levenberg-Marquardt) | trf (scipy)
    "theta_steps": 10,         # Levenberg-Marquardt steps of each candidate's theta polish
    "polish_max_nfev": 30,     # residual evaluations of each candidate's full polish
    "n_final": 1,              # best polished candidates that get the final full polish
    "final_max_nfev": 400,     # residual evaluations of each final polish
    "polish_tol": 1e-7,        # stop: relative decrease of the sum of squares (or relative step)
    "theta_tol": 3e-4,         # the same for the theta polish (a screening: the final polish settles)
    "swarm_evals": 3000,       # evaluations of the pso/dpso stage
    "batch": 512,              # projected thetas per evaluator call
}


#: capping rounds of the grid's screening projections (then over-bound pairs are scaled)
_GRID_ROUNDS = 1


_SEARCHES = ("auto", "grid", "kronecker", "sobol", "pso", "dpso")


def check_algorithm(algorithm) -> None:
    """Refuse an algorithm suffix (``varpro`` has none).

    Parameters
    ----------
    algorithm : str or None
    """
    if algorithm is not None:
        raise UserInputError(f"method: varpro takes no algorithm, got {algorithm!r}")


def _check_options(opts: dict) -> None:
    if opts["polish"] not in ("theta", "full"):
        raise UserInputError(f"options.polish: varpro polish must be theta or full, got {opts['polish']!r}")
    if opts["polisher"] not in ("lm", "trf"):
        raise UserInputError(f"options.polisher: varpro polisher must be lm or trf, got {opts['polisher']!r}")
    if opts["search"] not in _SEARCHES:
        raise UserInputError(f"options.search: varpro search must be one of {', '.join(_SEARCHES)}, "
                             f"got {opts['search']!r}")
    for key in ("n_init", "n_polish", "n_final", "theta_steps", "polish_max_nfev", "final_max_nfev",
                "swarm_evals", "batch"):
        v = opts[key]
        if not isinstance(v, (int, np.integer)) or v < 1:
            raise UserInputError(f"options.{key}: expected a positive integer, got {v!r}")
    for key in ("min_separation", "ridge", "polish_tol", "theta_tol"):
        v = opts[key]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise UserInputError(f"options.{key}: expected a non-negative number, got {v!r}")


# --------------------------------------------------------------------- global stage
def kronecker_points(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of a randomly shifted Kronecker (R_d) sequence in ``[0, 1)^d``.

    The additive recurrence ``u_i = shift + i * alpha mod 1`` with
    ``alpha_j = phi_d^-(j+1)``, ``phi_d`` the root of ``x^(d+1) = x + 1`` (Roberts' R_d
    sequence), is a low-discrepancy design that costs nothing to generate.

    Parameters
    ----------
    n, d : int
    rng : Generator
        Draws the shift.

    Returns
    -------
    ndarray, shape (n, d)

    Examples
    --------
    >>> U = kronecker_points(256, 3, np.random.default_rng(0))
    >>> U.shape, bool(U.min() >= 0 and U.max() < 1)
    ((256, 3), True)
    """
    phi = 2.0
    for _ in range(60):
        phi = (1.0 + phi) ** (1.0 / (d + 1))
    alpha = phi ** -np.arange(1, d + 1)
    shift = rng.random(d)
    return np.mod(shift + np.arange(1, n + 1)[:, None] * alpha, 1.0)


def _design_stage(ev, lin, rng, opts, groups):
    tb = lin.theta_bounds
    k = tb.shape[0]
    n = int(opts["n_init"])
    if opts["search"] == "sobol":
        from scipy.stats import qmc

        m = int(2 ** math.ceil(math.log2(n)))
        U = qmc.Sobol(d=k, scramble=True, seed=rng).random(m)[:n]
    else:
        U = kronecker_points(n, k, rng)
    Theta = sort_exchangeable(tb[:, 0] + (tb[:, 1] - tb[:, 0]) * U, groups)
    F = np.empty(n)
    X_all = np.empty((n, ev.dim))
    batch = int(opts["batch"])
    ev.nit += 1                     # counted when it starts: a target may stop it midway
    for s in range(0, n, batch):
        sl = slice(s, min(n, s + batch))
        X_all[sl], F[sl] = evaluate(ev, lin, feasible_projection(lin, Theta[sl], opts["ridge"]))
    ev.set_population(X_all, F)
    return Theta, F


def grid_sizes(widths: np.ndarray, groups, n_target: int) -> np.ndarray:
    """Points per dimension of a product grid with equal spacing in every dimension and
    about ``n_target`` distinct points, counting each exchangeable group's increasing
    combinations only (``C(n, size)``).

    Parameters
    ----------
    widths : ndarray, shape (k,)
        Widths of the theta bounds.
    groups : list of list of int
        Exchangeable groups.
    n_target : int

    Returns
    -------
    ndarray of int, shape (k,)

    Examples
    --------
    >>> grid_sizes(np.array([0.03, 0.05, 0.05]), [[1, 2]], 1000).tolist()
    [10, 16, 16]
    """
    key = (tuple(np.asarray(widths, dtype=float).tolist()), tuple(tuple(g) for g in groups), int(n_target))
    return np.array(_grid_sizes(*key))


@functools.lru_cache(maxsize=64)
def _grid_sizes(widths: tuple, groups: tuple, n_target: int) -> tuple:
    widths = np.asarray(widths, dtype=float)
    grouped = {i for g in groups for i in g}

    def count(sizes):
        total = 1.0
        for i, s in enumerate(sizes):
            if i not in grouped:
                total *= s
        for g in groups:
            total *= math.comb(int(sizes[g[0]]), len(g))
        return total

    h = widths.max()
    sizes = np.ones(len(widths), dtype=int)
    while count(sizes) < n_target:
        h *= 0.98
        sizes = np.maximum(np.ceil(widths / h).astype(int), [len(g) for g in _group_of(len(widths), groups)])
    return tuple(int(v) for v in sizes)


def _group_of(k: int, groups) -> list[list[int]]:
    """The exchangeable group of each dimension (itself alone if none)."""
    out = [[i] for i in range(k)]
    for g in groups:
        for i in g:
            out[i] = list(g)
    return out


def _grid_stage(ev, lin, rng, opts, groups):
    """Global stage on a randomly shifted product grid, from normal equations alone.

    For a design whose columns each depend on one nonlinear parameter
    (``LinearPart.column_owner``), the columns of every grid value are computed once and
    the normal equations of every grid point are assembled from their inner products:
    the cost of a point is a ``p x p`` solve, whatever the number of data. Each point's
    objective is the quadratic form ``|y|^2 - 2 g^T beta + beta^T G beta`` of its (feasible)
    projection: the objective at that point to rounding, counted as one evaluation. An
    exchangeable group takes the increasing combinations of one shared grid. Points over a
    norm bound are capped and re-solved only where that can matter for the best
    ``4 * n_polish`` (:func:`_worth_capping`); the others are scaled onto the bound.
    """
    tb = lin.theta_bounds
    k = tb.shape[0]
    widths = tb[:, 1] - tb[:, 0]
    sizes = grid_sizes(widths, groups, int(opts["n_init"]))
    shift = rng.random(k)
    for g in groups:
        shift[g] = shift[g[0]]
    values = [tb[i, 0] + (np.arange(sizes[i]) + shift[i]) * widths[i] / sizes[i] for i in range(k)]
    # every grid value's own columns, from one design call per grid row
    n_max = int(sizes.max())
    T = np.stack([np.resize(v, n_max) for v in values], axis=1)
    A = design_batch(lin, T)                                  # (n_max, m, p)
    owner = lin.column_owner
    # stacked columns: column c at grid value g is row base[c] + g (one row if c owns no theta)
    counts = np.where(owner < 0, 1, sizes[np.maximum(owner, 0)])
    base = np.concatenate([[0], np.cumsum(counts)[:-1]])
    C = np.concatenate([A[:count, :, c] for c, count in enumerate(counts)])
    W = C @ C.T
    v = C @ lin.y
    combos = grid_combinations(sizes, groups)                  # (N, k) grid indices
    idx = base + np.where(owner < 0, 0, combos[:, np.maximum(owner, 0)])
    Theta = np.stack([values[i][combos[:, i]] for i in range(k)], axis=1)
    P = Projection(lin, Theta, opts["ridge"], gram=(W[idx[:, :, None], idx[:, None, :]], v[idx]))
    make_feasible(P, opts["ridge"], _GRID_ROUNDS, _worth_capping(P, 4 * int(opts["n_polish"])))
    ev.nit += 1                     # counted when it starts: a target may stop it midway
    X_all, F = evaluate(ev, lin, P, points=False)
    ev.set_population(functools.partial(projected_points, ev, lin, P) if X_all is None else X_all, F)
    return Theta, F


def _worth_capping(P: Projection, n_keep: int) -> np.ndarray:
    """Rows whose capped re-solve can matter for the ``n_keep`` best: capping only raises a
    point's cost, so a row over its bound whose unconstrained cost is already above the
    ``n_keep``-th best of the rows within their bounds (exact values) cannot enter them;
    such rows are only scaled onto the bound."""
    lower = P.cost
    within = ~over_bound(P)
    if within.sum() < n_keep:
        return np.ones(len(lower), dtype=bool)
    threshold = np.partition(lower[within], n_keep - 1)[n_keep - 1]
    return within | (lower < threshold)


def grid_combinations(sizes: np.ndarray, groups) -> np.ndarray:
    """Grid index tuples of the grid search: all values for lone dimensions, increasing
    combinations within each exchangeable group (one representative per relabelling).

    Parameters
    ----------
    sizes : ndarray of int (k,)
        Grid points per dimension of ``theta`` (:func:`grid_sizes`).
    groups : list of list of int
        Exchangeable groups of dimensions (``Problem.theta_exchangeable``).

    Returns
    -------
    ndarray of int (N, k)
        Grid indices, one row per point.

    Examples
    --------
    >>> grid_combinations(np.array([2, 3, 3]), [[1, 2]]).tolist()
    [[0, 0, 1], [0, 0, 2], [0, 1, 2], [1, 0, 1], [1, 0, 2], [1, 1, 2]]
    """
    k = len(sizes)
    axes = []
    done = set()
    for i, g in enumerate(_group_of(k, groups)):
        if i in done:
            continue
        done |= set(g)
        if len(g) == 1:
            axes.append((g, np.arange(sizes[i])[:, None]))
        else:
            axes.append((g, np.array(list(itertools.combinations(range(int(sizes[i])), len(g))))))
    out = np.zeros((1, k), dtype=int)
    for g, vals in axes:
        rep = np.repeat(out, len(vals), axis=0)
        rep[:, g] = np.tile(vals, (len(out), 1))
        out = rep
    return out


def _run_swarm(sub: Problem, method: str, rng: np.random.Generator, max_evals: int,
               max_time: float | None, target: float | None) -> tuple[int, str]:
    """One registered method on ``sub`` with its own evaluator (what
    :func:`swarmfit.minimize` does, without the engine's front door): its iterations and
    stop reason."""
    make_rng(rng)                       # the seed minimize would record: same random stream
    spec = resolve(method)
    sub_ev = Evaluator(sub, max_evals=max_evals, max_time=max_time, target=target)
    try:
        stop = spec.run(sub_ev, rng=rng, x0=None, options=None) or "converged"
    except StopSearch as exc:
        stop = exc.reason
    except KeyboardInterrupt:
        stop = "interrupted"
    return sub_ev.nit, stop


def _swarm_stage(ev, lin, rng, opts, groups):
    tb = lin.theta_bounds
    seen_T: list[np.ndarray] = []
    seen_F: list[np.ndarray] = []

    def fun(Theta):
        Theta = sort_exchangeable(np.array(Theta, dtype=float), groups)
        F = evaluate(ev, lin, feasible_projection(lin, Theta, opts["ridge"]))[1]
        seen_T.append(Theta)
        seen_F.append(F)
        return F

    sub = Problem(fun=fun, bounds=tb, name="varpro-theta")
    budget = int(opts["swarm_evals"])
    if ev.remaining < budget:
        budget = max(1, int(ev.remaining))
    nit, stop = _run_swarm(sub, opts["search"], rng, budget, None if not math.isfinite(ev.time_left())
                           else max(ev.time_left(), 1e-3), ev.target)
    ev.nit += nit
    if stop in ("target", "max_time") or ev.remaining <= 0:
        raise StopSearch(stop if stop != "max_evals" else "max_evals")
    return np.concatenate(seen_T), np.concatenate(seen_F)


def _distinct_best(Theta, F, tb, n_pick, sep):
    U = (Theta - tb[:, 0]) / (tb[:, 1] - tb[:, 0])
    order = np.argsort(F, kind="stable")
    picked: list[int] = []
    for i in order:
        if not np.isfinite(F[i]):
            continue
        if all(np.max(np.abs(U[i] - U[j])) >= sep for j in picked):
            picked.append(int(i))
            if len(picked) >= n_pick:
                break
    return picked


def run(ev, *, rng: np.random.Generator, x0, options, algorithm=None):
    """Variable projection: global search over theta, exact beta, polish (the module docstring).

    Parameters
    ----------
    ev : Evaluator
    rng : Generator
    x0 : ndarray or None
        Ignored (the search is global).
    options : dict or None
        See :data:`DEFAULTS`.
    algorithm : None

    Returns
    -------
    str
        ``"converged"`` after the polishes (stop rules raise :class:`StopSearch`).
    """
    opts = merge_options(DEFAULTS, options, "varpro")
    _check_options(opts)
    prob = ev.problem
    lin = prob.linear
    if lin is None:
        raise UserInputError("method: varpro needs a problem with a linear part (Problem.linear)")
    if prob.residuals is None or prob.jacobian is None:
        raise UserInputError("method: varpro needs residuals and an analytic jacobian to polish")
    groups = list(prob.theta_exchangeable)
    if x0 is not None:
        ev(np.asarray(x0, dtype=float)[None, :])
    if opts["search"] == "grid" and lin.column_owner is None:
        raise UserInputError("options.search: 'grid' needs a linear part with column_owner")
    if opts["search"] == "grid" or (opts["search"] == "auto" and lin.column_owner is not None):
        Theta, F = _grid_stage(ev, lin, rng, opts, groups)
    elif opts["search"] in ("kronecker", "sobol", "auto"):
        Theta, F = _design_stage(ev, lin, rng, opts, groups)
    else:
        Theta, F = _swarm_stage(ev, lin, rng, opts, groups)
    picks = _distinct_best(Theta, F, lin.theta_bounds, int(opts["n_polish"]), float(opts["min_separation"]))
    if opts["polish"] == "theta":
        starts = Theta[picks]
        if x0 is not None:
            th0 = np.asarray(lin.from_full(np.asarray(x0, dtype=float)[None, :])[0], dtype=float)
            starts = np.vstack([th0, starts])
        ev.info["varpro_candidates"] = len(starts)
        X_end, F_end = theta_polish(ev, lin, starts, opts, groups)
        ends = sorted(zip(X_end, F_end), key=lambda e: e[1])
    else:
        starts = list(full_points(ev, lin, Theta[picks], opts["ridge"]))
        if x0 is not None:
            starts.insert(0, np.asarray(x0, dtype=float))
        ev.info["varpro_candidates"] = len(starts)
        ends = sorted((polish(ev, x_start, opts) for x_start in starts), key=lambda e: e[1])
    # the best ends get a final polish in all parameters (a check of the optimum when the
    # theta polish ran; slow valleys need more steps than the full candidates were given)
    final = dict(opts, polish_max_nfev=int(opts["final_max_nfev"]))
    for x_end, _ in ends[:int(opts["n_final"])]:
        polish(ev, x_end, final)
    return "converged"
