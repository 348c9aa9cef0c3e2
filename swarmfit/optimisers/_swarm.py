"""Shared particle-swarm machinery: one velocity/position update and one wall handler.

Used by :mod:`swarmfit.optimisers.pso` (including its CLPSO variant) and
:mod:`swarmfit.optimisers.dpso`, so that both families move particles, clamp velocities
and treat the box exactly the same way.

The update is the golf paper's equations (1)-(2) (Couceiro et al., *golf putting
detection and estimation*, section 5.1)::

    v <- w v + sum_k c_k * r_k * (a_k - x)      (r_k ~ U[0, 1], one per particle and dimension)
    x <- x + v

with any number of attractors ``a_k`` (global, personal, neighbourhood best...).

Walls (what happens to a component that leaves the box):

``"absorb"``
    Saturate the position at the violated bound and set that velocity component to zero:
    the "absorbing walls" of the microscope paper (section 2.2, after its ref. [24]).
``"reflect"``
    Mirror the position back into the box and reverse that velocity component.
``"random"``
    Redraw that position component uniformly inside the bounds, zero that velocity component.
``"fly"``
    "Let particles fly" (Bratton & Kennedy 2007, also CLPSO): positions may leave the box,
    but a particle outside is *not evaluated* (value ``+inf``, costs no evaluation) and
    so can never become a personal or global best. The closest safe equivalent of the
    microscope paper's "no bounds checking" (section 6.3.3): the objective is never
    called outside the box.

Every wall keeps every *evaluated* point inside the bounds.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import UserInputError

__all__ = ["WALLS", "velocity_limit", "move", "apply_walls", "evaluate_swarm", "ring_best",
           "check_positive", "check_fraction"]

WALLS = ("absorb", "reflect", "random", "fly")


def check_positive(name: str, value, *, allow_zero: bool = False, integer: bool = False) -> None:
    """Raise a one-line :class:`UserInputError` unless ``value`` is a positive number.

    Parameters
    ----------
    name : str
    value : object
    allow_zero : bool
    integer : bool
    """
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) \
        and np.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if ok and integer:
        ok = float(value).is_integer()
    if not ok:
        kind = "integer" if integer else "number"
        sign = "non-negative" if allow_zero else "positive"
        raise UserInputError(f"options.{name}: expected a {sign} {kind}, got {value!r}")


def check_fraction(name: str, value) -> None:
    """Raise unless ``0 < value <= 1``.

    Parameters
    ----------
    name : str
    value : object
    """
    check_positive(name, value)
    if value > 1:
        raise UserInputError(f"options.{name}: expected a fraction in (0, 1], got {value!r}")


def velocity_limit(lo: np.ndarray, hi: np.ndarray, vmax, vmax_frac) -> np.ndarray | None:
    """Per-dimension velocity clamp from an absolute limit or a fraction of the range.

    Parameters
    ----------
    lo, hi : ndarray
        Bounds.
    vmax : float, sequence or None
        Absolute limit: each velocity component is clipped to ``[-vmax, vmax]`` (the
        golf paper's +-0.5, the microscope Table 7's +-0.3).
    vmax_frac : float or None
        Limit as a fraction of each dimension's range ``hi - lo`` (the microscope
        Table 9's "clamped at 20 % of D" is ``0.2``).

    Returns
    -------
    ndarray or None
        ``None`` means no clamp.

    Examples
    --------
    >>> velocity_limit(np.zeros(2), np.array([1.0, 10.0]), None, 0.2).tolist()
    [0.2, 2.0]
    """
    if vmax is not None and vmax_frac is not None:
        raise UserInputError("options: give either vmax (absolute) or vmax_frac (fraction of the "
                             "range), not both")
    if vmax is not None:
        v = np.broadcast_to(np.asarray(vmax, dtype=float), lo.shape).copy() \
            if np.ndim(vmax) == 0 or np.shape(vmax) == lo.shape else None
        if v is None or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise UserInputError(f"options.vmax: expected a positive number or {lo.size} positive "
                                 f"numbers, got {vmax!r}")
        return v
    if vmax_frac is not None:
        check_positive("vmax_frac", vmax_frac)
        return float(vmax_frac) * (hi - lo)
    return None


def move(X: np.ndarray, V: np.ndarray, w, terms: Sequence[tuple[float | np.ndarray, np.ndarray]],
         rng: np.random.Generator, vlim: np.ndarray | None, lo: np.ndarray, hi: np.ndarray,
         walls: str) -> tuple[np.ndarray, np.ndarray]:
    """One swarm step, eqs (1)-(2) of the golf paper, then the walls.

    Parameters
    ----------
    X, V : ndarray, shape (n, d)
        Positions and velocities (not modified).
    w : float or ndarray
        Inertia (scalar, or ``(n, 1)`` per particle).
    terms : sequence of (coefficient, attractor)
        Each adds ``c * r * (attractor - X)`` with a fresh ``r ~ U[0, 1]`` per particle and
        dimension; the attractor has shape ``(n, d)`` or ``(d,)``. Terms whose coefficient
        is exactly 0 draw no random numbers.
    rng : Generator
    vlim : ndarray or None
        Per-dimension velocity clamp (:func:`velocity_limit`).
    lo, hi : ndarray
        Bounds.
    walls : str
        One of :data:`WALLS`.

    Returns
    -------
    X_new, V_new : ndarray

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.array([[0.9]]); V = np.array([[0.5]])
    >>> Xn, Vn = move(X, V, 1.0, [], rng, None, np.zeros(1), np.ones(1), "absorb")
    >>> Xn.tolist(), Vn.tolist()
    ([[1.0]], [[0.0]])
    """
    Vn = np.multiply(w, V)
    diff = np.empty_like(X)
    for c, a in terms:
        if np.ndim(c) == 0 and c == 0:
            continue
        r = rng.random(X.shape)
        np.subtract(a, X, out=diff)
        r *= diff
        if not (np.ndim(c) == 0 and c == 1):
            r *= c
        Vn += r
    if vlim is not None:
        np.clip(Vn, -vlim, vlim, out=Vn)
    Xn = X + Vn
    return apply_walls(Xn, Vn, lo, hi, walls, rng)


def apply_walls(X: np.ndarray, V: np.ndarray, lo: np.ndarray, hi: np.ndarray, walls: str,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Bring components that left the box back in (modifies and returns ``X, V``).

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.
    V : np.ndarray
    lo : np.ndarray
    hi : np.ndarray
    walls : str
    rng : np.random.Generator
        The run's randomness.

    Returns
    -------
    tuple[np.ndarray, np.ndarray]

    Examples
    --------
    >>> X = np.array([[1.5, -0.2]]); V = np.array([[0.7, -0.4]])
    >>> Xr, Vr = apply_walls(X.copy(), V.copy(), np.zeros(2), np.ones(2), "reflect", None)
    >>> np.round(Xr, 12).tolist(), Vr.tolist()
    ([[0.5, 0.2]], [[-0.7, 0.4]])
    """
    if walls == "fly" or X.size == 0:
        return X, V
    if np.all(X.min(axis=0) >= lo) and np.all(X.max(axis=0) <= hi):
        return X, V  # the common case, found without (n, d) temporaries
    below = X < lo
    above = X > hi
    out = below | above
    if not out.any():
        return X, V
    if walls == "absorb":
        np.clip(X, lo, hi, out=X)
        V[out] = 0.0
    elif walls == "reflect":
        X = np.where(below, 2 * lo - X, np.where(above, 2 * hi - X, X))
        np.clip(X, lo, hi, out=X)  # a step longer than the range: stop at the wall
        V[out] = -V[out]
    elif walls == "random":
        rows, cols = np.nonzero(out)
        X[rows, cols] = lo[cols] + (hi[cols] - lo[cols]) * rng.random(rows.size)
        V[out] = 0.0
    else:  # pragma: no cover - validated by the callers
        raise UserInputError(f"options.walls: expected one of {', '.join(WALLS)}, got {walls!r}")
    return X, V


