import numpy as np
import pytest
from scipy import stats

from swarmfit.errors import UserInputError
from swarmfit.likelihood import check_likelihood, gaussian_loglik, pointwise_loglik, student_t_loglik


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
    assert check_likelihood("gaussian", 3) is None and check_likelihood("student-t", 7) == 7.0
    with pytest.raises(UserInputError):
        check_likelihood("laplace", None)
    with pytest.raises(UserInputError):
        check_likelihood("student-t", -1)
