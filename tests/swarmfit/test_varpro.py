import numpy as np
import pytest

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.optimisers import varpro, varpro_polish, varpro_projection
from swarmfit.problem import LinearPart, Problem

T = np.linspace(0, 2, 60)


def _two_exp_problem(y):
    """y ~ beta1 exp(-th1 t) + beta2 exp(-th2 t): separable, two nonlinear parameters."""
    def design(th):
        th = np.asarray(th, dtype=float)
        return np.exp(-th[..., None, :] * T[:, None])

    def to_full(th, be):
        return np.concatenate([th, be], axis=-1)

    def from_full(x):
        x = np.asarray(x)
        return x[..., :2], x[..., 2:]

    def batch_res(X):
        return np.einsum("nmk,nk->nm", design(X[:, :2]), X[:, 2:]) - y

    def res(x):
        return design(x[:2]) @ x[2:] - y

    def jac(x):
        E = design(x[:2])
        return np.column_stack([-x[2] * T * E[:, 0], -x[3] * T * E[:, 1], E])

    lin = LinearPart(y=y, design=design, theta_bounds=[(0, 10), (0, 10)], to_full=to_full,
                     from_full=from_full, batched=True)
    return Problem.from_residuals(res, [(0, 10), (0, 10), (-10, 10), (-10, 10)], jacobian=jac,
                                  batch_residuals=batch_res, linear=lin)


def test_recovers_separable_optimum_and_counts_evaluations():
    y = 3 * np.exp(-1.0 * T) - 2 * np.exp(-5.0 * T)
    p = _two_exp_problem(y)
    calls = {"n": 0}
    fun = p.fun

    def counting(X):
        calls["n"] += len(X)
        return fun(X)

    p.fun = counting
    r = swarmfit.minimize(p, method="varpro", seed=0)
    assert r.fun < 1e-16
    th = np.sort(r.x[:2])
    np.testing.assert_allclose(th, [1.0, 5.0], atol=1e-6)
    # every design point is counted (most values come from the projection itself, whose
    # residuals are the problem's: see test_recorded_values_are_the_objective)
    assert r.nfev >= varpro.DEFAULTS["n_init"] and r.nfev >= calls["n"]
    assert r.njev > 0 and r.stop_reason == "converged"


def test_recorded_values_are_the_objective(monkeypatch):
    """Values varpro records without calling the objective equal the objective at the
    recorded points (to rounding), for a plain and for a norm-bounded linear part."""
    from puttstat import model
    from swarmfit.evaluation import Evaluator

    checked = []
    record = Evaluator.record

    def checking(self, X, F, freeze=None):
        points = np.array([X(i) for i in range(len(F))]) if callable(X) else np.atleast_2d(X)
        exact = self.problem.fun(points)
        np.testing.assert_allclose(F, exact, rtol=1e-9, atol=1e-12)
        if freeze is not None:    # a snapshot builds the same point
            np.testing.assert_array_equal(np.array([freeze(i)() for i in range(len(F))]), points)
        checked.append(len(F))
        return record(self, X, F, freeze=freeze)

    monkeypatch.setattr(Evaluator, "record", checking)
    y = 3 * np.exp(-1.0 * T) - 2 * np.exp(-5.0 * T)
    swarmfit.minimize(_two_exp_problem(y), method="varpro", seed=0)
    t = np.arange(0.0, 150.0)
    truth = np.array([30.0, 0.02, 0.3, 35.0, 0.04, -1.0, 20.0, 0.045, 2.0])
    y = model.curve(truth, t) + np.random.default_rng(1).normal(0, 0.8, t.size)
    p = model.stroke_problem(t, y)
    r = swarmfit.minimize(p, method="varpro", seed=0)
    assert sum(checked) > varpro.DEFAULTS["n_init"]
    assert r.fun == pytest.approx(float(p.fun(r.x[None, :])[0]), rel=1e-9)


