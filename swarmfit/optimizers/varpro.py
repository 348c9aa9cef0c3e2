"""Variable projection ("varpro") for separable least-squares problems.

A problem with a :class:`~swarmfit.problem.LinearPart` has residuals
``A(theta) @ beta - y``: for fixed nonlinear parameters ``theta`` the best ``beta`` is a
linear least-squares solution (Golub & Pereyra, *SIAM J. Numer. Anal.* 10 (1973) 413-432).
The method searches only ``theta``, polishes ``theta`` with ``beta`` exact, and finishes
with a polish in all parameters:

1. **Global stage over theta** (``options["search"]``):

   * ``"grid"`` (``"auto"`` picks it when the design's columns each depend on one
     nonlinear parameter, ``LinearPart.column_owner``): a randomly shifted product grid of
     about ``n_init`` points with equal spacing in every dimension (:func:`grid_sizes`),
     screened from *normal equations alone*: the columns of every grid value are computed
     once and each point's ``A^T A``, ``A^T y`` are assembled from their inner products,
     so a point costs a ``p x p`` solve whatever the number of data (:func:`_grid_stage`);
   * ``"kronecker"`` (``"auto"`` otherwise): a randomly shifted Kronecker (R_d)
     low-discrepancy design of ``n_init`` points (:func:`kronecker_points`); ``"sobol"``: a
     scrambled Sobol design (scipy);
   * ``"pso"`` / ``"dpso"``: our swarm (:func:`swarmfit.minimize`) over theta, with
     ``swarm_evals`` evaluations, its final population kept as candidates.

   Exchangeable groups of theta (``Problem.theta_exchangeable``) are sorted (grid:
   increasing combinations) so that each point stands for all its permutations. Every
   theta is *projected*: ``beta`` from the ridge-stabilised normal equations
   ``(A^T A + ridge * tr/p * I) beta = A^T y``; with ``LinearPart.norm_bounds`` (pairs
   ``(a cos c, a sin c)`` with ``a <= R``, e.g. a sinusoid's amplitude bound) a pair over its
   bound is *capped* -- held on its circle at its phase -- and the rest re-solved, until
   the point is feasible (:func:`_feasible_projection`). **Each projected theta counts as
   one evaluation**: its objective ``scale * |A beta - y|^2`` is the objective of that
   feasible full point ``to_full(theta, beta)`` to rounding (the linear part's contract;
   :meth:`~swarmfit.evaluation.Evaluator.record`); points that had to be moved into the
   box are evaluated by the problem itself.
2. **Theta polish** (``polish="theta"``, default): the ``n_polish`` best mutually distinct
   candidates (normalised theta distance ``>= min_separation``) take ``theta_steps``
   Levenberg-Marquardt steps together (one batched projection per step) on the projected
   residuals, with the exact Jacobian of the projection (Golub & Pereyra's derivative,
   ``LinearPart.column_derivative`` or ``design_derivative``; forward differences without
   them). Capped pairs move on their circle (their phase is a parameter), are released
   when their bound stops binding, and a free pair that reaches its bound is capped there
   (:func:`_theta_polish`). A candidate stops once a step gains less than ``theta_tol``
   (relative): this stage only has to tell the basins apart, the final polish settles
   the winner to ``polish_tol``.
   ``polish="full"`` instead polishes each candidate in all parameters
   (``polish_max_nfev`` residuals).
3. **Final polish** of the ``n_final`` best in all parameters: a bounded
   Levenberg-Marquardt method with the problem's analytic Jacobian -- Marquardt-scaled
   damped Gauss-Newton steps projected onto the box, accepted only when they lower the sum
   of squares (``polisher="lm"``), or scipy's ``least_squares(method="trf")``
   (``polisher="trf"``) -- for up to ``final_max_nfev`` residuals; it settles the bounds
   exactly. Residuals go through the evaluator (one evaluation each), Jacobians are counted
   in ``njev``. When the problem has a ``canonical`` map (onto an equivalent point
   inside the bounds with identical residuals) and ``polish_bounds`` (a wider box where
   the residual and Jacobian formulas stay valid), this polish runs in the wider box and
   every residual is evaluated at ``canonical(z)``: a phase can cross its wrap or an
   amplitude its sign without stopping at an artificial wall.
4. Stops: ``"converged"`` after the polishes, or the evaluator's stop rules
   (``max_evals``, ``max_time``, ``target``).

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

__all__ = ["run", "DEFAULTS", "project", "check_algorithm", "kronecker_points", "grid_sizes"]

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
#: a free pair this close (relative) to its bound when a step would cross it is capped
_CAP_NEAR = 0.02
#: ... provided the sum of squares rises by at most this (relative) in doing so
_CAP_RISE = 1e-3
#: capping rounds of the grid's screening projections (then over-bound pairs are scaled)
_GRID_ROUNDS = 1
#: stop when the linear model predicts a relative decrease below this times ``polish_tol``
_PREDICTED = 0.1
_SEARCHES = ("auto", "grid", "kronecker", "sobol", "pso", "dpso")


def check_algorithm(algorithm) -> None:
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
    for key in ("n_init", "n_polish", "n_final", "theta_steps", "polish_max_nfev", "final_max_nfev", "swarm_evals", "batch"):
        v = opts[key]
        if not isinstance(v, (int, np.integer)) or v < 1:
            raise UserInputError(f"options.{key}: expected a positive integer, got {v!r}")
    for key in ("min_separation", "ridge", "polish_tol", "theta_tol"):
        v = opts[key]
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise UserInputError(f"options.{key}: expected a non-negative number, got {v!r}")


# ----------------------------------------------------------------------- projection
def _design_batch(lin, Theta: np.ndarray) -> np.ndarray:
    if lin.batched:
        return np.asarray(lin.design(Theta), dtype=float)
    return np.stack([np.asarray(lin.design(th), dtype=float) for th in Theta])


def _to_full_batch(lin, Theta: np.ndarray, Beta: np.ndarray) -> np.ndarray:
    if lin.batched:
        return np.asarray(lin.to_full(Theta, Beta), dtype=float)
    return np.stack([np.asarray(lin.to_full(th, be), dtype=float) for th, be in zip(Theta, Beta)])


def _diagonal(M: np.ndarray) -> np.ndarray:
    """A writable view of the diagonals of a C-contiguous batch ``M (n, p, p)``: ``(n, p)``."""
    if not M.flags.c_contiguous:        # (reshape would copy, and writes would be lost)
        raise ValueError("_diagonal: needs a C-contiguous batch")
    n, p, _ = M.shape
    return M.reshape(n, p * p)[:, ::p + 1]


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched ``solve(M, b)`` (``b`` of shape (n, p) or (n, p, q)); rows that are
    singular fall back to least squares."""
    vec = b.ndim == 2
    rhs = b[:, :, None] if vec else b
    try:
        out = np.linalg.solve(M, rhs)
    except np.linalg.LinAlgError:
        out = np.stack([np.linalg.lstsq(Mi, bi, rcond=None)[0] for Mi, bi in zip(M, rhs)])
    return out[:, :, 0] if vec else out


