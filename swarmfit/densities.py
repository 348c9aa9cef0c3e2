"""The posterior densities the walkers sample, and the linear part's conditional draws.

:class:`MarginalTarget` is ``log p(theta | y)`` with the linear coefficients and the
noise integrated out (Bretthorst); :class:`FullTarget` is ``log p(x, log sigma | y)``.
:func:`conditional_draws` draws the noise and the linear part of kept ``theta`` states.
The model and the priors are described in ``docs/swarmfit.md`` and
:func:`swarmfit.posterior.sample_posterior`.
"""
from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

import numpy as np

from .errors import UserInputError
from .likelihood import student_t_loglik
from .problem import LinearPart, Problem

__all__ = ["MarginalTarget", "FullTarget", "Conditional", "prior_scale", "residual_batch",
           "to_full_batch", "from_full_theta", "always_inside", "box_inside", "conditional_draws"]


def prior_scale(linear_prior: Any, p: int) -> np.ndarray | None:
    """Prior standard deviations of the linear coefficients (``None``: flat).

    Parameters
    ----------
    linear_prior : "flat" or float or array_like
        The ``linear_prior`` of :func:`~swarmfit.posterior.sample_posterior`.
    p : int
        Number of linear coefficients.

    Returns
    -------
    ndarray of shape (p,) or None

    Examples
    --------
    >>> prior_scale(2.0, 3).tolist(), prior_scale("flat", 3)
    ([2.0, 2.0, 2.0], None)
    """
    if isinstance(linear_prior, str):
        if linear_prior != "flat":
            raise UserInputError(f"linear_prior: expected 'flat' or prior standard deviations, "
                                 f"got {linear_prior!r}")
        return None
    s = np.broadcast_to(np.asarray(linear_prior, dtype=float), (p,)).copy()
    if not np.all(np.isfinite(s) & (s > 0)):
        raise UserInputError("linear_prior: prior standard deviations must be positive and finite")
    return s



class Conditional(NamedTuple):
    """The conditional solution of a batch of ``theta`` (:meth:`MarginalTarget.solve`)."""

    design: np.ndarray      #: ``A``, shape (n, m, p)
    beta_hat: np.ndarray    #: ``G^-1 A^T y``, shape (n, p)
    chol: np.ndarray        #: lower Cholesky factor of ``G``, shape (n, p, p)
    logdet: np.ndarray      #: ``log |G|``, shape (n,)
    S: np.ndarray           #: residual sum of squares (plus the ridge term), shape (n,)
    ok: np.ndarray          #: whether ``G`` is positive definite and ``S > 0``, shape (n,)
    residuals: np.ndarray   #: ``y - A beta_hat``, shape (n, m)


