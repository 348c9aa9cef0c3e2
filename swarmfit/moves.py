"""emcee moves of the posterior sampler: a Student-t independence move fitted to the
complementary half of the ensemble, a frozen kernel-density mixture proposal for
independence Metropolis-Hastings, named move sets, and :class:`AdaptiveMoves`, the
staged adaptation of ``moves="auto"`` (described in ``docs/swarmfit.md``). The move
class itself is :class:`swarmfit.emcee_moves.EnsembleIndependenceMove` (imported when a
chain is run: emcee is heavy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import UserInputError

__all__ = ["AdaptiveMoves", "MixtureProposal", "ensemble_independence_move", "named_moves",
           "frozen_moves", "MOVE_NAMES"]

#: the names ``moves`` accepts
MOVE_NAMES = ("auto", "ensemble", "de", "de-snooker", "stretch")


def _emcee():
    # emcee costs about a second to import: loaded only when a chain is run
    import emcee

    return emcee


def ensemble_independence_move(scale: float = 1.3, df: float = 6.0):
    """An :class:`emcee.moves.RedBlueMove` proposing from a Student-t fitted to the
    complementary half of the ensemble (see :func:`~swarmfit.posterior.sample_posterior`'s
    ``moves``).

    Parameters
    ----------
    scale : float
        Spread of the proposal relative to the other half's covariance.
    df : float
        Degrees of freedom of the Student-t.

    Returns
    -------
    swarmfit.emcee_moves.EnsembleIndependenceMove
        An :class:`emcee.moves.RedBlueMove`.

    Examples
    --------
    >>> ensemble_independence_move(df=4.0).df
    4.0
    """
    # emcee costs about a second to import: its move classes are loaded only when a chain is run
    from .emcee_moves import EnsembleIndependenceMove

    return EnsembleIndependenceMove(scale=scale, df=df)




def named_moves(moves: Any):
    """The emcee moves of a ``moves`` name (see
    :func:`~swarmfit.posterior.sample_posterior`); emcee moves pass through.

    Parameters
    ----------
    moves : str or emcee moves
        One of :data:`MOVE_NAMES` (``"auto"`` here means its non-adaptive form,
        ``"ensemble"``), or anything :class:`emcee.EnsembleSampler` accepts.

    Returns
    -------
    emcee moves or None
        ``None`` is emcee's default (the stretch move).

    Examples
    --------
    >>> [type(m).__name__ for m, _ in named_moves("de-snooker")]
    ['DEMove', 'DESnookerMove']
    """
    emcee = _emcee()
    if isinstance(moves, str):
        if moves in ("auto", "ensemble"):
            return [(ensemble_independence_move(), 0.8), (emcee.moves.DEMove(), 0.2)]
        if moves == "de":
            return emcee.moves.DEMove()
        if moves == "de-snooker":
            return [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
        if moves == "stretch":
            return None
        raise UserInputError(f"moves: expected 'auto', 'ensemble', 'de', 'de-snooker', 'stretch' or emcee moves, "
                             f"got {moves!r}")
    return moves


def frozen_moves(proposal: "MixtureProposal"):
    """The kept-chain kernel of the adaptive scheme: 90 % independence Metropolis-Hastings
    from a fixed ``proposal``, 10 % differential evolution (robustness where the proposal
    is thin).

    Parameters
    ----------
    proposal : MixtureProposal
        The frozen independence proposal.

    Returns
    -------
    list of (emcee move, weight)
    """
    emcee = _emcee()
    return [(emcee.moves.MHMove(proposal), 0.9), (emcee.moves.DEMove(), 0.1)]


class MixtureProposal:
    """A fixed independence proposal fitted to past draws ``points`` (the adaptive scheme).

    ``q(x) = (1 - w) KDE(x) + w t(x)``: a Gaussian kernel density estimate on up to
    ``max_centres`` of the points (kernel covariance ``h^2 Sigma``, ``Sigma`` the points'
    covariance, ``h`` Silverman's factor times ``bandwidth``) -- it follows skewed, curved
    or multi-modal posteriors -- plus, with weight ``w``, a Student-t (``df`` degrees of
    freedom, covariance ``broad^2 Sigma``) whose heavier tails bound the importance ratio
    ``pi / q`` far from the points. Used through :class:`emcee.moves.MHMove`: the
    Metropolis-Hastings ratio includes ``log q(old) - log q(new)``, and since the proposal
    never changes while the chain that is kept runs, that chain is an ordinary
    (non-adaptive) Metropolis-Hastings chain with the posterior as its invariant
    distribution (independence chains: Tierney 1994, Ann. Statist. 22, 1701-1762, Sect. 2.3.3).

    Parameters
    ----------
    points : ndarray, shape (n, k)
        Past draws (non-finite rows are dropped).
    rng : numpy.random.Generator
        Picks the kernel centres when there are more than ``max_centres`` points.
    max_centres : int
        Kernel centres kept.
    bandwidth : float
        Factor on Silverman's bandwidth.
    broad_weight : float
        Weight ``w`` of the Student-t component.
    broad : float
        Scale of the Student-t component relative to the points' covariance.
    df : float
        Degrees of freedom of the Student-t component.
    """

    def __init__(self, points: np.ndarray, rng: np.random.Generator, *, max_centres: int = 256,
                 bandwidth: float = 1.0, broad_weight: float = 0.1, broad: float = 1.5,
                 df: float = 4.0):
        P = np.asarray(points, dtype=float)
        P = P[np.all(np.isfinite(P), axis=1)]
        n, k = P.shape
        self.k = k
        mu = P.mean(axis=0)
        S = np.atleast_2d(np.cov(P, rowvar=False)) if n > 1 else np.zeros((k, k))
        scale = np.maximum(np.sqrt(np.clip(np.diag(S), 0, None)), 1e-12 * (1 + np.abs(mu)))
        S = S + np.diag((1e-6 * scale) ** 2)
        if n > max_centres:
            P = P[np.sort(rng.choice(n, max_centres, replace=False))]
        self.centres = P
        N = len(P)
        h = bandwidth * (4.0 / (k + 2)) ** (1.0 / (k + 4)) * N ** (-1.0 / (k + 4))
        self.LH = np.linalg.cholesky(h * h * S)
        self.Lt = np.linalg.cholesky(broad * broad * S)
        self.mu = mu
        self.w = float(broad_weight)
        self.df = float(df)
        self.Zc = np.linalg.solve(self.LH, P.T)                    # (k, N) whitened centres
        self.zc2 = np.einsum("kn,kn->n", self.Zc, self.Zc)
        # log_q whitens with the inverse factors (one matmul per call, no triangular solves);
        # the centres' cross term is folded in: x^T LH^-T LH^-1 c = x @ Wc
        self.LH_inv_T = np.linalg.inv(self.LH).T
        self.Wc = self.LH_inv_T @ self.Zc
        self.Lt_inv_T = np.linalg.inv(self.Lt).T
        self._last = None            # (walkers, proposals, their log q) of the last call
        self.log_kern0 = (-0.5 * k * math.log(2 * math.pi) - np.log(np.diag(self.LH)).sum()
                          - math.log(N))
        self.log_t0 = (math.lgamma(0.5 * (self.df + k)) - math.lgamma(0.5 * self.df)
                       - 0.5 * k * math.log(self.df * math.pi) - np.log(np.diag(self.Lt)).sum())

    def log_q(self, X: np.ndarray) -> np.ndarray:
        """Log-density of the proposal.

        Parameters
        ----------
        X : ndarray, shape (n, k)

        Returns
        -------
        ndarray, shape (n,)
        """
        X = np.atleast_2d(X)
        Zx = X @ self.LH_inv_T                                     # (n, k) whitened points
        e = X @ self.Wc - 0.5 * self.zc2                           # -d2/2 up to a row constant
        top = e.max(axis=1, keepdims=True)
        e -= top
        lk = (self.log_kern0 - 0.5 * np.einsum("nk,nk->n", Zx, Zx) + top[:, 0]
              + np.log(np.exp(e, out=e).sum(axis=1)))
        r = (X - self.mu) @ self.Lt_inv_T
        lt = self.log_t0 - 0.5 * (self.df + self.k) * np.log1p(np.einsum("nk,nk->n", r, r) / self.df)
        return np.logaddexp(math.log1p(-self.w) + lk, math.log(self.w) + lt)

    def __call__(self, coords: np.ndarray, random) -> tuple[np.ndarray, np.ndarray]:
        """Proposals for every walker and ``log q(old) - log q(new)`` (emcee's MHMove)."""
        n, k = coords.shape
        z = random.randn(n, k)
        broad = random.rand(n) < self.w
        idx = random.randint(len(self.centres), size=n)
        u = random.chisquare(self.df, size=n) / self.df
        q = np.where(broad[:, None], self.mu + (z / np.sqrt(u)[:, None]) @ self.Lt.T,
                     self.centres[idx] + z @ self.LH.T)
        old = self._known_log_q(coords)
        if old is None:
            both = self.log_q(np.vstack([coords, q]))           # one call: old and new
            old, new = both[:n], both[n:]
        else:
            new = self.log_q(q)
        self._last = (np.array(coords), q.copy(), old, new)
        return q, old - new

    def _known_log_q(self, coords: np.ndarray) -> np.ndarray | None:
        """``log q`` of the walkers when each is where the last call left it (its proposal
        accepted or rejected: the usual case between two of these moves), else None."""
        if self._last is None or self._last[0].shape != coords.shape:
            return None
        before, proposed, log_before, log_proposed = self._last
        accepted = np.all(coords == proposed, axis=1)
        if not np.all(accepted | np.all(coords == before, axis=1)):
            return None
        return np.where(accepted, log_proposed, log_before)



@dataclass(frozen=True)
class AdaptiveMoves:
    """The adaptive scheme of ``moves="auto"``: staged, only the last stage kept.

    Adaptation: ensemble moves (:func:`ensemble_independence_move` + differential
    evolution) for the first half of ``adapt_steps``; a :class:`MixtureProposal` fitted to
    their second half drives a pilot stage, frozen; it is refitted to all of that and
    frozen again for the next stage. A stage whose ``max(tau)`` exceeds ``readapt_tau`` at
    a convergence check is replaced (at most ``max_readapt`` times in a run) by a new stage
    with the proposal refitted to everything so far. Within a stage nothing adapts (the
    kernel of :func:`frozen_moves` keeps the posterior invariant), so the kept stage is an
    ordinary MCMC chain.

    Parameters
    ----------
    adapt_steps : int
        Steps of adaptation before the first stage with a frozen proposal (at most half
        the step budget, at least 4).
    max_readapt : int
        Largest number of replaced stages in a run.
    readapt_tau : float
        A stage with ``max(tau)`` above this at a check is replaced.
    max_dim : int
        Beyond this sampled dimension ``"auto"`` runs the ``"ensemble"`` moves instead.

    Examples
    --------
    >>> AdaptiveMoves(max_readapt=0).applies(3), AdaptiveMoves().applies(8)
    (True, False)
    """

    adapt_steps: int = 100
    max_readapt: int = 1
    readapt_tau: float = 6.0
    max_dim: int = 6

    def applies(self, ndim: int) -> bool:
        """Whether the scheme runs for ``ndim`` sampled coordinates.

        Parameters
        ----------
        ndim : int

        Returns
        -------
        bool
        """
        return ndim <= self.max_dim

    def adapt(self, run, max_steps: int, rng: np.random.Generator) -> tuple[int, np.ndarray]:
        """Run the adaptation on ``run`` (a :class:`~swarmfit.chain.ChainRun`): ensemble
        moves for the first half, a proposal fitted to their second half; a pilot stage
        with it frozen, a refit on all of that (the pilot's frozen proposal reaches regions
        the ensemble moves had not yet), frozen for the kept chain.

        Parameters
        ----------
        run : ChainRun
        max_steps : int
            The run's step budget (the adaptation takes at most half).
        rng : Generator
            Draws the proposal's kernel centres.

        Returns
        -------
        stage_start : int
            First step of the kept stage (0 when the time budget ran out on the way: the
            chain so far is the stage).
        fit_points : ndarray
            The points the proposal was fitted to.
        """
        n_steps = max(min(self.adapt_steps, max_steps // 2), 4)
        first = n_steps // 2
        run.new_sampler(named_moves("ensemble"))
        run.advance(first)
        fit_points = run.chain()[first // 2:].reshape(-1, run.ndim)
        if run.out_of_budget:
            return 0, fit_points
        run.new_sampler(frozen_moves(MixtureProposal(fit_points, rng)))
        run.advance(n_steps - first)
        if run.out_of_budget:
            return 0, fit_points
        fit_points = np.concatenate([fit_points, run.chain()[first:].reshape(-1, run.ndim)])
        run.new_sampler(frozen_moves(MixtureProposal(fit_points, rng)))
        return run.n_done, fit_points

    def refit(self, run, fit_points: np.ndarray, burn: int, rng: np.random.Generator) -> np.ndarray:
        """Start a new stage whose frozen proposal is refitted to ``fit_points`` and the
        chain after ``burn`` (the old proposal missed part of the posterior: sticky walkers).

        Parameters
        ----------
        run : ChainRun
        fit_points : ndarray
            The points the current proposal was fitted to.
        burn : int
            First step of the current stage's chain after its burn-in.
        rng : Generator

        Returns
        -------
        ndarray
            The points the new proposal was fitted to.
        """
        fit_points = np.concatenate([fit_points, run.chain()[burn:].reshape(-1, run.ndim)])
        run.new_sampler(frozen_moves(MixtureProposal(fit_points, rng)))
        return fit_points
