"""Darwinian particle swarm optimisation (golf paper section 5.2, after Tillett et al. 2005).

A collection of swarms, each an ordinary PSO (golf paper eqs (1)-(2)), with natural
selection: swarms that improve are rewarded (a new particle, a longer life, perhaps a
child swarm) and swarms that stagnate are punished (their worst particle is deleted; a
swarm that falls below the minimum population is deleted).

The whole collection lives in one :class:`Collection`: the particles of all swarms
stacked swarm after swarm (so one evaluator call and one vectorised move serve every
swarm) and one entry per swarm for its best, stagnancy counter and kill count. The
population rules are small pure functions that take a collection and return a new one
(:func:`update_bests`, :func:`spawn_particles`, :func:`kill_worst`, :func:`counter_reset`,
:func:`reward_or_punish`, :func:`delete_failed_swarms`, :func:`spawning_swarms`,
:func:`spawn_swarm`), each vectorised over swarms and each testable on its own with
states built by :func:`stack_swarms` from :class:`Swarm` pieces.

References
----------
Couceiro et al., golf putting detection and estimation: section 5.2 (rules, eq. (3)),
section 6.1 (parameters). J. Tillett, T. M. Rao, F. Sahin, R. Rao, "Darwinian particle
swarm optimization", Proc. 2nd Indian Int. Conf. on Artificial Intelligence, 2005.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import UserInputError
from . import merge_options
from ._swarm import WALLS, check_positive, evaluate_swarm, move, ring_best, velocity_limit
from .dpso_swarms import (
    COUNTER_FORMS,
    Collection,
    Swarm,
    append_swarms,
    counter_reset,
    delete_failed_swarms,
    kill_worst,
    new_swarm,
    reward_or_punish,
    spawn_children,
    spawn_particles,
    spawn_swarm,
    spawning_swarms,
    stack_swarms,
    update_bests,
)
from .pso import run_length

__all__ = ["run", "DEFAULTS", "PRESETS", "Swarm", "Collection", "new_swarm", "stack_swarms",
           "append_swarms", "update_bests", "spawn_particles", "kill_worst", "counter_reset",
           "reward_or_punish", "delete_failed_swarms", "spawning_swarms", "spawn_swarm"]

#: Defaults: the golf paper's section 6.1 DPSO setting.
DEFAULTS: dict[str, Any] = {
    "w": 0.6,                 # inertia
    "rho1": 0.5,              # swarm-best ("global" within the swarm) coefficient
    "rho2": 0.5,              # personal-best coefficient
    "rho3": 0.0,              # ring-neighbourhood coefficient (within each swarm)
    "neighbours": 3,
    "swarms": 10,             # initial number of swarms
    "particles": 20,          # initial particles per swarm
    "min_particles": 15,      # a swarm with fewer is deleted
    "max_particles": 100,     # no particle is spawned beyond this
    "min_swarms": 1,          # never fewer swarms (see the docstring of run)
    "max_swarms": 100,        # no swarm is spawned beyond this
    "stagnancy": 5,           # SSc_max: stagnant generations before a particle is deleted
    "counter_reset": "tillett",  # eq. (3) form: "tillett" SSc_max (1 - 1/(N+1)), or "printed"
    "vmax": 0.5,              # absolute velocity clamp (golf paper: +-0.5)
    "vmax_frac": None,        # or clamp as a fraction of the range
    "walls": "absorb",
    "max_iter": None,         # generations; stop reason "max_iter"
}

#: ``"golf"`` is the default (section 6.1); listed for symmetry with ``"pso"``.
PRESETS: dict[str, dict[str, Any]] = {"golf": {}}


# ---------------------------------------------------------------- checking
def _check(opts: dict[str, Any]) -> None:
    for key in ("w", "rho1", "rho2", "rho3"):
        check_positive(key, opts[key], allow_zero=True)
    for key in ("swarms", "particles", "min_particles", "max_particles", "min_swarms",
                "max_swarms", "neighbours"):
        check_positive(key, opts[key], integer=True)
    check_positive("stagnancy", opts["stagnancy"])
    if opts["max_iter"] is not None:
        check_positive("max_iter", opts["max_iter"], integer=True)
    if not opts["min_particles"] <= opts["particles"] <= opts["max_particles"]:
        raise UserInputError(f"options: need min_particles <= particles <= max_particles, got "
                             f"{opts['min_particles']}, {opts['particles']}, {opts['max_particles']}")
    if not opts["min_swarms"] <= opts["swarms"] <= opts["max_swarms"]:
        raise UserInputError(f"options: need min_swarms <= swarms <= max_swarms, got "
                             f"{opts['min_swarms']}, {opts['swarms']}, {opts['max_swarms']}")
    if opts["walls"] not in WALLS:
        raise UserInputError(f"options.walls: expected one of {', '.join(WALLS)}, got {opts['walls']!r}")
    if opts["counter_reset"] not in COUNTER_FORMS:
        raise UserInputError(f"options.counter_reset: expected one of {', '.join(COUNTER_FORMS)}, "
                             f"got {opts['counter_reset']!r}")


# --------------------------------------------------------------------- run
def run(ev, *, rng: np.random.Generator, x0=None, options=None, algorithm=None) -> str | None:
    """Darwinian PSO (golf paper section 5.2 after Tillett et al. 2005; defaults section 6.1).

    Defaults (section 6.1): w = 0.6, rho1 = rho2 = 0.5, rho3 = 0, 10 initial swarms of 20
    particles, 15 to 100 particles per swarm, 1 to 100 swarms, stagnancy threshold 5,
    velocity clamp +-0.5 (absolute; ``vmax_frac`` gives a fraction of the range instead),
    absorbing walls (``walls`` as for ``"pso"``). ``max_iter`` limits the generations (stop
    reason ``"max_iter"``; 1000 when neither it nor ``max_evals`` is given).

    One generation evaluates every particle of every swarm in one evaluator call, rewards
    improved swarms (a particle, maybe a child swarm), punishes stagnant ones (their worst
    particle; a swarm below ``min_particles`` is deleted or, if it is the last, restarted)
    and moves every particle with its own swarm's best. The steps, and the choices made
    where the papers are silent: ``docs/swarmfit.md`` (Darwinian PSO).

    ``ev.info`` gets ``"n_swarms"`` and ``"n_particles"`` (lists, one entry per generation
    sent to the evaluator: the size of the collection evaluated; when the budget cuts a
    generation short the last entry is that cut generation, so the lists may be one
    longer than ``nit``) and totals ``"particles_spawned"``,
    ``"particles_killed"``, ``"swarms_spawned"``, ``"swarms_deleted"``,
    ``"swarms_restarted"``.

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
    str | None

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: (X ** 2).sum(1), [(-5, 5)] * 3, method="dpso",
    ...                       seed=0, max_evals=3000)
    >>> r.nfev, r.info["n_swarms"][0], r.info["n_particles"][0]
    (3000, 10, 200)
    """
    opts = merge_options(DEFAULTS, options, "dpso", PRESETS)
    _check(opts)
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    walls, form = opts["walls"], opts["counter_reset"]
    n_init, ssc_max = int(opts["particles"]), float(opts["stagnancy"])
    min_p, max_p = int(opts["min_particles"]), int(opts["max_particles"])
    min_s, max_s = int(opts["min_swarms"]), int(opts["max_swarms"])
    vlim = velocity_limit(lo, hi, opts["vmax"], opts["vmax_frac"])
    max_iter, _ = run_length(ev, opts["max_iter"], n_init)
    info = ev.info
    info.update({"n_swarms": [], "n_particles": [], "particles_spawned": 0, "particles_killed": 0,
                 "swarms_spawned": 0, "swarms_deleted": 0, "swarms_restarted": 0})

    col = stack_swarms([new_swarm(n_init, lo, hi, rng) for _ in range(int(opts["swarms"]))])
    if x0 is not None:
        col.X[0] = x0
        col.P[0] = x0
    while True:
        if max_iter is not None and ev.nit >= max_iter:
            return "max_iter"
        # 1. one evaluation of the whole collection
        info["n_swarms"].append(col.n_swarms)
        info["n_particles"].append(col.n_particles)
        F = evaluate_swarm(ev, col.X, walls)
        ev.nit += 1
        ev.set_population(col.X, F)
        # 2. rules, vectorised over swarms
        col, improved, fresh = update_bests(col, F)
        col, spawned, killed = reward_or_punish(col, improved, fresh, lo=lo, hi=hi, rng=rng,
                                                max_particles=max_p, ssc_max=ssc_max, form=form)
        info["particles_spawned"] += spawned
        info["particles_killed"] += killed
        col, n_children = spawn_children(col, improved, n_init, max_p, max_s, lo, hi, rng)
        info["swarms_spawned"] += n_children
        # 3. selection
        col, deleted, restarted = delete_failed_swarms(col, min_p, min_s, n_init, lo, hi, rng)
        info["swarms_deleted"] += deleted
        info["swarms_restarted"] += restarted
        # 4. move everyone in one vectorised step
        col = _move_all(col, opts, rng, vlim, lo, hi, walls)


def _move_all(col: Collection, opts, rng, vlim, lo, hi, walls) -> Collection:
    G = np.repeat(col.best_x, col.sizes, axis=0)
    terms = [(opts["rho1"], G), (opts["rho2"], col.P)]
    if opts["rho3"] != 0:
        ring = [ring_best(s.P, s.Pf, opts["neighbours"]) for s in col.swarms()]
        terms.append((opts["rho3"], np.concatenate(ring)))
    X, V = move(col.X, col.V, opts["w"], terms, rng, vlim, lo, hi, walls)
    return col.with_(X=X, V=V)
