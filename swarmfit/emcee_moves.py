"""emcee move classes of the posterior sampler: :class:`EnsembleIndependenceMove`.

This module imports emcee at the top (about a second): :mod:`swarmfit.moves` imports it
only when a chain is run, so importing swarmfit stays light.

Examples
--------
>>> from swarmfit.emcee_moves import EnsembleIndependenceMove
>>> EnsembleIndependenceMove(df=4.0).df
4.0
"""
from __future__ import annotations

import numpy as np
from emcee.moves import RedBlueMove

__all__ = ["EnsembleIndependenceMove"]


class EnsembleIndependenceMove(RedBlueMove):
    """Independence Metropolis-Hastings proposal fitted to the complementary ensemble.

    Each walker of one half proposes a point from a multivariate Student-t (``df``
    degrees of freedom) with the mean and ``scale^2`` times the covariance of the
    *other* half, accepted with the Hastings factor ``log q(old) - log q(new)``. The
    proposal depends only on the complementary half, which is fixed while this half
    moves, so the red-blue update keeps the posterior invariant (the same argument as
    emcee's ``KDEMove``; Foreman-Mackey et al. 2013, Sect. 3). On a near-Gaussian
    posterior it gives autocorrelation times of a few steps; mixed with the
    differential-evolution move it stays robust when the posterior is not Gaussian.

    Parameters
    ----------
    scale : float
        Spread of the proposal relative to the other half's covariance.
    df : float
        Degrees of freedom of the Student-t.
    **kwargs
        Passed to :class:`emcee.moves.RedBlueMove`.

    Examples
    --------
    >>> move = EnsembleIndependenceMove(scale=1.1)
    >>> move.scale, move.df
    (1.1, 6.0)
    """

    def __init__(self, scale: float = 1.3, df: float = 6.0, **kwargs):
        self.scale = float(scale)
        self.df = float(df)
        super().__init__(**kwargs)

    def get_proposal(self, s, c, random):
        """Proposals for the walkers ``s`` from the Student-t fitted to the other half ``c``.

        Parameters
        ----------
        s : ndarray, shape (n, k)
            The walkers that move.
        c : list of ndarray
            The complementary half (fixed while ``s`` moves).
        random : numpy.random.RandomState
            emcee's random state.

        Returns
        -------
        proposals : ndarray, shape (n, k)
        log_factors : ndarray, shape (n,)
            ``log q(old) - log q(new)`` (minus infinity where the other half is degenerate).
        """
        c = np.concatenate(c, axis=0)
        ns, ndim = s.shape
        mu = c.mean(axis=0)
        C = np.atleast_2d(np.cov(c, rowvar=False)) * self.scale ** 2
        C = C + np.diag(1e-12 * np.maximum(np.abs(np.diag(C)), 1e-300))
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            return s.copy(), np.full(ns, -np.inf)  # degenerate half: propose nothing
        z = random.randn(ns, ndim)
        u = random.chisquare(self.df, size=ns) / self.df
        q = mu + (z / np.sqrt(u)[:, None]) @ L.T

        def logq(x):
            r = np.linalg.solve(L, (x - mu).T)
            return -0.5 * (self.df + ndim) * np.log1p((r * r).sum(axis=0) / self.df)

        return q, logq(s) - logq(q)
