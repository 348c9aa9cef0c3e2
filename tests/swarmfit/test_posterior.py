"""swarmfit.posterior: analytic posteriors, initial ensembles, seeds, convergence, ArviZ."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from emcee.ensemble import walkers_independent

from swarmfit.errors import UserInputError
from swarmfit.moves import MixtureProposal
from swarmfit.posterior import Derived, Schedule, initial_ensemble, integrated_time, sample_posterior
from swarmfit.problem import LinearPart, Problem
from swarmfit.result import Result

M = 40
#: the step budget alone, no time limit: the same draws on a loaded machine
UNTIMED = Schedule(max_time=None)


def _linear_data(seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, M)
    A = np.column_stack([np.ones(M), t])
    y = A @ np.array([1.0, 2.0]) + 0.3 * rng.standard_normal(M)
    return t, A, y


def _linear_problem(seed=0, with_linear=False):
    """y = b0 + b1 t; with_linear adds a dummy nonlinear parameter theta that the design
    ignores (its posterior is then uniform on its bounds, beta's is the analytic one)."""
    t, A, y = _linear_data(seed)
    if not with_linear:
        return Problem.from_residuals(lambda x: A @ x - y, [(-20, 20), (-20, 20)],
                                      jacobian=lambda x: A, batch_residuals=lambda X: X @ A.T - y,
                                      names=["b0", "b1"]), A, y
    lin = LinearPart(y=y, design=lambda th: np.broadcast_to(A, (th.shape[0],) + A.shape),
                     theta_bounds=[(0.0, 1.0)], batched=True,
                     to_full=lambda th, b: np.column_stack([th, b]),
                     from_full=lambda X: (X[..., :1], X[..., 1:]))
    p = Problem.from_residuals(lambda x: A @ x[1:] - y, [(0, 1), (-20, 20), (-20, 20)],
                               batch_residuals=lambda X: X[:, 1:] @ A.T - y,
                               names=["theta", "b0", "b1"], linear=lin)
    return p, A, y


def _analytic(A, y):
    """Flat prior on beta, p(sigma) ~ 1/sigma: beta is Student-t with nu = m - p."""
    G = A.T @ A
    bhat = np.linalg.solve(G, A.T @ y)
    nu = A.shape[0] - A.shape[1]
    s2 = float(np.sum((y - A @ bhat) ** 2)) / nu
    cov = s2 * np.linalg.inv(G) * nu / (nu - 2)
    sigma2_mean = s2 * nu / (nu - 2)
    return bhat, cov, sigma2_mean


def _check_moments(draws, ess, bhat, cov, label):
    mean = draws.mean(axis=0)
    sd = np.sqrt(np.diag(cov))
    # Monte Carlo error of a mean is sd / sqrt(ESS): allow 4.5 of them
    assert np.all(np.abs(mean - bhat) < 4.5 * sd / np.sqrt(ess)), (label, mean, bhat)
    emp = np.cov(draws.T)
    # sample (co)variances: relative error ~ sqrt(2 / ESS) (heavier tails of t: allow 6)
    tol = 6 * np.sqrt(2.0 / ess) * np.outer(sd, sd)
    assert np.all(np.abs(emp - cov) < tol), (label, emp, cov)


@pytest.fixture(scope="module")
def full_post():
    p, A, y = _linear_problem()
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    return sample_posterior(p, x0=bhat, seed=11, mode="full", schedule=UNTIMED), A, y


@pytest.fixture(scope="module")
def marginal_post():
    p, A, y = _linear_problem(with_linear=True)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    return sample_posterior(p, x0=np.r_[0.5, bhat], seed=12, schedule=UNTIMED), A, y


def test_full_mode_converges_with_enough_effective_draws(full_post):
    post = full_post[0]
    assert post.mode == "full" and post.converged, post.message
    assert min(post.ess["b0"], post.ess["b1"]) > 300


def test_full_mode_matches_analytic_linear_gaussian_moments(full_post):
    post, A, y = full_post
    bhat, cov, _ = _analytic(A, y)
    _check_moments(post.draws(), min(post.ess["b0"], post.ess["b1"]), bhat, cov, "full")


def test_full_mode_noise_matches_its_analytic_posterior_mean(full_post):
    post, A, y = full_post
    s2 = post.values("sigma") ** 2
    assert abs(s2.mean() - _analytic(A, y)[2]) < 4.5 * s2.std() / math.sqrt(post.ess["sigma"])


def test_marginal_mode_converges_sampling_theta_only(marginal_post):
    post = marginal_post[0]
    assert post.mode == "marginal" and post.converged, post.message
    assert post.sampled_names == ["theta0"]
    assert post.info["rejected_fraction"] == 0.0


def test_marginal_mode_matches_analytic_linear_moments(marginal_post):
    post, A, y = marginal_post
    bhat, cov, _ = _analytic(A, y)
    _check_moments(post.draws()[:, 1:], min(post.ess["b0"], post.ess["b1"]), bhat, cov, "marginal")


def test_marginal_mode_noise_matches_its_analytic_posterior_mean(marginal_post):
    post, A, y = marginal_post
    s2 = post.values("sigma") ** 2
    assert abs(s2.mean() - _analytic(A, y)[2]) < 4.5 * s2.std() / math.sqrt(post.ess["sigma"])


def test_marginal_mode_theta_the_design_ignores_is_uniform(marginal_post):
    post = marginal_post[0]
    th, e = post.values("theta"), post.ess["theta"]     # uniform on [0, 1]
    assert abs(th.mean() - 0.5) < 4.5 * math.sqrt(1 / 12) / math.sqrt(e)
    assert abs(th.var() - 1 / 12) < 6 * math.sqrt(1 / 180) / math.sqrt(e)


def test_summary_has_ordered_intervals_of_every_parameter(full_post):
    s = full_post[0].summary()
    assert list(s.index) == ["b0", "b1", "sigma"]
    assert (s["lo"] < s["median"]).all() and (s["median"] < s["hi"]).all()


def test_summary_interval_holds_90_percent_of_the_draws(full_post):
    post = full_post[0]
    s, v = post.summary(), post.values("b1")
    assert abs(np.mean((v >= s.loc["b1", "lo"]) & (v <= s.loc["b1", "hi"])) - 0.9) < 0.01


def test_diagnostics_state_convergence_and_acceptance(full_post):
    d = full_post[0].diagnostics()
    assert d["converged"] and d["n_steps"] - d["burn"] >= 50 * d["tau_max"]
    assert 0.05 < d["acceptance"] < 0.9


def test_values_of_an_unknown_name_is_a_key_error(full_post):
    with pytest.raises(KeyError, match="not a parameter"):
        full_post[0].values("nope")


def test_inference_data_has_pointwise_log_likelihood(full_post):
    post, A, y = full_post
    idata = post.to_inference_data()
    ll = idata.log_likelihood["y"]
    n_chains, n_draws = post.sigma.shape
    assert ll.shape == (n_chains, n_draws, M)
    assert set(idata.posterior.data_vars) == {"b0", "b1", "sigma"}
    # pointwise values are the Gaussian log densities of the residuals
    x = post.samples[0, 0]
    s = post.sigma[0, 0]
    t, A_, y_ = _linear_data()
    r = y_ - A_ @ x
    expect = -0.5 * np.log(2 * np.pi * s ** 2) - r ** 2 / (2 * s ** 2)
    np.testing.assert_allclose(ll.values[0, 0], expect, rtol=1e-10)


def test_same_seed_same_draws_other_seed_differs():
    p, A, y = _linear_problem(seed=3)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    kw = dict(x0=bhat, mode="full", schedule=Schedule(min_steps=100, max_steps=100))
    a = sample_posterior(p, seed=5, **kw)
    b = sample_posterior(p, seed=5, **kw)
    c = sample_posterior(p, seed=6, **kw)
    np.testing.assert_array_equal(a.samples, b.samples)
    np.testing.assert_array_equal(a.sigma, b.sigma)
    assert not np.array_equal(a.samples, c.samples)
    g = sample_posterior(p, seed=np.random.default_rng(5), **kw)
    h = sample_posterior(p, seed=np.random.default_rng(5), **kw)
    np.testing.assert_array_equal(g.samples, h.samples)


@pytest.mark.parametrize("source", [5, "generator", "sequence"])
def test_rng_is_seed_under_scipys_name(source):
    """rng= (as minimize takes it) gives the draws of seed= for an int, a Generator and a SeedSequence."""
    p, A, y = _linear_problem(seed=3)
    kw = dict(x0=np.linalg.lstsq(A, y, rcond=None)[0], mode="full", schedule=Schedule(min_steps=50, max_steps=50))
    make = {5: lambda: 5, "generator": lambda: np.random.default_rng(5),
            "sequence": lambda: np.random.SeedSequence(5)}[source]
    a, b = sample_posterior(p, seed=make(), **kw), sample_posterior(p, rng=make(), **kw)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert a.seed == b.seed
    with pytest.raises(UserInputError, match="seed= or rng=, not both"):
        sample_posterior(p, seed=make(), rng=make(), **kw)


def test_n_walkers_keyword_moved_into_schedule():
    """The old n_walkers= keyword still works for one release, warns, and draws as Schedule(n_walkers=)."""
    p, A, y = _linear_problem(seed=3)
    kw = dict(x0=np.linalg.lstsq(A, y, rcond=None)[0], mode="full", seed=2)
    new = sample_posterior(p, schedule=Schedule(min_steps=50, max_steps=50, n_walkers=10), **kw)
    with pytest.warns(DeprecationWarning, match=r"Schedule\(n_walkers=\.\.\.\)"):
        old = sample_posterior(p, n_walkers=10, schedule=Schedule(min_steps=50, max_steps=50), **kw)
    assert new.samples.shape == old.samples.shape and new.info["n_walkers"] == 10
    np.testing.assert_array_equal(new.samples, old.samples)
    with pytest.raises(UserInputError, match="not also n_walkers="):
        sample_posterior(p, n_walkers=10, schedule=Schedule(n_walkers=12), **kw)


def test_global_random_state_untouched():
    p, A, y = _linear_problem(seed=4)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    state = np.random.get_state()[1].copy()
    sample_posterior(p, x0=bhat, seed=1, mode="full", schedule=Schedule(min_steps=50, max_steps=50))
    np.testing.assert_array_equal(np.random.get_state()[1], state)


def test_chain_is_extended_until_50_tau():
    p, A, y = _linear_problem(seed=5)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    post = sample_posterior(p, x0=bhat, seed=2, mode="full", schedule=Schedule(min_steps=50, chunk=50, max_time=None))
    assert post.converged, post.message
    assert post.n_steps > 50
    assert post.n_steps - post.burn >= 50 * post.tau.max()
    assert post.message.startswith("converged")


def test_not_converged_is_reported():
    p, A, y = _linear_problem(seed=6)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    post = sample_posterior(p, x0=bhat, seed=2, mode="full", schedule=Schedule(min_steps=40, max_steps=60))
    assert not post.converged
    assert "not converged" in post.message and "max_steps=60" in post.message
    assert post.diagnostics()["converged"] is False


def test_ball_inside_bounds_when_optimum_on_bound_or_at_zero():
    rng = np.random.default_rng(0)
    lo, hi = np.array([0.0, -1.0, 0.0]), np.array([1.0, 1.0, 5.0])
    center = np.array([0.0, 1.0, 0.0])             # on the lower, upper and zero bounds
    cov = np.zeros((3, 3))                          # degenerate Laplace covariance
    Z, src = initial_ensemble(center, cov, lo, hi, 12, rng, lambda Z: np.zeros(len(Z)))
    assert src == "ball" and Z.shape == (12, 3)
    assert np.all((Z >= lo) & (Z <= hi))
    assert walkers_independent(Z)
    # a singular direction in an otherwise wide covariance: still independent walkers
    cov2 = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    Z2, _ = initial_ensemble(center, cov2, lo, hi, 12, rng, lambda Z: np.zeros(len(Z)))
    assert np.all((Z2 >= lo) & (Z2 <= hi)) and walkers_independent(Z2)


def test_posterior_with_optimum_on_a_bound():
    """y is pure noise around -0.2, the model's level is bounded below by 0: the optimum
    sits on the bound and the posterior piles up against it, never outside."""
    rng = np.random.default_rng(1)
    y = -0.2 + 0.5 * rng.standard_normal(30)
    p = Problem.from_residuals(lambda x: x[0] - y, [(0.0, 3.0)],
                               batch_residuals=lambda X: X[:, :1] - y)
    post = sample_posterior(p, x0=[0.0], seed=3, mode="full", schedule=UNTIMED)
    v = post.values("x0")
    assert v.min() >= 0.0 and v.max() <= 3.0
    assert np.median(v) < 0.2


def test_walkers_start_from_the_swarm_population():
    p, A, y = _linear_problem(seed=7)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    rng = np.random.default_rng(0)
    pop = bhat + 0.02 * rng.standard_normal((40, 2))
    far = np.array([[15.0, -15.0]])                 # far from the optimum: not used
    P = np.vstack([pop, far])
    res = Result(x=bhat, fun=float(p.fun(bhat[None])[0]), nfev=0, nit=0, time_s=0.0,
                 stop_reason="converged", method="test", seed=0, trace=pd.DataFrame(),
                 population=P, population_fun=p.fun(P))
    post = sample_posterior(p, res, seed=1, mode="full", schedule=Schedule(min_steps=50, max_steps=50))
    assert post.info["init"] in ("population", "population+ball")
    first = post.chain[0]
    assert np.all(np.abs(first[:, :2] - bhat).max(axis=0) < 1.0)


def test_transform_and_derived_hooks(marginal_post):
    p, A, y = _linear_problem(with_linear=True)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    post = sample_posterior(p, x0=np.r_[0.5, bhat], seed=4, schedule=Schedule(min_steps=100, max_steps=100),
                            transform=lambda X: np.column_stack([X[:, :1] * 0 + 0.25, X[:, 1:]]),
                            derived=lambda X: {"slope_x2": 2 * X[:, 2]})
    assert np.all(post.values("theta") == 0.25)
    np.testing.assert_allclose(post.values("slope_x2"), 2 * post.values("b1"))
    assert "slope_x2" in post.summary().index


def test_rejection_keeps_full_parameters_inside_bounds():
    """Bounds on a linear coefficient: draws outside are rejected, the rest stay inside."""
    t, A, y = _linear_data(8)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    lin = LinearPart(y=y, design=lambda th: np.broadcast_to(A, (th.shape[0],) + A.shape),
                     theta_bounds=[(0.0, 1.0)], batched=True,
                     to_full=lambda th, b: np.column_stack([th, b]),
                     from_full=lambda X: (X[..., :1], X[..., 1:]))
    cut = float(bhat[1])                            # half the slope's posterior is outside
    p = Problem.from_residuals(lambda x: A @ x[1:] - y, [(0, 1), (-20, 20), (-20, cut)],
                               batch_residuals=lambda X: X[:, 1:] @ A.T - y, linear=lin)
    post = sample_posterior(p, x0=np.r_[0.5, bhat[0], cut], seed=4, schedule=Schedule(min_steps=200, max_steps=200))
    assert post.values("x2").max() <= cut
    assert 0.3 < post.info["rejected_fraction"] < 0.7


def _never(X):
    return np.full(len(X), -np.inf)


@pytest.mark.parametrize("kwargs, message", [
    (dict(x0=[1.0, 2.0], mode="marginal"), "marginal"),
    (dict(x0=[1.0, 2.0], mode="nope"), "mode"),
    (dict(x0=[1.0]), "x0"),
    (dict(), "Result or x0"),
    (dict(x0=[1.0, 2.0], schedule=Schedule(n_walkers=3), mode="full"), "n_walkers"),
    (dict(x0=[1.0, 2.0], mode="full", log_prior=_never), "zero posterior"),
])
def test_bad_arguments_raise_user_errors(kwargs, message):
    p, _, _ = _linear_problem()
    with pytest.raises(UserInputError, match=message):
        sample_posterior(p, **kwargs)


def test_a_problem_without_residuals_is_refused():
    q = Problem(lambda X: (X ** 2).sum(1), [(-1, 1)])
    with pytest.raises(UserInputError, match="residuals"):
        sample_posterior(q, x0=[0.0])



def test_integrated_time_constant_and_white_noise():
    rng = np.random.default_rng(0)
    chain = np.concatenate([rng.standard_normal((3000, 6, 1)), np.ones((3000, 6, 1))], axis=2)
    tau = integrated_time(chain)
    assert tau[0] < 1.5 and tau[1] == 1.0


def test_mixture_proposal_log_density_matches_its_draws():
    """The frozen independence proposal: log_q must be the density its draws come from
    (a wrong normaliser would bias every Metropolis-Hastings ratio). Importance weights
    of a normalised reference density under q average to 1."""

    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.gamma(2.0, 1.0, 3000), rng.standard_normal(3000)])
    pts[:, 1] += 0.5 * pts[:, 0]                         # skewed and correlated
    q = MixtureProposal(pts, rng)
    rs = np.random.RandomState(1)
    X, _ = q(np.zeros((40000, 2)), rs)
    ref_mu, ref_sd = np.array([2.0, 1.0]), np.array([1.0, 1.2])
    log_ref = (-0.5 * (((X - ref_mu) / ref_sd) ** 2).sum(axis=1)
               - np.log(2 * np.pi * ref_sd.prod()))
    w = np.exp(log_ref - q.log_q(X))
    assert abs(w.mean() - 1.0) < 5 * w.std() / np.sqrt(w.size) + 1e-3, w.mean()
    # the returned log ratio is log q(old) - log q(new)
    old = pts[:5]
    new, ratio = q(old, np.random.RandomState(2))
    np.testing.assert_allclose(ratio, q.log_q(old) - q.log_q(new), rtol=1e-9, atol=1e-9)