class MarginalTarget:
    """``log p(theta | y)`` with the linear coefficients and the noise integrated out.

    With ``lam`` the ridge (0 for the flat prior), ``G = A^T A + diag(lam)``,
    ``beta_hat = G^-1 A^T y`` and ``S = |y - A beta_hat|^2 + beta_hat^T diag(lam) beta_hat``:
    ``log p(theta | y) = -1/2 log|G| - nu/2 log S`` (+ const), ``nu = m - p`` (flat) or
    ``m`` (ridge); ``sigma^2 | theta, y ~ S / chi2(nu)`` and
    ``beta | theta, sigma, y ~ N(beta_hat, sigma^2 G^-1)``.

    Parameters
    ----------
    lin : LinearPart
        The separable structure (design, data, ``theta`` bounds).
    lam : ndarray or None
        Ridge per linear coefficient (the conjugate Gaussian prior); None for the flat prior.
    log_prior : callable or None
        Extra log prior of ``theta``.
    inside : callable, optional
        ``inside(theta, beta) -> bool`` array: the full parameters lie in the problem's box; with
        ``n_trunc`` it truncates the marginal to the box.
    n_trunc : int
        Common random draws estimating the probability inside the box (0: no truncation).
    rng : numpy.random.Generator, optional
        Draws those common random numbers (needed when ``n_trunc > 0``).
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
        self._ridge = np.zeros((self.p + 1, self.p + 1))     # diag(lam) bordered by a zero row and column
        if lam is not None:
            self._ridge[np.arange(self.p), np.arange(self.p)] = lam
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
        """The design matrices of a batch ``theta[n, k]``.

        Parameters
        ----------
        theta : ndarray, shape (n, k)

        Returns
        -------
        ndarray, shape (n, m, p)
        """
        if self.lin.batched:
            A = np.asarray(self.lin.design(theta), dtype=float)
            if A.ndim == 3 and A.shape[0] == theta.shape[0]:
                return A
        return np.stack([np.asarray(self.lin.design(t), dtype=float) for t in theta])

    def solve(self, theta: np.ndarray):
        """Batched conditional solution of ``theta[n, k]``.

        Parameters
        ----------
        theta : ndarray, shape (n, k)

        Returns
        -------
        Conditional
            Design, ``beta_hat``, Cholesky factor, ``log |G|``, ``S``, ``ok`` and residuals.
        """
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
        return Conditional(A, beta, L, logdet, S, ok & (S > 0), r)

    def __call__(self, T: np.ndarray) -> np.ndarray:
        T = np.atleast_2d(np.asarray(T, dtype=float))
        tb = self.theta_bounds
        ok = ((T >= tb[:, 0]) & (T <= tb[:, 1])).all(axis=1)
        if self.log_prior is not None and ok.any():
            e = np.full(T.shape[0], -np.inf)
            e[ok] = np.asarray(self.log_prior(T[ok]), dtype=float)
            ok &= np.isfinite(e)
        else:
            e = np.zeros(T.shape[0])
        if ok.all():                                # the common case: no copies of the batch
            self.nfev += T.shape[0]
            return self._log_marginal(T) + e
        out = np.full(T.shape[0], -np.inf)
        if ok.any():
            self.nfev += int(ok.sum())
            out[ok] = self._log_marginal(T[ok]) + e[ok]
        return out

    def _log_marginal(self, T: np.ndarray) -> np.ndarray:
        """``-1/2 log|G| - nu/2 log S`` from one Cholesky factor of the bordered matrix
        ``[[G, g], [g^T, y^T y]]`` (``g = A^T y``): its first ``p`` diagonal entries give
        ``log|G|`` and its last one is ``sqrt(S)``, ``S = y^T y - g^T G^-1 g`` (the Schur
        complement), so no triangular solve is needed (fewest array calls: the sampler's
        cost is dominated by per-call overhead). A batch with a non-positive-definite
        ``G`` or ``S <= 0`` goes through :meth:`_log_marginal_solve`, which handles each
        row; so does the truncated marginal (it needs ``beta_hat``)."""
        if self.n_trunc:
            return self._log_marginal_solve(T)
        A = self.design(T)
        p = self.p
        M = np.empty((T.shape[0], p + 1, p + 1))
        M[:, :p, :p] = np.swapaxes(A, 1, 2) @ A
        g = self.y @ A
        M[:, :p, p] = g
        M[:, p, :p] = g
        M[:, p, p] = self.yy
        if self.lam is not None:
            M += self._ridge
        try:
            L = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            return self._log_marginal_solve(T)
        log_diag = np.log(np.diagonal(L, axis1=1, axis2=2))
        val = -log_diag[:, :p].sum(axis=1) - self.nu * log_diag[:, p]
        return np.where(np.isfinite(val), val, -np.inf)

    def _log_marginal_solve(self, T: np.ndarray) -> np.ndarray:
        """:meth:`_log_marginal` by ``S = y^T y - |L^-1 g|^2`` (``L`` the Cholesky factor of
        ``G``), row by row where ``G`` is not positive definite, with the truncation to the
        box when ``n_trunc``."""
        A = self.design(T)
        G = np.swapaxes(A, 1, 2) @ A
        if self.lam is not None:
            G += np.diag(self.lam)
        g = (self.y @ A)[..., None]
        try:
            L = np.linalg.cholesky(G)
        except np.linalg.LinAlgError:
            return np.array([self._log_marginal_solve(t[None, :])[0] if self._spd(t) else -np.inf for t in T])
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


class FullTarget:
    """``log p(x, log sigma | y)`` with flat priors in the bounds; Gaussian or Student-t noise.

    Parameters
    ----------
    problem : Problem
        With residuals when ``df`` is given (Student-t noise needs every residual).
    m : int
        Number of data points.
    logs_bounds : (float, float)
        Support of ``log sigma``.
    log_prior : callable or None
        Extra log prior of the parameters, ``log_prior(X[n, d]) -> [n]``.
    df : float, optional
        Student-t degrees of freedom; None for Gaussian noise.
    """

    def __init__(self, problem: Problem, m: int, logs_bounds, log_prior, df: float | None = None):
        self.problem = problem
        self.df = df              #: Student-t degrees of freedom (None: Gaussian)
        self.residuals = residual_batch(problem) if df is not None else None
        self.m = m
        self.d = problem.dim
        self.logs_bounds = logs_bounds
        self.log_prior = log_prior
        self.nfev = 0
        self.const = -0.5 * m * math.log(2 * math.pi)

    def inside(self, Z: np.ndarray) -> np.ndarray:
        """Whether the states ``Z[n, d + 1]`` (parameters, ``log sigma``) are inside the box.

        Parameters
        ----------
        Z : ndarray, shape (n, d + 1)

        Returns
        -------
        ndarray of bool, shape (n,)
        """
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
        if self.df is not None:
            val = student_t_loglik(self.residuals(X), logs, self.df) + extra[ok]
        else:
            ss = np.asarray(self.problem.fun(X), dtype=float) / self.problem.scale
            val = self.const - self.m * logs - ss / (2 * np.exp(2 * logs)) + extra[ok]
        out[ok] = np.where(np.isfinite(val), val, -np.inf)
        return out


def residual_batch(problem: Problem) -> Callable[[np.ndarray], np.ndarray]:
    """Residuals for a batch of full parameter vectors (sign-free: only squares are used).

    Parameters
    ----------
    problem : Problem
        A least-squares problem; ``extra["batch_residuals"]`` (when callable) is used as the
        batched form, else ``residuals`` one point at a time.

    Returns
    -------
    callable
        ``R(X[n, d]) -> (n, m)``.
    """
    fn = problem.extra.get("batch_residuals") if isinstance(problem.extra, dict) else None
    if callable(fn):
        return lambda X: np.asarray(fn(X), dtype=float)
    if problem.residuals is None:
        raise UserInputError(f"{problem.name}: a posterior needs a least-squares problem (residuals)")
    return lambda X: np.stack([np.asarray(problem.residuals(x), dtype=float) for x in X])


def to_full_batch(lin: LinearPart, theta: np.ndarray, beta: np.ndarray, d: int) -> np.ndarray:
    """The full parameters of a batch ``(theta, beta)`` (``lin.to_full`` batched, or one at a time).

    Parameters
    ----------
    lin : LinearPart
    theta : ndarray, shape (n, k)
    beta : ndarray, shape (n, p)
    d : int
        The problem's dimension.

    Returns
    -------
    ndarray, shape (n, d)
    """
    try:
        X = np.asarray(lin.to_full(theta, beta), dtype=float)
        if X.shape == (theta.shape[0], d):
            return X
    except Exception:  # noqa: BLE001 - a to_full for one point only; fall back to a loop
        pass
    return np.stack([np.asarray(lin.to_full(t, b), dtype=float) for t, b in zip(theta, beta)])


def from_full_theta(lin: LinearPart, X: np.ndarray, k: int) -> np.ndarray:
    """The nonlinear parameters of full parameter vectors (``lin.from_full`` batched, or one at a time).

    Parameters
    ----------
    lin : LinearPart
    X : ndarray, shape (n, d)
    k : int
        Number of nonlinear parameters.

    Returns
    -------
    ndarray, shape (n, k)
    """
    try:
        th, _ = lin.from_full(X)
        th = np.asarray(th, dtype=float)
        if th.shape == (X.shape[0], k):
            return th
    except Exception:  # noqa: BLE001
        pass
    return np.stack([np.asarray(lin.from_full(x)[0], dtype=float) for x in X])



def always_inside(T: np.ndarray, B: np.ndarray) -> np.ndarray:
    """The box test of an unbounded linear part: every draw is inside.

    Parameters
    ----------
    T : ndarray, shape (n, k)
    B : ndarray, shape (n, N, p)

    Returns
    -------
    ndarray of bool, shape (n, N)
    """
    return np.ones(B.shape[:2], dtype=bool)


def box_inside(lin: LinearPart, problem: Problem) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Generic test ``inside(theta[n, k], beta[n, N, p]) -> bool[n, N]`` via ``to_full`` and the
    problem's bounds (tolerance ``1e-9`` of each width).

    Parameters
    ----------
    lin : LinearPart
    problem : Problem

    Returns
    -------
    callable
    """
    tol = 1e-9 * (problem.upper - problem.lower)

    def inside(T: np.ndarray, B: np.ndarray) -> np.ndarray:
        n, N, p = B.shape
        X = to_full_batch(lin, np.repeat(T, N, axis=0), B.reshape(n * N, p), problem.dim)
        ok = np.all((X >= problem.lower - tol) & (X <= problem.upper + tol), axis=1)
        return ok.reshape(n, N)

    return inside


