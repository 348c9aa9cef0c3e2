"""``"pattern"``: generalised pattern search with a Latin-hypercube search step.

The golf paper's "Pattern Search Latin Hypercube" (section 6.1, the second of its five
methods; MATLAB's ``patternsearch`` with the Latin-hypercube search function there).
It is written here, vectorised, after Torczon (1997) and Audet & Dennis (2003):

1. **Search step (Latin hypercube).** At the start of each run, a Latin-hypercube
   design of ``lhs_points`` points (default ``15 * d``, MATLAB's default level) is
   evaluated in one batch; the best of it (and of ``x0``, when given, on the first
   start) becomes the incumbent.
2. **Poll step.** The ``2 d`` compass directions ``+-e_i`` (the maximal positive basis,
   MATLAB's ``GPSPositiveBasis2N``), scaled by the mesh size ``delta`` times each
   range, are evaluated as **one batch** (a complete poll). Points outside the box
   are not evaluated (the extreme barrier of Lewis & Torczon 1999 for bounds, so
   every evaluated point is feasible).
3. **Mesh update.** A poll that improves the incumbent moves to its best point and
   expands the mesh (``delta *= expansion``, default 2, capped at ``max_mesh`` = 0.5
   of the range so one of ``+-e_i`` always stays feasible); an unsuccessful poll
   contracts it (``delta *= contraction``, default 0.5).
4. **Restarts.** When ``delta`` falls below ``mesh_tol`` the run has converged and a
   new Latin-hypercube search step starts the next one, up to ``n_starts`` runs. By
   default (``n_starts=None``) the search restarts until ``max_evals`` or ``max_time``
   stops it, so it uses the same budget as the methods it is compared with; without
   either limit it makes one run and returns ``"converged"``.

Coordinates are scaled to the unit box internally, so ``initial_mesh`` and
``mesh_tol`` are fractions of each parameter's range.

References
----------
V. Torczon (1997), On the convergence of pattern search algorithms, SIAM J. Optim.
7(1), 1-25. C. Audet, J. E. Dennis Jr. (2003), Analysis of generalized pattern
searches, SIAM J. Optim. 13(3), 889-903. R. M. Lewis, V. Torczon (1999), Pattern
search algorithms for bound constrained minimization, SIAM J. Optim. 9(4), 1082-1099.
M. D. McKay, R. J. Beckman, W. J. Conover (1979), A comparison of three methods for
selecting values of input variables (Latin hypercube sampling), Technometrics 21(2).
Golf paper (golf-putting-detection-estimation), section 6.1, "Pattern Search Latin
Hypercube"; MATLAB Global Optimization Toolbox, ``patternsearch`` / ``searchlhs``.
"""
from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from ..errors import UserInputError
from . import merge_options

__all__ = ["run", "latin_hypercube", "DEFAULTS"]

DEFAULTS: dict[str, Any] = {
    "n_starts": None,       # search steps + pattern searches (None: until the budget, or 1 without one)
    "lhs_points": None,     # points per Latin-hypercube design (None: 15 * d)
    "initial_mesh": 0.25,   # initial mesh size, fraction of each range
    "expansion": 2.0,       # mesh expansion after a successful poll
    "contraction": 0.5,     # mesh contraction after an unsuccessful poll
    "mesh_tol": 1e-9,       # converged when the mesh is below this fraction of the range
    "max_mesh": 0.5,        # largest mesh size, fraction of the range
}


def latin_hypercube(rng: np.random.Generator, n: int, bounds: np.ndarray) -> np.ndarray:
    """``n`` points of a random Latin hypercube in the box ``bounds`` (shape ``(d, 2)``).

    Each dimension's range is cut into ``n`` equal strata and each stratum holds
    exactly one point, placed uniformly inside it (McKay, Beckman & Conover 1979).

    Parameters
    ----------
    rng : np.random.Generator
        The run's randomness.
    n : int
        Number of points.
    bounds : np.ndarray
        Box bounds.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> import numpy as np
    >>> X = latin_hypercube(np.random.default_rng(0), 4, np.array([[0.0, 4.0], [0.0, 1.0]]))
    >>> sorted(np.floor(X[:, 0]).astype(int).tolist())
    [0, 1, 2, 3]
    """
    bounds = np.asarray(bounds, dtype=float)
    d = bounds.shape[0]
    strata = np.argsort(rng.random((n, d)), axis=0)  # an independent permutation per column
    u = (strata + rng.random((n, d))) / n
    return bounds[:, 0] + u * (bounds[:, 1] - bounds[:, 0])


