"""The contract of ``Result.status`` and ``Result.success`` over every method (issue 25 item 3):
a problem that makes each method fail never comes back ``converged``.

Failing problems: an objective that is NaN (an error, with the best point so far), one that is
``+inf`` everywhere (no finite value: ``failed``), a budget of one evaluation (``limit``, not a
success), a start outside the box (refused), and a callback that raises ``StopIteration``
(``interrupted``)."""
import numpy as np
import pytest

import swarmfit
from swarmfit.errors import ObjectiveError, UserInputError
from swarmfit.optimisers import available_methods, resolve
from swarmfit.optimisers.scipy import algorithm_names
from swarmfit.problem import LinearPart, Problem

D = 3
BOUNDS = [(-5.0, 5.0)] * D
LEAST_SQUARES = {"scipy:least_squares", "scipy:least_squares-multistart"}
NEEDS_LINEAR_PART = {"varpro"}
METHODS = (available_methods()
           + [f"scipy:{name}" for name in algorithm_names()]
           + ["cma:ipop", "cma:bipop", "nlopt:LN_NELDERMEAD", "nlopt:LN_BOBYQA", "nlopt:LN_SBPLX",
              "nlopt:LD_LBFGS", "nlopt:LD_MMA", "nlopt:GN_CRS2_LM", "nlopt:GN_ISRES",
              "nlopt:G_MLSL_LDS+LD_LBFGS"])


T = np.linspace(0.0, 2.0, 30)


def separable(y):
    """y ~ beta exp(-theta t): one nonlinear and one linear parameter (variable projection's kind)."""
    def design(th):
        return np.exp(-np.asarray(th, dtype=float)[..., None, :] * T[:, None])

    lin = LinearPart(y=y, design=design, theta_bounds=[(0, 5)], batched=True,
                     to_full=lambda th, be: np.concatenate([th, be], axis=-1),
                     from_full=lambda x: (np.asarray(x)[..., :1], np.asarray(x)[..., 1:]))
    def jacobian(x):
        e = design(x[:1])[:, 0]
        return np.column_stack([-x[1] * T * e, e])

    return Problem.from_residuals(lambda x: design(x[:1]) @ x[1:] - y, [(0, 5), (-5, 5)], linear=lin,
                                  jacobian=jacobian,
                                  batch_residuals=lambda X: np.einsum("nmk,nk->nm", design(X[:, :1]), X[:, 1:]) - y)


def problem(method, value):
    """A problem whose every value is ``value`` (NaN, inf) away from the first point."""
    def fun(X):
        return np.full(len(X), value)

    if method in NEEDS_LINEAR_PART:
        return separable(np.full(T.size, value))
    if method in LEAST_SQUARES:
        return Problem.from_residuals(lambda x: np.full(4, value), BOUNDS)
    return Problem(fun, BOUNDS)


def sphere(method):
    if method in NEEDS_LINEAR_PART:
        return separable(2.0 * np.exp(-1.5 * T))
    if method in LEAST_SQUARES:
        return Problem.from_residuals(lambda x: x - 0.5, BOUNDS, jacobian=lambda x: np.eye(D))
    return Problem(lambda X: ((X - 0.5) ** 2).sum(axis=1), BOUNDS)


@pytest.mark.parametrize("method", METHODS)
def test_a_nan_objective_is_a_failure_never_converged(method):
    with pytest.raises(ObjectiveError, match="NaN") as info:
        swarmfit.minimize(problem(method, np.nan), method=method, seed=0, max_evals=500)
    r = info.value.result
    assert (r.stop_reason, r.status, r.success) == ("error", "failed", False)
    assert r.as_dict()["success"] is False


@pytest.mark.parametrize("method", METHODS)
def test_no_finite_value_anywhere_is_a_failure(method):
    try:
        r = swarmfit.minimize(problem(method, np.inf), method=method, seed=0, max_evals=300)
    except ObjectiveError as exc:  # a method may refuse an infinite start (least squares)
        r = exc.result
    assert r.status == "failed" and not r.success, r
    assert r.fun == np.inf and (r.nfev >= 1 or method in LEAST_SQUARES)


@pytest.mark.parametrize("method", METHODS)
def test_a_budget_of_one_evaluation_is_a_limit_not_a_success(method):
    r = swarmfit.minimize(sphere(method), method=method, seed=0, max_evals=1)
    assert (r.stop_reason, r.status, r.success, r.nfev) == ("max_evals", "limit", False, 1)


