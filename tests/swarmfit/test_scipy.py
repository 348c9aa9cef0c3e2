"""scipy:<name>, "gradient" (interior point) and "nelder-mead" (downhill simplex)."""
import numpy as np
import pytest

import swarmfit
from swarmfit.errors import ObjectiveError, UserInputError
from swarmfit.optimisers.scipy import algorithm_names
from swarmfit.problem import Problem

B3 = [(-2.0, 2.0)] * 3


def sphere(X):
    return ((X - 0.7) ** 2).sum(axis=1)


class Recorder:
    def __init__(self, fun=sphere):
        self.fun, self.batches = fun, []

    def __call__(self, X):
        self.batches.append(X.copy())
        return self.fun(X)

    @property
    def points(self):
        return np.vstack(self.batches)


_GLOBAL_FAST = {"shgo": {"n": 30}}
_BUDGET = {"differential_evolution": 3000}


@pytest.mark.parametrize("name", [n for n in algorithm_names() if not n.startswith("least_squares")]
                         + ["gradient", "nelder-mead"])
def test_every_method_runs_in_budget_and_box(name):
    f = Recorder()
    method = name if name in ("gradient", "nelder-mead") else f"scipy:{name}"
    budget = _BUDGET.get(name, 400)
    r = swarmfit.minimize(f, B3, method=method, seed=0, max_evals=budget, options=_GLOBAL_FAST.get(name))
    X = f.points
    assert len(X) == r.nfev <= budget
    assert np.all(X >= -2.0) and np.all(X <= 2.0)
    assert r.fun < 1e-3, r


def test_gradient_is_scipys_interior_point_method_with_feasible_iterates():
    f = Recorder(lambda X: ((X - 2.0) ** 2).sum(1))  # optimum on the upper bound
    r = swarmfit.minimize(f, B3, method="gradient", seed=0, max_evals=3000)
    assert r.info["scipy_method"] == "tr_interior_point"
    assert np.all(f.points <= 2.0) and np.all(f.points >= -2.0)
    assert r.fun < 1e-6


def test_nelder_mead_is_adaptive_simplex_with_a_range_scaled_start():
    f = Recorder()
    r = swarmfit.minimize(f, B3, method="nelder-mead", seed=0, x0=[0.0, 0.0, 0.0], max_evals=2000)
    first = f.points[:4]  # the initial simplex: x0 and x0 + 10 % of each range
    np.testing.assert_allclose(first[1:] - first[0], 0.4 * np.eye(3))
    assert r.fun < 1e-12 and r.stop_reason == "converged"
    with pytest.raises(UserInputError, match="initial_step"):
        swarmfit.minimize(sphere, B3, method="nelder-mead", options={"initial_step": 2})


def test_differential_evolution_is_vectorised_and_seeded():
    f = Recorder()
    r = swarmfit.minimize(f, B3, method="scipy:differential_evolution", seed=0, max_evals=2000,
                          options={"popsize": 10, "polish": False})
    sizes = [len(b) for b in f.batches]
    assert max(sizes) == 30 and sizes.count(30) >= len(sizes) - 1  # one batch per generation
    again = swarmfit.minimize(sphere, B3, method="scipy:differential_evolution", seed=0, max_evals=2000,
                              options={"popsize": 10, "polish": False})
    assert np.array_equal(r.x, again.x)


def test_differential_evolution_polishes_with_batched_gradients():
    f = Recorder()
    r = swarmfit.minimize(f, B3, method="scipy:differential_evolution", seed=0, max_evals=20_000,
                          options={"maxiter": 5})
    assert r.fun < 1e-12  # five generations are far from it; the polish gets there
    assert (3 + 1) in [len(b) for b in f.batches]  # forward-difference batches


def residual_problem(jacobian=True):
    t = np.linspace(0, 1, 20)
    y = 1.5 * np.exp(-2.0 * t)

    def res(x):
        return x[0] * np.exp(-x[1] * t) - y

    def jac(x):
        e = np.exp(-x[1] * t)
        return np.column_stack([e, -x[0] * t * e])

    return Problem.from_residuals(res, [(0.0, 5.0), (0.0, 10.0)], jacobian=jac if jacobian else None)


@pytest.mark.parametrize("jacobian", [True, False])
def test_least_squares_uses_residuals_and_counts_every_residual_vector(jacobian):
    p = residual_problem(jacobian)
    calls = {"n": 0}
    inner = p.residuals

    def counted(x):
        calls["n"] += 1
        return inner(x)

    p.residuals = counted
    r = swarmfit.minimize(p, method="scipy:least_squares", seed=0, max_evals=500)
    np.testing.assert_allclose(r.x, [1.5, 2.0], rtol=1e-6)
    assert r.nfev == calls["n"] and r.stop_reason == "converged"
    assert (r.njev > 0) == jacobian


