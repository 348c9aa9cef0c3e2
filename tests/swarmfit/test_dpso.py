"""Darwinian PSO: the whole run, and each population rule on its own (golf paper 5.2)."""
from dataclasses import replace

import numpy as np
import pytest

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.optimisers import dpso
from swarmfit.optimisers.dpso import (
    Swarm,
    append_swarms,
    counter_reset,
    delete_failed_swarms,
    kill_worst,
    new_swarm,
    reward_or_punish,
    spawn_particles,
    spawn_swarm,
    spawning_swarms,
    stack_swarms,
    update_bests,
)

LO, HI = np.zeros(2), np.ones(2)


def sphere(X):
    return (X ** 2).sum(axis=1)


def swarm_at(value: float, n: int, d: int = 2, pf=None) -> Swarm:
    """A swarm whose particles all sit at ``value`` (so their origin can be told apart)."""
    X = np.full((n, d), float(value)) + np.arange(n)[:, None] * 1e-3
    Pf = np.arange(n, dtype=float) if pf is None else np.asarray(pf, dtype=float)
    return Swarm(X=X, V=np.full_like(X, value), P=X.copy(), Pf=Pf, best_x=X[0].copy(),
                 best_f=float(Pf.min()))


# ---------------------------------------------------------------- whole run
def test_solves_10d_sphere_to_1e6_within_budget():
    for seed in range(3):
        r = swarmfit.minimize(sphere, [(-5, 5)] * 10, method="dpso", seed=seed, max_evals=200_000,
                              target=1e-6)
        assert r.fun <= 1e-6, (seed, r.fun)


@pytest.mark.parametrize("budget", [150, 1234, 5001])
def test_budget_is_exact_even_inside_the_stacked_batch(budget):
    r = swarmfit.minimize(sphere, [(-1, 1)] * 4, method="dpso", seed=2, max_evals=budget)
    assert r.nfev == budget and r.stop_reason == "max_evals"
    assert r.trace["nfev"].iloc[-1] == budget


def test_one_stacked_evaluation_per_generation_and_history_in_info():
    calls = []

    def spy(X):
        calls.append(X.shape[0])
        return sphere(X)

    r = swarmfit.minimize(spy, [(-1, 1)] * 3, method="dpso", seed=0, options={"max_iter": 12})
    assert r.stop_reason == "max_iter" and r.nit == 12 and len(calls) == 12
    assert calls == r.info["n_particles"] and calls[0] == 200  # 10 swarms x 20 particles
    assert len(r.info["n_swarms"]) == 12 and r.info["n_swarms"][0] == 10
    assert r.population.shape == (calls[-1], 3)


def test_same_seed_bit_identical_and_no_global_rng():
    np.random.seed(5)
    state = np.random.get_state()[1].copy()
    a = swarmfit.minimize(sphere, [(-2, 2)] * 4, method="dpso", seed=21, max_evals=6000)
    assert np.array_equal(state, np.random.get_state()[1])
    np.random.seed(77)
    b = swarmfit.minimize(sphere, [(-2, 2)] * 4, method="dpso", seed=21, max_evals=6000)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun and a.nfev == b.nfev
    assert np.array_equal(a.trace["best"].to_numpy(), b.trace["best"].to_numpy())
    assert np.array_equal(a.population, b.population)
    assert a.info == b.info


def test_counts_stay_within_their_limits_during_a_run():
    opts = {"swarms": 4, "particles": 6, "min_particles": 4, "max_particles": 8,
            "min_swarms": 2, "max_swarms": 6, "stagnancy": 2}
    r = swarmfit.minimize(lambda X: np.abs(X).sum(1) + (X[:, 0] > 0), [(-1, 1)] * 3,
                          method="dpso", seed=4, max_evals=20_000, options=opts)
    ns, npart = np.array(r.info["n_swarms"]), np.array(r.info["n_particles"])
    assert ns.min() >= 2 and ns.max() <= 6
    assert np.all(npart <= ns * 8) and np.all(npart >= ns * 4)
    # the rules actually fired in this run
    assert r.info["particles_killed"] > 0 and r.info["particles_spawned"] > 0
    assert r.info["swarms_deleted"] + r.info["swarms_restarted"] > 0