def test_adaptive_default_and_ensemble_moves_agree_with_the_analytic_posterior():
    """moves="auto" (adaptive: a pilot then a frozen fitted proposal) and the plain
    ensemble moves target the same posterior; the kept chain starts after adaptation."""
    p, A, y = _linear_problem(seed=9)
    bhat, cov, _ = _analytic(A, y)
    auto = sample_posterior(p, x0=bhat, seed=5, mode="full", schedule=UNTIMED)
    ens = sample_posterior(p, x0=bhat, seed=5, mode="full", moves="ensemble", schedule=UNTIMED)
    assert auto.info["adaptive"] and not ens.info["adaptive"]
    assert auto.burn >= auto.info["stage_start"] > 0
    for post in (auto, ens):
        assert post.converged, post.message
        _check_moments(post.draws(), min(post.ess["b0"], post.ess["b1"]), bhat, cov, post.info["adaptive"])
    assert auto.tau.max() < ens.tau.max()              # the fitted proposal mixes faster


def test_adaptive_run_out_of_time_returns_an_unconverged_posterior():
    """The time budget running out during the adaptation keeps the chain so far (it used
    to leave an empty stage and fail)."""
    p, A, y = _linear_problem(seed=9)
    bhat = np.linalg.solve(A.T @ A, A.T @ y)
    post = sample_posterior(p, x0=bhat, seed=5, mode="full", schedule=Schedule(max_time=1e-9))
    assert not post.converged and post.info["stage_start"] == 0 and post.info["adaptive"]
    assert post.chain.shape[0] > 0 and np.all(np.isfinite(post.chain))


