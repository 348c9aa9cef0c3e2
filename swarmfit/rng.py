"""Seeds: every run owns its generator; nothing touches global random state."""
from __future__ import annotations

import contextlib
import random
from typing import Iterator

import numpy as np

from .errors import UserInputError

__all__ = ["make_rng", "spawn_seeds", "preserve_global_random_state"]

SeedLike = "int | np.random.Generator | None"


def make_rng(seed: int | np.random.Generator | None) -> tuple[int, np.random.Generator]:
    """Return ``(seed_int, generator)``.

    With ``None`` a fresh integer seed is drawn from OS entropy and returned, so the
    run can be repeated from its ``Result.seed``. A ``Generator`` is used as it is, and
    the integer returned with it is drawn from it: an integer for seeding sub-tasks, not
    one that rebuilds the generator (:func:`swarmfit.minimize` records None then).

    Parameters
    ----------
    seed : int, Generator or None

    Returns
    -------
    seed_int : int
    generator : numpy.random.Generator

    Examples
    --------
    >>> s, g = make_rng(42)
    >>> s, float(g.random()) == float(np.random.default_rng(42).random())
    (42, True)
    """
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63 - 1)), seed
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(2, dtype=np.uint64)[0] >> np.uint64(1))
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserInputError(f"seed: expected a non-negative integer or a numpy Generator, got {seed!r}")
    return int(seed), np.random.default_rng(int(seed))


def spawn_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent integer seeds derived from ``seed`` (stable across versions).

    Parameters
    ----------
    seed : int
    n : int

    Returns
    -------
    list of int

    Examples
    --------
    >>> spawn_seeds(1, 3) == spawn_seeds(1, 3)
    True
    """
    ss = np.random.SeedSequence(int(seed))
    return [int(s.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)) for s in ss.spawn(n)]


@contextlib.contextmanager
def preserve_global_random_state() -> Iterator[None]:
    """Restore numpy's and Python's global random state on exit.

    For libraries (pycma, nlopt's Python helpers) that seed or draw from global state.

    Yields
    ------
    None
        Inside the block the global states may change; they are restored on exit.
    """
    np_state = np.random.get_state()
    py_state = random.getstate()
    try:
        yield
    finally:
        np.random.set_state(np_state)
        random.setstate(py_state)
