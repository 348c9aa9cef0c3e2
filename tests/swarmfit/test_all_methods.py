"""Shared behaviour of every method: solves the 10-D sphere within a stated budget, exact
budgets, bit-identical reproduction, no global random state touched, clear errors, the
best point surviving an exception or Ctrl-C, and the time limit."""
import importlib.util
import random

import numpy as np
import pytest
import scipy.optimize  # noqa: F401

import swarmfit
from swarmfit.errors import ObjectiveError, UserInputError
from swarmfit.problem import Problem

D = 10
BOUNDS = [(-5.0, 5.0)] * D
OPTIMUM = 0.7  # off-centre: no method gets the answer from a centre bias

#: Evaluations each method is given to reach f <= 1e-6 on the 10-D sphere in [-5, 5]^10.
#: About 1.5-2x the largest count seen over seeds 0-5 while tuning; the test uses other
#: seeds. (pso and dpso: the golf-paper settings of their modules, nothing tuned here.)
BUDGET = {
    "pso": 15_000,
    "dpso": 150_000,
    "pattern": 6_000,
    "gradient": 300,
    "nelder-mead": 1_500,
    "cma": 2_500,
    "cma:ipop": 2_500,
    "nlopt:LN_NELDERMEAD": 5_000,
    "nlopt:LN_BOBYQA": 200,
    "nlopt:LN_SBPLX": 1_500,
    "nlopt:LD_LBFGS": 200,
    "nlopt:LD_MMA": 400,
    "nlopt:GN_CRS2_LM": 10_000,
    "nlopt:G_MLSL_LDS+LD_LBFGS": 300,
    "nlopt:GN_ISRES": 100_000,  # reaches 1e-6 at 57k-67k evaluations (seeds 0-5)
    "scipy:L-BFGS-B": 200,
    "scipy:differential_evolution": 30_000,
    "scipy:least_squares": 50,  # on the sphere written as residuals x - 0.7 with its Jacobian
}
METHODS = list(BUDGET)
LEAST_SQUARES = {"scipy:least_squares", "scipy:least_squares-multistart"}


def _needs_module(method):
    """pso/dpso are written in parallel; skip (with the reason) until their module exists."""
    name = method.split(":")[0]
    if name in ("pso", "dpso") and importlib.util.find_spec(f"swarmfit.optimisers.{name}") is None:
        return pytest.mark.skip(reason=f"swarmfit/optimisers/{name}.py is not there yet")
    return ()


PARAMS = [pytest.param(m, marks=_needs_module(m), id=m) for m in METHODS]
PARAMS_PLUS = PARAMS + [pytest.param("cma:bipop", id="cma:bipop"),
                        pytest.param("scipy:least_squares-multistart", id="scipy:least_squares-multistart")]


def sphere(X):
    return ((X - OPTIMUM) ** 2).sum(axis=1)


def rosenbrock(X):
    return (100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1.0 - X[:, :-1]) ** 2).sum(axis=1)


def sphere_problem(method):
    if method in LEAST_SQUARES:
        return Problem.from_residuals(lambda x: x - OPTIMUM, BOUNDS, jacobian=lambda x: np.eye(D),
                                      batch_residuals=lambda X: X - OPTIMUM, scale=1.0)
    return Problem(sphere, BOUNDS)


def rosenbrock_problem(method):
    if method in LEAST_SQUARES:
        def res(x):
            return np.concatenate([10.0 * (x[1:] - x[:-1] ** 2), 1.0 - x[:-1]])
        return Problem.from_residuals(res, BOUNDS, scale=1.0)  # no Jacobian: finite differences
    return Problem(rosenbrock, BOUNDS)


@pytest.mark.parametrize("method", PARAMS)
@pytest.mark.parametrize("seed", [11, 12])
def test_solves_the_10d_sphere_within_its_stated_budget(method, seed):
    r = swarmfit.minimize(sphere_problem(method), method=method, seed=seed,
                          max_evals=BUDGET[method], target=1e-6)
    assert r.fun <= 1e-6, f"{method}: {r}"
    assert r.stop_reason == "target" and r.nfev <= BUDGET[method]
    assert np.all(r.x >= -5) and np.all(r.x <= 5)
    np.testing.assert_allclose(r.x, OPTIMUM, atol=2e-3)


@pytest.mark.parametrize("method", PARAMS_PLUS)
def test_budget_exact_seed_reproducible_and_no_global_state_touched(method):
    budget = 157  # cuts every batch size; Rosenbrock keeps every method busy past it
    np_state, py_state = np.random.get_state(), random.getstate()
    a = swarmfit.minimize(rosenbrock_problem(method), method=method, seed=5, max_evals=budget)
    b = swarmfit.minimize(rosenbrock_problem(method), method=method, seed=5, max_evals=budget)
    c = swarmfit.minimize(rosenbrock_problem(method), method=method, seed=6, max_evals=budget)
    assert a.nfev == budget and a.stop_reason == "max_evals"
    assert a.trace["nfev"].iloc[-1] == budget
    assert np.array_equal(a.x, b.x) and a.fun == b.fun and a.nfev == b.nfev
    assert a.trace["best"].tolist() == b.trace["best"].tolist()
    assert not np.array_equal(a.x, c.x)
    after = np.random.get_state()
    assert after[0] == np_state[0] and np.array_equal(after[1], np_state[1]) and after[2:] == np_state[2:]
    assert random.getstate() == py_state


