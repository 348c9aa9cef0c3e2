import numpy as np
import pytest

from swarmfit import Problem, minimize
from swarmfit.errors import UserInputError
from swarmfit.robust import irls, least_trimmed_squares, mad_scale, outlier_mask, rho, robust_objective, weights


@pytest.mark.parametrize("loss", ["soft_l1", "huber", "cauchy"])
def test_losses_are_quadratic_near_zero_and_weights_their_derivative(loss):
    z = np.array([1e-6, 0.5, 4.0, 100.0])
    assert rho(z[:1], loss)[0] == pytest.approx(z[0], rel=1e-5)
    eps = 1e-6
    np.testing.assert_allclose(weights(z, loss), (rho(z + eps, loss) - rho(z - eps, loss)) / (2 * eps), rtol=1e-5)
    assert np.all(rho(z, loss) <= z + 1e-12)


def test_irls_ignores_gross_outliers_where_least_squares_does_not():
    rng = np.random.default_rng(0)
    x = np.linspace(-1, 1, 200)
    A = np.vander(x, 3, increasing=True)
    y = A @ [1.0, -2.0, 0.5] + 0.05 * rng.standard_normal(200)
    y[rng.choice(200, 8, replace=False)] += 5.0
    beta, scale, w = irls(A, y, "soft_l1")
    ls = np.linalg.lstsq(A, y, rcond=None)[0]
    assert np.max(np.abs(beta - [1.0, -2.0, 0.5])) < 0.03 < np.max(np.abs(ls - [1.0, -2.0, 0.5]))
    assert outlier_mask(y - A @ beta).sum() == 8


def test_lts_recovers_the_line_with_40_percent_contamination():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, 100)
    A = np.column_stack([np.ones(100), x])
    y = 2.0 + 0.5 * x + 0.1 * rng.standard_normal(100)
    y[:40] = rng.uniform(20, 40, 40)
    beta, kept = least_trimmed_squares(A, y, seed=3)
    assert np.allclose(beta, [2.0, 0.5], atol=0.1) and not kept[:40].any()
    with pytest.raises(UserInputError):
        least_trimmed_squares(A, y, h=1)


def test_robust_objective_serves_any_method():
    t = np.linspace(0, 1, 50)
    y = 3.0 * t
    y[5] += 50.0

    def batch(X):
        return X[:, :1] * t - y

    prob = Problem(fun=robust_objective(batch, "soft_l1", mad_scale(y - 3 * t) + 0.1), bounds=[(0, 10)])
    res = minimize(prob, method="nlopt:LN_BOBYQA", seed=0, x0=[1.0])
    assert abs(res.x[0] - 3.0) < 0.05
    with pytest.raises(UserInputError, match="loss"):
        robust_objective(batch, "l2", 1.0)