# ------------------------------------------------------------- initial ensembles on bounds
class _Started(Exception):
    """Raised by the intercepted ``run_mcmc``: the initial state is all a test needs."""


@pytest.fixture
def first_state(monkeypatch):
    """``first_state(call)`` runs ``call`` up to emcee's first ``run_mcmc`` and returns the
    initial walkers and their log-probabilities (no sampling)."""
    import emcee

    seen = {}

    def run_mcmc(self, initial_state, nsteps, **kwargs):
        coords = np.array(getattr(initial_state, "coords", initial_state), dtype=float)
        seen["Z"], seen["lp"] = coords, self.compute_log_prob(coords)[0]
        raise _Started

    monkeypatch.setattr(emcee.EnsembleSampler, "run_mcmc", run_mcmc)

    def first(call):
        seen.clear()
        with pytest.raises(_Started):
            call()
        return seen["Z"], seen["lp"]

    return first


def _condition(Z):
    C = Z - Z.mean(axis=0)
    C = C / np.abs(C).max(axis=0)
    return float(np.linalg.cond(C / np.sqrt((C * C).sum(axis=0))))


TB = np.array([(0.2, 1.0), (1.0, 3.0), (3.0, 8.0)])      # rates of three exponentials


def _exponentials(n_on_bound, seed=0):
    """y = sum_j b_j exp(-theta_j t) with the first ``n_on_bound`` rates on a bound
    (lower, upper, lower) and the amplitude of the first on its upper bound; the
    optimum ``x_hat`` and a grid-like population whose on-bound coordinates all sit
    exactly on the bound (as a capped grid search leaves them)."""
    t = np.linspace(0.0, 4.0, 60)
    theta = np.array([0.5, 2.0, 5.0])
    for j, side in zip(range(n_on_bound), (0, 1, 0)):
        theta[j] = TB[j, side]
    beta = np.array([3.0, -2.0, 1.5])
    y = np.exp(-np.outer(t, theta)) @ beta + 0.02 * np.random.default_rng(seed).standard_normal(t.size)
    bounds = np.array([TB[0], (-3.0, 3.0), TB[1], (-10, 10), TB[2], (-10, 10)])

    def design(th):
        return np.exp(-t[None, :, None] * np.asarray(th)[:, None, :])

    lin = LinearPart(y=y, design=design, theta_bounds=TB, batched=True,
                     to_full=lambda th, b: np.stack([th[:, 0], b[:, 0], th[:, 1], b[:, 1], th[:, 2],
                                                     b[:, 2]], axis=1),
                     from_full=lambda X: (X[..., 0::2], X[..., 1::2]))
    p = Problem.from_residuals(lambda x: np.exp(-np.outer(t, x[0::2])) @ x[1::2] - y, bounds,
                               batch_residuals=lambda X: (design(X[:, 0::2]) @ X[:, 1::2, None])[..., 0] - y,
                               linear=lin)
    x_hat = np.empty(6)
    x_hat[0::2], x_hat[1::2] = theta, beta
    x_hat[1] = 3.0 if n_on_bound else beta[0]            # an amplitude on its bound too
    rng = np.random.default_rng(100 + seed)
    on = np.zeros(6, bool)
    on[[0, 2, 4][:n_on_bound]] = True
    on[1] = n_on_bound > 0
    steps = np.where(on, 0.0, 0.01 * (bounds[:, 1] - bounds[:, 0]))
    P = np.clip(x_hat + steps * rng.integers(-1, 2, size=(60, 6)), bounds[:, 0], bounds[:, 1])
    res = Result(x=x_hat, fun=float(p.fun(x_hat[None])[0]), nfev=0, nit=0, time_s=0.0,
                 stop_reason="converged", method="test", seed=0, trace=pd.DataFrame(),
                 population=P, population_fun=p.fun(P))
    return p, res


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["full", "marginal"])
@pytest.mark.parametrize("n_on_bound", [1, 2, 3])
def test_initial_ensemble_usable_for_every_seed_with_parameters_on_bounds(first_state, mode, n_on_bound):
    """200 seeds: the walkers emcee starts from are independent (its own test and a
    condition number far below its 1e8 limit), strictly inside the support and of finite
    probability -- with the optimum on bounds and a population that shares those values."""
    p, res = _exponentials(n_on_bound)
    lo, hi = (TB[:, 0], TB[:, 1]) if mode == "marginal" else (p.lower, p.upper)
    for seed in range(200):
        Z, lp = first_state(lambda: sample_posterior(p, res, seed=seed, mode=mode))
        X = Z[:, : lo.size]
        assert walkers_independent(Z) and _condition(Z) < 1e6, (seed, _condition(Z))
        assert np.all((X > lo) & (X < hi)), seed
        assert np.all(np.isfinite(lp)), seed



