"""nlopt:<ALGORITHM>: every algorithm runs, GLOBAL+LOCAL, gradients, seeds, limits, traps."""
import nlopt
import numpy as np
import pytest

import swarmfit
from swarmfit.errors import ObjectiveError, UserInputError
from swarmfit.evaluation import Evaluator
from swarmfit.optimisers.nlopt import DEFAULT_CALLS_PER_DIM, algorithm_names, central_value_and_grad, check_algorithm
from swarmfit.problem import Problem

B3 = [(-2.0, 2.0)] * 3


def sphere(X):
    return ((X - 0.7) ** 2).sum(axis=1)


def test_every_compiled_algorithm_is_known_and_the_uncompiled_one_is_not():
    names = algorithm_names()
    declared = [n for n in dir(nlopt) if n.startswith(("GN_", "GD_", "LN_", "LD_", "G_MLSL", "AUGLAG"))]
    assert len(names) >= 40 and set(names) <= set(declared)
    assert "LD_LBFGS_NOCEDAL" not in names  # "NOT COMPILED" in this NLopt build
    with pytest.raises(UserInputError, match="unknown nlopt algorithm"):
        check_algorithm("LD_LBFGS_NOCEDAL")


_SLOW = {"GD_STOGO", "GD_STOGO_RAND"}  # StoGO: seconds per call of box work in d >= 3
_RUNNABLE = [n for n in algorithm_names() if n not in _SLOW and n not in ("G_MLSL", "G_MLSL_LDS", "AUGLAG",
                                                                            "AUGLAG_EQ")]


@pytest.mark.parametrize("name", _RUNNABLE + ["G_MLSL+LN_BOBYQA", "G_MLSL_LDS+LD_MMA",
                                              "AUGLAG+LN_SBPLX", "AUGLAG_EQ+LD_LBFGS",
                                              "GN_MLSL_LDS+LN_NELDERMEAD"])
def test_every_algorithm_runs_inside_the_budget_and_the_box(name):
    seen = []

    def f(X):
        seen.append(X.copy())
        return sphere(X)

    r = swarmfit.minimize(f, B3, method=f"nlopt:{name}", seed=1, max_evals=300)
    X = np.vstack(seen)
    assert len(X) == r.nfev <= 300
    assert np.all(X >= -2.0) and np.all(X <= 2.0)
    assert r.fun < sphere(np.zeros((1, 3)))[0]  # better than the centre: it did search
    assert r.stop_reason in ("max_evals", "converged", "max_iter")


@pytest.mark.parametrize("name", ["GD_STOGO", "GD_STOGO_RAND"])
def test_stogo_runs_in_low_dimension(name):
    r = swarmfit.minimize(sphere, [(-2.0, 2.0)] * 2, method=f"nlopt:{name}", seed=0, max_evals=200)
    assert r.nfev <= 200 and r.fun < 1e-6


def test_analytic_gradient_is_used_and_written_in_place():
    p = Problem(sphere, B3, grad=lambda x: 2.0 * (x - 0.7))
    r = swarmfit.minimize(p, method="nlopt:LD_LBFGS", seed=0, max_evals=200)
    assert r.fun < 1e-20 and r.njev == r.nfev  # one evaluation per gradient call
    # a wrong gradient (rebinding instead of writing in place would give NLopt zeros
    # and stop at the start) would not get here


def test_finite_difference_gradients_are_counted():
    r = swarmfit.minimize(sphere, B3, method="nlopt:LD_LBFGS", seed=0, max_evals=10_000)
    assert r.fun < 1e-12 and r.nfev == r.nit * (2 * 3 + 1)  # central differences, one batch per call
    r = swarmfit.minimize(sphere, B3, method="nlopt:LD_LBFGS", seed=0, max_evals=10_000,
                          options={"fd": "forward"})
    assert r.fun < 1e-10 and r.nfev == r.nit * (3 + 1)


def test_central_differences_are_accurate_and_stay_inside():
    ev = Evaluator(Problem(lambda X: np.sin(X).sum(1) + (X ** 3).sum(1), [(-1, 1)] * 3))
    x = np.array([0.3, -1.0, 1.0])
    f, g = central_value_and_grad(ev, x)
    np.testing.assert_allclose(g, np.cos(x) + 3 * x ** 2, rtol=1e-4)
    assert ev.nfev == 7 and f == pytest.approx(np.sin(x).sum() + (x ** 3).sum())


def test_mlsl_with_lbfgs_finds_the_global_minimum_of_a_multimodal_function():
    def rastrigin(X):
        return (X ** 2 - 10 * np.cos(2 * np.pi * X) + 10).sum(1)

    r = swarmfit.minimize(rastrigin, [(-5.12, 5.12)] * 3, method="nlopt:G_MLSL_LDS+LD_LBFGS",
                          seed=2, max_evals=20_000)
    assert r.fun < 1e-8 and r.nfev == 20_000


def test_seed_reaches_nlopt_and_the_process_global_seed_is_reset_each_run():
    a = swarmfit.minimize(sphere, B3, method="nlopt:GN_CRS2_LM", seed=4, max_evals=500)
    nlopt.srand(12345)  # someone else touches NLopt's global generator in between
    b = swarmfit.minimize(sphere, B3, method="nlopt:GN_CRS2_LM", seed=4, max_evals=500)
    c = swarmfit.minimize(sphere, B3, method="nlopt:GN_CRS2_LM", seed=5, max_evals=500, x0=a.x * 0 + 0.1)
    assert np.array_equal(a.x, b.x) and a.fun == b.fun
    assert not np.array_equal(a.x, c.x)