@pytest.mark.parametrize("walls", ["absorb", "reflect", "random", "fly"])
def test_walls_keep_every_evaluated_point_inside(walls):
    seen = []

    def spy(X):
        seen.append(X.copy())
        return ((X - 3.0) ** 2).sum(1)

    swarmfit.minimize(spy, [(-1, 1)] * 3, method="dpso", seed=0, max_evals=4000,
                      options={"walls": walls, "vmax": 3.0})
    X = np.vstack(seen)
    assert np.all(X >= -1) and np.all(X <= 1)


def test_defaults_are_the_papers_section_6_1():
    d = dpso.DEFAULTS
    assert (d["w"], d["rho1"], d["rho2"], d["rho3"], d["swarms"], d["particles"], d["min_particles"],
            d["max_particles"], d["min_swarms"], d["max_swarms"], d["stagnancy"], d["vmax"]) == \
        (0.6, 0.5, 0.5, 0.0, 10, 20, 15, 100, 1, 100, 5, 0.5)


@pytest.mark.parametrize("options, match", [
    ({"particles": 10}, "min_particles <= particles"),
    ({"swarms": 200}, "min_swarms <= swarms"),
    ({"counter_reset": "zero"}, "counter_reset"),
    ({"walls": "stick"}, "walls"),
    ({"stagnancy": 0}, "stagnancy"),
    ({"swarm_count": 3}, "does not take"),
])
def test_bad_options_are_clear_errors(options, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(sphere, [(-1, 1)] * 2, method="dpso", seed=0, max_evals=100, options=options)


# ------------------------------------------------------------ single rules
def test_counter_reset_eq3_both_forms():
    assert [counter_reset(k, 5) for k in (1, 2, 4)] == pytest.approx([2.5, 10 / 3, 4.0])
    assert [counter_reset(k, 5, "printed") for k in (1, 2, 4)] == pytest.approx([4.5, 5 - 1 / 3, 4.8])
    assert counter_reset(np.array([1, 3]), 5).tolist() == pytest.approx([2.5, 3.75])
    with pytest.raises(UserInputError):
        counter_reset(1, 5, "other")


def test_stack_and_unstack_round_trip():
    a, b = replace(swarm_at(0.2, 3), counter=2.0, n_kill=1, ever_killed=True), swarm_at(0.8, 5)
    c = stack_swarms([a, b])
    assert c.sizes.tolist() == [3, 5] and c.starts.tolist() == [0, 3]
    for orig, back in zip([a, b], c.swarms()):
        assert np.array_equal(orig.X, back.X) and np.array_equal(orig.Pf, back.Pf)
        assert (orig.counter, orig.n_kill, orig.ever_killed) == (back.counter, back.n_kill,
                                                                 back.ever_killed)


def test_update_bests_per_swarm_and_first_evaluation_is_no_merit():
    a, b = swarm_at(0.2, 3, pf=[1.0, 2.0, 3.0]), swarm_at(0.8, 2, pf=[4.0, 5.0])
    c = stack_swarms([a, replace(b, best_f=np.inf)])
    F = np.array([5.0, 0.5, 2.5, 4.5, 4.2])
    c2, improved, fresh = update_bests(c, F)
    assert improved.tolist() == [True, False] and fresh.tolist() == [False, True]
    assert c2.best_f.tolist() == [0.5, 4.0]
    assert np.array_equal(c2.best_x[0], c.X[1]) and c2.Pf.tolist() == [1.0, 0.5, 2.5, 4.0, 4.2]
    _, improved, fresh = update_bests(c2, np.full(5, 9.0))
    assert not improved.any() and not fresh.any()


def test_spawn_particle_adds_one_random_unevaluated_particle_below_the_cap():
    rng = np.random.default_rng(0)
    c = stack_swarms([swarm_at(0.2, 3), swarm_at(0.8, 5), swarm_at(0.5, 4)])
    c2, grew = spawn_particles(c, np.array([True, True, False]), LO, HI, rng, max_particles=5)
    assert grew.tolist() == [True, False, False] and c2.sizes.tolist() == [4, 5, 4]
    s0 = c2.swarm(0)
    assert np.array_equal(s0.X[:3], c.swarm(0).X)  # the new particle goes at the end
    assert np.all((s0.X[3] >= LO) & (s0.X[3] <= HI)) and np.all(s0.V[3] == 0) and s0.Pf[3] == np.inf
    assert np.array_equal(c2.swarm(1).X, c.swarm(1).X) and np.array_equal(c2.swarm(2).X, c.swarm(2).X)
    assert c.sizes.tolist() == [3, 5, 4]  # the input is not modified


def test_kill_worst_removes_the_worst_personal_best_and_resets_by_eq3():
    a = replace(swarm_at(0.2, 4, pf=[3.0, 9.0, 1.0, 2.0]), counter=5.0, n_kill=1)
    b = swarm_at(0.8, 3, pf=[7.0, 8.0, 6.0])
    c = kill_worst(stack_swarms([a, b]), np.array([True, False]), 5)
    s = c.swarm(0)
    assert s.Pf.tolist() == [3.0, 1.0, 2.0]
    assert np.array_equal(s.X, a.X[[0, 2, 3]]) and np.array_equal(s.V, a.V[[0, 2, 3]])
    assert s.n_kill == 2 and s.ever_killed and s.counter == pytest.approx(5 * (1 - 1 / 3))
    assert c.swarm(1).Pf.tolist() == [7.0, 8.0, 6.0] and not c.swarm(1).ever_killed
    # a never-evaluated particle counts as the worst
    c = kill_worst(stack_swarms([replace(a, Pf=np.array([1.0, np.inf, 5.0, 2.0]))]), np.array([True]), 5)
    assert c.Pf.tolist() == [1.0, 5.0, 2.0]


def test_reward_spawns_and_extends_life():
    rng = np.random.default_rng(0)
    s = replace(swarm_at(0.5, 3), counter=3.0, n_kill=2, ever_killed=True)
    c, spawned, killed = reward_or_punish(stack_swarms([s]), np.array([True]), lo=LO, hi=HI, rng=rng,
                                          max_particles=10, ssc_max=5)
    t = c.swarm(0)
    assert (spawned, killed) == (1, 0) and t.size == 4 and t.counter == 0 and t.n_kill == 0
    assert t.ever_killed
    c, spawned, _ = reward_or_punish(stack_swarms([s]), np.array([True]), lo=LO, hi=HI, rng=rng,
                                     max_particles=3, ssc_max=5)
    assert spawned == 0 and c.sizes.tolist() == [3] and c.counter.tolist() == [0.0]
    # a skipped (fresh) swarm is neither rewarded nor punished
    c, spawned, killed = reward_or_punish(stack_swarms([replace(s, counter=4.0)]), np.array([False]),
                                          np.array([True]), lo=LO, hi=HI, rng=rng,
                                          max_particles=10, ssc_max=5)
    assert (spawned, killed) == (0, 0) and c.counter.tolist() == [4.0]


def test_punishment_sequence_follows_eq3():
    """Stagnant steps: kill at the threshold, then resets 2.5, 3.33, 3.75 (SSc_max = 5)."""
    rng = np.random.default_rng(0)
    c = stack_swarms([swarm_at(0.5, 10)])
    kills = []
    for step in range(12):
        c, _, killed = reward_or_punish(c, np.array([False]), lo=LO, hi=HI, rng=rng,
                                        max_particles=100, ssc_max=5)
        if killed:
            kills.append(step)
    # 5 steps to the first kill (counter 2.5), 3 more (3.5, 4.5, 5.5), then 2 (4.33, 5.33) ...
    assert kills[:3] == [4, 7, 9]
    assert c.n_kill.tolist() == [len(kills)] and c.sizes.tolist() == [10 - len(kills)]


def test_swarm_deleted_below_min_population_but_never_below_min_swarms():
    rng = np.random.default_rng(0)
    small, big = swarm_at(0.1, 14), swarm_at(0.9, 20)
    out, deleted, restarted = delete_failed_swarms(stack_swarms([small, big]), 15, 1, 20, LO, HI, rng)
    assert out.sizes.tolist() == [20] and np.array_equal(out.X, big.X) and (deleted, restarted) == (1, 0)
    out, deleted, restarted = delete_failed_swarms(stack_swarms([swarm_at(0.1, 14)]), 15, 1, 20,
                                                   LO, HI, rng)
    assert out.sizes.tolist() == [20] and (deleted, restarted) == (0, 1)
    assert np.all(np.isinf(out.Pf)) and np.isinf(out.best_f[0])  # a fresh random swarm
    out, deleted, restarted = delete_failed_swarms(
        stack_swarms([swarm_at(0.1, 3), swarm_at(0.2, 3), big]), 15, 2, 20, LO, HI, rng)
    assert out.n_swarms == 2 and (deleted, restarted) == (1, 1)
    assert np.array_equal(out.swarm(1).X, big.X)


def test_only_never_killed_improved_swarms_below_the_cap_may_spawn():
    rng = np.random.default_rng(0)
    c = stack_swarms([swarm_at(0.5, 5) for _ in range(4)])
    killed = c.with_(ever_killed=np.array([True, True, False, True]))
    picks = np.concatenate([spawning_swarms(killed, np.ones(4, bool), 100, rng) for _ in range(500)])
    assert picks.size > 0 and set(picks.tolist()) == {2}
    picks = np.concatenate([spawning_swarms(c, np.array([True, False, True, False]), 100, rng)
                            for _ in range(500)])
    assert set(picks.tolist()) == {0, 2}
    assert all(spawning_swarms(c, np.ones(4, bool), 4, rng).size == 0 for _ in range(100))
    assert all(spawning_swarms(c, np.ones(4, bool), 5, rng).size <= 1 for _ in range(500))


@pytest.mark.parametrize("ns", [1, 2, 5])
def test_swarm_spawn_probability_is_f_over_ns(ns):
    rng = np.random.default_rng(ns)
    c = stack_swarms([swarm_at(0.5, 2) for _ in range(ns)])
    reps = 20_000
    hits = sum(spawning_swarms(c, np.ones(ns, bool), 1000, rng).size for _ in range(reps))
    n, p = reps * ns, 1 / (2 * ns)  # E[f / NS] with f ~ U[0, 1]
    assert abs(hits / n - p) < 5 * np.sqrt(p * (1 - p) / n)


def test_child_swarm_takes_half_of_parent_and_half_of_other_then_tops_up():
    rng = np.random.default_rng(0)
    c = stack_swarms([swarm_at(0.2, 8), swarm_at(0.5, 4), swarm_at(0.8, 6)])
    before = c.X.copy()
    child = spawn_swarm(c, 0, 2, n_init=10, max_particles=100, lo=LO, hi=HI, rng=rng)
    from_parent = np.isclose(child.X[:, 0], 0.2, atol=0.01)
    from_other = np.isclose(child.X[:, 0], 0.8, atol=0.01)
    assert from_parent.sum() == 4 and from_other.sum() == 3 and child.size == 10
    assert not np.isclose(child.X[:, 0], 0.5, atol=0.01).any()
    topped = ~(from_parent | from_other)
    assert np.all(np.isinf(child.Pf[topped])) and np.all(child.V[topped] == 0)
    assert len({tuple(x) for x in child.X[from_parent]}) == 4  # drawn without replacement
    # copies keep velocity and personal best; the child's best is the best copied one
    assert np.all(child.V[from_parent] == 0.2) and np.all(child.V[from_other] == 0.8)
    assert child.best_f == child.Pf.min() and child.counter == 0 and child.n_kill == 0
    assert not child.ever_killed and np.array_equal(c.X, before)
    grown = append_swarms(c, [child])
    assert grown.sizes.tolist() == [8, 4, 6, 10] and np.array_equal(grown.swarm(3).X, child.X)
    # no other swarm: half of the parent, the rest random; never above the cap
    child = spawn_swarm(c, 0, None, n_init=10, max_particles=100, lo=LO, hi=HI, rng=rng)
    assert np.isclose(child.X[:, 0], 0.2, atol=0.01).sum() == 4 and child.size == 10
    big = stack_swarms([swarm_at(0.2, 40), swarm_at(0.8, 40)])
    assert spawn_swarm(big, 0, 1, n_init=10, max_particles=30, lo=LO, hi=HI, rng=rng).size == 30


def test_new_swarm_starts_with_zero_velocity_inside_the_bounds():
    s = new_swarm(20, LO, HI, np.random.default_rng(1))
    assert s.size == 20 and np.all(s.V == 0) and np.all((s.X >= 0) & (s.X <= 1))
    assert s.best_f == np.inf and not s.ever_killed


def test_x0_is_evaluated_in_the_first_generation():
    first = []

    def spy(X):
        if not first:
            first.append(X[0].copy())
        return sphere(X)

    swarmfit.minimize(spy, [(-1, 1)] * 3, method="dpso", seed=0, max_evals=500, x0=[0.25, -0.5, 0.75])
    assert first[0].tolist() == [0.25, -0.5, 0.75]