def test_recorded_seed_repeats_the_run_and_is_none_for_a_generator():
    p, A, y = _linear_problem(seed=3)
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    kw = dict(x0=bhat, mode="full", schedule=Schedule(min_steps=60, max_steps=60))
    a = sample_posterior(p, seed=None, **kw)
    again = sample_posterior(p, seed=a.seed, **kw)
    np.testing.assert_array_equal(a.samples, again.samples)
    g = sample_posterior(p, seed=np.random.default_rng(5), **kw)
    assert g.seed is None and g.diagnostics()["seed"] is None


def test_the_default_schedule_has_no_wall_clock_limit():
    """Issue 25 item 4: step budgets only, so a seed gives the same draws on any machine."""
    assert Schedule().max_time is None and Schedule().checked().max_time is None
    assert Schedule(max_time=5).checked().max_time == 5.0  # a time limit stays available, opt-in


def test_summary_carries_arviz_r_hat_and_ess_the_same_as_az_summary(full_post):
    import arviz as az

    post = full_post[0]
    ours = post.summary()
    theirs = az.summary(post.to_inference_data(), kind="diagnostics")
    assert list(ours.columns[-3:]) == ["ess_bulk", "ess_tail", "r_hat"]
    for name in post.quantity_names:
        assert ours.loc[name, "ess_bulk"] == pytest.approx(theirs.loc[name, "ess_bulk"], abs=0.5)
        assert ours.loc[name, "ess_tail"] == pytest.approx(theirs.loc[name, "ess_tail"], abs=0.5)
        assert ours.loc[name, "r_hat"] == pytest.approx(theirs.loc[name, "r_hat"], abs=0.005)
        assert ours.loc[name, "r_hat"] < 1.05 and ours.loc[name, "ess_bulk"] > 300
    d = post.diagnostics()
    assert d["ess_min"] == pytest.approx(ours["ess_bulk"].min())
    assert d["r_hat_max"] == pytest.approx(ours["r_hat"].max())
    conv = post.convergence_json(["b0", "nope"])
    assert set(conv) == {"r_hat", "ess_bulk", "ess_tail"} and set(conv["r_hat"]) == {"b0"}


