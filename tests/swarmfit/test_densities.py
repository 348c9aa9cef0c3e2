"""swarmfit.densities (and the posterior fields of Problem / LinearPart)."""
from __future__ import annotations

import numpy as np
import pytest

from swarmfit.densities import Conditional, MarginalTarget
from swarmfit.errors import UserInputError
from swarmfit.problem import LinearPart, Problem


def _lin(truncation_draws=0):
    t = np.linspace(0.0, 2.0, 30)
    y = 1.5 * np.exp(-0.7 * t) + 0.2 + 0.01 * np.random.default_rng(0).standard_normal(t.size)

    def design(th):
        th = np.atleast_2d(th)
        return np.stack([np.exp(-th[:, :1] * t), np.ones((len(th), t.size))], axis=2)

    return LinearPart(y=y, design=design, theta_bounds=[(0.1, 3.0)], batched=True,
                      to_full=lambda th, b: np.column_stack([th, b]),
                      from_full=lambda X: (X[..., :1], X[..., 1:]), truncation_draws=truncation_draws)


def test_solve_is_a_named_conditional_solution_matching_least_squares():
    lin = _lin()
    target = MarginalTarget(lin, None, None)
    theta = np.array([[0.5], [0.7], [2.0]])
    sol = target.solve(theta)
    assert isinstance(sol, Conditional) and sol._fields == (
        "design", "beta_hat", "chol", "logdet", "S", "ok", "residuals")
    for i, th in enumerate(theta):
        A = lin.design(th[None])[0]
        beta, *_ = np.linalg.lstsq(A, lin.y, rcond=None)
        np.testing.assert_allclose(sol.beta_hat[i], beta, rtol=1e-9)
        np.testing.assert_allclose(sol.residuals[i], lin.y - A @ beta, atol=1e-10)
        np.testing.assert_allclose(sol.S[i], np.sum((lin.y - A @ beta) ** 2), rtol=1e-9)
        np.testing.assert_allclose(sol.chol[i] @ sol.chol[i].T, A.T @ A, rtol=1e-9)
        assert sol.logdet[i] == pytest.approx(np.linalg.slogdet(A.T @ A)[1], rel=1e-9)
    assert sol.ok.all()
    # the marginal peaks near the rate the data were made with
    grid = np.linspace(0.1, 3.0, 300)[:, None]
    assert abs(grid[np.argmax(target(grid)), 0] - 0.7) < 0.05


def test_linear_part_and_problem_posterior_fields_are_checked():
    assert _lin().bounded and _lin().inside_bounds is None and _lin(16).truncation_draws == 16
    for bad in (-1, 2.5, True):
        with pytest.raises(UserInputError, match="truncation_draws"):
            _lin(bad)
    p = Problem(lambda X: (X ** 2).sum(1), [(-1, 1)] * 2, polish_bounds=[(-2, 2)] * 2,
                theta_exchangeable=[(0, 1)])
    assert p.polish_bounds.shape == (2, 2) and p.theta_exchangeable == [[0, 1]]
    assert p.canonical is None and Problem(lambda X: X[:, 0], [(0, 1)]).theta_exchangeable == []
    with pytest.raises(UserInputError, match="polish_bounds"):
        Problem(lambda X: X[:, 0], [(0, 1)] * 2, polish_bounds=[(-2, 2)])


def test_the_old_module_name_warns_and_names_the_new_one(monkeypatch):
    import importlib
    import sys

    monkeypatch.delitem(sys.modules, "swarmfit.targets", raising=False)
    with pytest.warns(DeprecationWarning, match="swarmfit.targets is deprecated.*swarmfit.densities"):
        old = importlib.import_module("swarmfit.targets")
    assert old.MarginalTarget is MarginalTarget
