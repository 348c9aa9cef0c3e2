"""Variable projection's linear algebra: for a batch of ``theta``, the projected least
squares ``beta`` (ridge-stabilised normal equations) with norm-bounded pairs capped on their
circle until the point is feasible, and the projected points' accounting through the
evaluator. Used by :mod:`swarmfit.optimisers.varpro`; described there.
"""
from __future__ import annotations

import functools

import numpy as np

__all__ = ["Projection", "cap", "design_batch", "diagonal", "evaluate", "feasible_projection", "full_points",
           "make_feasible", "over_bound", "project", "projected_points", "released", "solve", "solve_spd",
           "sort_exchangeable"]


# ----------------------------------------------------------------------- projection
def design_batch(lin, Theta: np.ndarray) -> np.ndarray:
    """The designs of a batch of ``theta`` (``lin.design`` batched, or one at a time).

    Parameters
    ----------
    lin : LinearPart
        The problem's linear part.
    Theta : ndarray, shape (n, k)

    Returns
    -------
    ndarray, shape (n, m, p)
    """
    if lin.batched:
        return np.asarray(lin.design(Theta), dtype=float)
    return np.stack([np.asarray(lin.design(th), dtype=float) for th in Theta])


def _to_full_batch(lin, Theta: np.ndarray, Beta: np.ndarray) -> np.ndarray:
    if lin.batched:
        return np.asarray(lin.to_full(Theta, Beta), dtype=float)
    return np.stack([np.asarray(lin.to_full(th, be), dtype=float) for th, be in zip(Theta, Beta)])


def diagonal(M: np.ndarray) -> np.ndarray:
    """A writable view of the diagonals of a C-contiguous batch.

    Parameters
    ----------
    M : ndarray, shape (n, p, p)
        C-contiguous (a copy would lose the writes).

    Returns
    -------
    ndarray, shape (n, p)
        A view: writing to it writes ``M``.

    Examples
    --------
    >>> M = np.zeros((1, 2, 2)); diagonal(M)[:] = 3.0; M[0].tolist()
    [[3.0, 0.0], [0.0, 3.0]]
    """
    if not M.flags.c_contiguous:        # (reshape would copy, and writes would be lost)
        raise ValueError("diagonal: needs a C-contiguous batch")
    n, p, _ = M.shape
    return M.reshape(n, p * p)[:, ::p + 1]


def solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched ``solve(M, b)``; rows that are singular fall back to least squares.

    Parameters
    ----------
    M : ndarray, shape (n, p, p)
    b : ndarray, shape (n, p) or (n, p, q)

    Returns
    -------
    ndarray
        Shaped like ``b``.
    """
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


def solve_spd(M: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """``M^{-1} b`` for a small symmetric positive-definite ``M`` (LAPACK ``posv`` directly,
    without ``numpy.linalg.solve``'s per-call overhead), a general solve when the Cholesky
    factorisation fails.

    Parameters
    ----------
    M : ndarray, shape (p, p)
    b : ndarray, shape (p,) or (p, q)

    Returns
    -------
    ndarray or None
        ``None`` when ``M`` is singular.
    """
    _, x, info = _lapack_posv()(M, b)
    if info == 0:
        return x
    try:
        return np.linalg.solve(M, b)
    except np.linalg.LinAlgError:
        return None


class Projection:
    """Projected least squares for a batch of ``theta``.

    Norm-bounded groups (``LinearPart.norm_bounds``, pairs ``(u, v) = a (cos phi, sin phi)``
    with ``a <= R``) are either *free* (solved with the other coefficients) or *capped*: held
    on their circle, ``(u, v) = R (cos phi, sin phi)`` with the phase ``phi`` a nonlinear
    parameter. For a batch ``theta[n, k]``, caps ``capped[n, J]`` and phases ``phase[n, J]``
    this holds the normal equations ``G0 = A^T A``, ``g0 = A^T y``, the coefficients
    ``beta`` (free ones exact given the capped ones), the free columns and the matrix ``G``
    of their normal equations (identity rows for capped columns); with the design ``A``
    also the residuals ``r = A beta - y``. ``gram=(G0, g0)`` builds one from normal
    equations alone (the grid stage of :mod:`swarmfit.optimisers.varpro`); its cost is then the quadratic form.

    Parameters
    ----------
    lin : swarmfit.problem.LinearPart
        The separable structure.
    Theta : ndarray, shape (n, k)
        Nonlinear parameters of the batch.
    ridge : float
        Relative ridge of the normal equations.
    capped : ndarray of bool, shape (n, J), optional
        Norm-bounded groups held on their circle (default none).
    phase : ndarray, shape (n, J), optional
        Phases of the capped groups (default 0).
    gram : (G0, g0), optional
        Normal equations instead of the design (no residuals are kept then).
    """

    def __init__(self, lin, Theta: np.ndarray, ridge: float, capped=None, phase=None, gram=None):
        if gram is None:
            A = design_batch(lin, Theta)                   # (n, m, p)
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
        """Solve the free coefficients for the current caps and phases (in place).

        Parameters
        ----------
        ridge : float
            Relative ridge of the normal equations.
        """
        G, g = self.G0.copy(), self.g0
        n, p = g.shape
        diagonal(G)[...] += ridge * np.einsum("nii->n", G)[:, None] / p + 1e-300
        self.free = np.ones((n, p), dtype=bool)
        if not self.capped.any():
            self.G = G
            self.beta = solve(G, g)
        else:
            fixed = self._fixed_beta()
            g = g - (self.G0 @ fixed[:, :, None])[:, :, 0]  # A^T (y - A beta_fixed)
            self.free[:, self.pairs[:, 0]] &= ~self.capped
            self.free[:, self.pairs[:, 1]] &= ~self.capped
            both = self.free[:, :, None] & self.free[:, None, :]
            self.G = np.where(both, G, 0.0) + np.eye(p) * (~self.free)[:, :, None]
            self.beta = solve(self.G, np.where(self.free, g, 0.0)) + fixed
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
        """``A_j (cos phi_j, sin phi_j)`` per group of ``rows``: the model per unit amplitude.

        Parameters
        ----------
        rows : ndarray of int

        Returns
        -------
        ndarray, shape (len(rows), m, J)
        """
        A, phase = self.A[rows], self.phase[rows]
        return A[:, :, self.pairs[:, 0]] * np.cos(phase)[:, None, :] + \
            A[:, :, self.pairs[:, 1]] * np.sin(phase)[:, None, :]

    def norms(self) -> np.ndarray:
        """The norm of every group's coefficient pair.

        Returns
        -------
        ndarray, shape (n, J)
        """
        return np.hypot(self.beta[:, self.pairs[:, 0]], self.beta[:, self.pairs[:, 1]])

    @property
    def cost(self) -> np.ndarray:
        """``|A beta - y|^2`` per row."""
        if self.A is not None:
            return np.einsum("nm,nm->n", self.r, self.r)
        b = self.beta
        quad = np.einsum("np,np->n", (self.G0 @ b[:, :, None])[:, :, 0], b)
        return np.maximum(self.y @ self.y - 2.0 * np.einsum("np,np->n", self.g0, b) + quad, 0.0)

    def rows(self, idx: np.ndarray) -> "Projection":
        """The projection of the rows ``idx`` (copies of their arrays; no design).

        Parameters
        ----------
        idx : ndarray of int

        Returns
        -------
        Projection
        """
        out = object.__new__(Projection)
        out.pairs, out.R, out.y, out.A, out.names = self.pairs, self.R, self.y, None, self.names
        for name in self.names:
            setattr(out, name, getattr(self, name)[idx])
        return out

    def update(self, idx: np.ndarray, other: "Projection") -> None:
        """Write the rows of ``other`` into the rows ``idx`` (in place).

        Parameters
        ----------
        idx : ndarray of int
        other : Projection
            As many rows as ``idx``.
        """
        for name in self.names:
            getattr(self, name)[idx] = getattr(other, name)


def feasible_projection(lin, Theta: np.ndarray, ridge: float, capped=None, phase=None,
                         gram=None, rounds: int | None = None) -> Projection:
    """Projection whose free groups respect their norm bounds: the most violated group of
    each row is capped at its current phase and the rest re-solved, until none violates
    (at most one round per group). Greedy, so close to but not always the constrained
    optimum; the theta polish then settles the caps exactly.

    Parameters
    ----------
    lin : LinearPart
        The problem's linear part.
    Theta : ndarray, shape (n, k)
    ridge : float
    capped, phase : ndarray, shape (n, J), optional
        Caps and phases to start from.
    gram : (ndarray, ndarray), optional
        Normal equations ``(A^T A, A^T y)`` instead of the design (the grid stage).
    rounds : int, optional
        Capping rounds (see :func:`make_feasible`).

    Returns
    -------
    Projection
    """
    return make_feasible(Projection(lin, Theta, ridge, capped, phase, gram), ridge, rounds)


def make_feasible(P: Projection, ridge: float, rounds: int | None = None,
                   focus: np.ndarray | None = None) -> Projection:
    """Cap, row by row, the most violated free group at its phase and re-solve, until no
    free group exceeds its bound (in place).

    Parameters
    ----------
    P : Projection
    ridge : float
    rounds : int, optional
        At most this many capping rounds; over-bound groups left after them are scaled onto
        their bound.
    focus : ndarray of bool, optional
        Only these rows are capped and re-solved (the others are scaled).

    Returns
    -------
    Projection
        ``P``.
    """
    J = len(P.R)
    for _ in range(J if rounds is None else min(rounds, J)):
        over = _newly_capped(P)
        if focus is not None:
            over &= focus[:, None]
        rows = np.flatnonzero(over.any(axis=1))
        if rows.size == 0:
            return P
        Q = P.rows(rows)
        cap(Q, over[rows])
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


def _newly_capped(P: Projection, tol: float = _OVER) -> np.ndarray:
    """Per row, the free group exceeding its bound most (relatively), if any."""
    ratio = np.where(P.capped, 0.0, P.norms() / P.R)
    out = np.zeros(ratio.shape, dtype=bool)
    if ratio.shape[1]:
        j = np.argmax(ratio, axis=1)
        rows = np.arange(len(ratio))
        out[rows, j] = ratio[rows, j] > 1 + tol
    return out


def over_bound(P: Projection) -> np.ndarray:
    """Rows with a free group over its bound.

    Parameters
    ----------
    P : Projection

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    return np.any(~P.capped & (P.norms() > P.R * (1 + _OVER)), axis=1)


def cap(P: Projection, new: np.ndarray) -> None:
    """Cap the groups ``new`` at the phase of their current coefficients (in place).

    Parameters
    ----------
    P : Projection
    new : ndarray of bool, shape (n, J)
    """
    phase = np.arctan2(P.beta[:, P.pairs[:, 1]], P.beta[:, P.pairs[:, 0]])
    P.phase = np.where(new, phase, P.phase)
    P.capped = P.capped | new


def released(P: Projection, rows: np.ndarray) -> np.ndarray:
    """Capped groups (of ``rows``) whose bound no longer binds: the sum of squares would
    fall if their amplitude shrank (``d |r|^2 / d a_j = 2 r^T A_j (cos phi_j, sin phi_j) > 0``).

    Parameters
    ----------
    P : Projection
    rows : ndarray of int

    Returns
    -------
    ndarray of bool, shape (len(rows), J)
    """
    slope = np.einsum("nm,nmj->nj", P.r[rows], P.circle_columns(rows))
    return P.capped[rows] & (slope > 0)


def project(lin, Theta, ridge: float = 1e-10) -> np.ndarray:
    """Least-squares ``beta`` for each row of ``Theta`` (batched normal equations).

    ``(A^T A + ridge * (tr(A^T A)/p + tiny) * I) beta = A^T y``: the ridge only matters when
    ``A`` is (nearly) rank deficient, e.g. a zero frequency or two equal ones. With
    ``lin.norm_bounds`` every group is kept within its bound (groups that exceed it are
    capped at their phase and the others re-solved: a feasible point, near the
    constrained optimum).

    Parameters
    ----------
    lin : LinearPart
    Theta : array_like, shape (n, k)
    ridge : float

    Returns
    -------
    ndarray, shape (n, p)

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
    return feasible_projection(lin, Theta, ridge).beta


def projected_points(ev, lin, P: Projection, X: np.ndarray | None = None) -> np.ndarray:
    """The full points of a projection, inside the box (a singular design's row at the box centre).

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (counts every evaluation).
    lin : LinearPart
        The problem's linear part.
    P : Projection
    X : ndarray, optional
        The raw full points, when already built.

    Returns
    -------
    ndarray, shape (n, d)
    """
    X = _to_full_batch(lin, P.theta, P.beta) if X is None else X.copy()
    bad = ~np.all(np.isfinite(X), axis=1)
    if bad.any():  # a singular design that the ridge could not rescue: use the box centre
        X[bad] = ev.bounds.mean(axis=1)
    return np.clip(X, ev.bounds[:, 0], ev.bounds[:, 1])


def full_points(ev, lin, Theta, ridge):
    """The full points of the feasible projections of ``Theta``.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (counts every evaluation).
    lin : LinearPart
        The problem's linear part.
    Theta : ndarray, shape (n, k)
    ridge : float

    Returns
    -------
    ndarray, shape (n, d)
    """
    return projected_points(ev, lin, feasible_projection(lin, Theta, ridge))


def sort_exchangeable(Theta, groups):
    """Sort each exchangeable group of columns of ``Theta`` (in place).

    Parameters
    ----------
    Theta : ndarray, shape (n, k)
    groups : list of list of int

    Returns
    -------
    ndarray
        ``Theta``.

    Examples
    --------
    >>> sort_exchangeable(np.array([[0.1, 0.5, 0.2]]), [[1, 2]]).tolist()
    [[0.1, 0.2, 0.5]]
    """
    for g in groups:
        idx = np.asarray(g, dtype=int)
        Theta[:, idx] = np.sort(Theta[:, idx], axis=1)
    return Theta


def evaluate(ev, lin, P: Projection, points: bool = True) -> tuple[np.ndarray | None, np.ndarray]:
    """The projected full points and their objectives, each counted as one evaluation.

    A point that lies in the box has the residuals ``A beta - y`` of the projection (the
    linear part's contract), so its objective ``scale * |r|^2`` is recorded without
    evaluating the model again; points that had to be moved into the box (clipped, or a
    singular design) are evaluated by the problem itself. When the linear part guarantees
    its points are in the box (``LinearPart.in_box``) and the caller needs no ``points``,
    only a point that becomes the evaluator's best is built, from a snapshot, when it is read.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (counts every evaluation).
    lin : LinearPart
        The problem's linear part.
    P : Projection
    points : bool
        Whether the caller needs the full points.

    Returns
    -------
    X : ndarray or None
        The full points (``None`` when not built).
    F : ndarray, shape (n,)
        Their objectives.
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
    X = projected_points(ev, lin, P, X_raw)
    width = ev.bounds[:, 1] - ev.bounds[:, 0]
    moved = ~np.all(np.abs(X - X_raw) <= 1e-9 * width, axis=1)   # NaN rows count as moved
    F = ev.problem.scale * P.cost
    if moved.any():
        F[moved] = ev(X[moved])
        ev.record(X[~moved], F[~moved])
        return X, F
    return X, ev.record(X, F)