def feasible_rows(X: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Boolean mask of the rows of ``X`` inside the box.

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.
    lo : np.ndarray
    hi : np.ndarray

    Returns
    -------
    np.ndarray
    """
    return np.all((X >= lo) & (X <= hi), axis=1)


def evaluate_swarm(ev, X: np.ndarray, walls: str) -> np.ndarray:
    """Evaluate a whole swarm in ONE call to the evaluator.

    With ``walls="fly"`` only the rows inside the box are evaluated (and counted); the
    others get ``+inf``. Otherwise every row is evaluated.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (every evaluation goes through it).
    X : np.ndarray
        Points, one per row.
    walls : str

    Returns
    -------
    np.ndarray
    """
    if walls != "fly":
        return ev(X)
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    ok = feasible_rows(X, lo, hi)
    if ok.all():
        return ev(X)
    F = np.full(X.shape[0], np.inf)
    if ok.any():
        F[ok] = ev(X[ok])
    return F


def ring_best(P: np.ndarray, Pf: np.ndarray, size: int) -> np.ndarray:
    """Best personal-best position within each particle's ring neighbourhood.

    The neighbourhood of particle ``i`` is the ``size`` particles centred on it on a ring
    (``size=3``: ``i-1, i, i+1``; an even ``size`` takes one more on the right).

    Parameters
    ----------
    P : np.ndarray
    Pf : np.ndarray
    size : int

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> P = np.arange(5.0)[:, None]; Pf = np.array([5., 1., 4., 3., 2.])
    >>> ring_best(P, Pf, 3)[:, 0].tolist()
    [1.0, 1.0, 1.0, 4.0, 4.0]
    """
    n = Pf.size
    size = max(1, min(int(size), n))
    offsets = np.arange(size) - (size - 1) // 2
    idx = (np.arange(n)[:, None] + offsets[None, :]) % n
    best = idx[np.arange(n), np.argmin(Pf[idx], axis=1)]
    return P[best]
