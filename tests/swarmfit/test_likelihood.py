import numpy as np
import pytest
from scipy import stats

from swarmfit.errors import UserInputError
from swarmfit.likelihood import StudentT, check_likelihood, gaussian_loglik, pointwise_loglik, student_t_loglik
from swarmfit.posterior import Schedule, sample_posterior
from swarmfit.problem import Problem


def test_against_scipy_densities():
    rng = np.random.default_rng(0)
    R = rng.standard_normal((4, 7)) * 3
    logs = np.log(rng.uniform(0.5, 2.0, 4))
    s = np.exp(logs)[:, None]
    np.testing.assert_allclose(gaussian_loglik(R, logs), stats.norm.logpdf(R, scale=s).sum(1))
    np.testing.assert_allclose(student_t_loglik(R, logs, 2.5), stats.t.logpdf(R, 2.5, scale=s).sum(1))
    big = pointwise_loglik(R, logs, 1e7)
    np.testing.assert_allclose(big, pointwise_loglik(R, logs, None), atol=1e-4)


def test_checks():
    assert check_likelihood("gaussian") is None and check_likelihood("student-t") == 4.0
    assert check_likelihood(StudentT(df=7)) == 7.0
    with pytest.raises(UserInputError, match="likelihood"):
        check_likelihood("laplace")
    with pytest.raises(UserInputError, match="df"):
        check_likelihood(StudentT(df=-1))
    with pytest.raises(UserInputError, match="df"):
        check_likelihood(StudentT(df="four"))


def test_student_t_posterior_ignores_gross_outliers_where_the_gaussian_does_not():
    rng = np.random.default_rng(4)
    t = np.linspace(0, 1, 60)
    y = 1.0 + 2.0 * t + 0.05 * rng.standard_normal(60)
    y[[5, 30, 47]] += 3.0

    def batch(X):
        return X[:, :1] + X[:, 1:2] * t - y

    p = Problem.from_residuals(lambda x: batch(x[None])[0], [(-5, 5), (-5, 5)], batch_residuals=batch,
                               jacobian=lambda x: np.column_stack([np.ones_like(t), t]))
    p.extra["batch_residuals"] = batch
    untimed = Schedule(max_time=None)          # the step budget alone: the same draws under load
    robust = sample_posterior(p, x0=[1.0, 2.0], seed=1, likelihood=StudentT(df=3), schedule=untimed)
    gauss = sample_posterior(p, x0=[1.0, 2.0], seed=1, schedule=untimed)
    med_t = np.median(robust.samples.reshape(-1, 2), axis=0)
    med_g = np.median(gauss.samples.reshape(-1, 2), axis=0)
    assert np.max(np.abs(med_t - [1.0, 2.0])) < 0.05 < np.max(np.abs(med_g - [1.0, 2.0]))
    assert robust.info["likelihood"] == "student-t (df 3)" and robust.mode == "full"
    ll = robust.log_likelihood.reshape(-1, 60)[0]
    x0 = robust.samples.reshape(-1, 2)[0]
    s0 = robust.sigma.reshape(-1)[0]
    np.testing.assert_allclose(ll, stats.t.logpdf(batch(x0[None])[0], 3, scale=s0), rtol=1e-10)
    with pytest.raises(UserInputError, match="mode 'full'"):
        sample_posterior(p, x0=[1.0, 2.0], seed=1, likelihood="student-t", mode="marginal")