def test_budget_is_never_exceeded_and_seed_reproducible():
    y = 3 * np.exp(-1.0 * T) - 2 * np.exp(-5.0 * T)
    p = _two_exp_problem(y)
    r = swarmfit.minimize(p, method="varpro", seed=3, max_evals=300)
    assert r.nfev == 300 and r.stop_reason == "max_evals"
    a = swarmfit.minimize(p, method="varpro", seed=5)
    b = swarmfit.minimize(p, method="varpro", seed=5)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.nfev == b.nfev


def test_project_solves_linear_least_squares():
    rng = np.random.default_rng(0)
    y = rng.normal(size=T.size)
    p = _two_exp_problem(y)
    Th = np.array([[1.0, 3.0], [0.5, 7.0]])
    B = varpro.project(p.linear, Th)
    for th, be in zip(Th, B):
        A = p.linear.design(th)
        np.testing.assert_allclose(be, np.linalg.lstsq(A, y, rcond=None)[0], rtol=1e-6)


def test_swarm_search_option_and_bad_options():
    y = 3 * np.exp(-1.0 * T) - 2 * np.exp(-5.0 * T)
    p = _two_exp_problem(y)
    r = swarmfit.minimize(p, method="varpro", seed=0, options={"search": "pso", "swarm_evals": 800})
    assert r.fun < 1e-12
    with pytest.raises(UserInputError, match="search"):
        swarmfit.minimize(p, method="varpro", seed=0, options={"search": "lattice"})
    with pytest.raises(UserInputError, match="column_owner"):
        swarmfit.minimize(p, method="varpro", seed=0, options={"search": "grid"})
    with pytest.raises(UserInputError, match="n_init"):
        swarmfit.minimize(p, method="varpro", seed=0, options={"n_init": 0})
    plain = Problem(lambda X: (X ** 2).sum(1), [(-1, 1)])
    with pytest.raises(UserInputError, match="linear part"):
        swarmfit.minimize(plain, method="varpro", seed=0)


def test_polish_crosses_phase_wrap_with_canonical_hook():
    from puttstat import model

    t = np.arange(0.0, 200.0)
    truth = np.array([20.0, 0.02, 3.1, 5.0, 0.035, -3.1, 2.0, 0.045, 0.5])
    y = model.curve(truth, t)
    p = model.stroke_problem(t, y)
    # start across the wrap from the optimum: with the hook the polish reaches it
    x0 = model.canonical(truth + np.array([0, 0, 0.2, 0, 0, -0.2, 0, 0, 0]))
    r = swarmfit.minimize(p, method="varpro", seed=0, x0=x0, options={"n_init": 16, "n_polish": 1})
    assert r.fun < 1e-10


def test_grid_sizes_give_about_the_target_count_with_equal_spacing():
    from swarmfit.optimisers.varpro import grid_combinations, grid_sizes

    widths = np.array([0.03, 0.05, 0.05])
    for n in (64, 512, 2000):
        sizes = grid_sizes(widths, [[1, 2]], n)
        count = len(grid_combinations(sizes, [[1, 2]]))
        assert n <= count <= 1.6 * n
        spacing = widths / sizes
        assert spacing.max() / spacing.min() < 1.35
    combos = grid_combinations(np.array([2, 4, 4]), [[1, 2]])
    assert len(combos) == 2 * 6 and np.all(combos[:, 1] < combos[:, 2])


def _stroke_problem(seed=1, truth=(30.0, 0.02, 0.3, 35.0, 0.04, -1.0, 20.0, 0.045, 2.0)):
    from puttstat import model

    t = np.arange(0.0, 150.0)
    y = model.curve(np.array(truth), t) + np.random.default_rng(seed).normal(0, 0.8, t.size)
    return model.stroke_problem(t, y)


