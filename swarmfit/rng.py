"""Seeds: every run owns its generator; nothing touches global random state."""
from __future__ import annotations

import contextlib
import random
from typing import Iterator, Optional, Union

import numpy as np

from .errors import UserInputError

__all__ = ["make_rng", "seed_or_rng", "integer_repeats", "spawn_seeds", "child_seed", "child_seeds", "legacy_seed",
           "preserve_global_random_state", "RandomSource"]

SeedLike = "int | np.random.Generator | None"
#: what ``seed=`` and ``rng=`` take: an int, a Generator, a SeedSequence or None
RandomSource = Optional[Union[int, np.random.Generator, np.random.SeedSequence]]

# The first word of a named child's spawn key: a numpy SeedSequence spawn key of two words or more
# never equals the one-word keys ``(i,)`` of :func:`spawn_seeds`' children, so a named child is never
# one of the numbered ones.
_NAMED_CHILD = 0x6E616D65  # "name" in ASCII
_LEGACY_SEED_SPAN = 2**32


def make_rng(seed: RandomSource) -> tuple[int, np.random.Generator]:
    """Return ``(seed_int, generator)``.

    With ``None`` a fresh integer seed is drawn from OS entropy and returned, so the
    run can be repeated from its ``Result.seed``. A ``Generator`` is used as it is, and
    the integer returned with it is drawn from it: an integer for seeding sub-tasks, not
    one that rebuilds the generator (:func:`swarmfit.minimize` records None then). A
    ``SeedSequence`` builds the generator (``numpy.random.default_rng(sequence)``); one made
    from an integer alone (no spawn key) is that integer's generator, and the integer is returned.

    Parameters
    ----------
    seed : int, Generator, SeedSequence or None

    Returns
    -------
    seed_int : int
    generator : numpy.random.Generator

    Examples
    --------
    >>> s, g = make_rng(42)
    >>> s, float(g.random()) == float(np.random.default_rng(42).random())
    (42, True)
    >>> make_rng(np.random.SeedSequence(42))[0]
    42
    """
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63 - 1)), seed
    if isinstance(seed, np.random.SeedSequence):
        if _plain_integer_sequence(seed):
            return int(seed.entropy), np.random.default_rng(int(seed.entropy))
        return _seed_of(seed), np.random.default_rng(seed)
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(2, dtype=np.uint64)[0] >> np.uint64(1))
    if isinstance(seed, (bool, float)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserInputError(f"seed: expected a non-negative integer, a numpy Generator or SeedSequence, "
                             f"got {seed!r}")
    return int(seed), np.random.default_rng(int(seed))


def _plain_integer_sequence(sequence: np.random.SeedSequence) -> bool:
    """Whether ``sequence`` is ``SeedSequence(n)`` for a non-negative integer ``n`` (no spawn key)."""
    entropy = sequence.entropy
    return (isinstance(entropy, (int, np.integer)) and entropy >= 0 and not sequence.spawn_key
            and sequence.pool_size == 4)


def integer_repeats(seed: RandomSource) -> bool:
    """Whether the integer :func:`make_rng` returns for ``seed`` rebuilds the same generator (an
    int, None, or a ``SeedSequence(n)``; not a Generator or a spawned SeedSequence), so that a
    result may record it as its seed.

    Parameters
    ----------
    seed : int, Generator, SeedSequence or None

    Returns
    -------
    bool

    Examples
    --------
    >>> integer_repeats(3), integer_repeats(np.random.default_rng(3)), integer_repeats(np.random.SeedSequence(3))
    (True, False, True)
    """
    if isinstance(seed, np.random.Generator):
        return False
    if isinstance(seed, np.random.SeedSequence):
        return _plain_integer_sequence(seed)
    return True


def seed_or_rng(seed: RandomSource, rng: RandomSource) -> RandomSource:
    """The one source of randomness given as ``seed=`` or ``rng=`` (scikit-image's and SciPy's
    newer name); both at once is an error.

    Parameters
    ----------
    seed : int, Generator, SeedSequence or None
    rng : int, Generator, SeedSequence or None

    Returns
    -------
    int, Generator, SeedSequence or None
        Whichever was given (``seed=s`` and ``rng=s`` give the same numbers).

    Examples
    --------
    >>> seed_or_rng(None, 3), seed_or_rng(3, None)
    (3, 3)
    """
    if seed is not None and rng is not None:
        raise UserInputError("rng: give seed= or rng=, not both")
    return rng if rng is not None else seed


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
    return [_seed_of(s) for s in ss.spawn(n)]


def _seed_of(sequence: np.random.SeedSequence) -> int:
    """A non-negative 63-bit integer seed from a SeedSequence's first 64-bit word."""
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def child_seed(seed: int, name: str) -> int:
    """The seed of ``seed``'s child called ``name``: how every derived seed is made.

    A numpy ``SeedSequence`` of ``seed`` with the spawn key ``(tag, *name.encode("utf-8"))``:
    independent of the parent's own numbers, of every other name and of
    :func:`spawn_seeds`' numbered children, the same on every executor, platform and
    call. Never add to a seed (``seed + 1`` is the next user's seed ``1``): name the child.

    Parameters
    ----------
    seed : int
        The parent seed (non-negative).
    name : str
        What the child seeds, e.g. ``"held-out recording"`` (non-empty).

    Returns
    -------
    int
        A non-negative 63-bit seed.

    Examples
    --------
    >>> child_seed(0, "held-out recording") == child_seed(0, "held-out recording")
    True
    >>> child_seed(0, "held-out recording") in (0, 1, child_seed(0, "study"))
    False
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"name: expected a non-empty string, got {name!r}")
    key = (_NAMED_CHILD, *name.encode("utf-8"))
    return _seed_of(np.random.SeedSequence(int(seed), spawn_key=key))


def child_seeds(seed: int, name: str, n: int) -> list[int]:
    """``n`` numbered seeds of ``seed``'s child ``name``: ``spawn_seeds(child_seed(seed, name), n)``.

    For a family of runs that share a purpose (one seed per fold, per case, per player).

    Parameters
    ----------
    seed : int
    name : str
    n : int

    Returns
    -------
    list of int

    Examples
    --------
    >>> folds = child_seeds(7, "fold models", 3)
    >>> len(set(folds)), folds == spawn_seeds(child_seed(7, "fold models"), 3)
    (3, True)
    """
    return spawn_seeds(child_seed(seed, name), n)


def legacy_seed(seed: int) -> int:
    """``seed`` reduced to the 32-bit range of the APIs that take no more.

    numpy's legacy ``np.random.seed``, scikit-learn's ``random_state`` and ArviZ take a seed
    below ``2**32``; a seed below it is returned unchanged, a larger one modulo ``2**32``.

    Parameters
    ----------
    seed : int

    Returns
    -------
    int
        In ``[0, 2**32)``.

    Examples
    --------
    >>> legacy_seed(5), legacy_seed(2**32 + 5)
    (5, 5)
    """
    return int(seed) % _LEGACY_SEED_SPAN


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
