"""swarmfit.walkers: independent walkers strictly inside the support."""
from __future__ import annotations

import numpy as np

from swarmfit.walkers import initial_ensemble, walkers_independent


def test_walkers_independent_refuses_constant_and_collinear_ensembles():
    rng = np.random.default_rng(0)
    Z = rng.standard_normal((10, 3))
    assert walkers_independent(Z)
    flat = Z.copy()
    flat[:, 1] = 0.05                                   # one coordinate shared by every walker
    assert not walkers_independent(flat)
    line = Z.copy()
    line[:, 2] = 2 * line[:, 0] - line[:, 1]            # an exact linear relation
    assert not walkers_independent(line)
    assert not walkers_independent(Z[:3])               # fewer walkers than coordinates + 1


def test_points_on_a_bound_and_a_grid_give_independent_walkers_inside():
    """Points that all share one coordinate value on its bound (a grid search's capped
    points) still give independent walkers strictly inside the box, for every seed."""
    lo, hi = np.array([0.0, 0.0]), np.array([1.0, 1.0])
    points = np.column_stack([np.linspace(0.2, 0.4, 30), np.ones(30)])      # x1 on its bound
    for seed in range(50):
        Z, src = initial_ensemble(np.array([0.3, 1.0]), np.diag([0.01, 1e-8]), lo, hi, 12,
                                  np.random.default_rng(seed), lambda Z: np.zeros(len(Z)), points=points)
        assert src == "population" and walkers_independent(Z)
        assert np.all((Z > lo) & (Z < hi))