def _check(opts: dict[str, Any], d: int) -> dict[str, Any]:
    o = dict(opts)
    if o["n_starts"] is None:
        o["n_starts"] = 1
    if o["lhs_points"] is None:
        o["lhs_points"] = 15 * d
    for key in ("n_starts", "lhs_points"):
        if not (isinstance(o[key], (int, np.integer)) and o[key] >= 1):
            raise UserInputError(f"options.{key}: expected a positive integer, got {o[key]!r}")
    if not 0 < o["max_mesh"] <= 0.5:
        raise UserInputError(f"options.max_mesh: expected a fraction of the range in (0, 0.5], got {o['max_mesh']!r}")
    if not 0 < o["initial_mesh"] <= o["max_mesh"]:
        raise UserInputError(f"options.initial_mesh: expected a fraction in (0, max_mesh={o['max_mesh']}], "
                             f"got {o['initial_mesh']!r}")
    if not o["expansion"] >= 1:
        raise UserInputError(f"options.expansion: expected >= 1, got {o['expansion']!r}")
    if not 0 < o["contraction"] < 1:
        raise UserInputError(f"options.contraction: expected a factor in (0, 1), got {o['contraction']!r}")
    if not o["mesh_tol"] > 0:
        raise UserInputError(f"options.mesh_tol: expected a positive fraction, got {o['mesh_tol']!r}")
    return o


def _poll_points(u: np.ndarray, delta: float) -> np.ndarray:
    """The ``2 d`` compass points around ``u`` (unit-box coordinates) at mesh size ``delta``."""
    d = u.size
    steps = np.vstack([np.eye(d), -np.eye(d)]) * delta
    return u + steps


def _lhs_search(ev, rng, lo, span, n_points: int, incumbent):
    """Evaluate a Latin-hypercube design in one batch; return the best (u, f)."""
    X = latin_hypercube(rng, n_points, ev.bounds)
    F = ev(X)
    ev.set_population(X, F)
    i = int(np.argmin(F))
    if incumbent is not None and incumbent[1] <= F[i]:
        return incumbent
    return (X[i] - lo) / span, float(F[i])


def _pattern_search(ev, lo, span, u: np.ndarray, fu: float, o: dict[str, Any]) -> tuple[np.ndarray, float]:
    """Poll / mesh-update loop from the incumbent ``u`` until the mesh is below ``mesh_tol``."""
    delta = float(o["initial_mesh"])
    while delta >= o["mesh_tol"]:
        P = _poll_points(u, delta)
        feasible = np.all((P >= 0.0) & (P <= 1.0), axis=1)
        P = P[feasible]
        X = lo + P * span
        F = ev(X)
        ev.set_population(X, F)
        ev.nit += 1
        i = int(np.argmin(F))
        if F[i] < fu:
            u, fu = P[i], float(F[i])
            delta = min(delta * o["expansion"], o["max_mesh"])
        else:
            delta *= o["contraction"]
    return u, fu


def run(ev, *, rng: np.random.Generator, x0, options, algorithm=None) -> str:
    """Generalised pattern search with Latin-hypercube search steps.

    Parameters
    ----------
    ev : Evaluator
    rng : numpy.random.Generator
        Draws the Latin-hypercube designs.
    x0 : ndarray or None
        Competes with the first design for the incumbent.
    options : dict or None
        See :data:`DEFAULTS`: ``n_starts``, ``lhs_points``, ``initial_mesh``,
        ``expansion``, ``contraction``, ``mesh_tol``, ``max_mesh``.
    algorithm : None

    Returns
    -------
    str
        ``"converged"`` when ``n_starts`` runs (or, without a budget, one run) have
        converged; budget, time and target stops propagate as ``StopSearch``.

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: ((X - 0.3) ** 2).sum(1), [(-1, 1)] * 3,
    ...                       method="pattern", seed=0, max_evals=3000, options={"n_starts": 1})
    >>> bool(r.fun < 1e-12), r.stop_reason
    (True, 'converged')
    >>> r = swarmfit.minimize(lambda X: ((X - 0.3) ** 2).sum(1), [(-1, 1)] * 3,
    ...                       method="pattern", seed=0, max_evals=3000)
    >>> r.stop_reason, r.nfev, r.info["starts_run"] > 1
    ('max_evals', 3000, True)
    """
    merged = merge_options(DEFAULTS, options, "pattern")
    until_budget = merged["n_starts"] is None and (math.isfinite(ev.remaining) or math.isfinite(ev.time_left()))
    o = _check(merged, ev.dim)
    lo, span = ev.bounds[:, 0], ev.bounds[:, 1] - ev.bounds[:, 0]
    incumbent = None
    if x0 is not None:
        x = np.asarray(x0, dtype=float)
        incumbent = ((x - lo) / span, ev.f(x))
    starts = itertools.count() if until_budget else range(int(o["n_starts"]))
    for start in starts:
        ev.info["starts_run"] = start + 1
        u, fu = _lhs_search(ev, rng, lo, span, int(o["lhs_points"]), incumbent)
        _pattern_search(ev, lo, span, u, fu, o)
        incumbent = None
    return "converged"
