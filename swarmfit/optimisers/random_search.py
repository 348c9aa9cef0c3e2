"""Uniform random search: the floor every method must beat, and a test fixture."""
from __future__ import annotations

import numpy as np

from . import merge_options

DEFAULTS = {"batch": 100}


def run(ev, *, rng: np.random.Generator, x0, options, algorithm=None):
    """Draw batches of uniform points inside the bounds until a stop rule fires.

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
    object

    Examples
    --------
    >>> import swarmfit
    >>> swarmfit.minimize(lambda X: (X**2).sum(1), [(-1, 1)], method="random",
    ...                   seed=0, max_evals=50).nfev
    50
    """
    opts = merge_options(DEFAULTS, options, "random")
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    batch = int(opts["batch"])
    if x0 is not None:
        ev(np.asarray(x0, dtype=float)[None, :])
    if ev.max_evals is None and ev.max_time is None and ev.target is None and ev.stagnation is None:
        ev.max_evals = 10_000 * ev.dim  # an unbounded random search would never end
    while True:
        X = lo + (hi - lo) * rng.random((batch, ev.dim))
        F = ev(X)
        ev.set_population(X, F)
        ev.nit += 1
