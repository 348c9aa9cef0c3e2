"""swarmfit.compare: information criteria against hand-computed values, LOO, weights."""
from __future__ import annotations

import math

import numpy as np
import pytest

from swarmfit.compare import (
    aic,
    aicc,
    akaike_weights,
    bic,
    compare_models,
    gaussian_loglik,
    information_criteria,
    loo,
    loo_compare,
)
from swarmfit.errors import UserInputError
from swarmfit.posterior import Schedule, sample_posterior
from swarmfit.problem import Problem


def test_information_criteria_by_hand():
    # n = 50 residuals, SSE = 12.5 -> sigma2_mle = 0.25
    ll = -25 * (math.log(2 * math.pi * 0.25) + 1)
    assert gaussian_loglik(12.5, 50) == pytest.approx(ll, rel=1e-14)
    ic = information_criteria(12.5, 50, n_params=3)
    k = 4                                            # 3 parameters + sigma
    assert ic["k"] == k and ic["mse"] == 0.25
    assert ic["aic"] == pytest.approx(2 * k - 2 * ll)
    assert ic["aicc"] == pytest.approx(2 * k - 2 * ll + 2 * k * (k + 1) / (50 - k - 1))
    assert ic["bic"] == pytest.approx(k * math.log(50) - 2 * ll)
    assert aicc(ll, 49, 50) == math.inf
    assert aic(-3.0, 2) == 10.0 and bic(-3.0, 2, 100) == pytest.approx(2 * math.log(100) + 6.0)


def test_akaike_weights():
    w = akaike_weights([100.0, 102.0, 110.0, math.inf])
    e = np.exp([0.0, -1.0, -5.0])
    np.testing.assert_allclose(w[:3], e / e.sum())
    assert w[3] == 0.0
    with pytest.raises(UserInputError):
        akaike_weights([math.nan, 1.0])
    with pytest.raises(UserInputError):
        akaike_weights([])


def test_bad_inputs():
    with pytest.raises(UserInputError, match="sse"):
        gaussian_loglik(-1.0, 10)
    with pytest.raises(UserInputError, match="n"):
        gaussian_loglik(1.0, 0)
    with pytest.raises(UserInputError, match="lacks"):
        compare_models({"a": {"sse": 1.0, "n": 10}})
    with pytest.raises(UserInputError, match="different numbers"):
        compare_models({"a": {"sse": 1.0, "n": 10, "n_params": 1},
                        "b": {"sse": 1.0, "n": 11, "n_params": 1}})
    with pytest.raises(UserInputError):
        loo(object())


def _poly_posterior(y, t, degree, seed):
    A = np.vander(t, degree + 1, increasing=True)
    b = np.linalg.lstsq(A, y, rcond=None)[0]
    p = Problem.from_residuals(lambda x: A @ x - y, [(-50, 50)] * (degree + 1),
                               batch_residuals=lambda X: X @ A.T - y)
    post = sample_posterior(p, x0=b, seed=seed, mode="full", max_draws=2000,
                            schedule=Schedule(max_time=None))  # the step budget alone: the same draws under load
    sse = float(np.sum((A @ b - y) ** 2))
    return {"sse": sse, "n": y.size, "n_params": degree + 1, "posterior": post}


@pytest.fixture(scope="module")
def quadratic_models():
    rng = np.random.default_rng(3)
    t = np.linspace(-1, 1, 60)
    y = 1.0 - 2.0 * t + 3.0 * t ** 2 + 0.3 * rng.standard_normal(60)
    return {f"deg{d}": _poly_posterior(y, t, d, seed=d) for d in (1, 2)}


def test_loo_close_to_exact_leave_one_out_scale(quadratic_models):
    r = loo(quadratic_models["deg2"]["posterior"])
    n = 60
    assert r["pareto_k"].shape == (n,)
    assert r["n_bad_k"] == 0
    # p_loo is close to the number of parameters (3 + sigma) for a well-specified model
    assert 2.0 < r["p_loo"] < 7.0
    # elpd_loo lies a little below the maximised log-likelihood
    ll = gaussian_loglik(quadratic_models["deg2"]["sse"], n)
    assert ll - 10 < r["elpd_loo"] < ll


@pytest.fixture(scope="module")
def comparison(quadratic_models):
    return compare_models(quadratic_models)


def test_compare_models_table_has_a_row_per_model_and_every_criterion(comparison):
    assert list(comparison.index) == ["deg1", "deg2"]
    for col in ("loglik", "aic", "aicc", "bic", "aic_weight", "elpd_loo", "se", "p_loo",
                "loo_weight", "elpd_diff", "dse"):
        assert col in comparison.columns


def test_compare_models_every_criterion_prefers_the_true_degree(comparison):
    assert comparison["aic"].idxmin() == "deg2" and comparison["bic"].idxmin() == "deg2"
    assert comparison["elpd_loo"].idxmax() == "deg2"


def test_compare_models_loo_weights_sum_to_one_and_favour_the_true_degree(comparison):
    assert comparison["loo_weight"].sum() == pytest.approx(1.0, abs=1e-6)
    assert comparison.loc["deg2", "loo_weight"] > 0.9
    assert comparison.loc["deg2", "elpd_diff"] == 0.0


def test_loo_compare_ranks_the_true_degree_first(quadratic_models):
    cmp = loo_compare({k: v["posterior"] for k, v in quadratic_models.items()}, method="pseudo-BMA")
    assert cmp.index[0] == "deg2"


def test_loo_compare_refuses_an_unknown_method(quadratic_models):
    with pytest.raises(UserInputError, match="method"):
        loo_compare({k: v["posterior"] for k, v in quadratic_models.items()}, method="nope")


def test_compare_models_without_posteriors_has_no_loo_columns():
    df = compare_models({"a": {"sse": 10.0, "n": 30, "n_params": 2},
                         "b": {"sse": 9.9, "n": 30, "n_params": 5}})
    assert "elpd_loo" not in df.columns
    assert df["bic"].idxmin() == "a"
    np.testing.assert_allclose(df["bic_weight"].sum(), 1.0)
