"""Benchmark functions (known optima and values) and the COCO/BBOB adapter."""
import pickle

import numpy as np
import pytest

from swarmfit.benchmarks import (
    FUNCTIONS,
    ackley,
    ackley_fun,
    griewank,
    griewank_fun,
    make_problem,
    rastrigin,
    rastrigin_fun,
    rosenbrock,
    rosenbrock_fun,
    sphere,
    sphere_fun,
)
from swarmfit.errors import UserInputError


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
@pytest.mark.parametrize("dim", [2, 7, 30])
def test_known_optimum_is_zero_and_a_minimum(name, dim):
    p = make_problem(name, dim)
    x_opt = p.extra["x_opt"]
    assert p.fun(x_opt[None, :])[0] == pytest.approx(0.0, abs=1e-12)
    # random points inside the bounds are all worse
    X = np.random.default_rng(0).uniform(p.lower, p.upper, size=(500, dim))
    F = p.fun(X)
    assert F.shape == (500,) and np.all(F > 1e-9)
    # small perturbations of the optimum are worse too
    assert np.all(p.fun(x_opt + 1e-3 * np.random.default_rng(1).standard_normal((50, dim))) > 0)


def test_known_values_away_from_the_optimum():
    # Rastrigin: each coordinate at an integer k contributes k**2 (cos(2 pi k) = 1)
    assert rastrigin_fun(np.array([[1.0, 2.0, -3.0]]))[0] == pytest.approx(1 + 4 + 9)
    # Rastrigin at x = 0.5: 0.25 - 10 cos(pi) + 10 = 20.25 per coordinate
    assert rastrigin_fun(np.full((1, 30), 0.5))[0] == pytest.approx(30 * 20.25)
    assert sphere_fun(np.array([[3.0, 4.0]]))[0] == 25.0
    # Rosenbrock at the origin: (1 - 0)**2 per consecutive pair
    assert rosenbrock_fun(np.zeros((1, 5)))[0] == 4.0
    assert rosenbrock_fun(np.array([[-1.0, 1.0]]))[0] == pytest.approx(4.0)
    # Ackley at (1, 1): -20 exp(-0.2) - exp(cos 2 pi) + 20 + e
    assert ackley_fun(np.ones((1, 2)))[0] == pytest.approx(-20 * np.exp(-0.2) - np.e + 20 + np.e)
    # Griewank at (pi, 0): 1 + pi^2/4000 - cos(pi) * cos(0)
    assert griewank_fun(np.array([[np.pi, 0.0]]))[0] == pytest.approx(2 + np.pi ** 2 / 4000)


def test_vectorised_rows_match_one_at_a_time():
    X = np.random.default_rng(2).uniform(-2, 2, size=(17, 6))
    for fun in (rastrigin_fun, sphere_fun, rosenbrock_fun, ackley_fun, griewank_fun):
        batch = fun(X)
        assert batch.shape == (17,)
        assert np.allclose(batch, [fun(x[None, :])[0] for x in X], rtol=1e-14, atol=0)
        assert fun(X[0]).shape == (1,)  # one point as a 1-D array


def test_standard_bounds_names_and_picklable():
    assert rastrigin().dim == 30 and rastrigin(30).bounds.tolist() == [[-5.12, 5.12]] * 30
    assert rosenbrock(3).bounds[0].tolist() == [-5.0, 10.0]
    assert ackley(3).bounds[0].tolist() == [-32.768, 32.768]
    assert griewank(3).bounds[0].tolist() == [-600.0, 600.0]
    assert sphere(4).name == "sphere-4"
    p = pickle.loads(pickle.dumps(rastrigin(5)))
    assert p.fun(np.zeros((1, 5)))[0] == 0.0


def test_bad_benchmark_arguments():
    with pytest.raises(UserInputError, match="unknown function 'rastrign'"):
        make_problem("rastrign", 3)
    with pytest.raises(UserInputError, match="dim"):
        rosenbrock(1)
    with pytest.raises(UserInputError, match="dim"):
        rastrigin(2.5)


# ----------------------------------------------------------------------------- COCO
def test_coco_problem_matches_cocoex_and_knows_its_optimum():
    import cocoex

    from swarmfit.benchmarks import coco_problem

    p = coco_problem(15, 2, 1)
    bare = cocoex.BareProblem("bbob", 15, 2, 1)
    X = np.random.default_rng(3).uniform(-5, 5, (5, 2))
    assert np.allclose(p.fun(X), [bare(x) for x in X])
    assert p.fun(np.asarray(bare.best_parameter())[None, :])[0] == pytest.approx(p.extra["f_opt"])
    # and it pickles (for worker processes) without the cocoex object
    q = pickle.loads(pickle.dumps(p))
    assert np.allclose(q.fun(X), p.fun(X))


def test_coco_ecdf_is_a_monotone_fraction_and_counts_pairs():
    from swarmfit.benchmarks import coco_targets, run_coco

    r = run_coco("random", functions=[1, 2, 3], dimensions=[2], instances=[1], budget_multiplier=200,
                 runs=2, seed=4)
    assert len(r.hits) == 3 * 2 * 51  # functions x runs x targets
    f = r.ecdf["fraction"].to_numpy()
    assert np.all((f >= 0) & (f <= 1)) and np.all(np.diff(f) >= 0)
    # the ECDF at each budget equals the share of hits within it
    last = r.final_fraction().iloc[0]
    assert last["nfev"] == 400
    assert last["fraction"] == pytest.approx((r.hits["evals"] <= 400).mean())
    # hits agree with the study's final values: target reached iff final precision <= target
    t = r.study.table.set_index(["problem", "run"])["fun"]
    from swarmfit.benchmarks import coco_problem

    f_opt = {n: coco_problem(int(n[6:9]), 2, 1).extra["f_opt"] for n in t.index.get_level_values(0)}
    for (name, run), g in r.hits.groupby(["problem", "run"]):
        precision = t[(name, run)] - f_opt[name]
        assert np.array_equal(g["evals"].notna().to_numpy(), precision <= g["target"].to_numpy())
    assert np.allclose(coco_targets(), 10.0 ** np.linspace(2, -8, 51))


def _good_local_method():
    from swarmfit.optimisers import resolve

    for name in ("nlopt:LN_BOBYQA", "nelder-mead", "nlopt:LN_NELDERMEAD", "cma", "pso"):
        try:
            resolve(name).load()
            return name
        except (ModuleNotFoundError, UserInputError):
            continue
    pytest.skip("no local/global optimiser beyond 'random' is installed yet")


def test_coco_ecdf_reaches_one_on_the_sphere_with_a_good_method():
    from swarmfit.benchmarks import run_coco

    method = _good_local_method()
    r = run_coco(method, functions=[1], dimensions=[2], instances=[1, 2], budget_multiplier=2000, seed=0)
    assert r.final_fraction()["fraction"].iloc[0] == 1.0
    assert set(r.study.table["stop_reason"]) == {"target"}


def test_coco_bad_arguments():
    from swarmfit.benchmarks import run_coco

    with pytest.raises(UserInputError, match="dimensions"):
        run_coco("random", functions=[1], dimensions=[4])
    with pytest.raises(UserInputError, match="functions"):
        run_coco("random", functions=[25], dimensions=[2])
    with pytest.raises(UserInputError, match="targets"):
        run_coco("random", functions=[1], dimensions=[2], targets=[1.0, -1.0])