def test_derived_stats_go_to_sample_stats_not_the_posterior_group():
    import arviz as az

    p, A, y = _linear_problem()
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]

    def derived(X):
        return {"slope_x2": 2 * X[:, 1], "slope_status": (X[:, 1] > bhat[1]).astype(float)}

    post = sample_posterior(p, x0=bhat, seed=3, mode="full", derived=Derived(derived, stats=("slope_status",)),
                            schedule=Schedule(min_steps=200, max_steps=400))
    assert "slope_status" not in post.summary().index and "slope_x2" in post.summary().index
    assert post.values("slope_status").shape == (post.n_draws,)
    idata = post.to_inference_data()
    assert "slope_status" in idata.sample_stats and "slope_status" not in idata.posterior
    assert "slope_status" not in az.summary(idata).index
    with pytest.raises(UserInputError, match="derived.stats: 'nope' is not an output of derived"):
        sample_posterior(p, x0=bhat, seed=3, mode="full", derived=Derived(derived, stats=("nope",)),
                         schedule=Schedule(min_steps=100, max_steps=100))


def test_a_seed_sequence_seeds_a_posterior_and_a_spawned_one_records_no_seed():
    p, A, y = _linear_problem()
    bhat = np.linalg.lstsq(A, y, rcond=None)[0]
    short = Schedule(min_steps=100, max_steps=100)
    a = sample_posterior(p, x0=bhat, seed=4, mode="full", schedule=short)
    b = sample_posterior(p, x0=bhat, seed=np.random.SeedSequence(4), mode="full", schedule=short)
    assert np.array_equal(a.samples, b.samples) and a.seed == b.seed == 4
    c = sample_posterior(p, x0=bhat, seed=np.random.SeedSequence(4).spawn(1)[0], mode="full", schedule=short)
    assert c.seed is None and not np.array_equal(a.samples, c.samples)
