"""The swarms of Darwinian PSO and their operations: a collection of swarms as flat
arrays with segment offsets, particle spawning and killing, swarm rewards and punishments,
deletion and spawning of swarms (golf paper, Sect. 5.2; Tillett et al. 2005). Used by
:mod:`swarmfit.optimisers.dpso`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import UserInputError

__all__ = ["COUNTER_FORMS", "Swarm", "Collection", "new_swarm", "stack_swarms", "append_swarms", "counter_reset",
           "update_bests", "spawn_particles", "kill_worst", "reward_or_punish", "delete_failed_swarms",
           "spawning_swarms", "spawn_swarm", "spawn_children"]


COUNTER_FORMS = ("tillett", "printed")


# ------------------------------------------------------------------ states
@dataclass(frozen=True)
class Swarm:
    """One swarm on its own (to build a :class:`Collection` and to inspect one).

    Attributes
    ----------
    X, V : ndarray, shape (n, d)
        Positions and velocities.
    P : ndarray, shape (n, d)
        Personal bests; ``Pf`` their values (``inf`` for a particle never evaluated).
    best_x, best_f
        The swarm's best point and value (``inf`` before its first evaluation).
    counter : float
        Stagnancy counter SSc (generations without a new swarm best, reset by eq. (3)).
    n_kill : int
        Particles deleted since the swarm last improved (eq. (3)'s N_kill).
    ever_killed : bool
        Whether the swarm ever lost a particle (such swarms may not spawn swarms).
    """

    X: np.ndarray
    V: np.ndarray
    P: np.ndarray
    Pf: np.ndarray
    best_x: np.ndarray
    best_f: float
    counter: float = 0.0
    n_kill: int = 0
    ever_killed: bool = False

    @property
    def size(self) -> int:
        return int(self.X.shape[0])


@dataclass(frozen=True)
class Collection:
    """All swarms: particles stacked swarm after swarm, plus one entry per swarm.

    Attributes
    ----------
    X, V, P : ndarray, shape (N, d)
        Positions, velocities, personal bests of all particles (swarm 0's first).
    Pf : ndarray, shape (N,)
        Personal-best values.
    sizes : ndarray of int, shape (S,)
        Particles per swarm.
    best_x : ndarray, shape (S, d); best_f : ndarray, shape (S,)
        Each swarm's best.
    counter, n_kill, ever_killed : ndarray, shape (S,)
        As in :class:`Swarm`.
    """

    X: np.ndarray
    V: np.ndarray
    P: np.ndarray
    Pf: np.ndarray
    sizes: np.ndarray
    best_x: np.ndarray
    best_f: np.ndarray
    counter: np.ndarray
    n_kill: np.ndarray
    ever_killed: np.ndarray

    @property
    def n_swarms(self) -> int:
        return int(self.sizes.size)

    @property
    def n_particles(self) -> int:
        return int(self.X.shape[0])

    @property
    def starts(self) -> np.ndarray:
        """Row of each swarm's first particle."""
        return np.cumsum(self.sizes) - self.sizes

    def swarm(self, i: int) -> Swarm:
        """Swarm ``i`` on its own (copies).

        Parameters
        ----------
        i : int

        Returns
        -------
        Swarm
        """
        a = int(self.starts[i])
        rows = slice(a, a + int(self.sizes[i]))
        return Swarm(X=self.X[rows].copy(), V=self.V[rows].copy(), P=self.P[rows].copy(),
                     Pf=self.Pf[rows].copy(), best_x=self.best_x[i].copy(),
                     best_f=float(self.best_f[i]), counter=float(self.counter[i]),
                     n_kill=int(self.n_kill[i]), ever_killed=bool(self.ever_killed[i]))

    def swarms(self) -> list[Swarm]:
        """Swarms.

        Returns
        -------
        list[Swarm]
        """
        return [self.swarm(i) for i in range(self.n_swarms)]

    def with_(self, **changes) -> "Collection":
        """A copy with some fields changed (cheaper than :func:`dataclasses.replace`).

        Parameters
        ----------
        **changes
            Field names and their new values.

        Returns
        -------
        'Collection'
        """
        new = object.__new__(Collection)
        new.__dict__.update(self.__dict__)
        new.__dict__.update(changes)
        return new


def new_swarm(n: int, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator) -> Swarm:
    """A swarm of ``n`` random particles (uniform in the bounds, zero velocity, not evaluated).

    Parameters
    ----------
    n : int
        Number of points.
    lo : np.ndarray
    hi : np.ndarray
    rng : np.random.Generator
        The run's randomness.

    Returns
    -------
    Swarm

    Examples
    --------
    >>> s = new_swarm(4, np.zeros(2), np.ones(2), np.random.default_rng(0))
    >>> s.size, s.best_f, bool(np.all(s.V == 0))
    (4, inf, True)
    """
    X = lo + (hi - lo) * rng.random((n, lo.size))
    return Swarm(X=X, V=np.zeros_like(X), P=X.copy(), Pf=np.full(n, np.inf),
                 best_x=X[0].copy(), best_f=np.inf)


def stack_swarms(swarms: list[Swarm]) -> Collection:
    """Stack swarms into a :class:`Collection` (at least one swarm).

    Parameters
    ----------
    swarms : list[Swarm]

    Returns
    -------
    Collection

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> c = stack_swarms([new_swarm(3, np.zeros(2), np.ones(2), rng) for _ in range(2)])
    >>> c.n_swarms, c.n_particles, c.sizes.tolist()
    (2, 6, [3, 3])
    """
    return Collection(
        X=np.concatenate([s.X for s in swarms]), V=np.concatenate([s.V for s in swarms]),
        P=np.concatenate([s.P for s in swarms]), Pf=np.concatenate([s.Pf for s in swarms]),
        sizes=np.array([s.size for s in swarms], dtype=np.int64),
        best_x=np.stack([np.asarray(s.best_x, dtype=float) for s in swarms]),
        best_f=np.array([s.best_f for s in swarms], dtype=float),
        counter=np.array([s.counter for s in swarms], dtype=float),
        n_kill=np.array([s.n_kill for s in swarms], dtype=np.int64),
        ever_killed=np.array([s.ever_killed for s in swarms], dtype=bool))


def append_swarms(col: Collection, swarms: list[Swarm]) -> Collection:
    """The collection with ``swarms`` added at the end.

    Parameters
    ----------
    col : Collection
        The swarms.
    swarms : list[Swarm]

    Returns
    -------
    Collection
    """
    if not swarms:
        return col
    extra = stack_swarms(swarms)
    return Collection(**{k: np.concatenate([getattr(col, k), getattr(extra, k)])
                         for k in col.__dataclass_fields__})


def _segment_pick(values: np.ndarray, col: Collection, best: str) -> np.ndarray:
    """Row of the first minimum (``best="min"``) or maximum of ``values`` in each swarm.

    Empty swarms get ``-1``.
    """
    out = np.full(col.n_swarms, -1, dtype=np.int64)
    ok = col.sizes > 0
    if not ok.any():
        return out
    starts = col.starts[ok]
    reduce = np.minimum if best == "min" else np.maximum
    extreme = reduce.reduceat(values, starts)
    owner = np.repeat(np.arange(col.n_swarms), col.sizes)
    full = np.empty(col.n_swarms)
    full[ok] = extreme
    rows = np.arange(values.size)
    cand = np.where(values == full[owner], rows, values.size)
    out[ok] = np.minimum.reduceat(cand, starts)
    return out


# ------------------------------------------------------------------- rules
def counter_reset(n_kill, ssc_max: float, form: str = "tillett"):
    """Stagnancy counter after the ``n_kill``-th deletion (golf paper eq. (3)).

    ``"tillett"``: ``SSc_max * (1 - 1/(N_kill + 1))`` -- the multiplicative form used in
    this implementation by default. The golf paper prints ``SSc_max - 1/(N_kill + 1)``,
    which with the paper's integer threshold (5) resets to 4.5, 4.67, ... so the swarm is
    punished again after a single further stagnant step whatever N_kill is: the reset
    would not depend meaningfully on N_kill. The multiplicative form gives the
    behaviour both texts describe ("reset to a value approaching the threshold" as more
    particles are deleted: 2.5, 3.33, 3.75, ... for SSc_max = 5), so a swarm gets more
    time after its first loss and less after each further one. ``"printed"`` selects the
    paper's printed form. Works on scalars and arrays.

    Parameters
    ----------
    n_kill : int
    ssc_max : float
    form : str

    Returns
    -------
    object

    Examples
    --------
    >>> [round(counter_reset(k, 5), 3) for k in (1, 2, 3)]
    [2.5, 3.333, 3.75]
    >>> counter_reset(1, 5, "printed")
    4.5
    """
    n = np.asarray(n_kill, dtype=float)
    if form == "tillett":
        out = float(ssc_max) * (1.0 - 1.0 / (n + 1.0))
    elif form == "printed":
        out = float(ssc_max) - 1.0 / (n + 1.0)
    else:
        raise UserInputError(f"options.counter_reset: expected one of {', '.join(COUNTER_FORMS)}, "
                             f"got {form!r}")
    return float(out) if out.ndim == 0 else out


def update_bests(col: Collection, F: np.ndarray) -> tuple[Collection, np.ndarray, np.ndarray]:
    """Personal and swarm bests after evaluating every particle at ``col.X`` (values ``F``).

    Returns ``(collection, improved, fresh)``: ``improved[i]`` when swarm ``i`` found a
    new swarm best ("the swarm got better"), ``fresh[i]`` when this was swarm ``i``'s first
    evaluation (its best was ``inf``; a first evaluation is no merit, so ``improved`` is
    false for fresh swarms).

    Parameters
    ----------
    col : Collection
        The swarms.
    F : np.ndarray

    Returns
    -------
    tuple[Collection, np.ndarray, np.ndarray]

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> c = stack_swarms([new_swarm(2, np.zeros(1), np.ones(1), rng) for _ in range(2)])
    >>> c, improved, fresh = update_bests(c, np.array([3.0, 1.0, 2.0, 5.0]))
    >>> c.best_f.tolist(), improved.tolist(), fresh.tolist()
    ([1.0, 2.0], [False, False], [True, True])
    >>> c, improved, _ = update_bests(c, np.array([0.5, 9.0, 9.0, 9.0]))
    >>> c.best_f.tolist(), improved.tolist()
    ([0.5, 2.0], [True, False])
    """
    better = F < col.Pf
    P = np.where(better[:, None], col.X, col.P)
    Pf = np.where(better, F, col.Pf)
    fresh = ~np.isfinite(col.best_f)
    rows = _segment_pick(Pf, col, "min")
    seg_best = np.where(rows >= 0, Pf[np.maximum(rows, 0)], np.inf)
    new_best = seg_best < col.best_f
    best_x = np.where(new_best[:, None], P[np.maximum(rows, 0)], col.best_x)
    best_f = np.where(new_best, seg_best, col.best_f)
    return col.with_(P=P, Pf=Pf, best_x=best_x, best_f=best_f), new_best & ~fresh, fresh


def spawn_particles(col: Collection, which: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    rng: np.random.Generator, max_particles: int) -> tuple[Collection, np.ndarray]:
    """Reward: one new random particle for each swarm in ``which`` below ``max_particles``.

    The new particle is uniform in the bounds with zero velocity and no personal best yet
    (``Pf = inf``); it is added at the end of its swarm and evaluated with the rest of the
    collection at the next generation. Returns the collection and the mask of swarms that
    grew.

    Parameters
    ----------
    col : Collection
        The swarms.
    which : np.ndarray
    lo : np.ndarray
    hi : np.ndarray
    rng : np.random.Generator
        The run's randomness.
    max_particles : int

    Returns
    -------
    tuple[Collection, np.ndarray]

    Examples
    --------
    >>> rng = np.random.default_rng(0); lo, hi = np.zeros(2), np.ones(2)
    >>> c = stack_swarms([new_swarm(3, lo, hi, rng), new_swarm(4, lo, hi, rng)])
    >>> c2, grew = spawn_particles(c, np.array([True, True]), lo, hi, rng, max_particles=4)
    >>> c2.sizes.tolist(), grew.tolist()
    ([4, 4], [True, False])
    """
    grow = np.asarray(which, dtype=bool) & (col.sizes < max_particles)
    k = int(grow.sum())
    if k == 0:
        return col, grow
    at = (col.starts + col.sizes)[grow]
    Xn = lo + (hi - lo) * rng.random((k, lo.size))
    return col.with_(X=np.insert(col.X, at, Xn, axis=0),
                     V=np.insert(col.V, at, np.zeros_like(Xn), axis=0),
                     P=np.insert(col.P, at, Xn, axis=0),
                     Pf=np.insert(col.Pf, at, np.full(k, np.inf)),
                     sizes=col.sizes + grow), grow


def kill_worst(col: Collection, which: np.ndarray, ssc_max: float,
               form: str = "tillett") -> Collection:
    """Punishment: each swarm in ``which`` loses its worst particle; counter reset by eq. (3).

    The worst particle is the one with the worst personal best (the first of ties;
    never-evaluated particles, ``Pf = inf``, count as worst). ``n_kill`` grows by one,
    ``ever_killed`` becomes true and the counter is set to :func:`counter_reset`
    (``n_kill``).

    Parameters
    ----------
    col : Collection
        The swarms.
    which : np.ndarray
    ssc_max : float
    form : str

    Returns
    -------
    Collection

    Examples
    --------
    >>> s = Swarm(X=np.zeros((3, 1)), V=np.zeros((3, 1)), P=np.zeros((3, 1)),
    ...           Pf=np.array([1.0, 3.0, 2.0]), best_x=np.zeros(1), best_f=1.0, counter=5.0)
    >>> k = kill_worst(stack_swarms([s]), np.array([True]), 5)
    >>> k.Pf.tolist(), k.n_kill.tolist(), k.counter.tolist(), k.ever_killed.tolist()
    ([1.0, 2.0], [1], [2.5], [True])
    """
    which = np.asarray(which, dtype=bool) & (col.sizes > 0)
    if not which.any():
        return col
    worst = _segment_pick(col.Pf, col, "max")[which]
    keep = np.ones(col.n_particles, dtype=bool)
    keep[worst] = False
    n_kill = col.n_kill + which
    counter = np.where(which, counter_reset(n_kill, ssc_max, form), col.counter)
    return col.with_(X=col.X[keep], V=col.V[keep], P=col.P[keep], Pf=col.Pf[keep],
                     sizes=col.sizes - which, n_kill=n_kill, counter=counter,
                     ever_killed=col.ever_killed | which)


def reward_or_punish(col: Collection, improved: np.ndarray, skip: np.ndarray | None = None, *,
                     lo, hi, rng, max_particles: int, ssc_max: float,
                     form: str = "tillett") -> tuple[Collection, int, int]:
    """The swarm-level rule of one generation (golf paper section 5.2, Algorithm 2).

    * improved: spawn a particle (:func:`spawn_particles`, below ``max_particles``) and
      extend the swarm's life: counter = 0 and n_kill = 0 (the stagnant period is over);
    * not improved: counter += 1; once it reaches ``ssc_max``, delete the worst particle
      (:func:`kill_worst`, counter reset by eq. (3)).

    Swarms in ``skip`` (their first evaluation) are left alone. Returns the collection and
    the numbers of particles spawned and killed.

    Parameters
    ----------
    col : Collection
        The swarms.
    improved : np.ndarray
    skip : np.ndarray | None
    lo : ndarray, shape (d,)
    hi : ndarray, shape (d,)
    rng : numpy.random.Generator
        The run's randomness.
    max_particles : int
    ssc_max : float
    form : str

    Returns
    -------
    tuple[Collection, int, int]

    Examples
    --------
    >>> rng = np.random.default_rng(0); lo, hi = np.zeros(1), np.ones(1)
    >>> s = Swarm(X=np.zeros((3, 1)), V=np.zeros((3, 1)), P=np.zeros((3, 1)),
    ...           Pf=np.array([1.0, 2.0, 3.0]), best_x=np.zeros(1), best_f=1.0, counter=4.0)
    >>> c, spawned, killed = reward_or_punish(stack_swarms([s, s]), np.array([True, False]),
    ...                                       lo=lo, hi=hi, rng=rng, max_particles=10, ssc_max=5)
    >>> c.sizes.tolist(), c.counter.tolist(), spawned, killed
    ([4, 2], [0.0, 2.5], 1, 1)
    """
    improved = np.asarray(improved, dtype=bool)
    active = np.ones(col.n_swarms, dtype=bool) if skip is None else ~np.asarray(skip, dtype=bool)
    reward = improved & active
    stale = ~improved & active
    col, grew = spawn_particles(col, reward, lo, hi, rng, max_particles)
    counter = np.where(reward, 0.0, col.counter + stale)
    col = col.with_(counter=counter, n_kill=np.where(reward, 0, col.n_kill))
    punish = stale & (counter >= ssc_max)
    col = kill_worst(col, punish, ssc_max, form)
    return col, int(grew.sum()), int(punish.sum())


def delete_failed_swarms(col: Collection, min_particles: int, min_swarms: int, n_init: int,
                         lo, hi, rng) -> tuple[Collection, int, int]:
    """Delete swarms with fewer than ``min_particles`` particles (golf paper section 5.2).

    Failed swarms are deleted in order while at least ``min_swarms`` swarms remain; a
    failed swarm whose deletion would leave fewer becomes a restart instead: it is
    replaced by a fresh random swarm of ``n_init`` particles (the collection's best point
    is kept by the evaluator, so nothing is lost).

    Returns ``(collection, n_deleted, n_restarted)``.

    Parameters
    ----------
    col : Collection
        The swarms.
    min_particles : int
    min_swarms : int
    n_init : int
    lo : ndarray, shape (d,)
    hi : ndarray, shape (d,)
    rng : numpy.random.Generator
        The run's randomness.

    Returns
    -------
    tuple[Collection, int, int]

    Examples
    --------
    >>> rng = np.random.default_rng(0); lo, hi = np.zeros(1), np.ones(1)
    >>> c = stack_swarms([new_swarm(2, lo, hi, rng), new_swarm(5, lo, hi, rng)])
    >>> out, deleted, restarted = delete_failed_swarms(c, 3, 1, 4, lo, hi, rng)
    >>> out.sizes.tolist(), deleted, restarted
    ([5], 1, 0)
    """
    failed = np.flatnonzero(col.sizes < min_particles)
    if failed.size == 0:
        return col, 0, 0
    can_delete = max(0, col.n_swarms - int(min_swarms))
    delete, restart = failed[:can_delete], failed[can_delete:]
    keep = np.ones(col.n_swarms, dtype=bool)
    keep[delete] = False
    if restart.size:
        swarms = [new_swarm(n_init, lo, hi, rng) if i in set(restart.tolist()) else col.swarm(i)
                  for i in np.flatnonzero(keep)]
        return stack_swarms(swarms), int(delete.size), int(restart.size)
    rows = np.repeat(keep, col.sizes)
    return col.with_(X=col.X[rows], V=col.V[rows], P=col.P[rows], Pf=col.Pf[rows],
                     sizes=col.sizes[keep], best_x=col.best_x[keep], best_f=col.best_f[keep],
                     counter=col.counter[keep], n_kill=col.n_kill[keep],
                     ever_killed=col.ever_killed[keep]), int(delete.size), 0


def spawning_swarms(col: Collection, improved: np.ndarray, max_swarms: int,
                    rng: np.random.Generator) -> np.ndarray:
    """Swarms that spawn a child this generation (golf paper section 5.2).

    Candidates: swarms that improved this generation and never lost a particle. Each
    spawns with probability ``p = f / NS`` with ``f ~ U[0, 1]`` and ``NS`` the number of
    swarms at the start of spawning: we draw ``f`` and a second uniform ``u`` per candidate
    and spawn when ``u < f / NS`` (an overall chance of ``1 / (2 NS)``). At most
    ``max_swarms - NS`` children (the first candidates win). Draws no random numbers when
    there is no candidate or no room.

    Parameters
    ----------
    col : Collection
        The swarms.
    improved : np.ndarray
    max_swarms : int
    rng : np.random.Generator
        The run's randomness.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> c = stack_swarms([new_swarm(2, np.zeros(1), np.ones(1), rng) for _ in range(3)])
    >>> spawning_swarms(c.with_(ever_killed=np.array([True] * 3)), np.ones(3, bool), 10, rng).tolist()
    []
    """
    ns = col.n_swarms
    room = int(max_swarms) - ns
    cand = np.flatnonzero(np.asarray(improved, dtype=bool) & ~col.ever_killed)
    if room <= 0 or cand.size == 0:
        return np.empty(0, dtype=np.int64)
    f, u = rng.random((2, cand.size))
    return cand[u < f / ns][:room]


def spawn_swarm(col: Collection, parent: int, other: int | None, n_init: int, max_particles: int,
                lo, hi, rng: np.random.Generator) -> Swarm:
    """A child swarm (golf paper section 5.2): half the parent's particles, half another's.

    ``size // 2`` particles picked at random (without replacement) from the parent swarm
    and ``size // 2`` from the ``other`` swarm (``None`` when there is none), copied with
    their velocities and personal bests; then random particles are added until the child
    has ``n_init`` particles, and it is cut to ``max_particles``. The collection is
    unchanged (add the child with :func:`append_swarms`). The child starts with counter 0,
    ``n_kill = 0`` and ``ever_killed = False``; its best is the best copied personal best.

    Parameters
    ----------
    col : Collection
        The swarms.
    parent : int
    other : int | None
    n_init : int
    max_particles : int
    lo : ndarray, shape (d,)
    hi : ndarray, shape (d,)
    rng : np.random.Generator
        The run's randomness.

    Returns
    -------
    Swarm

    Examples
    --------
    >>> rng = np.random.default_rng(0); lo, hi = np.zeros(1), np.ones(1)
    >>> c = stack_swarms([new_swarm(6, lo, hi, rng), new_swarm(4, lo, hi, rng)])
    >>> spawn_swarm(c, 0, 1, 10, 100, lo, hi, rng).size
    10
    """
    starts = col.starts
    picks = []
    for i in (parent, other):
        if i is None:
            continue
        n = int(col.sizes[i])
        if n >= 2:
            picks.append(starts[i] + rng.choice(n, size=n // 2, replace=False))
    rows = np.concatenate(picks) if picks else np.empty(0, dtype=np.int64)
    X, V, P, Pf = col.X[rows], col.V[rows], col.P[rows], col.Pf[rows]
    missing = n_init - rows.size
    if missing > 0:
        Xn = lo + (hi - lo) * rng.random((missing, lo.size))
        X, V = np.concatenate([X, Xn]), np.concatenate([V, np.zeros_like(Xn)])
        P, Pf = np.concatenate([P, Xn]), np.concatenate([Pf, np.full(missing, np.inf)])
    X, V, P, Pf = X[:max_particles], V[:max_particles], P[:max_particles], Pf[:max_particles]
    i = int(np.argmin(Pf))
    return Swarm(X=X, V=V, P=P, Pf=Pf, best_x=P[i].copy(), best_f=float(Pf[i]))


def spawn_children(col: Collection, improved: np.ndarray, n_init: int, max_p: int,
                    max_s: int, lo, hi, rng) -> tuple[Collection, int]:
    """The child swarms of this step: each swarm chosen by :func:`spawning_swarms` spawns one
    (:func:`spawn_swarm`, with a random other swarm as second parent when there is one).

    Parameters
    ----------
    col : Collection
    improved : ndarray of bool, shape (n_swarms,)
        Which swarms improved this step.
    n_init : int
        Particles of a new swarm.
    max_p : int
        Most particles of a swarm.
    max_s : int
        Most swarms.
    lo, hi : ndarray, shape (d,)
        The box.
    rng : numpy.random.Generator

    Returns
    -------
    col : Collection
        With the children appended.
    n_children : int
    """
    children = []
    ns = col.n_swarms
    for parent in spawning_swarms(col, improved, max_s, rng):
        other = None
        if ns > 1:
            j = int(rng.integers(0, ns - 1))
            other = j if j < parent else j + 1
        children.append(spawn_swarm(col, int(parent), other, n_init, max_p, lo, hi, rng))
    return append_swarms(col, children), len(children)
