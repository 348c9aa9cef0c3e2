"""CMA-ES via pycma: vectorised generations, bounds, contained seeding, no files, restarts."""
import os

import numpy as np
import pytest

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.optimisers.cma import default_popsize

B = [(-5.12, 5.12)] * 5
B3 = [(-5.12, 5.12)] * 3  # pycma costs ~3 ms per generation: restart tests stay small


def sphere(X):
    return ((X - 0.7) ** 2).sum(axis=1)


def rastrigin(X):
    return (X ** 2 - 10 * np.cos(2 * np.pi * X) + 10).sum(axis=1)


def test_each_generation_is_one_batch_inside_the_bounds():
    batches = []

    def f(X):
        batches.append(X.copy())
        return ((X - 5.12) ** 2).sum(1)  # optimum in a corner: the transform must reach it

    r = swarmfit.minimize(f, B, method="cma", seed=0, max_evals=4000, target=1e-7)
    sizes = {len(b) for b in batches[:-1]}
    assert sizes == {default_popsize(5)} and r.nit == len(batches) - 1  # the last one hit the target
    X = np.vstack(batches)
    assert np.all(X >= -5.12) and np.all(X <= 5.12)
    assert r.fun < 1e-6
    assert r.population.shape[1] == 5


def test_no_files_and_no_output(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    swarmfit.minimize(sphere, B, method="cma:bipop", seed=0, max_evals=2000)
    assert os.listdir(tmp_path) == []
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""


def test_global_random_state_is_restored_even_when_the_run_stops_inside():
    np.random.seed(99)
    expected = np.random.random(3)
    np.random.seed(99)
    swarmfit.minimize(sphere, B, method="cma", seed=1, max_evals=123)  # stops mid-generation
    assert np.array_equal(np.random.random(3), expected)


def test_ipop_restarts_double_the_population_and_bipop_uses_both_regimes():
    ipop = swarmfit.minimize(rastrigin, B3, method="cma:ipop", seed=3, max_evals=3000)
    assert ipop.info["cma_runs"] >= 3 and ipop.nfev == 3000
    assert ipop.info["cma_last_popsize"] == default_popsize(3) * 2 ** (ipop.info["cma_runs"] - 1)
    assert ipop.info["cma_evals_large"] == 3000
    bipop = swarmfit.minimize(rastrigin, B3, method="cma:bipop", seed=3, max_evals=3000)
    assert bipop.info["cma_evals_small"] > 0 and bipop.info["cma_evals_large"] > 0
    assert bipop.info["cma_evals_small"] + bipop.info["cma_evals_large"] == 3000
    single = swarmfit.minimize(rastrigin, B3, method="cma", seed=3, max_evals=3000)
    assert single.info["cma_runs"] == 1 and single.stop_reason == "converged"
    assert single.nfev < 3000  # a single run stops on its own criteria


def test_ipop_doubles_a_user_popsize_in_the_batches_pycma_asks_for():
    # as pycma's own fmin does: the user's popsize is the first run's, then times incpopsize
    sizes = []

    def f(X):
        sizes.append(len(X))
        return ((X - 0.7) ** 2).sum(axis=1)  # each run converges: restarts come quickly

    r = swarmfit.minimize(f, B3, method="cma:ipop", seed=0, max_evals=20_000, options={"popsize": 200})
    assert r.nfev == 20_000 and r.info["cma_runs"] >= 3
    full = sizes[:-1]  # the last batch may be cut at the budget
    runs = [size for k, size in enumerate(full) if k == 0 or size != full[k - 1]]
    assert runs == [200 * 2 ** i for i in range(len(runs))] and len(runs) >= r.info["cma_runs"] - 1
    assert r.info["cma_last_popsize"] == 200 * 2 ** (r.info["cma_runs"] - 1)
    tripled = swarmfit.minimize(sphere, B3, method="cma:ipop", seed=0, max_evals=20_000,
                                options={"popsize": 30, "incpopsize": 3})
    assert tripled.info["cma_last_popsize"] == 30 * 3 ** (tripled.info["cma_runs"] - 1)
    assert tripled.info["cma_runs"] >= 3


def test_restarts_can_only_improve_on_the_first_run():
    # a restart strategy begins with the very run plain "cma" makes from the same seed
    single = [swarmfit.minimize(rastrigin, B3, method="cma", seed=s, max_evals=2000) for s in range(4)]
    ipop = [swarmfit.minimize(rastrigin, B3, method="cma:ipop", seed=s, max_evals=2000) for s in range(4)]
    for a, b in zip(single, ipop):
        assert b.fun <= a.fun
        assert b.trace["best"].iloc[:len(a.trace) - 1].tolist() == a.trace["best"].iloc[:-1].tolist()
    assert sum(b.fun < a.fun for a, b in zip(single, ipop)) >= 1


def test_x0_starts_the_first_run_and_options_reach_pycma():
    r = swarmfit.minimize(sphere, B, method="cma", seed=0, x0=[0.7] * 5, max_evals=10,
                          options={"sigma0": 1e-6})
    assert r.fun < 1e-9  # the first generation sits on the start
    r = swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=200, options={"popsize": 40})
    assert r.population.shape[0] == 40
    r = swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=5000,
                          options={"cma_options": {"tolfun": 1e-1, "tolx": 1e-1}})
    assert r.stop_reason == "converged" and r.nfev < 1000 and "tol" in r.message