def test_feasible_projection_keeps_every_pair_within_its_bound():
    p = _stroke_problem()
    lin = p.linear
    tb = lin.theta_bounds
    rng = np.random.default_rng(0)
    Theta = tb[:, 0] + (tb[:, 1] - tb[:, 0]) * rng.random((400, 3))
    free = varpro_projection.Projection(lin, Theta, 1e-10)
    P = varpro_projection.feasible_projection(lin, Theta, 1e-10)
    assert np.all(P.norms() <= lin.group_radius * (1 + 1e-9))
    assert P.capped.any() and not P.capped.all()
    # rows that needed no cap are the plain least-squares solution, capped pairs sit on R
    plain = ~P.capped.any(axis=1)
    np.testing.assert_allclose(P.beta[plain], free.beta[plain], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(P.norms()[P.capped], np.broadcast_to(lin.group_radius, P.capped.shape)[P.capped])
    # and a projection is never worse than the capped-coefficient points it stands for
    assert np.all(P.cost[~plain] >= free.cost[~plain] - 1e-9)


def _full_design_derivative(lin):
    """The general ``(n, k, m, p)`` derivative spelled out from the compact column form."""
    def derivative(theta, A):
        D = lin.column_derivative(theta, A)
        return D[:, None, :, :] * lin.owner_matrix.T[None, :, None, :]
    return derivative


@pytest.mark.parametrize("form", ["column", "design"])
@pytest.mark.parametrize("caps", [(False, False, False), (False, True, True)])
def test_projected_jacobian_matches_finite_differences(caps, form):
    import dataclasses

    from swarmfit.evaluation import Evaluator

    p = _stroke_problem()
    lin = p.linear
    if form == "design":
        lin = dataclasses.replace(lin, column_derivative=None, design_derivative=_full_design_derivative(lin))
    theta = np.array([[0.015, 0.03, 0.045]])
    capped, phase = np.array([caps]), np.array([[0.0, 0.3, -1.0]])
    P = varpro_projection.Projection(lin, theta, 1e-10, capped, phase)
    analytic = varpro_polish._profile_jacobian(lin, P, Evaluator(p), 1e-10)[0]
    z0 = np.concatenate([theta[0], phase[0]])
    for i in range(6):
        if i >= 3 and not caps[i - 3]:
            assert np.all(analytic[:, i] == 0)      # a free pair's phase is not a parameter
            continue
        h = 1e-7 if i < 3 else 1e-6
        z = z0.copy()
        z[i] += h
        Q = varpro_projection.Projection(lin, z[None, :3], 1e-10, capped, z[None, 3:])
        fd = (Q.r[0] - P.r[0]) / h
        assert np.max(np.abs(analytic[:, i] - fd)) <= 1e-4 * np.max(np.abs(fd))


def test_linear_part_validates_norm_bounds_and_column_owner():
    design = lambda th: np.ones((3, 4))  # noqa: E731
    with pytest.raises(UserInputError, match="two indices"):
        LinearPart(y=np.zeros(3), design=design, theta_bounds=[(0, 1)], to_full=None,
                   from_full=None, norm_bounds=[([0, 1, 2], 1.0)])
    with pytest.raises(UserInputError, match="disjoint"):
        LinearPart(y=np.zeros(3), design=design, theta_bounds=[(0, 1)], to_full=None,
                   from_full=None, norm_bounds=[([0, 1], 1.0), ([1, 2], 1.0)])
    with pytest.raises(UserInputError, match="positive"):
        LinearPart(y=np.zeros(3), design=design, theta_bounds=[(0, 1)], to_full=None,
                   from_full=None, norm_bounds=[([0, 1], -1.0)])
    with pytest.raises(UserInputError, match="column_owner"):
        LinearPart(y=np.zeros(3), design=design, theta_bounds=[(0, 1)], to_full=None,
                   from_full=None, column_owner=[0, 0, 1, 1])
    with pytest.raises(UserInputError, match="column_derivative: needs column_owner"):
        LinearPart(y=np.zeros(3), design=design, theta_bounds=[(0, 1)], to_full=None,
                   from_full=None, column_derivative=lambda th, A: A)


def test_bounded_optimum_beats_or_matches_clipped_full_polish():
    """A stroke whose optimum has amplitudes on their bound (a = 35): the default (grid,
    projected polish with caps) reaches the optimum of polishing every candidate in all
    parameters from a dense design within the issue's +0.1 % (this stroke's optimum lies
    in a flat valley -- an amplitude traded against a small frequency -- where the last
    0.05 % needs thousands of residuals), over several seeds."""
    p = _stroke_problem(truth=(30.0, 0.02, 0.3, 60.0, 0.04, -1.0, 20.0, 0.045, 2.0))
    for seed in range(3):
        ours = swarmfit.minimize(p, method="varpro", seed=seed)
        dense = swarmfit.minimize(p, method="varpro", seed=100 + seed,
                                  options={"polish": "full", "search": "kronecker", "n_init": 2048,
                                           "n_polish": 8})
        assert ours.fun <= dense.fun * (1 + 1e-3)
        assert np.max(ours.x[0::3]) >= 35.0 - 1e-6       # a bound is active


def test_grid_population_is_built_on_first_access_and_pickles_as_an_array():
    import pickle

    from swarmfit.result import LazyPopulation

    p = _stroke_problem()
    r = swarmfit.minimize(p, method="varpro", seed=3)
    assert isinstance(object.__getattribute__(r, "population"), LazyPopulation)
    back = pickle.loads(pickle.dumps(r))
    pop = r.population
    assert isinstance(pop, np.ndarray) and pop.shape == (len(r.population_fun), p.dim)
    np.testing.assert_array_equal(back.population, pop)
    # each screened point is a point of the box whose objective is the recorded value
    assert np.all((pop >= p.lower) & (pop <= p.upper))
    np.testing.assert_allclose(p.fun(pop), r.population_fun, rtol=1e-9, atol=1e-12)


def test_spd_solve_matches_numpy_and_falls_back():
    rng = np.random.default_rng(4)
    B = rng.normal(size=(9, 9))
    M, b = B @ B.T + np.eye(9), rng.normal(size=9)
    np.testing.assert_allclose(varpro_projection.solve_spd(M, b), np.linalg.solve(M, b), rtol=1e-10)
    indefinite = np.array([[1.0, 2.0], [2.0, 1.0]])            # Cholesky fails, solve does not
    np.testing.assert_allclose(varpro_projection.solve_spd(indefinite, np.array([1.0, 2.0])), [1.0, 0.0])
    assert varpro_projection.solve_spd(np.zeros((2, 2)), np.array([1.0, 2.0])) is None


def test_evaluator_builds_a_frozen_best_point_only_when_read():
    from swarmfit.evaluation import Evaluator
    from swarmfit.problem import Problem

    ev = Evaluator(Problem(lambda X: (X**2).sum(1), [(-1, 1)]))
    rows = np.array([[0.5], [0.2], [0.9]])
    built = []

    def freeze(i):
        snapshot = rows[i].copy()
        return lambda: built.append(i) or snapshot

    ev.record(lambda i: rows[i], (rows**2).sum(1), freeze=freeze)
    rows[:] = 7.0                      # the method's arrays change afterwards
    assert built == [] and ev.best_f == pytest.approx(0.04)
    assert ev.best_x.tolist() == [0.2] and built == [1]
    ev.best_x                          # built once
    assert built == [1] and ev.nfev == 3


def test_grid_caps_only_where_it_can_change_the_best_points(monkeypatch):
    """Scaling instead of re-solving the hopeless over-bound grid points leaves the best
    grid points (the polish's candidates) exactly as with every point capped."""
    from swarmfit.evaluation import Evaluator

    every = lambda P, n_keep: np.ones(len(P.g0), dtype=bool)  # noqa: E731
    shortcut = []
    for seed in range(5):
        p = _stroke_problem(seed=seed)
        opts = dict(varpro.DEFAULTS)
        runs = []
        for mask in (varpro._worth_capping, every):
            monkeypatch.setattr(varpro, "_worth_capping", mask)
            runs.append(varpro._grid_stage(Evaluator(p), p.linear, np.random.default_rng(seed), opts, [[1, 2]])[1])
        fast, full = runs
        top = np.argsort(full)[:4 * opts["n_polish"]]
        np.testing.assert_array_equal(np.argsort(fast)[:len(top)], top)
        np.testing.assert_allclose(fast[top], full[top], rtol=1e-12)
        shortcut.append(np.any(np.abs(fast - full) > 1e-9 * full))
    assert any(shortcut)                                       # (and it was taken)