def conditional_draws(model: MarginalTarget, lin: LinearPart, problem: Problem, theta: np.ndarray,
                       rng: np.random.Generator, inside_fn, *, need: int, until_inside: bool,
                       max_rounds: int = 64):
    """Draw ``sigma, beta | theta, y`` for kept ``theta`` states; keep full parameters in bounds.

    ``until_inside=False`` (exact rejection): rounds of one draw per state, draws outside
    the box discarded, until ``1.25 need`` are inside (or ``max_rounds``): the sampler's
    joint is the untruncated posterior and the truncated one is it times the box
    indicator. ``until_inside=True`` (the walkers already sampled the truncated marginal
    of ``theta``): each state gets its first inside draw, i.e. a draw from the truncated
    conditional; states with none in ``max_rounds`` tries are dropped.

    Parameters
    ----------
    model : MarginalTarget
    lin : LinearPart
    problem : Problem
    theta : ndarray, shape (n, k)
        The kept states.
    rng : Generator
    inside_fn : callable
        ``inside(theta[n, k], beta[n, N, p]) -> bool[n, N]``.
    need : int
        Draws wanted (rejection mode).
    until_inside : bool
    max_rounds : int

    Returns
    -------
    idx : ndarray of int
        The state of every kept draw (walker-major order).
    X : ndarray, shape (len(idx), d)
        Full parameters.
    resid : ndarray, shape (len(idx), m)
        Residuals ``y - A beta``.
    sigma : ndarray, shape (len(idx),)
    info : dict
        ``n_conditional_draws``, ``rejected_fraction``, ``dropped_states``.
    """
    n, d = theta.shape[0], problem.dim
    beta_hat = np.empty((n, model.p))
    LT = np.empty((n, model.p, model.p))
    S = np.empty(n)
    for start in range(0, n, 1000):
        sl = slice(start, min(n, start + 1000))
        sol = model.solve(theta[sl])
        beta_hat[sl], LT[sl], S[sl] = sol.beta_hat, np.swapaxes(sol.chol, 1, 2), sol.S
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
    X = to_full_batch(lin, theta[idx], beta, d) if len(idx) else np.empty((0, d))
    if inside_fn is not always_inside:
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

