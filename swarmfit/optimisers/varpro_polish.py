"""Variable projection's polishes: the batched Levenberg-Marquardt polish of ``theta``
with ``beta`` exact (the Golub-Pereyra Jacobian of the projected residuals, caps on and off
their bounds) and the final bounded Levenberg-Marquardt polish in all parameters. Used by
:mod:`swarmfit.optimisers.varpro`; described there.
"""
from __future__ import annotations

import math

import numpy as np

from .varpro_projection import (
    Projection,
    cap,
    diagonal,
    evaluate,
    feasible_projection,
    make_feasible,
    over_bound,
    projected_points,
    released,
    solve,
    solve_spd,
    sort_exchangeable,
)

__all__ = ["polish", "theta_polish"]


#: a free pair this close (relative) to its bound when a step would cross it is capped
_CAP_NEAR = 0.02


#: ... provided the sum of squares rises by at most this (relative) in doing so
_CAP_RISE = 1e-3


#: stop when the linear model predicts a relative decrease below this times ``polish_tol``
_PREDICTED = 0.1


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
            step_f = solve_spd(M, -gf)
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
    d = diagonal(H).copy()
    diagonal(H)[...] += lam[:, None] * np.where(d > 0, d, 1.0)
    if not (~free & (d > 0)).any():
        # every fixed parameter has a zero column (e.g. the phase of a free pair): its row
        # of the damped system is lam * x_j = 0 and decoupled, so no masking is needed
        return -solve(H, g)
    both = free[:, :, None] & free[:, None, :]
    H = np.where(both, H, 0.0) + np.eye(q) * (~free)[:, :, None]
    return -solve(H, np.where(free, g, 0.0))


def _profile_jacobian(lin, P: Projection, ev, ridge: float, h: float = 1e-7) -> np.ndarray:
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


def _follow_free(P: Projection, u: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``u - A_F G_F^{-1} (A_F^T u + w_F)`` for direction columns ``u (n, m, q)``."""
    rhs = np.swapaxes(P.A, 1, 2) @ u + w                                   # (n, p, q)
    dbeta = solve(P.G, np.where(P.free[:, :, None], -rhs, 0.0))
    return u + P.A @ dbeta


def _theta_jacobian_fd(lin, P: Projection, ev, ridge: float, h: float) -> np.ndarray:
    n, k = P.theta.shape
    tb = lin.theta_bounds
    steps = h * (tb[:, 1] - tb[:, 0])
    T = np.repeat(P.theta[:, None, :], k, axis=1)
    sign = np.where(P.theta + steps <= tb[:, 1], 1.0, -1.0)                 # step inward
    T[:, np.arange(k), np.arange(k)] += sign * steps
    Q = Projection(lin, T.reshape(n * k, -1), ridge, np.repeat(P.capped, k, axis=0),
                    np.repeat(P.phase, k, axis=0))
    evaluate(ev, lin, Q)
    R = Q.r.reshape(n, k, -1)
    return np.swapaxes((R - P.r[:, None, :]) / (sign * steps)[:, :, None], 1, 2)


def _trial_projection(lin, P: Projection, idx: np.ndarray, step: np.ndarray,
                      ridge: float) -> tuple[Projection, np.ndarray]:
    """The projection at ``z + step`` for rows ``idx`` of ``P`` (caps kept) and which rows
    it would take outside the norm bounds (a free group over its radius): those trials
    are rejected, so the step shrinks towards the bound; groups that end up on a bound
    are settled by the final polish in all parameters."""
    k = P.theta.shape[1]
    Q = Projection(lin, P.theta[idx] + step[:, :k], ridge, P.capped[idx], P.phase[idx] + step[:, k:])
    return Q, over_bound(Q)


def _release_slack_caps(ev, lin, P: Projection, rows: np.ndarray, ridge: float) -> np.ndarray:
    """Release capped groups of ``rows`` whose bound no longer binds (:func:`released`)
    and re-solve; kept where that lowers the sum of squares (the new points are counted).
    Returns the rows that changed."""
    gone = released(P, rows)
    some = gone.any(axis=1)
    return _recap(ev, lin, P, rows[some], P.capped[rows[some]] & ~gone[some], ridge,
                  accept=lambda new, old: new < old)


def _cap_at_bound(ev, lin, P: Projection, rows: np.ndarray, ridge: float) -> np.ndarray:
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


def _recap(ev, lin, P: Projection, rows: np.ndarray, caps: np.ndarray, ridge: float, accept) -> np.ndarray:
    """Rows ``rows`` of ``P`` re-solved with the caps ``caps`` (a newly capped group holds
    its current phase) and made feasible, each point counted; kept where
    ``accept(new_cost, old_cost)``. Returns the rows that changed."""
    if rows.size == 0:
        return rows
    Q = P.rows(rows)
    cap(Q, caps & ~Q.capped)
    Q.capped = caps
    Q.solve(ridge)
    evaluate(ev, lin, make_feasible(Q, ridge), points=False)
    keep = accept(Q.cost, P.cost[rows])
    P.update(rows[keep], Q.rows(np.flatnonzero(keep)))
    return rows[keep]


def theta_polish(ev, lin, Theta0: np.ndarray, opts: dict, groups) -> tuple[np.ndarray, np.ndarray]:
    """Levenberg-Marquardt over ``z = (theta, phases of capped groups)`` for a batch of
    starts, the free linear coefficients exact (Golub & Pereyra 1973). Capped pairs move on
    their circle and are released when their bound stops binding; a trial that would take a
    free pair over its bound is rejected and the pair capped once near its bound. All rows
    step together (one batched projection per step, every trial counted); each stops on its
    own (relative decrease or step below ``theta_tol``, damping exhausted, ``theta_steps``
    steps, or a losing row that could not reach the batch's best). Details:
    ``docs/swarmfit.md``.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (counts every evaluation).
    lin : LinearPart
        The problem's linear part.
    Theta0 : ndarray, shape (n, k)
        The starts.
    opts : dict
        The method's options (``ridge``, ``theta_steps``, ``theta_tol``).
    groups : list of list of int
        Exchangeable groups of theta.

    Returns
    -------
    X : ndarray, shape (n, d)
        The final full points.
    F : ndarray, shape (n,)
        Their objectives.
    """
    ridge, tol, max_steps = float(opts["ridge"]), float(opts["theta_tol"]), int(opts["theta_steps"])
    tb = lin.theta_bounds
    P = feasible_projection(lin, sort_exchangeable(np.clip(Theta0, tb[:, 0], tb[:, 1]), groups), ridge)
    evaluate(ev, lin, P, points=False)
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
            evaluate(ev, lin, Q.rows(np.flatnonzero(~outside)) if outside.any() else Q, points=False)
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
    return projected_points(ev, lin, P), ev.problem.scale * cost


def polish(ev, x0, opts):
    """Levenberg-Marquardt in all parameters from ``x0`` (``polisher`` lm or trf), across the
    phase wrap when the problem has ``canonical`` and ``polish_bounds``.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (counts every evaluation).
    x0 : ndarray, shape (d,)
    opts : dict
        The method's options (``polisher``, ``final_max_nfev``, ``polish_tol``).

    Returns
    -------
    x : ndarray, shape (d,)
        The polished point (inside the box).
    ss : float
        Its sum of squared residuals.
    """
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