@pytest.mark.parametrize("method", METHODS)
def test_a_start_outside_the_box_is_refused(method):
    x0 = [6.0, 0.0] if method in NEEDS_LINEAR_PART else [6.0, 0.0, 0.0]
    with pytest.raises(UserInputError, match="x0: outside the bounds"):
        swarmfit.minimize(sphere(method), method=method, seed=0, x0=x0)


@pytest.mark.parametrize("method", METHODS)
def test_a_callback_raising_stopiteration_stops_the_run_and_says_so(method):
    seen = []

    def callback(intermediate_result):
        seen.append((intermediate_result.nit, intermediate_result.fun, intermediate_result.x.copy()))
        raise StopIteration

    r = swarmfit.minimize(sphere(method), method=method, seed=0, max_evals=20_000, callback=callback)
    assert (r.stop_reason, r.status, r.success) == ("callback", "interrupted", False)
    assert len(seen) == 1 and "StopIteration" in r.message
    nit, fun, x = seen[0]
    assert fun == r.fun and np.array_equal(x, r.x)


def test_a_callback_of_x_alone_is_called_with_the_best_point():
    xs = []
    r = swarmfit.minimize(sphere("pso"), method="pso", seed=0, max_evals=400, callback=xs.append)
    values = sphere("pso").fun(np.array(xs))
    assert len(xs) == r.nit and np.all(np.diff(values) <= 0) and values[-1] >= r.fun


@pytest.mark.parametrize("method", METHODS)
def test_infinite_bounds_local_methods_take_them_global_ones_refuse(method):
    bounds = [(-np.inf, np.inf), (0.0, np.inf), (-5.0, 5.0)]
    if method in NEEDS_LINEAR_PART:
        pytest.skip("varpro's box is its linear part's theta_bounds (finite by LinearPart's check)")
    if method in LEAST_SQUARES:
        p = Problem.from_residuals(lambda x: x - 0.5, bounds, jacobian=lambda x: np.eye(D),
                                   allow_infinite=True)
    else:
        p = Problem(sphere(method).fun, bounds, allow_infinite=True)
    if not resolve(method).infinite_bounds():
        with pytest.raises(UserInputError, match=r"bounds\[0\]: .* takes no infinite bound"):
            swarmfit.minimize(p, method=method, x0=[0.0, 1.0, 0.0])
        return
    r = swarmfit.minimize(p, method=method, x0=[3.0, 1.0, 0.0], seed=0, max_evals=5000)
    np.testing.assert_allclose(r.x, 0.5, atol=1e-3)
    assert r.status in ("converged", "limit")
    with pytest.raises(UserInputError, match="x0: required"):
        swarmfit.minimize(p, method=method)


def test_scipy_bounds_objects_are_accepted():
    from scipy.optimize import Bounds

    a = swarmfit.minimize(sphere("pso").fun, Bounds([-5.0] * D, [5.0] * D), method="pso", seed=2,
                          max_evals=300)
    b = swarmfit.minimize(sphere("pso").fun, BOUNDS, method="pso", seed=2, max_evals=300)
    assert np.array_equal(a.x, b.x)
    with pytest.raises(UserInputError, match=r"bounds\[1\]: pso searches a finite box"):
        swarmfit.minimize(sphere("pso").fun, Bounds([0.0, 0.0, 0.0], [1.0, np.inf, 1.0]), method="pso")


@pytest.mark.parametrize("method", ["dpso", "cma", "scipy:differential_evolution", "nlopt:GN_CRS2_LM"])
def test_rng_gives_the_numbers_of_seed(method):
    kw = dict(method=method, max_evals=400)
    by_seed = swarmfit.minimize(sphere(method), seed=7, **kw)
    by_rng = swarmfit.minimize(sphere(method), rng=7, **kw)
    by_sequence = swarmfit.minimize(sphere(method), rng=np.random.SeedSequence(7), **kw)
    assert np.array_equal(by_seed.x, by_rng.x) and np.array_equal(by_seed.x, by_sequence.x)
    assert by_seed.seed == by_rng.seed == by_sequence.seed == 7
    spawned = np.random.SeedSequence(7).spawn(1)[0]
    r = swarmfit.minimize(sphere(method), rng=spawned, **kw)
    assert r.seed is None and not np.array_equal(r.x, by_seed.x)
    again = swarmfit.minimize(sphere(method), rng=np.random.SeedSequence(7).spawn(1)[0], **kw)
    assert np.array_equal(r.x, again.x)
    generator = swarmfit.minimize(sphere(method), rng=np.random.default_rng(7), **kw)
    assert generator.seed is None


def test_seed_and_rng_together_are_refused():
    with pytest.raises(UserInputError, match="rng: give seed= or rng=, not both"):
        swarmfit.minimize(sphere("pso"), method="pso", seed=1, rng=1, max_evals=10)