def test_least_squares_without_residuals_is_a_clear_error():
    with pytest.raises(UserInputError, match="needs a problem with residuals"):
        swarmfit.minimize(sphere, B3, method="scipy:least_squares")
    with pytest.raises(UserInputError, match="'trf' or 'dogbox'"):
        swarmfit.minimize(residual_problem(), method="scipy:least_squares", options={"method": "lm"})


def test_least_squares_multistart_runs_its_starts_and_beats_a_bad_single_start():
    # f = (x - 2)^2 + 9 sin^2(2x): local minima near multiples of pi/2, the global one near 1.6
    def res(x):
        return np.array([x[0] - 2.0, 3.0 * np.sin(2.0 * x[0])])

    p = Problem.from_residuals(res, [(-3.0, 3.0)], scale=1.0)
    grid = np.linspace(-3, 3, 600_001)
    best_x = grid[np.argmin((grid - 2.0) ** 2 + 9.0 * np.sin(2.0 * grid) ** 2)]
    single = swarmfit.minimize(p, method="scipy:least_squares", x0=[-2.5], seed=0, max_evals=2000)
    multi = swarmfit.minimize(p, method="scipy:least_squares-multistart", x0=[-2.5], seed=0,
                              max_evals=2000, options={"n_starts": 8})
    assert multi.info["starts_run"] == 8 and multi.stop_reason == "converged"
    assert abs(single.x[0] - best_x) > 1.0  # the bad start stays in its basin
    assert multi.x[0] == pytest.approx(best_x, abs=1e-4) and multi.fun < single.fun
    with pytest.raises(UserInputError, match="n_starts"):
        swarmfit.minimize(p, method="scipy:least_squares-multistart", options={"n_starts": 0})


def test_residuals_raising_keep_the_best_point():
    p = residual_problem()
    inner, calls = p.residuals, {"n": 0}

    def failing(x):
        calls["n"] += 1
        if calls["n"] > 4:
            raise OverflowError("model blew up")
        return inner(x)

    p.residuals = failing
    with pytest.raises(ObjectiveError, match="OverflowError") as info:
        swarmfit.minimize(p, method="scipy:least_squares", seed=0, max_evals=500)
    assert info.value.result.nfev == 4 and np.isfinite(info.value.result.fun)


@pytest.mark.parametrize("name, options, match", [
    ("L-BFGS-B", {"maxiterr": 3}, "does not take 'maxiterr'.*maxiter"),
    ("differential_evolution", {"pop_size": 3}, "does not take 'pop_size'"),
    ("least_squares", {"ftoll": 1e-3}, "does not take 'ftoll'"),
])
def test_option_typos_are_errors_not_scipy_warnings(name, options, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(residual_problem(), method=f"scipy:{name}", options=options, max_evals=100)


def test_names_are_case_insensitive_and_options_reach_scipy():
    a = swarmfit.minimize(sphere, B3, method="scipy:l-bfgs-b", seed=0, options={"maxiter": 1})
    b = swarmfit.minimize(sphere, B3, method="scipy:L-BFGS-B", seed=0)
    assert a.stop_reason == "max_iter" and b.stop_reason == "converged" and a.fun > b.fun


@pytest.mark.parametrize("method", ["scipy:least_squares", "scipy:least_squares-multistart"])
def test_ctrl_c_in_the_residuals_stops_with_the_best_point(method):
    p = residual_problem()
    inner, seen = p.residuals, []

    def interrupted(x):
        if len(seen) >= 6:
            raise KeyboardInterrupt
        r = inner(x)
        seen.append(float(r @ r) * p.scale)
        return r

    p.residuals = interrupted
    r = swarmfit.minimize(p, method=method, seed=0, max_evals=500)
    assert r.stop_reason == "interrupted" and r.nfev == 6 and r.fun == min(seen)


@pytest.mark.parametrize("message, stop_reason, status", [
    ("ABNORMAL_TERMINATION_IN_LNSRCH", "failed", "failed"),          # was reported as converged
    ("STOP: TOTAL NO. OF ITERATIONS REACHED LIMIT", "max_iter", "limit"),
])
def test_an_unsuccessful_scipy_end_is_never_converged(monkeypatch, message, stop_reason, status):
    """SciPy's ``success=False`` becomes a limit when its message says one, else a failure."""
    import scipy.optimize
    from scipy.optimize import OptimizeResult

    real = scipy.optimize.minimize

    def ends_badly(fun, x0, **kwargs):
        res = real(fun, x0, **kwargs)
        return OptimizeResult({**res, "success": False, "message": message})

    monkeypatch.setattr(scipy.optimize, "minimize", ends_badly)
    r = swarmfit.minimize(lambda X: (X**2).sum(1), [(-1, 1)] * 3, method="scipy:L-BFGS-B", seed=0)
    assert (r.stop_reason, r.status, r.success) == (stop_reason, status, status == "converged")
    assert message in r.message