def test_default_budget_when_the_user_gives_none():
    # without tolerances CRS stops on nothing but its call limit
    r = swarmfit.minimize(sphere, [(-2.0, 2.0)] * 2, method="nlopt:GN_CRS2_LM", seed=0,
                          options={"xtol_rel": 0})
    assert r.stop_reason == "max_iter"
    assert DEFAULT_CALLS_PER_DIM * 2 <= r.nfev <= DEFAULT_CALLS_PER_DIM * 2 + 20  # CRS overshoots a little
    r = swarmfit.minimize(sphere, [(-2.0, 2.0)] * 2, method="nlopt:GN_CRS2_LM", seed=0,
                          options={"maxeval": 700, "xtol_rel": 0})
    assert r.stop_reason == "max_iter" and 700 <= r.nfev <= 720


def test_time_limit_reaches_nlopt():
    r = swarmfit.minimize(sphere, [(-2.0, 2.0)] * 4, method="nlopt:GN_ISRES", seed=0, max_time=0.3)
    assert r.stop_reason == "max_time" and r.time_s < 1.5


def test_options_reach_nlopt():
    a = swarmfit.minimize(sphere, B3, method="nlopt:LN_BOBYQA", seed=0, max_evals=2000,
                          options={"xtol_rel": 1e-2})
    b = swarmfit.minimize(sphere, B3, method="nlopt:LN_BOBYQA", seed=0, max_evals=2000)
    assert a.nfev < b.nfev and a.stop_reason == "converged" and a.fun > b.fun
    c = swarmfit.minimize(sphere, B3, method="nlopt:GN_CRS2_LM", seed=0, max_evals=400,
                          options={"population": 50})
    d = swarmfit.minimize(sphere, B3, method="nlopt:GN_CRS2_LM", seed=0, max_evals=400)
    assert not np.array_equal(c.x, d.x)
    e = swarmfit.minimize(sphere, B3, method="nlopt:LN_NELDERMEAD", seed=0, max_evals=400,
                          options={"initial_step": 0.01})
    f = swarmfit.minimize(sphere, B3, method="nlopt:LN_NELDERMEAD", seed=0, max_evals=400)
    assert not np.array_equal(e.x, f.x)


@pytest.mark.parametrize("options, match", [
    ({"initial_step": -1}, "initial_step"),
    ({"fd": "backward"}, "options.fd"),
    ({"xtol": 1e-3}, "does not take 'xtol'"),
])
def test_bad_options(options, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(sphere, B3, method="nlopt:LD_MMA", seed=0, max_evals=100, options=options)


@pytest.mark.parametrize("name", ["LN_BOBYQA", "LD_LBFGS", "GN_CRS2_LM", "G_MLSL_LDS+LD_LBFGS", "AUGLAG+LN_COBYLA"])
def test_an_exception_in_the_objective_comes_out_with_its_type_and_the_best_point(name):
    calls = {"n": 0, "best": np.inf}

    def f(X):
        calls["n"] += 1
        if calls["n"] > 3:
            raise ZeroDivisionError("bad model")
        F = sphere(X)
        calls["best"] = min(calls["best"], F.min())
        return F

    with pytest.raises(ObjectiveError, match="ZeroDivisionError: bad model") as info:
        swarmfit.minimize(f, B3, method=f"nlopt:{name}", seed=0, max_evals=10_000)
    assert info.value.result.fun == calls["best"] and info.value.result.stop_reason == "error"


def test_stop_search_from_the_target_ends_nlopt_cleanly():
    r = swarmfit.minimize(sphere, B3, method="nlopt:GN_CRS2_LM", seed=0, max_evals=50_000, target=1e-3)
    assert r.stop_reason == "target" and r.fun <= 1e-3 and r.nfev < 50_000


@pytest.mark.parametrize("name", ["LD_LBFGS", "LD_TNEWTON", "LD_VAR2"])
def test_a_generic_nlopt_failure_is_not_success(name):
    """A gradient that contradicts the objective makes NLopt's line search give up with
    NLOPT_FAILURE (a bare RuntimeError): the run is ``failed``, not ``converged``."""
    wrong = Problem(sphere, B3, grad=lambda x: -2.0 * (x - 0.7) + 5.0)
    r = swarmfit.minimize(wrong, method=f"nlopt:{name}", seed=0, max_evals=500)
    assert r.stop_reason == "failed" and not r.success
    assert r.message.startswith("nlopt: ") and "gradient" in r.message
    assert np.isfinite(r.fun) and r.nfev >= 1  # the best point so far is kept
    right = Problem(sphere, B3, grad=lambda x: 2.0 * (x - 0.7))
    r = swarmfit.minimize(right, method=f"nlopt:{name}", seed=0, max_evals=500)
    assert r.success and r.stop_reason in ("converged", "max_evals") and r.fun < 1e-10


@pytest.mark.parametrize("code", [nlopt.FAILURE, nlopt.INVALID_ARGS, nlopt.OUT_OF_MEMORY, nlopt.FORCED_STOP])
def test_a_negative_result_code_returned_without_an_exception_is_a_failure(code, monkeypatch):
    monkeypatch.setattr(nlopt.opt, "optimize", lambda self, x: np.asarray(x))
    monkeypatch.setattr(nlopt.opt, "last_optimize_result", lambda self: code)
    r = swarmfit.minimize(sphere, B3, method="nlopt:LN_BOBYQA", seed=0, max_evals=100)
    assert r.stop_reason == "failed" and not r.success and r.info["nlopt_result"] == code
