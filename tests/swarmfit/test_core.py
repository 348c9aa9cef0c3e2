"""The evaluator, the registry and minimize's shared behaviour (with the random method)."""
import numpy as np
import pytest

import swarmfit
from swarmfit.errors import ObjectiveError, UserInputError


def sphere(X):
    return (X ** 2).sum(axis=1)


def test_budget_is_exact_even_inside_a_batch():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="random", seed=1, max_evals=1234,
                          options={"batch": 100})
    assert r.nfev == 1234 and r.stop_reason == "max_evals"
    assert r.trace["nfev"].iloc[-1] == 1234


def test_same_seed_same_result_and_no_global_state_touched():
    state = np.random.get_state()[1].copy()
    a = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="random", seed=7, max_evals=500)
    b = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="random", seed=7, max_evals=500)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun
    assert np.array_equal(state, np.random.get_state()[1])


def test_target_stops_and_says_so():
    r = swarmfit.minimize(sphere, [(-1, 1)] * 2, method="random", seed=0, target=0.5, max_evals=10_000)
    assert r.stop_reason == "target" and r.fun <= 0.5


def test_not_vectorised_objective():
    r = swarmfit.minimize(lambda x: float(x @ x), [(-1, 1)] * 2, method="random", seed=0,
                          max_evals=50, vectorized=False)
    assert r.nfev == 50


@pytest.mark.parametrize("bounds, match", [
    ([(1, -1)], "bounds\\[0\\]"),
    ([(np.nan, 1)], "finite"),
    ([], "pairs"),
])
def test_bad_bounds(bounds, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(sphere, bounds, method="random", max_evals=10)


def test_unknown_method():
    with pytest.raises(UserInputError, match="unknown method"):
        swarmfit.minimize(sphere, [(-1, 1)], method="nope")


def test_wrong_shape_and_nan_are_clear_errors_that_keep_the_best():
    with pytest.raises(ObjectiveError, match="shape"):
        swarmfit.minimize(lambda X: X, [(-1, 1)] * 2, method="random", max_evals=10)
    calls = {"n": 0}

    def sometimes_nan(X):
        calls["n"] += 1
        f = sphere(X)
        if calls["n"] > 3:
            f[0] = np.nan
        return f

    with pytest.raises(ObjectiveError, match="NaN") as info:
        swarmfit.minimize(sometimes_nan, [(-1, 1)] * 2, method="random", seed=0, max_evals=10_000)
    assert info.value.result.nfev == 300 and np.isfinite(info.value.result.fun)


def test_ctrl_c_in_the_objective_keeps_the_best_point():
    calls = {"n": 0}

    def interrupted(X):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt
        return sphere(X)

    r = swarmfit.minimize(interrupted, [(-1, 1)] * 2, method="random", seed=0, max_evals=10_000)
    assert r.stop_reason == "interrupted" and r.nfev == 400 and np.isfinite(r.fun)


def test_unknown_option_is_named():
    with pytest.raises(UserInputError, match="'batchsize'"):
        swarmfit.minimize(sphere, [(-1, 1)], method="random", max_evals=10, options={"batchsize": 3})


def test_result_seed_repeats_the_run_and_is_none_for_a_generator():
    a = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="pso", seed=None, max_evals=300)
    again = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="pso", seed=a.seed, max_evals=300)
    assert isinstance(a.seed, int) and np.array_equal(a.x, again.x) and a.fun == again.fun
    g = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="pso", seed=np.random.default_rng(5), max_evals=300)
    assert g.seed is None and g.as_dict()["seed"] is None
    same_state = swarmfit.minimize(sphere, [(-1, 1)] * 3, method="pso", seed=np.random.default_rng(5),
                                   max_evals=300)
    assert np.array_equal(g.x, same_state.x)  # the generator's state is what repeats it
