"""Generalised pattern search with Latin-hypercube search steps."""
import numpy as np
import pytest

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.optimisers.pattern import latin_hypercube

B = [(-5.0, 5.0)] * 4


class Recorder:
    def __init__(self, fun):
        self.fun, self.batches = fun, []

    def __call__(self, X):
        self.batches.append(X.copy())
        return self.fun(X)


@pytest.mark.parametrize("n, d", [(1, 1), (7, 3), (50, 10)])
def test_latin_hypercube_puts_one_point_in_every_stratum(n, d):
    bounds = np.column_stack([np.arange(d) - 1.0, np.arange(d) * 2.0 + 1.0])
    X = latin_hypercube(np.random.default_rng(n), n, bounds)
    u = (X - bounds[:, 0]) / (bounds[:, 1] - bounds[:, 0])
    assert X.shape == (n, d) and np.all((u >= 0) & (u < 1))
    for j in range(d):
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))


def test_search_step_then_compass_polls_as_batches():
    f = Recorder(lambda X: ((X - 0.7) ** 2).sum(1))
    r = swarmfit.minimize(f, B, method="pattern", seed=0, max_evals=5000, options={"n_starts": 1})
    sizes = [len(b) for b in f.batches]
    assert sizes[0] == 15 * 4  # the Latin-hypercube search step
    assert set(sizes[1:]) <= set(range(1, 2 * 4 + 1)) and sizes.count(8) > len(sizes) // 2
    assert r.nit == len(sizes) - 1 and r.stop_reason == "converged" and r.fun < 1e-12


def test_polls_are_compass_steps_on_a_shrinking_mesh():
    f = Recorder(lambda X: ((X - 0.7) ** 2).sum(1))
    swarmfit.minimize(f, B, method="pattern", seed=0, max_evals=5000, options={"initial_mesh": 0.25,
                                                                              "n_starts": 1})
    first_poll = f.batches[1]
    centre = first_poll.mean(axis=0) if len(first_poll) == 8 else None
    steps = np.abs(first_poll - centre)
    assert np.allclose(np.sort(steps, axis=1)[:, -1], 0.25 * 10) and np.allclose(np.sort(steps, axis=1)[:, :-1], 0)
    last = f.batches[-1]
    assert np.ptp(last, axis=0).max() < 1e-6 * 10


def test_extreme_barrier_keeps_every_point_feasible_and_reaches_a_corner():
    f = Recorder(lambda X: ((X - 5.0) ** 2).sum(1))
    r = swarmfit.minimize(f, B, method="pattern", seed=1, max_evals=5000)
    X = np.vstack(f.batches)
    assert np.all(X >= -5.0) and np.all(X <= 5.0)
    assert r.fun < 1e-12


def test_restarts_from_new_latin_hypercubes_help_on_a_multimodal_function():
    def rastrigin(X):
        return (X ** 2 - 10 * np.cos(2 * np.pi * X) + 10).sum(1)

    b = [(-5.12, 5.12)] * 3
    one = [swarmfit.minimize(rastrigin, b, method="pattern", seed=s, max_evals=20_000,
                             options={"n_starts": 1}).fun for s in range(8)]
    many = [swarmfit.minimize(rastrigin, b, method="pattern", seed=s, max_evals=20_000,
                              options={"n_starts": 30}).fun for s in range(8)]
    r = swarmfit.minimize(rastrigin, b, method="pattern", seed=0, max_evals=20_000, options={"n_starts": 30})
    assert r.info["starts_run"] == 30
    assert np.median(many) < np.median(one) and all(m <= 2.0 for m in many)


def test_by_default_it_restarts_until_the_budget_and_once_without_one():
    f = lambda X: ((X - 0.7) ** 2).sum(1)  # noqa: E731
    r = swarmfit.minimize(f, B, method="pattern", seed=0, max_evals=20_000)
    assert r.stop_reason == "max_evals" and r.nfev == 20_000 and r.info["starts_run"] > 2
    r = swarmfit.minimize(f, B, method="pattern", seed=0)
    assert r.stop_reason == "converged" and r.info["starts_run"] == 1


def test_x0_competes_with_the_first_design():
    r = swarmfit.minimize(lambda X: ((X - 0.7) ** 2).sum(1), B, method="pattern", seed=0,
                          x0=[0.7] * 4, max_evals=100)
    assert r.fun == 0.0


@pytest.mark.parametrize("options, match", [
    ({"n_starts": 0}, "n_starts"),
    ({"lhs_points": 2.5}, "lhs_points"),
    ({"initial_mesh": 0.9}, "initial_mesh"),
    ({"contraction": 1.0}, "contraction"),
    ({"expansion": 0.5}, "expansion"),
    ({"mesh_tol": 0}, "mesh_tol"),
])
def test_bad_options(options, match):
    with pytest.raises(UserInputError, match=match):
        swarmfit.minimize(lambda X: (X ** 2).sum(1), B, method="pattern", options=options, max_evals=10)
