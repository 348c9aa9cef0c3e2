"""swarmfit.chain: the schedule's checks and the run to convergence."""
from __future__ import annotations

import math

import numpy as np
import pytest

from swarmfit.chain import ChainRun, Schedule, integrated_time, rank_diagnostics, run_to_convergence
from swarmfit.errors import UserInputError
from swarmfit.moves import AdaptiveMoves


def test_schedule_checks_every_field_and_raises_max_steps_to_min_steps():
    s = Schedule(min_steps=400, max_steps=100).checked()
    assert s.max_steps == 400 and s.tau_factor == 50.0 and s.max_time is None   # no wall-clock limit by default
    assert Schedule(max_time=None).checked().max_time is None and Schedule(max_time=2).checked().max_time == 2.0
    for kw, field in ((dict(tau_factor=0), "tau_factor"), (dict(chunk=5), "chunk"),
                      (dict(min_steps=2.5), "min_steps"), (dict(max_steps=True), "max_steps"),
                      (dict(max_time=0), "max_time"), (dict(max_time=float("nan")), "max_time"),
                      (dict(max_time="1"), "max_time")):
        with pytest.raises(UserInputError, match=field):
            Schedule(**kw).checked()
    assert Schedule().log_sigma_bounds(1.0) == (-10.0, 10.0)
    lo, hi = Schedule(sigma_bounds=(0.5, 2.0)).log_sigma_bounds(1.0)
    assert (lo, hi) == pytest.approx((math.log(0.5), math.log(2.0)))
    with pytest.raises(UserInputError, match="sigma_bounds"):
        Schedule(sigma_bounds=(2.0, 1.0)).log_sigma_bounds(1.0)


def _gaussian_run(seed, n_walkers=16, k=2):
    def log_prob(Z):
        return -0.5 * np.sum(np.atleast_2d(Z) ** 2, axis=1)

    rng = np.random.default_rng(seed)
    Z0 = 0.1 * rng.standard_normal((n_walkers, k))
    return ChainRun(log_prob, n_walkers, k, Z0, np.random.RandomState(seed), chunk=100,
                    t_start=0.0, max_time=None), rng


@pytest.mark.parametrize("moves", ["de", AdaptiveMoves()])
def test_a_standard_normal_converges_with_a_kept_chain_of_50_tau(moves):
    run, rng = _gaussian_run(1)
    out = run_to_convergence(run, Schedule(min_steps=200).checked(), moves, rng)
    assert out.converged
    assert run.n_done - out.burn >= 50 * out.tau.max() and run.n_done >= 200
    kept = run.chain()[out.burn:].reshape(-1, 2)
    ess = kept.shape[0] / out.tau                     # per coordinate
    # Monte Carlo errors: sd / sqrt(ESS) of a mean, ~ 1 / sqrt(2 ESS) of a unit sd; 5 of them
    assert np.all(np.abs(kept.mean(axis=0)) < 5 / np.sqrt(ess))
    assert np.all(np.abs(kept.std(axis=0) - 1) < 5 / np.sqrt(2 * ess))


def test_the_step_budget_ends_an_unconverged_run():
    run, rng = _gaussian_run(2)
    out = run_to_convergence(run, Schedule(tau_factor=1e4, min_steps=50, max_steps=120, chunk=50).checked(),
                             "de", rng)
    assert not out.converged and run.n_done == 120


@pytest.mark.parametrize("seed", range(8))
def test_integrated_time_equals_emcees_estimator(seed):
    """The batched estimator is emcee's (tol=0) to rounding, on AR(1) chains of any length,
    walker count and correlation."""
    import warnings

    from emcee.autocorr import integrated_time as emcee_tau

    rng = np.random.default_rng(seed)
    n, walkers, k = int(rng.integers(2, 2500)), int(rng.integers(2, 40)), int(rng.integers(1, 10))
    phi = rng.uniform(0.0, 0.99, size=k)
    x = np.empty((n, walkers, k))
    x[0] = rng.standard_normal((walkers, k))
    for t in range(1, n):
        x[t] = phi * x[t - 1] + rng.standard_normal((walkers, k))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        expected = np.maximum(emcee_tau(x, c=5.0, tol=0, quiet=True), 1.0)
    np.testing.assert_allclose(integrated_time(x), expected, rtol=1e-12)


def _arviz_three(x):
    import warnings

    import arviz as az

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.ess(x, method="bulk"), az.ess(x, method="tail"), az.rhat(x)


@pytest.mark.parametrize("shape", [(24, 33), (24, 34), (8, 100), (2, 7), (1, 50)])
def test_rank_diagnostics_equal_arviz(shape):
    # independent, sticky (random-walk), tied and indicator draws; the odd length drops a middle draw
    rng = np.random.default_rng(sum(shape))
    x = rng.standard_normal(shape)
    kinds = [x, np.cumsum(x, axis=1), np.round(x), (x > 1.5).astype(float), np.ones(shape)]
    got = rank_diagnostics(np.stack(kinds))
    for j, k in enumerate(kinds):
        for ours, theirs in zip((g[j] for g in got), _arviz_three(k)):
            if np.isnan(theirs):
                assert np.isnan(ours)
            else:
                assert ours == pytest.approx(theirs, rel=1e-12)
