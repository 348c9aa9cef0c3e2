"""PSO (golf paper eqs 1-2), its presets and schedule, CLPSO, and the shared swarm update."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.optimisers import merge_options, pso
from swarmfit.optimisers._swarm import apply_walls, move, ring_best, velocity_limit


def sphere(X):
    return (X ** 2).sum(axis=1)


SPHERE10 = [(-5.0, 5.0)] * 10


# ------------------------------------------------------------------ solving
@pytest.mark.parametrize("method, options, budget", [
    ("pso", None, 20_000),
    ("pso", {"preset": "golf"}, 100_000),
    ("pso", {"preset": "lbest-ring"}, 60_000),
    ("clpso", None, 60_000),
])
def test_solves_10d_sphere_to_1e6_within_budget(method, options, budget):
    for seed in range(4):
        r = swarmfit.minimize(sphere, SPHERE10, method=method, seed=seed, max_evals=budget,
                              options=options, target=1e-6)
        assert r.fun <= 1e-6, (seed, r.fun)
        assert r.nfev <= budget
        assert np.all(np.abs(r.x) <= 5)


# ------------------------------------------------------------------ budgets
@pytest.mark.parametrize("method, options", [
    ("pso", None), ("pso", {"preset": "golf"}), ("clpso", None), ("clpso", {"walls": "absorb"}),
    ("pso", {"walls": "fly"}),
])
def test_budget_is_exact_even_inside_an_iteration(method, options):
    r = swarmfit.minimize(sphere, [(-1, 1)] * 4, method=method, seed=3, max_evals=1234,
                          options=options)
    assert r.nfev == 1234 and r.stop_reason == "max_evals"
    assert r.trace["nfev"].iloc[-1] == 1234


def test_max_iter_counts_generations_and_says_so():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 2, method="pso", seed=0,
                          options={"particles": 7, "max_iter": 5})
    assert (r.nfev, r.nit, r.stop_reason) == (35, 5, "max_iter")
    assert r.population.shape == (7, 2) and r.population_fun.shape == (7,)


def test_run_without_limits_ends():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 2, method="pso", seed=0, options={"particles": 5})
    assert r.stop_reason == "max_iter" and r.nit == 1000


def test_stall_iters_stops_with_stagnation():
    r = swarmfit.minimize(lambda X: np.ones(len(X)), [(-1, 1)] * 2, method="pso", seed=0,
                          options={"particles": 5, "stall_iters": 4, "max_iter": 100})
    assert r.stop_reason == "stagnation" and r.nit == 5


# ------------------------------------------------------------- reproducible
@pytest.mark.parametrize("method, options", [("pso", None), ("clpso", None),
                                             ("pso", {"rho3": 1.0, "walls": "random"})])
def test_same_seed_bit_identical_and_no_global_rng(method, options):
    np.random.seed(123)
    state = np.random.get_state()[1].copy()
    a = swarmfit.minimize(sphere, [(-2, 2)] * 5, method=method, seed=11, max_evals=3000, options=options)
    assert np.array_equal(state, np.random.get_state()[1])
    np.random.seed(999)  # a different global state must not matter
    b = swarmfit.minimize(sphere, [(-2, 2)] * 5, method=method, seed=11, max_evals=3000, options=options)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun and a.nfev == b.nfev
    assert np.array_equal(a.trace["best"].to_numpy(), b.trace["best"].to_numpy())
    assert np.array_equal(a.population, b.population)
    c = swarmfit.minimize(sphere, [(-2, 2)] * 5, method=method, seed=12, max_evals=3000, options=options)
    assert not np.array_equal(a.population, c.population)


def test_one_evaluator_call_per_generation_with_the_whole_swarm():
    calls = []

    def spy(X):
        calls.append(X.shape[0])
        return sphere(X)

    swarmfit.minimize(spy, [(-1, 1)] * 3, method="pso", seed=0, options={"particles": 13, "max_iter": 6})
    assert calls == [13] * 6


# ------------------------------------------------------------------ presets
def test_presets_apply_the_published_numbers():
    golf = merge_options(pso.DEFAULTS, {"preset": "golf"}, "pso", pso.PRESETS)
    assert (golf["particles"], golf["w"], golf["rho1"], golf["rho2"], golf["rho3"], golf["vmax"],
            golf["vmax_frac"]) == (500, 0.85, 1.0, 1.0, 0.0, 0.5, None)
    t7 = merge_options(pso.DEFAULTS, {"preset": "microscope-table7"}, "pso", pso.PRESETS)
    # Table 7: NP 50, velocity +-0.3, c1 (personal) 0.9, c2 (social) 0.5, w 0.9, 100 stale cycles
    assert (t7["particles"], t7["vmax"], t7["rho2"], t7["rho1"], t7["w"], t7["stall_iters"]) == \
        (50, 0.3, 0.9, 0.5, 0.9, 100)
    t9 = merge_options(pso.DEFAULTS, {"preset": "microscope-distortion"}, "pso", pso.PRESETS)
    # Table 9: 50 particles, clamp 20 % of D, c1 2.0, c2 0.2, w 0.9, 25,000 cycles, no bounds checks
    assert (t9["particles"], t9["vmax_frac"], t9["vmax"], t9["rho2"], t9["rho1"], t9["w"],
            t9["max_iter"], t9["walls"]) == (50, 0.2, None, 2.0, 0.2, 0.9, 25_000, "fly")
    m = merge_options(pso.DEFAULTS, {"preset": "microscope-matching"}, "pso", pso.PRESETS)
    assert (m["particles"], m["rho2"], m["w"], m["vmax"], m["max_iter"], m["social_schedule"],
            m["social_start"], m["social_end"]) == (50, 0.9, 0.9, 0.3, 5000, "ramp", 0.1, 5.0)
    # a user option overrides the preset
    assert merge_options(pso.DEFAULTS, {"preset": "golf", "particles": 9}, "pso",
                         pso.PRESETS)["particles"] == 9


def test_golf_preset_runs_500_particles():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 2, method="pso", seed=0,
                          options={"preset": "golf", "max_iter": 2})
    assert r.nfev == 1000 and r.population.shape == (500, 2)


def test_absolute_clamp_bounds_every_step():
    seen = []

    def spy(X):
        seen.append(X.copy())
        return sphere(X - 40)

    swarmfit.minimize(spy, [(-50, 50)] * 3, method="pso", seed=0,
                      options={"preset": "golf", "particles": 20, "max_iter": 15})
    steps = np.abs(np.diff(np.stack(seen), axis=0))
    assert steps.max() <= 0.5 + 1e-12


def test_velocity_limit_absolute_or_fraction():
    lo, hi = np.zeros(2), np.array([1.0, 10.0])
    assert velocity_limit(lo, hi, 0.5, None).tolist() == [0.5, 0.5]
    assert velocity_limit(lo, hi, None, 0.2).tolist() == [0.2, 2.0]
    assert velocity_limit(lo, hi, None, None) is None
    with pytest.raises(UserInputError, match="not both"):
        velocity_limit(lo, hi, 0.5, 0.2)
    with pytest.raises(UserInputError, match="vmax"):
        velocity_limit(lo, hi, -1.0, None)


# ----------------------------------------------------------------- schedule
def test_social_schedule_is_flat_then_linear():
    assert pso.social_coefficient(0.0) == 0.1
    assert pso.social_coefficient(0.5) == 0.1
    assert pso.social_coefficient(1.0) == pytest.approx(5.0)
    ps = np.linspace(0.5, 1.0, 11)
    vals = np.array([pso.social_coefficient(p) for p in ps])
    assert np.allclose(np.diff(vals), 4.9 / 10)


def test_schedule_used_by_a_run_over_its_iterations():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 2, method="pso", seed=0,
                          options={"preset": "microscope-matching", "max_iter": 21, "particles": 4})
    rho1 = np.array(r.info["rho1"])
    assert rho1.size == 20  # one per move
    first, second = rho1[:10], rho1[10:]
    assert np.all(first == 0.1)
    assert np.allclose(np.diff(second), np.diff(second)[0]) and second[-1] == pytest.approx(5.0)
    assert second[0] > 0.1


def test_schedule_follows_the_budget_without_max_iter():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 2, method="pso", seed=0, max_evals=400,
                          options={"social_schedule": "ramp", "particles": 10})
    rho1 = np.array(r.info["rho1"])
    assert rho1.size == 39 and np.all(rho1[:19] == 0.1) and rho1[-1] == pytest.approx(5.0)


# -------------------------------------------------------------------- walls
@pytest.mark.parametrize("method", ["pso", "clpso"])
@pytest.mark.parametrize("walls", ["absorb", "reflect", "random", "fly"])
def test_walls_keep_every_evaluated_point_inside(method, walls):
    lo, hi = np.array([-1.0, 0.0, 2.0]), np.array([1.0, 0.5, 3.0])
    seen = []

    def spy(X):
        seen.append(X.copy())
        return ((X - np.array([5.0, -5.0, 2.5])) ** 2).sum(1)  # optimum outside the box

    swarmfit.minimize(spy, list(zip(lo, hi)), method=method, seed=1, max_evals=3000,
                      options={"walls": walls, "vmax": None, "vmax_frac": 2.0})
    X = np.vstack(seen)
    assert len(X) > 0 and np.all(X >= lo) and np.all(X <= hi)


def test_absorb_saturates_and_zeroes_that_velocity_component():
    X = np.array([[1.3, 0.5, -0.1]])
    V = np.array([[0.4, 0.2, -0.3]])
    Xn, Vn = apply_walls(X.copy(), V.copy(), np.zeros(3), np.ones(3), "absorb", None)
    assert Xn.tolist() == [[1.0, 0.5, 0.0]] and Vn.tolist() == [[0.0, 0.2, 0.0]]


def test_random_wall_redraws_only_the_violating_components():
    rng = np.random.default_rng(0)
    X = np.tile([[1.3, 0.5]], (100, 1))
    Xn, Vn = apply_walls(X.copy(), np.ones_like(X), np.zeros(2), np.ones(2), "random", rng)
    assert np.all(Xn[:, 1] == 0.5) and np.all((Xn[:, 0] >= 0) & (Xn[:, 0] <= 1))
    assert np.unique(Xn[:, 0]).size == 100 and np.all(Vn[:, 0] == 0) and np.all(Vn[:, 1] == 1)


def test_move_draws_random_numbers_per_particle_and_dimension():
    rng = np.random.default_rng(0)
    X = np.zeros((50, 4))
    _, V = move(X, np.zeros_like(X), 0.0, [(1.0, np.ones(4))], rng, None, -np.ones(4) * 9,
                np.ones(4) * 9, "absorb")
    assert np.unique(V).size == V.size and np.all((V >= 0) & (V <= 1))


def test_ring_best_neighbourhoods():
    P = np.arange(6.0)[:, None]
    Pf = np.array([6., 5., 4., 3., 2., 1.])
    assert ring_best(P, Pf, 1)[:, 0].tolist() == P[:, 0].tolist()
    assert ring_best(P, Pf, 3)[:, 0].tolist() == [5.0, 2.0, 3.0, 4.0, 5.0, 5.0]
    assert ring_best(P, Pf, 6)[:, 0].tolist() == [5.0] * 6


# ------------------------------------------------------------------- CLPSO
def test_clpso_learning_probabilities_and_exemplars():
    pc = pso.clpso_learning_probability(40)
    assert pc[0] == pytest.approx(0.05) and pc[-1] == pytest.approx(0.5) and np.all(np.diff(pc) > 0)
    rng = np.random.default_rng(0)
    Pf = rng.random(10)
    E = pso._clpso_exemplars(np.arange(10), Pf, np.ones(10), 8, rng)  # always learn from others
    assert np.all(E != np.arange(10)[:, None])
    E = pso._clpso_exemplars(np.arange(10), Pf, np.zeros(10), 8, rng)  # never: one forced dim
    assert np.all((E != np.arange(10)[:, None]).sum(1) == 1)


# -------------------------------------------------------------- bad options
@pytest.mark.parametrize("options, match", [
    ({"walls": "bounce"}, "walls"),
    ({"particles": 0}, "particles"),
    ({"particles": 2.5}, "particles"),
    ({"w": -1}, "options.w"),
    ({"social_schedule": "cosine"}, "social_schedule"),
    ({"inertia": 0.5}, "does not take"),
    ({"preset": "nope"}, "no preset"),
    ({"vmax": 0.3}, "not both"),
])
def test_bad_options_are_clear_errors(options, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(sphere, [(-1, 1)] * 2, method="pso", seed=0, max_evals=100, options=options)


def test_clpso_rejects_pso_only_options():
    with pytest.raises(UserInputError, match="clpso does not take"):
        swarmfit.minimize(sphere, [(-1, 1)] * 2, method="clpso", seed=0, max_evals=100,
                          options={"rho1": 1.0})


# ------------------------------------------------------- property and slow


@settings(max_examples=60, deadline=None)
@given(x=st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
       v=st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
       walls=st.sampled_from(["absorb", "reflect", "random"]), seed=st.integers(0, 2**16))
def test_every_wall_returns_points_inside_the_box(x, v, walls, seed):
    lo, hi = np.array([-1.0, 0.0, 10.0]), np.array([1.0, 1e-3, 20.0])
    X, V = apply_walls(np.array([x]), np.array([v]), lo, hi, walls, np.random.default_rng(seed))
    assert np.all(X >= lo) and np.all(X <= hi)
    inside = (np.array(x) >= lo) & (np.array(x) <= hi)
    assert np.array_equal(X[0, inside], np.array(x)[inside])  # components inside are untouched
    assert np.array_equal(V[0, inside], np.array(v)[inside])


def rastrigin(X):
    return (X ** 2 - 10 * np.cos(2 * np.pi * X) + 10).sum(axis=1)


@pytest.mark.slow
def test_clpso_finds_the_global_basin_of_rastrigin10_where_golf_pso_does_not():
    """Every CLPSO run ends below 1 (the nearest local minimum is ~0.995); golf PSO's median is
    above 1 at the same budget (6 seeds each; measured: CLPSO all ~0, PSO median ~6)."""
    b = [(-5.12, 5.12)] * 10
    cl = [swarmfit.minimize(rastrigin, b, method="clpso", seed=s, max_evals=40_000).fun for s in range(6)]
    ps = [swarmfit.minimize(rastrigin, b, method="pso", seed=s, max_evals=40_000,
                            options={"preset": "golf"}).fun for s in range(6)]
    assert max(cl) < 0.9, cl
    assert np.median(ps) > 1.0, ps


@pytest.mark.parametrize("method", ["pso", "clpso"])
def test_x0_is_the_first_particle(method):
    first = []

    def spy(X):
        if not first:
            first.append(X[0].copy())
        return sphere(X)

    swarmfit.minimize(spy, [(-1, 1)] * 3, method=method, seed=0, max_evals=200, x0=[0.25, -0.5, 0.75])
    assert first[0].tolist() == [0.25, -0.5, 0.75]