@pytest.mark.parametrize("options, match", [
    ({"sigma0": 0}, "sigma0"),
    ({"popsize": 1}, "popsize"),
    ({"restarts": -1}, "restarts"),
    ({"cma_options": {"tolfunn": 1}}, "pycma has no option 'tolfunn'"),
    ({"cma_options": {"seed": 1}}, "set by swarmfit"),
])
def test_bad_options(options, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=100, options=options)


def test_recombination_weights_set_the_population_and_are_refused_with_restarts():
    weights = {"CMA_recombination_weights": [3.0, 2.0, 1.0, 0.0, -1.0]}
    for method in ("cma:ipop", "cma:bipop"):
        with pytest.raises(UserInputError, match="fixes the population size"):
            swarmfit.minimize(sphere, B, method=method, seed=0, max_evals=100,
                              options={"cma_options": weights})
    sizes = []

    def counting(X):
        sizes.append(len(X))
        return sphere(X)

    r = swarmfit.minimize(counting, B, method="cma", seed=0, max_evals=200, options={"cma_options": weights})
    assert r.info["cma_last_popsize"] == 5 and set(sizes[:-1]) == {5}
    with pytest.raises(UserInputError, match="5 weights"):
        swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=100,
                          options={"popsize": 8, "cma_options": weights})
    # pycma's own check (the last weight must not be positive) is a user error, not a traceback
    with pytest.raises(UserInputError, match="pycma rejected"):
        swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=100,
                          options={"cma_options": {"CMA_recombination_weights": [0.5, 0.3, 0.2]}})


def test_the_vectorised_bound_transform_is_pycmas():
    from cma.transformations import BoxConstraintsLinQuadTransformation

    from swarmfit.optimisers.cma import linquad_into_unit_box, linquad_inverse

    G = np.random.default_rng(0).normal(0.5, 3.0, size=(500, 4))
    ref = BoxConstraintsLinQuadTransformation([[0.0, 1.0]] * 4)
    np.testing.assert_array_equal(linquad_into_unit_box(G), np.array([ref(g) for g in G]))
    X = np.random.default_rng(1).random((50, 4))
    np.testing.assert_allclose(linquad_inverse(X), np.array([ref.inverse(x) for x in X]), atol=1e-15)
    np.testing.assert_allclose(linquad_into_unit_box(linquad_inverse(X)), X, atol=1e-15)


def test_blas_threads_option():
    r = swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=300, options={"blas_threads": None})
    s = swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=300)
    assert np.array_equal(r.x, s.x)  # a speed setting only
    with pytest.raises(UserInputError, match="blas_threads"):
        swarmfit.minimize(sphere, B, method="cma", seed=0, max_evals=10, options={"blas_threads": 0})
