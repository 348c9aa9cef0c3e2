"""swarmfit.fit_report: lmfit-style text of a fit and of a posterior (issue 25 item 4)."""
import numpy as np
import pytest

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.fit_report import Estimate, fit_report, standard_errors
from swarmfit.posterior import Schedule, sample_posterior

T = np.linspace(0.0, 1.0, 25)
A = np.column_stack([T, np.ones_like(T)])
Y = A @ np.array([2.0, 0.5]) + 0.05 * np.random.default_rng(4).standard_normal(T.size)


def _problem(jacobian=True):
    return swarmfit.Problem.from_residuals(lambda x: A @ x - Y, [(0, 5), (-1, 1)], names=["slope", "offset"],
                                           jacobian=(lambda x: A) if jacobian else None,
                                           batch_residuals=lambda X: X @ A.T - Y)


@pytest.mark.parametrize("jacobian", [True, False])
def test_standard_errors_are_the_linear_least_squares_ones(jacobian):
    beta = np.linalg.lstsq(A, Y, rcond=None)[0]
    s2 = float(np.sum((A @ beta - Y) ** 2)) / (T.size - 2)
    cov = s2 * np.linalg.inv(A.T @ A)
    se, ours = standard_errors(_problem(jacobian), beta)
    np.testing.assert_allclose(se, np.sqrt(np.diag(cov)), rtol=1e-6)
    np.testing.assert_allclose(ours, cov, rtol=1e-6)


def test_fit_report_gives_values_errors_intervals_and_correlations():
    p = _problem()
    r = swarmfit.minimize(p, method="scipy:least_squares", seed=0)
    text = fit_report(r, p)
    se, cov = standard_errors(p, r.x)
    assert text.startswith("[[Fit]]") and "[[Variables]]" in text and "[[Correlations]]" in text
    assert "status        = converged (converged)" in text
    line = next(ln for ln in text.splitlines() if ln.strip().startswith("slope:"))
    assert f"+/- {se[0]:.4g}" in line and f"[{r.x[0] - 1.6448536 * se[0]:.5g}"[:-1] in line
    rho = cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1])
    assert f"C(slope, offset)  = {rho:.4f}" in text
    assert "standard errors need" in fit_report(r)  # without the problem: values alone, and it says so


def test_fit_report_of_a_posterior_has_its_diagnostics():
    p = _problem()
    post = sample_posterior(p, x0=np.linalg.lstsq(A, Y, rcond=None)[0], seed=2, mode="full",
                            schedule=Schedule(min_steps=200, max_steps=2000))
    text = fit_report(post)
    table = post.summary()
    assert text.startswith("[[Posterior]]") and "r_hat max" in text and "ess_tail min" in text
    for name in ("slope", "offset", "sigma"):
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(f"{name}:"))
        assert f"r_hat {table.loc[name, 'r_hat']:.3f}" in line and f"[{table.loc[name, 'lo']:.6g}, " in line
    assert "C(slope, offset)" in text


def test_fit_report_refuses_other_objects_and_bad_levels():
    with pytest.raises(UserInputError, match="obj: expected a swarmfit Result, Posterior or Estimate"):
        fit_report(42)
    r = swarmfit.minimize(_problem(), method="random", seed=0, max_evals=10)
    with pytest.raises(UserInputError, match="prob: expected a probability"):
        fit_report(r, prob=1.5)


def test_an_estimate_is_reported_like_a_result():
    """A calibration's Estimate gets the Result's [[Variables]] and [[Correlations]] from its own numbers."""
    p = _problem()
    r = swarmfit.minimize(p, method="scipy:least_squares", seed=0)
    se, cov = standard_errors(p, r.x)
    e = Estimate(["slope", "offset"], r.x, se, cov, [("method", "ours")])
    ours, theirs = fit_report(e).splitlines(), fit_report(r, p).splitlines()
    assert ours[:2] == ["[[Fit]]", "    method        = ours"]
    start = theirs.index("[[Variables]]")
    assert ours[ours.index("[[Variables]]"):] == theirs[start:]


def test_an_estimate_without_errors_or_with_some_undetermined():
    plain = fit_report(Estimate(["a", "b"], [1.0, 2.0]))
    assert plain.splitlines() == ["[[Fit]]", "[[Variables]]", "    a:  1", "    b:  2"]
    cov = np.array([[0.04, 0.0, 0.03], [0.0, 0.0, 0.0], [0.03, 0.0, 0.09]])
    text = fit_report(Estimate(["a", "held", "c"], [1.0, 5.0, 2.0], [0.2, None, 0.3], cov))
    assert "held:  5 +/- (undetermined)" in text and "C(a, c)  = 0.5000" in text and "held," not in text
    with pytest.raises(UserInputError, match="2 names, 3 values"):
        fit_report(Estimate(["a", "b"], [1.0, 2.0, 3.0]))