@pytest.mark.parametrize("method", PARAMS_PLUS)
def test_option_typo_is_a_clear_error(method):
    with pytest.raises(UserInputError, match="no_such_option"):
        swarmfit.minimize(sphere_problem(method), method=method, seed=0, max_evals=50,
                          options={"no_such_option": 1})


@pytest.mark.parametrize("method, match", [
    ("nlopt:LN_FOO", "unknown nlopt algorithm 'LN_FOO'.*LN_BOBYQA"),
    ("nlopt:G_MLSL_LDS", "needs its local optimiser"),
    ("nlopt:LN_BOBYQA+LD_LBFGS", "takes no local optimiser"),
    ("nlopt:G_MLSL+GN_CRS2_LM", "not an nlopt local algorithm"),
    ("nlopt:LD_LBFGS_NOCEDAL", "unknown nlopt algorithm"),  # not compiled into NLopt
    ("scipy:nonexistent", "unknown scipy method 'nonexistent'.*L-BFGS-B"),
    ("scipy:BFGS", "unknown scipy method"),  # no bounds
    ("cma:lmm", "unknown CMA-ES variant"),
])
def test_unknown_algorithm_names_list_the_valid_ones(method, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(sphere, BOUNDS, method=method, seed=0, max_evals=10)


class Failing:
    """Sphere that raises (or is interrupted) once ``after`` points have been evaluated."""

    def __init__(self, after, exc):
        self.after, self.exc, self.seen, self.best = after, exc, 0, np.inf

    def __call__(self, X):
        if self.seen >= self.after:
            raise self.exc
        F = sphere(X)
        self.seen += len(X)
        self.best = min(self.best, float(F.min()))
        return F


@pytest.mark.parametrize("method", PARAMS)
def test_an_objective_that_raises_keeps_the_best_point(method):
    if method in LEAST_SQUARES:
        pytest.skip("least squares evaluates residuals; see test_scipy")
    f = Failing(20, RuntimeError("disk on fire"))
    with pytest.raises(ObjectiveError, match="disk on fire") as info:
        swarmfit.minimize(f, BOUNDS, method=method, seed=3, max_evals=10_000)
    r = info.value.result
    assert r.stop_reason == "error" and r.nfev == f.seen >= 20
    assert r.status == "failed" and not r.success
    assert r.fun == f.best and np.isfinite(r.x).all()
    np.testing.assert_allclose(sphere(r.x[None, :])[0], r.fun)


@pytest.mark.parametrize("method", PARAMS)
def test_ctrl_c_in_the_objective_stops_with_the_best_point(method):
    if method in LEAST_SQUARES:
        pytest.skip("least squares evaluates residuals; see test_scipy")
    f = Failing(20, KeyboardInterrupt())
    r = swarmfit.minimize(f, BOUNDS, method=method, seed=3, max_evals=10_000)
    assert r.stop_reason == "interrupted" and r.nfev == f.seen and r.fun == f.best
    assert r.status == "interrupted" and not r.success


class VirtualClock:
    """A stand-in for the evaluator's ``time`` module: each objective call takes ``tick``
    seconds of this clock and nothing else does, so a time limit is a count of calls."""

    def __init__(self, tick: float):
        self.now, self.tick = 0.0, tick

    def perf_counter(self) -> float:
        return self.now

    def advance(self) -> None:
        self.now += self.tick


@pytest.mark.parametrize("method", PARAMS)
def test_max_time_is_honoured(method, monkeypatch):
    """Every method stops with ``max_time`` at the first check past the limit: 0.25 s of
    objective calls taking 0.01 s each (a virtual clock, the same on a loaded machine)."""
    import swarmfit.evaluation

    clock = VirtualClock(0.01)
    monkeypatch.setattr(swarmfit.evaluation, "time", clock)
    base = rosenbrock_problem(method)

    def slow(X):
        clock.advance()
        return base.fun(X)

    def slow_residuals(x):
        clock.advance()
        return base.residuals(x)

    problem = Problem(slow, BOUNDS, residuals=slow_residuals if base.residuals else None,
                      scale=base.scale)
    r = swarmfit.minimize(problem, method=method, seed=0, max_time=0.25)
    assert r.stop_reason == "max_time"
    assert 0.25 <= r.time_s <= 0.25 + 0.01 + 1e-9  # stopped by the call that crossed the limit