@functools.cache
def _lapack_posv():
    from scipy.linalg import lapack

    return lapack.dposv


def _solve_spd(M: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """``M^{-1} b`` for a small symmetric positive-definite ``M`` (LAPACK ``posv`` directly:
    a quarter of ``numpy.linalg.solve``'s overhead), a general solve when the Cholesky
    factorisation fails, ``None`` when ``M`` is singular."""
    _, x, info = _lapack_posv()(M, b)
    if info == 0:
        return x
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:
        return None


class _Projection:
    """Projected least squares for a batch of ``theta``.

    Norm-bounded groups (``LinearPart.norm_bounds``, pairs ``(u, v) = a (cos phi, sin phi)``
    with ``a <= R``) are either *free* (solved with the other coefficients) or *capped*: held
    on their circle, ``(u, v) = R (cos phi, sin phi)`` with the phase ``phi`` a nonlinear
    parameter. For a batch ``theta[n, k]``, caps ``capped[n, J]`` and phases ``phase[n, J]``
    this holds the normal equations ``G0 = A^T A``, ``g0 = A^T y``, the coefficients
    ``beta`` (free ones exact given the capped ones), the free columns and the matrix ``G``
    of their normal equations (identity rows for capped columns); with the design ``A``
    also the residuals ``r = A beta - y``. ``gram=(G0, g0)`` builds one from normal
    equations alone (:func:`_grid_stage`); its cost is then the quadratic form.
    """

    def __init__(self, lin, Theta: np.ndarray, ridge: float, capped=None, phase=None, gram=None):
        if gram is None:
            A = _design_batch(lin, Theta)                   # (n, m, p)
            self.A, self.G0, self.g0 = A, np.swapaxes(A, 1, 2) @ A, lin.y @ A
            self.names = ("theta", "capped", "phase", "G0", "g0", "beta", "free", "G", "A", "r")
        else:
            self.A, (self.G0, self.g0) = None, gram
            self.names = ("theta", "capped", "phase", "G0", "g0", "beta", "free", "G")
        n = len(self.g0)
        self.pairs, self.R, self.y = lin.group_index, lin.group_radius, lin.y
        J = len(self.R)
        self.capped = np.zeros((n, J), dtype=bool) if capped is None else np.array(capped, dtype=bool)
        self.phase = np.zeros((n, J)) if phase is None else np.array(phase, dtype=float)
        self.theta = Theta
        self.solve(ridge)

    def solve(self, ridge: float) -> None:
        """Solve the free coefficients for the current caps and phases."""
        G, g = self.G0.copy(), self.g0
        n, p = g.shape
        _diagonal(G)[...] += ridge * np.einsum("nii->n", G)[:, None] / p + 1e-300
        self.free = np.ones((n, p), dtype=bool)
        if not self.capped.any():
            self.G = G
            self.beta = _solve(G, g)
        else:
            fixed = self._fixed_beta()
            g = g - (self.G0 @ fixed[:, :, None])[:, :, 0]  # A^T (y - A beta_fixed)
            self.free[:, self.pairs[:, 0]] &= ~self.capped
            self.free[:, self.pairs[:, 1]] &= ~self.capped
            both = self.free[:, :, None] & self.free[:, None, :]
            self.G = np.where(both, G, 0.0) + np.eye(p) * (~self.free)[:, :, None]
            self.beta = _solve(self.G, np.where(self.free, g, 0.0)) + fixed
        if self.A is not None:
            self.r = (self.A @ self.beta[:, :, None])[:, :, 0] - self.y

    def _fixed_beta(self) -> np.ndarray:
        """Coefficients of the capped groups, ``R (cos phi, sin phi)``; zero elsewhere."""
        out = np.zeros(self.g0.shape)
        if self.R.size:
            amp = np.where(self.capped, self.R, 0.0)
            out[:, self.pairs[:, 0]] = amp * np.cos(self.phase)
            out[:, self.pairs[:, 1]] = amp * np.sin(self.phase)
        return out

    def circle_columns(self, rows: np.ndarray) -> np.ndarray:
        """``A_j (cos phi_j, sin phi_j)`` per group of ``rows``: the model per unit
        amplitude, ``(len(rows), m, J)``."""
        A, phase = self.A[rows], self.phase[rows]
        return A[:, :, self.pairs[:, 0]] * np.cos(phase)[:, None, :] + \
            A[:, :, self.pairs[:, 1]] * np.sin(phase)[:, None, :]

    def norms(self) -> np.ndarray:
        return np.hypot(self.beta[:, self.pairs[:, 0]], self.beta[:, self.pairs[:, 1]])

    @property
    def cost(self) -> np.ndarray:
        """``|A beta - y|^2`` per row."""
        if self.A is not None:
            return np.einsum("nm,nm->n", self.r, self.r)
        b = self.beta
        quad = np.einsum("np,np->n", (self.G0 @ b[:, :, None])[:, :, 0], b)
        return np.maximum(self.y @ self.y - 2.0 * np.einsum("np,np->n", self.g0, b) + quad, 0.0)

    def rows(self, idx: np.ndarray) -> "_Projection":
        out = object.__new__(_Projection)
        out.pairs, out.R, out.y, out.A, out.names = self.pairs, self.R, self.y, None, self.names
        for name in self.names:
            setattr(out, name, getattr(self, name)[idx])
        return out

    def update(self, idx: np.ndarray, other: "_Projection") -> None:
        for name in self.names:
            getattr(self, name)[idx] = getattr(other, name)


def _feasible_projection(lin, Theta: np.ndarray, ridge: float, capped=None, phase=None,
                         gram=None, rounds: int | None = None) -> _Projection:
    """Projection whose free groups respect their norm bounds: the most violated group of
    each row is capped at its current phase and the rest re-solved, until none violates
    (at most one round per group). Greedy, so close to but not always the constrained
    optimum; the theta polish then settles the caps exactly. See :func:`_make_feasible`
    for ``rounds``."""
    return _make_feasible(_Projection(lin, Theta, ridge, capped, phase, gram), ridge, rounds)


def _make_feasible(P: _Projection, ridge: float, rounds: int | None = None,
                   focus: np.ndarray | None = None) -> _Projection:
    """Cap, row by row, the most violated free group at its phase and re-solve, until no
    free group exceeds its bound (in place; returns ``P``). With fewer ``rounds`` than
    groups (a screening design), groups still over their bound after the last round are
    scaled onto it without re-solving the others: feasible, if not the best such point;
    rows outside ``focus`` (a boolean mask) are only scaled."""
    J = len(P.R)
    for _ in range(J if rounds is None else min(rounds, J)):
        over = _newly_capped(P)
        if focus is not None:
            over &= focus[:, None]
        rows = np.flatnonzero(over.any(axis=1))
        if rows.size == 0:
            return P
        Q = P.rows(rows)
        _cap(Q, over[rows])
        Q.solve(ridge)
        P.update(rows, Q)
    ratio = np.where(P.capped, 1.0, np.maximum(P.norms() / P.R, 1.0))
    if np.any(ratio > 1.0):
        scale = np.ones_like(P.beta)
        scale[:, P.pairs[:, 0]] = scale[:, P.pairs[:, 1]] = 1.0 / ratio
        P.beta = P.beta * scale
        if P.A is not None:
            P.r = (P.A @ P.beta[:, :, None])[:, :, 0] - P.y
    return P


#: relative excess over a norm bound that counts as a violation
_OVER = 1e-9


def _newly_capped(P: _Projection, tol: float = _OVER) -> np.ndarray:
    """Per row, the free group exceeding its bound most (relatively), if any."""
    ratio = np.where(P.capped, 0.0, P.norms() / P.R)
    out = np.zeros(ratio.shape, dtype=bool)
    if ratio.shape[1]:
        j = np.argmax(ratio, axis=1)
        rows = np.arange(len(ratio))
        out[rows, j] = ratio[rows, j] > 1 + tol
    return out


def _over_bound(P: _Projection) -> np.ndarray:
    """Rows with a free group over its bound (those :func:`_newly_capped` would cap)."""
    return np.any(~P.capped & (P.norms() > P.R * (1 + _OVER)), axis=1)


def _cap(P: _Projection, new: np.ndarray) -> None:
    """Cap the groups ``new`` at the phase of their current coefficients."""
    phase = np.arctan2(P.beta[:, P.pairs[:, 1]], P.beta[:, P.pairs[:, 0]])
    P.phase = np.where(new, phase, P.phase)
    P.capped = P.capped | new


def _released(P: _Projection, rows: np.ndarray) -> np.ndarray:
    """Capped groups (of ``rows``) whose bound no longer binds: the sum of squares would
    fall if their amplitude shrank (``d |r|^2 / d a_j = 2 r^T A_j (cos phi_j, sin phi_j) > 0``)."""
    slope = np.einsum("nm,nmj->nj", P.r[rows], P.circle_columns(rows))
    return P.capped[rows] & (slope > 0)


def project(lin, Theta, ridge: float = 1e-10) -> np.ndarray:
    """Least-squares ``beta`` for each row of ``Theta`` (batched normal equations).

    ``(A^T A + ridge * (tr(A^T A)/p + tiny) * I) beta = A^T y``: the ridge only matters when
    ``A`` is (nearly) rank deficient, e.g. a zero frequency or two equal ones. With
    ``lin.norm_bounds`` every group is kept within its bound (groups that exceed it are
    capped at their phase and the others re-solved: a feasible point, near the
    constrained optimum).

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.problem import LinearPart
    >>> t = np.arange(5.0)
    >>> lin = LinearPart(y=3 * t, design=lambda th: np.stack([t * th[0]], 1),
    ...                  theta_bounds=[(1, 2)], to_full=None, from_full=None)
    >>> project(lin, np.array([[1.0], [2.0]])).round(6).tolist()
    [[3.0], [1.5]]
    """
    Theta = np.atleast_2d(np.asarray(Theta, dtype=float))
    return _feasible_projection(lin, Theta, ridge).beta


def _projected_points(ev, lin, P: _Projection, X: np.ndarray | None = None) -> np.ndarray:
    X = _to_full_batch(lin, P.theta, P.beta) if X is None else X.copy()
    bad = ~np.all(np.isfinite(X), axis=1)
    if bad.any():  # a singular design that the ridge could not rescue: use the box centre
        X[bad] = ev.bounds.mean(axis=1)
    return np.clip(X, ev.bounds[:, 0], ev.bounds[:, 1])


def _full_points(ev, lin, Theta, ridge):
    return _projected_points(ev, lin, _feasible_projection(lin, Theta, ridge))


def _sort_exchangeable(Theta, groups):
    for g in groups:
        idx = np.asarray(g, dtype=int)
        Theta[:, idx] = np.sort(Theta[:, idx], axis=1)
    return Theta


# --------------------------------------------------------------------- global stage
def kronecker_points(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of a randomly shifted Kronecker (R_d) sequence in ``[0, 1)^d``.

    The additive recurrence ``u_i = shift + i * alpha mod 1`` with
    ``alpha_j = phi_d^-(j+1)``, ``phi_d`` the root of ``x^(d+1) = x + 1`` (Roberts' R_d
    sequence), is a low-discrepancy design that costs nothing to generate.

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
    Theta = _sort_exchangeable(tb[:, 0] + (tb[:, 1] - tb[:, 0]) * U, groups)
    F = np.empty(n)
    X_all = np.empty((n, ev.dim))
    batch = int(opts["batch"])
    ev.nit += 1                     # counted when it starts: a target may stop it midway
    for s in range(0, n, batch):
        sl = slice(s, min(n, s + batch))
        X_all[sl], F[sl] = _evaluate(ev, lin, _feasible_projection(lin, Theta[sl], opts["ridge"]))
    ev.set_population(X_all, F)
    return Theta, F


def grid_sizes(widths: np.ndarray, groups, n_target: int) -> np.ndarray:
    """Points per dimension of a product grid with equal spacing in every dimension and
    about ``n_target`` distinct points, counting each exchangeable group's increasing
    combinations only (``C(n, size)``).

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
    A = _design_batch(lin, T)                                  # (n_max, m, p)
    owner = lin.column_owner
    # stacked columns: column c at grid value g is row base[c] + g (one row if c owns no theta)
    counts = np.where(owner < 0, 1, sizes[np.maximum(owner, 0)])
    base = np.concatenate([[0], np.cumsum(counts)[:-1]])
    C = np.concatenate([A[:count, :, c] for c, count in enumerate(counts)])
    W = C @ C.T
    v = C @ lin.y
    combos = _grid_combinations(sizes, groups)                  # (N, k) grid indices
    idx = base + np.where(owner < 0, 0, combos[:, np.maximum(owner, 0)])
    Theta = np.stack([values[i][combos[:, i]] for i in range(k)], axis=1)
    P = _Projection(lin, Theta, opts["ridge"], gram=(W[idx[:, :, None], idx[:, None, :]], v[idx]))
    _make_feasible(P, opts["ridge"], _GRID_ROUNDS, _worth_capping(P, 4 * int(opts["n_polish"])))
    ev.nit += 1                     # counted when it starts: a target may stop it midway
    X_all, F = _evaluate(ev, lin, P, points=False)
    ev.set_population(functools.partial(_projected_points, ev, lin, P) if X_all is None else X_all, F)
    return Theta, F


def _worth_capping(P: _Projection, n_keep: int) -> np.ndarray:
    """Rows whose capped re-solve can matter for the ``n_keep`` best: capping only raises a
    point's cost, so a row over its bound whose unconstrained cost is already above the
    ``n_keep``-th best of the rows within their bounds (exact values) cannot enter them;
    such rows are only scaled onto the bound."""
    lower = P.cost
    within = ~_over_bound(P)
    if within.sum() < n_keep:
        return np.ones(len(lower), dtype=bool)
    threshold = np.partition(lower[within], n_keep - 1)[n_keep - 1]
    return within | (lower < threshold)


def _grid_combinations(sizes: np.ndarray, groups) -> np.ndarray:
    """Grid index tuples: all values for lone dimensions, increasing combinations within
    each exchangeable group."""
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
        Theta = _sort_exchangeable(np.array(Theta, dtype=float), groups)
        F = _evaluate(ev, lin, _feasible_projection(lin, Theta, opts["ridge"]))[1]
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


# --------------------------------------------------------------------------- polish
def _projected_lm(fun, jac, z0, lo, hi, max_nfev: int, tol: float) -> np.ndarray:
    """Levenberg-Marquardt with Marquardt scaling, steps projected onto ``[lo, hi]``.

    Parameters on a bound whose descent direction points out of the box are held fixed
    for the step (an active set), so the projection never stalls the others.
    A step is accepted only when it lowers the sum of squares; the damping shrinks after
    a success and grows after a failure. Stops when the relative decrease of the sum of
    squares, the decrease the linearised model predicts for the next step, or the relative
    step falls below ``tol``, or after ``max_nfev`` residuals.
    """
    z = z0.copy()
    r = fun(z)
    cost = float(r @ r)
    nfev = 1
    lam = 1e-3
    J = jac(z)
    while nfev < max_nfev:
        g = J.T @ r
        free = _free_parameters(z, g, lo, hi)
        every = bool(free.all())
        if not every and not free.any():
            return z
        H = J.T @ J
        d = H.diagonal().copy()
        d[d <= 0] = 1.0
        Hf, gf, df = (H, g, d) if every else (H[np.ix_(free, free)], g[free], d[free])
        diag = np.arange(len(df))
        while nfev < max_nfev:
            M = Hf.copy()
            M[diag, diag] += lam * df
            step_f = _solve_spd(M, -gf)
            if step_f is None:
                lam *= 10.0
                continue
            if every:
                z_new = np.minimum(np.maximum(z + step_f, lo), hi)
            else:
                step = np.zeros_like(z)
                step[free] = step_f
                z_new = np.minimum(np.maximum(z + step, lo), hi)
            h = z_new - z
            Jh = J @ h
            predicted = -(2.0 * (g @ h) + Jh @ Jh)               # decrease the linear model expects
            if predicted <= 0:                                    # a clipped step going uphill
                lam *= 4.0
                if lam > 1e12:
                    return z
                continue
            moved = float(np.max(np.abs(h) / (np.abs(z) + 1e-8)))
            if predicted <= _PREDICTED * tol * cost or moved <= tol:
                return z                                          # stationary to tolerance
            r_new = fun(z_new)
            nfev += 1
            c_new = float(r_new @ r_new)
            if c_new < cost:
                break
            lam *= 4.0
            if lam > 1e12:
                return z
        else:
            return z
        decrease = cost - c_new
        z, r, cost = z_new, r_new, c_new
        lam = max(lam / 3.0, 1e-12)
        if decrease <= tol * cost or moved <= tol:
            return z
        J = jac(z)
    return z


def _free_parameters(Z: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Parameters free to move: not on a bound with the descent direction pointing out
    (a batch ``(n, q)`` or one point ``(q,)``)."""
    return ~(((Z <= lo) & (g > 0)) | ((Z >= hi) & (g < 0)))


def _lm_steps(J: np.ndarray, g: np.ndarray, free: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Marquardt-scaled Levenberg-Marquardt steps for a batch: ``J (n, m, q)``, gradient
    ``g = J^T r (n, q)``; fixed parameters (``~free``) get a zero step."""
    H = np.swapaxes(J, 1, 2) @ J
    q = H.shape[-1]
    d = _diagonal(H).copy()
    _diagonal(H)[...] += lam[:, None] * np.where(d > 0, d, 1.0)
    if not (~free & (d > 0)).any():
        # every fixed parameter has a zero column (e.g. the phase of a free pair): its row
        # of the damped system is lam * x_j = 0 and decoupled, so no masking is needed
        return -_solve(H, g)
    both = free[:, :, None] & free[:, None, :]
    H = np.where(both, H, 0.0) + np.eye(q) * (~free)[:, :, None]
    return -_solve(H, np.where(free, g, 0.0))


def _profile_jacobian(lin, P: _Projection, ev, ridge: float, h: float = 1e-7) -> np.ndarray:
    """Jacobian of the projected residuals ``r = A beta - y`` in ``z = (theta, phi)``.

    The free coefficients follow every change exactly (variable projection; Golub &
    Pereyra's derivative): for a direction with direct model change ``u`` (``beta`` held) and
    ``w = (dA)^T r``, ``dr = u - A_F G_F^{-1} (A_F^T u + w_F)``. ``theta`` columns use
    ``lin.column_derivative`` or ``lin.design_derivative`` (forward differences of the
    projection without them, each perturbed point counted); the phase ``phi_j`` of a
    capped group moves its coefficients along their circle (zero column for free groups).
    """
    n, m, p = P.A.shape
    if lin.column_derivative is not None and lin.owner_matrix is not None:
        ev.njev += n
        D = np.asarray(lin.column_derivative(P.theta, P.A), dtype=float)   # (n, m, p)
        u = (D * P.beta[:, None, :]) @ lin.owner_matrix                     # (n, m, k)
        w = (P.r[:, None, :] @ D)[:, 0, :, None] * lin.owner_matrix         # (n, p, k)
        Jt = _follow_free(P, u, w)
    elif lin.design_derivative is not None:
        ev.njev += n
        dA = np.asarray(lin.design_derivative(P.theta, P.A), dtype=float)  # (n, k, m, p)
        u = np.einsum("nkmp,np->nmk", dA, P.beta)
        w = np.einsum("nkmp,nm->npk", dA, P.r)
        Jt = _follow_free(P, u, w)
    else:
        Jt = _theta_jacobian_fd(lin, P, ev, ridge, h)
    J = len(P.R)
    if not P.capped.any():
        return np.concatenate([Jt, np.zeros((n, m, J))], axis=2)
    dfix = np.zeros((n, p, J))
    amp = np.where(P.capped, P.R, 0.0)
    dfix[:, P.pairs[:, 0], np.arange(J)] = -amp * np.sin(P.phase)
    dfix[:, P.pairs[:, 1], np.arange(J)] = amp * np.cos(P.phase)
    Jp = _follow_free(P, P.A @ dfix, np.zeros_like(dfix))
    return np.concatenate([Jt, Jp], axis=2)


def _follow_free(P: _Projection, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``u - A_F G_F^{-1} (A_F^T u + w_F)`` for direction columns ``u (n, m, q)``."""
    rhs = np.swapaxes(P.A, 1, 2) @ u + w                                   # (n, p, q)
    dbeta = _solve(P.G, np.where(P.free[:, :, None], -rhs, 0.0))
    return u + P.A @ dbeta


def _theta_jacobian_fd(lin, P: _Projection, ev, ridge: float, h: float) -> np.ndarray:
    n, k = P.theta.shape
    tb = lin.theta_bounds
    steps = h * (tb[:, 1] - tb[:, 0])
    T = np.repeat(P.theta[:, None, :], k, axis=1)
    sign = np.where(P.theta + steps <= tb[:, 1], 1.0, -1.0)                 # step inward
    T[:, np.arange(k), np.arange(k)] += sign * steps
    Q = _Projection(lin, T.reshape(n * k, -1), ridge, np.repeat(P.capped, k, axis=0),
                    np.repeat(P.phase, k, axis=0))
    _evaluate(ev, lin, Q)
    R = Q.r.reshape(n, k, -1)
    return np.swapaxes((R - P.r[:, None, :]) / (sign * steps)[:, :, None], 1, 2)


def _evaluate(ev, lin, P: _Projection, points: bool = True) -> tuple[np.ndarray | None, np.ndarray]:
    """The projected full points and their objectives, each counted as one evaluation.

    A point that lies in the box has the residuals ``A beta - y`` of the projection (the
    linear part's contract), so its objective ``scale * |r|^2`` is recorded without
    evaluating the model again; points that had to be moved into the box (clipped, or a
    singular design) are evaluated by the problem itself. When the linear part guarantees
    its points are in the box (``LinearPart.in_box``) and the caller needs no ``points``,
    only a point that becomes the evaluator's best is built, from a snapshot, when it is read.
    """
    if not points and lin.in_box:
        F = ev.problem.scale * P.cost

        def build(i: int, theta=P.theta, beta=P.beta) -> np.ndarray:
            x = _to_full_batch(lin, theta[i:i + 1], beta[i:i + 1])[0]
            return np.clip(x, ev.bounds[:, 0], ev.bounds[:, 1])

        def freeze(i: int):
            theta, beta = P.theta[i:i + 1].copy(), P.beta[i:i + 1].copy()
            return lambda: build(0, theta, beta)

        return None, ev.record(build, F, freeze=freeze)
    X_raw = _to_full_batch(lin, P.theta, P.beta)
    X = _projected_points(ev, lin, P, X_raw)
    width = ev.bounds[:, 1] - ev.bounds[:, 0]
    moved = ~np.all(np.abs(X - X_raw) <= 1e-9 * width, axis=1)   # NaN rows count as moved
    F = ev.problem.scale * P.cost
    if moved.any():
        F[moved] = ev(X[moved])
        ev.record(X[~moved], F[~moved])
        return X, F
    return X, ev.record(X, F)


def _trial_projection(lin, P: _Projection, idx: np.ndarray, step: np.ndarray,
                      ridge: float) -> tuple[_Projection, np.ndarray]:
    """The projection at ``z + step`` for rows ``idx`` of ``P`` (caps kept) and which rows
    it would take outside the norm bounds (a free group over its radius): those trials
    are rejected, so the step shrinks towards the bound; groups that end up on a bound
    are settled by the final polish in all parameters."""
    k = P.theta.shape[1]
    Q = _Projection(lin, P.theta[idx] + step[:, :k], ridge, P.capped[idx], P.phase[idx] + step[:, k:])
    return Q, _over_bound(Q)


def _release_slack_caps(ev, lin, P: _Projection, rows: np.ndarray, ridge: float) -> np.ndarray:
    """Release capped groups of ``rows`` whose bound no longer binds (:func:`_released`)
    and re-solve; kept where that lowers the sum of squares (the new points are counted).
    Returns the rows that changed."""
    gone = _released(P, rows)
    some = gone.any(axis=1)
    return _recap(ev, lin, P, rows[some], P.capped[rows[some]] & ~gone[some], ridge,
                  accept=lambda new, old: new < old)


def _cap_at_bound(ev, lin, P: _Projection, rows: np.ndarray, ridge: float) -> np.ndarray:
    """For rows whose last trial left the bounds: cap the free pairs already within
    ``_CAP_NEAR`` (relative) of their bound at their current phase and re-solve; kept where
    the sum of squares rises by at most ``_CAP_RISE`` (relative): from then on the pair
    moves on its circle instead of stalling the steps at the bound. Returns the rows that
    changed."""
    if rows.size == 0:
        return rows
    close = ~P.capped[rows] & (P.norms()[rows] >= (1.0 - _CAP_NEAR) * P.R)
    some = close.any(axis=1)
    return _recap(ev, lin, P, rows[some], P.capped[rows[some]] | close[some], ridge,
                  accept=lambda new, old: new <= old * (1 + _CAP_RISE))


def _recap(ev, lin, P: _Projection, rows: np.ndarray, caps: np.ndarray, ridge: float, accept) -> np.ndarray:
    """Rows ``rows`` of ``P`` re-solved with the caps ``caps`` (a newly capped group holds
    its current phase) and made feasible, each point counted; kept where
    ``accept(new_cost, old_cost)``. Returns the rows that changed."""
    if rows.size == 0:
        return rows
    Q = P.rows(rows)
    _cap(Q, caps & ~Q.capped)
    Q.capped = caps
    Q.solve(ridge)
    _evaluate(ev, lin, _make_feasible(Q, ridge), points=False)
    keep = accept(Q.cost, P.cost[rows])
    P.update(rows[keep], Q.rows(np.flatnonzero(keep)))
    return rows[keep]


def _theta_polish(ev, lin, Theta0: np.ndarray, opts: dict, groups) -> tuple[np.ndarray, np.ndarray]:
    """Levenberg-Marquardt over ``z = (theta, phases of capped groups)`` for a batch of
    starts, the free linear coefficients exact; returns the final full points and their
    objectives.

    The projected objective has no long valleys of correlated linear coefficients
    (Golub & Pereyra 1973), so few steps bring a candidate near its optimum. Norm bounds:
    capped pairs (:func:`_feasible_projection`) move on their circle (their phase is a
    parameter); a capped pair whose bound no longer binds is released after an accepted
    step; a trial that would take a free pair over its bound is rejected (the step
    shrinks, and is neither a point of the problem nor counted) and the pair is capped once
    it is near its bound (:func:`_cap_at_bound`). The final polish in all parameters
    settles the bounds exactly. All rows step together (one batched projection per step, every trial point
    counted); each stops on its own: relative decrease or step below ``theta_tol``,
    damping exhausted, ``theta_steps`` steps, or -- for a row above the batch's best --
    when its last decrease, kept up for its remaining steps, could not reach the best
    (slow valleys of losing candidates are not followed to the end).
    """
    ridge, tol, max_steps = float(opts["ridge"]), float(opts["theta_tol"]), int(opts["theta_steps"])
    tb = lin.theta_bounds
    P = _feasible_projection(lin, _sort_exchangeable(np.clip(Theta0, tb[:, 0], tb[:, 1]), groups), ridge)
    _evaluate(ev, lin, P, points=False)
    k, J, n = tb.shape[0], len(P.R), len(P.theta)
    lo = np.concatenate([tb[:, 0], np.full(J, -np.inf)])
    hi = np.concatenate([tb[:, 1], np.full(J, np.inf)])
    span = np.concatenate([tb[:, 1] - tb[:, 0], np.full(J, 2 * math.pi)])
    cost = P.cost
    lam = np.full(n, 1e-3)
    gain = np.full(n, np.inf)           # the last accepted decrease of each row
    steps = np.zeros(n, dtype=int)
    live = np.ones(n, dtype=bool)
    Jac = _profile_jacobian(lin, P, ev, ridge)
    while live.any():
        idx = np.flatnonzero(live)
        Z = np.concatenate([P.theta[idx], P.phase[idx]], axis=1)
        g = np.einsum("nmq,nm->nq", Jac[idx], P.r[idx])
        free = _free_parameters(Z, g, lo, hi)
        free[:, k:] &= P.capped[idx]
        step = np.clip(Z + _lm_steps(Jac[idx], g, free, lam[idx]), lo, hi) - Z
        Jh = np.einsum("nmq,nq->nm", Jac[idx], step)
        predicted = -(2.0 * np.einsum("nq,nq->n", g, step) + np.einsum("nm,nm->n", Jh, Jh))
        # the linear model: a clipped step that predicts no decrease is refused untried;
        # a positive prediction below tolerance means stationary (stop without a trial)
        uphill, flat = predicted <= 0, (predicted > 0) & (predicted <= _PREDICTED * tol * cost[idx])
        lam[idx[uphill]] *= 4.0
        live[idx[flat]] = False
        live[idx[uphill & (lam[idx] > 1e10)]] = False
        keep = ~(uphill | flat)
        if not keep.all():
            idx, Z, g, free, step = idx[keep], Z[keep], g[keep], free[keep], step[keep]
            if idx.size == 0:
                continue
        Q, outside = _trial_projection(lin, P, idx, step, ridge)
        ev.nit += 1
        if not outside.all():           # (an infeasible trial is not a point of the problem)
            _evaluate(ev, lin, Q.rows(np.flatnonzero(~outside)) if outside.any() else Q, points=False)
        steps[idx] += 1
        c_try = np.where(outside, np.inf, Q.cost)
        better = c_try < cost[idx]
        acc = idx[better]
        if acc.size:
            moved = np.max(np.abs(step[better]) / (np.abs(Z[better]) + 1e-8 * span), axis=1)
            small = ((cost[acc] - c_try[better]) <= tol * c_try[better]) | (moved <= tol)
            gain[acc] = cost[acc] - c_try[better]
            Q_acc = Q if better.all() else Q.rows(np.flatnonzero(better))
            P.update(acc, Q_acc)
            released = _release_slack_caps(ev, lin, P, acc[np.any(Q_acc.capped, axis=1)], ridge)
            if released.size:
                small &= ~np.isin(acc, released)
            cost[acc] = P.cost[acc]
            lam[acc] = np.maximum(lam[acc] / 3.0, 1e-12)
            live[acc[small]] = False
            grow = acc[~small]
            if grow.size:       # (the accepted trials are those rows of P unless a cap was released)
                whole = released.size == 0 and grow.size == acc.size
                Jac[grow] = _profile_jacobian(lin, Q_acc if whole else P.rows(grow), ev, ridge)
        rej = idx[~better]
        hit = _cap_at_bound(ev, lin, P, rej[outside[~better]], ridge)
        if hit.size:                            # the bound is reached: it holds from now on
            cost[hit] = P.cost[hit]
            Jac[hit] = _profile_jacobian(lin, P.rows(hit), ev, ridge)
        lam[rej] *= 4.0
        live[rej[lam[rej] > 1e10]] = False
        live[idx[~free.any(axis=1)]] = False     # every parameter pinned to its bound
        live &= steps < max_steps
        behind = cost - cost.min()
        with np.errstate(invalid="ignore"):     # (inf gain before a first accepted step)
            live &= ~((steps >= 3) & (behind > 2.0 * gain * (max_steps - steps)))
    return _projected_points(ev, lin, P), ev.problem.scale * cost


def _polish(ev, x0, opts):
    """Levenberg-Marquardt in all parameters from ``x0`` (``polisher`` lm or trf)."""
    prob = ev.problem
    canon = prob.canonical
    pb = prob.polish_bounds if canon is not None else None
    lo, hi = (np.asarray(pb, dtype=float).T if pb is not None else (prob.lower, prob.upper))
    to_box = canon if canon is not None else (lambda z: z)
    z0 = np.clip(np.asarray(x0, dtype=float), lo, hi)

    box_lo, box_hi = prob.lower, prob.upper

    def fun(z):
        if (z >= box_lo).all() and (z <= box_hi).all():
            return ev.residuals(z)          # already a point of the box
        return ev.residuals(np.clip(to_box(z), box_lo, box_hi))

    def jac(z):
        return ev.jacobian(z)

    tol = float(opts["polish_tol"])
    ev.nit += 1
    if opts["polisher"] == "trf":
        from scipy.optimize import least_squares

        z = least_squares(fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale="jac",
                          ftol=tol, xtol=tol, gtol=tol, max_nfev=int(opts["polish_max_nfev"])).x
    else:
        z = _projected_lm(fun, jac, z0, lo, hi, int(opts["polish_max_nfev"]), tol)
    x = np.clip(to_box(z), box_lo, box_hi)
    r = prob.residuals(x)   # not counted: the polish already evaluated this point
    return x, float(r @ r)


def run(ev, *, rng: np.random.Generator, x0, options, algorithm=None):
    """Variable projection: global search over theta, exact beta, polish.

    See the module docstring; returns ``"converged"`` after the polishes.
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
        X_end, F_end = _theta_polish(ev, lin, starts, opts, groups)
        ends = sorted(zip(X_end, F_end), key=lambda e: e[1])
    else:
        starts = list(_full_points(ev, lin, Theta[picks], opts["ridge"]))
        if x0 is not None:
            starts.insert(0, np.asarray(x0, dtype=float))
        ev.info["varpro_candidates"] = len(starts)
        ends = sorted((_polish(ev, x_start, opts) for x_start in starts), key=lambda e: e[1])
    # the best ends get a final polish in all parameters (a check of the optimum when the
    # theta polish ran; slow valleys need more steps than the full candidates were given)
    final = dict(opts, polish_max_nfev=int(opts["final_max_nfev"]))
    for x_end, _ in ends[:int(opts["n_final"])]:
        _polish(ev, x_end, final)
    return "converged"
