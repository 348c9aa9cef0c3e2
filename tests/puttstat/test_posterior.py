"""puttstat.posterior: canonical draws, phases with intervals, JSON fields, honest coverage."""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from puttstat.model import bounds, canonical, curve
from puttstat.phases import PHASE_NAMES, phases_batch
from puttstat.posterior import WIDE_FREQUENCY_FACTOR, ordered_frequencies, posterior_json_fields, stroke_posterior
from swarmfit.errors import UserInputError

TRUTH = np.array([15.0, 0.022, -2.6, 6.0, 0.035, 0.4, 2.0, 0.045, 1.0])


def _stroke(truth=TRUTH, sigma=0.8, seed=0, n=220):
    from scipy.optimize import least_squares

    from puttstat.model import jacobian

    rng = np.random.default_rng(seed)
    t = np.arange(float(n))
    keep = rng.random(n) > 0.1
    t = t[keep]
    y = curve(truth, t) + sigma * rng.standard_normal(t.size)
    b = bounds(truth.size // 3)
    r = least_squares(lambda x: curve(x, t) - y, truth, jac=lambda x: jacobian(x, t),
                      bounds=(b[:, 0], b[:, 1]))
    return SimpleNamespace(x=canonical(r.x), frames=t, x_cm=y, fps=210.0, result=None,
                           file="synthetic.csv", mse=float(np.mean(r.fun ** 2)))


@pytest.fixture(scope="module")
def post():
    return stroke_posterior(_stroke(), seed=3)


def test_draws_are_canonical_inside_the_prior_support_and_ordered(post):
    X = post.samples
    assert X.shape[1] == 9 and X.shape[0] == post.sigma_samples.size
    np.testing.assert_allclose(canonical(X), X, atol=1e-12)
    b = bounds(3)
    assert np.all(X[:, 0::3] >= 0) and np.all(X[:, 1::3] >= 0)
    assert np.all(X[:, 1::3] <= WIDE_FREQUENCY_FACTOR * b[1::3, 1])
    assert np.all(X[:, 4] <= X[:, 7])                    # b2 <= b3
    assert post.converged, post.message


def test_paper_bounds_truncate_the_posterior():
    """An optimum on the amplitude bound: with prior_bounds="paper" no draw leaves the box."""
    truth = np.array([35.0, 0.02, -2.6, 8.0, 0.035, 0.4, 2.0, 0.045, 1.0])
    fit = _stroke(truth, seed=5)
    p = stroke_posterior(fit, seed=2, prior_bounds="paper")
    b = bounds(3)
    assert np.all((p.samples >= b[:, 0] - 1e-12) & (p.samples <= b[:, 1] + 1e-12))
    assert p.samples[:, 0].max() > 33                   # it does reach the bound
    with pytest.raises(UserInputError, match="prior_bounds"):
        stroke_posterior(fit, prior_bounds="nope")


def test_summary_covers_parameters_sigma_and_phases(post):
    names = [f"{p}{i}" for i in (1, 2, 3) for p in "abc"] + ["sigma"] + list(PHASE_NAMES)
    assert set(names) <= set(post.summary.index)
    s = post.summary
    assert np.all(s["lo"] <= s["median"]) and np.all(s["median"] <= s["hi"])
    assert 0.6 < post.sigma < 1.0                        # the noise was 0.8 cm
    # phases per draw agree with phases_batch on the same draws
    ph = phases_batch(post.samples[:50], fps=210.0, t_max=float(_stroke().frames[-1]), step=0.5)
    np.testing.assert_allclose(post.phases["impact_frame"].to_numpy()[:50], ph["impact_frame"], atol=1e-6)


def test_json_fields_schema_and_serialisable():
    fit = _stroke(seed=1)
    d = posterior_json_fields(fit, seed=0)
    assert sorted(d) == ["converged", "outside_search_box", "posterior", "prior_support",
                         "search_box", "sigma", "tau"]
    assert d["prior_support"]["name"] == "wide" and d["prior_support"]["description"]
    assert sorted(d["search_box"]) == sorted(f"{p}{i}" for i in (1, 2, 3) for p in "abc")
    assert d["search_box"]["a1"] == [0.0, 35.0] and d["search_box"]["b1"][1] == pytest.approx(0.03)
    assert set(d["outside_search_box"]) <= set(d["search_box"])
    assert isinstance(d["converged"], bool) and d["tau"] > 0 and d["sigma"] > 0
    expect = [f"{p}{i}" for i in (1, 2, 3) for p in "abc"] + list(PHASE_NAMES)
    assert sorted(d["posterior"]) == sorted(expect)
    for v in d["posterior"].values():
        assert sorted(v) == ["ess_bulk", "ess_tail", "hi", "lo", "median", "r_hat"]  # ArviZ's diagnostics too
        assert v["lo"] <= v["median"] <= v["hi"]
    json.dumps(d, allow_nan=False)


def test_same_seed_same_posterior():
    fit = _stroke(seed=2)
    a = stroke_posterior(fit, seed=7, max_steps=300)
    b = stroke_posterior(fit, seed=7, max_steps=300)
    np.testing.assert_array_equal(a.samples, b.samples)
    assert a.summary.equals(b.summary)


def test_inference_data_and_loo_shape(post):
    idata = post.to_inference_data()
    n_chains, n_draws = post.posterior.sigma.shape
    m = post.posterior.observed.size
    assert idata.log_likelihood["y"].shape == (n_chains, n_draws, m)
    assert "impact_frame" in idata.posterior and "a1" in idata.posterior


def test_one_sinusoid_interval_contains_truth():
    truth = np.array([10.0, np.pi / 100, -np.pi])
    fit = _stroke(truth, sigma=0.5, seed=4, n=160)
    p = stroke_posterior(fit, seed=1)
    true_ph = phases_batch(truth[None, :], t_max=float(fit.frames[-1]))
    for name in ("neg_amplitude", "impact_frame"):
        lo, hi = p.summary.loc[name, ["lo", "hi"]]
        # one posterior sd around the 90 % interval is about the 99.6 % interval
        sd = p.summary.loc[name, "sd"]
        assert lo - sd < true_ph[name][0] < hi + sd


def test_ordered_frequencies_and_bad_fit():
    assert ordered_frequencies(np.array([[0.01, 0.02]])).tolist() == [0.0]
    with pytest.raises(UserInputError, match="3 per sinusoid"):
        stroke_posterior(SimpleNamespace(x=np.ones(4), frames=np.arange(10.0), x_cm=np.ones(10), fps=210.0))
    with pytest.raises(UserInputError, match="StrokeFit"):
        stroke_posterior(object())


# --------------------------------------------------------------------------- honest uncertainty
N_COVERAGE = 150          # 90 % nominal: sd sqrt(.09/150) = 0.0245, so 85-95 % is +-2.0 sd
COVERAGE_NAMES = ("neg_amplitude", "pos_amplitude", "impact_frame")


def _player_stroke(name, rng, tries=50):
    """A Table-2 player's trial (noise 0.6-1.0 cm, 5-20 % gaps plus a gap at impact).

    A sampled trial whose curve has no well-formed stroke on synth_stroke's window is
    redrawn (synth_stroke refuses it)."""
    from puttstat.synth.players import sample_player_params, synth_stroke

    for _ in range(tries):
        x = sample_player_params(name, rng)
        try:
            return synth_stroke(x, rng)
        except UserInputError:
            continue
    raise AssertionError(f"{name}: no well-formed synthetic stroke in {tries} draws")


def coverage_run(n, seed, max_draws=1000):
    """Fraction of strokes whose 90 % intervals contain the true phases, and diagnostics."""
    from puttstat.fit import fit_stroke
    from puttstat.synth.players import players
    from swarmfit.rng import spawn_seeds

    names = [p.name for p in players()]
    hits = {k: 0 for k in COVERAGE_NAMES}
    conv = 0
    for i, s in enumerate(spawn_seeds(seed, n)):
        rng = np.random.default_rng(s)
        cloud, truth = _player_stroke(names[i % len(names)], rng)
        fit = fit_stroke(cloud, seed=int(rng.integers(2**31)))
        post = stroke_posterior(fit, seed=int(rng.integers(2**31)), max_draws=max_draws)
        conv += post.converged
        true_ph = phases_batch(truth["params"][None, :], fps=float(fit.fps),
                               t_max=float(np.asarray(fit.frames)[-1]))
        for k in COVERAGE_NAMES:
            lo, hi = post.summary.loc[k, "lo"], post.summary.loc[k, "hi"]
            hits[k] += bool(lo <= true_ph[k][0] <= hi)
    return {k: v / n for k, v in hits.items()}, conv / n


@pytest.mark.slow
def test_90_percent_intervals_cover_the_truth_85_to_95_percent():
    """Issue 4, honest uncertainty: on Table-2 players' strokes with known truth the 90 %
    intervals of neg_amplitude, pos_amplitude and impact_frame each contain the truth for
    85-95 % of N_COVERAGE strokes (a calibrated interval fails one of the three with ~10 %
    chance; n = 150 rather than 200 to keep the test near two minutes)."""
    cover, conv = coverage_run(N_COVERAGE, seed=2026)
    assert conv >= 0.9, f"only {conv:.0%} of the chains converged"
    for k, c in cover.items():
        assert 0.85 <= c <= 0.95, f"{k}: 90 % intervals cover the truth for {c:.1%} of strokes ({cover})"


def test_relabel_picks_the_eligible_component_nearest_the_pivot():
    from puttstat.posterior import relabel, sorted_frequencies

    X = np.array([[1.0, 0.01, 0.1, 2.0, 0.02, 0.2, 3.0, 0.03, 0.3, 4.0, 0.06, 0.4],
                  [1.0, 0.01, 0.1, 2.0, 0.025, 0.2, 3.0, 0.05, 0.3, 4.0, 0.06, 0.4],
                  [1.0, 0.05, 0.1, 2.0, 0.055, 0.2, 3.0, 0.06, 0.3, 4.0, 0.07, 0.4]])
    Y = relabel(X, 0.045, pivot=0.028)
    np.testing.assert_array_equal(Y[:, 1], [0.03, 0.025, 0.05])   # nearest eligible (none: first)
    for x, y in zip(X, Y):           # the curve is unchanged, the other components keep their order
        np.testing.assert_allclose(curve(y, np.arange(50.0)), curve(x, np.arange(50.0)))
        assert np.all(np.diff(y[[4, 7, 10]]) > 0)
    lp = sorted_frequencies(np.array([[0.01, 0.05, 0.06], [0.02, 0.01, 0.03]]), 0.045)
    assert lp[0] == 0.0 and lp[1] == -np.inf             # count 1; unsorted


def test_sorted_sampler_matches_the_labelled_posterior():
    """Sampling sorted frequencies with the count prior and relabelling is the labelled
    posterior: on a two-sinusoid stroke whose second frequency straddles component 1's
    bound (where only one labelling exists, so the count factor matters: without it that
    region's mass doubles), the fraction of draws beyond the bound and the phase medians
    agree with the labelled sampler's (plain ensemble moves) within their Monte Carlo
    errors."""
    from puttstat.model import stroke_problem
    from puttstat.posterior import wide_problem
    from swarmfit.chain import integrated_time
    from swarmfit.posterior import Schedule, sample_posterior

    truth = np.array([12.0, 0.02, -2.0, 4.0, 0.045, 0.5])
    fit = _stroke(truth, sigma=1.0, seed=3, n=130)
    b1_max = 0.03 * WIDE_FREQUENCY_FACTOR
    ours = stroke_posterior(fit, seed=10, max_draws=4000)
    p = wide_problem(stroke_problem(fit.frames, fit.x_cm, 2))
    ref = sample_posterior(p, x0=np.clip(fit.x, p.lower, p.upper), seed=20, mode="marginal",
                           linear_prior=35.0, moves="ensemble", max_draws=6000,
                           schedule=Schedule(tau_factor=150))
    assert ours.converged and ref.converged

    def beyond(post):
        """Fraction of draws with a frequency beyond the bound, and its sd (ESS of the indicator)."""
        ind = (post.samples[..., 1::3].max(axis=-1) > b1_max).astype(float)   # (chains, draws)
        f = ind.mean()
        ess = ind.size / integrated_time(ind.T[:, :, None])[0]  # n / tau over the (chains, draws) grid
        return f, np.sqrt(f * (1 - f) / ess)

    (fa, sa), (fb, sb) = beyond(ours.posterior), beyond(ref)
    assert 0.03 < fb < 0.3 and abs(fa - fb) < 4 * np.hypot(sa, sb), (fa, sa, fb, sb)
    # components 1 and 2 are exchangeable below the bound; the pivot labelling keeps
    # component 1 on the fitted slow sinusoid: its frequency interval is one peak around it
    lo, hi = ours.summary.loc["b1", ["lo", "hi"]]
    assert lo < fit.x[1] < hi and hi - lo < 0.01


# ------------------------------------------- the initial ensemble with parameters on bounds
class _Started(Exception):
    """Raised by the intercepted ``run_mcmc``: the initial state is all a test needs."""


def _on_bound_stroke(name, mods, seed):
    """A synthetic stroke of a Table-2 player with some parameters pushed past the paper's
    bounds, so that the fit's optimum sits on them."""
    from puttstat.synth.players import player_params, synth_stroke

    x = player_params(name).copy()
    for i, v in mods.items():
        x[i] = v
    return synth_stroke(x, np.random.default_rng(seed))[0]


#: (player, pushed parameters, stroke seed) -> indices of the fit's parameters on a bound
ON_BOUND = {
    # (the re-solved players' a2 is 20 cm: pushed to 38 so that the fit's a2 sits on 35, as
    # the old P6's fit did unpushed)
    "one": (("P6", {3: 38.0}, 101), [3]),                          # a2 = 35
    "two": (("P6", {3: 38.0}, 100), [3, 7]),                       # a2 = 35, b3 = 0.05 (issue 10)
    "three": (("P1", {0: 40.0, 3: 38.0, 7: 0.054}, 0), [0, 3, 7]),  # a1 = a2 = 35, b3 = 0.05
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(ON_BOUND))
def test_initial_walkers_usable_for_200_seeds_with_parameters_on_bounds(case, monkeypatch):
    """As ``puttstat fit --posterior --seed S`` does (fit and posterior with seed S): for
    200 seeds the walkers emcee starts from pass its independence test with a condition
    number far below its 1e8 limit, lie strictly inside the prior's box and have a finite
    probability. Before the fix, seed 14 of the "two" stroke (then of the old, unpushed
    P6) crashed."""
    import emcee
    from emcee.ensemble import walkers_independent

    from puttstat.fit import fit_stroke

    (name, mods, stroke_seed), on = ON_BOUND[case]
    cloud = _on_bound_stroke(name, mods, stroke_seed)
    seen = {}

    def run_mcmc(self, initial_state, nsteps, **kwargs):
        seen["Z"] = np.array(initial_state.coords, dtype=float)
        seen["lp"] = self.compute_log_prob(seen["Z"])[0]
        raise _Started

    monkeypatch.setattr(emcee.EnsembleSampler, "run_mcmc", run_mcmc)
    b = bounds(3)
    hi = WIDE_FREQUENCY_FACTOR * b[1::3, 1]
    for seed in range(200):
        fit = fit_stroke(cloud, seed=seed)
        if seed == 0:
            assert np.flatnonzero(np.isclose(fit.x, b[:, 0]) | np.isclose(fit.x, b[:, 1])).tolist() == on
        with pytest.raises(_Started):
            stroke_posterior(fit, seed=seed)
        Z = seen["Z"]
        C = Z - Z.mean(axis=0)
        C = C / np.abs(C).max(axis=0)
        assert walkers_independent(Z) and np.linalg.cond(C / np.sqrt((C * C).sum(axis=0))) < 1e6, seed
        assert np.all((Z > 0) & (Z < hi)) and np.all(np.isfinite(seen["lp"])), seed


def test_posterior_runs_where_the_initial_state_was_degenerate():
    """The issue's stroke and seed (a2 and b3 on their bounds, seed 14) and two more seeds:
    full runs that converge, on both prior supports."""
    from puttstat.fit import fit_stroke

    cloud = _on_bound_stroke("P6", {}, 100)
    for seed, support in ((14, "wide"), (2, "wide"), (14, "paper")):
        post = stroke_posterior(fit_stroke(cloud, seed=seed), seed=seed, prior_bounds=support)
        assert post.converged, (seed, support, post.message)
        assert np.all(np.isfinite(post.samples))


def test_posterior_support_follows_the_frame_rate():
    """A stroke at 120 fps needs frequencies beyond the 210 fps per-frame bounds: the
    posterior's box (here the paper's, truncated) scales with the frame rate too."""
    from puttstat.fit import fit_stroke
    from puttstat.model import rescale_frame_rate

    truth = rescale_frame_rate(TRUTH, 210.0, 120.0)          # b3 = 0.07875 > 0.05
    rng = np.random.default_rng(4)
    t = np.arange(0.0, 126.0)
    y = curve(truth, t) + 0.8 * rng.standard_normal(t.size)
    fit = fit_stroke((t, y), seed=1, fps=120.0)
    p = stroke_posterior(fit, seed=2, prior_bounds="paper")
    b = bounds(3, fps=120.0)
    assert np.all((p.samples >= b[:, 0] - 1e-12) & (p.samples <= b[:, 1] + 1e-12))
    assert np.quantile(p.samples[:, 7], 0.05) > 0.05        # beyond the 210 fps cap, inside the box
    ph = phases_batch(truth, fps=120.0, t_max=t[-1])
    med = p.summary["median"]
    assert abs(med["impact_frame"] - ph["impact_frame"][0]) < 1.5
    assert abs(med["neg_amplitude"] - ph["neg_amplitude"][0]) < 0.5
    assert abs(med["time_s"] - ph["time_s"][0]) < 2 / 120


# ----------------------------------------------------------------- the fast sampler against the plain one
def _plain_sampler(monkeypatch):
    """Undo the speed-ups of issue 23: the log marginal by triangular solves, log q by solves
    and no cache, emcee's own sampler, ArviZ's diagnostics one quantity at a time, the design
    by stacking, the frequency prior by logs."""
    import warnings

    import arviz as az

    from puttstat import model as model_mod
    from puttstat import posterior as post_mod
    from swarmfit import chain as chain_mod
    from swarmfit import posterior as sp_mod
    from swarmfit.densities import MarginalTarget
    from swarmfit.moves import MixtureProposal

    def log_q(self, X):
        X = np.atleast_2d(X)
        Zx = np.linalg.solve(self.LH, X.T)
        e = (Zx.T @ self.Zc) - 0.5 * self.zc2[None, :]
        top = e.max(axis=1, keepdims=True)
        lk = (self.log_kern0 - 0.5 * np.einsum("kn,kn->n", Zx, Zx) + top[:, 0]
              + np.log(np.exp(e - top).sum(axis=1)))
        r = np.linalg.solve(self.Lt, (X - self.mu).T)
        lt = self.log_t0 - 0.5 * (self.df + self.k) * np.log1p(np.einsum("kn,kn->n", r, r) / self.df)
        return np.logaddexp(np.log1p(-self.w) + lk, np.log(self.w) + lt)

    def diagnostics(grids):
        tables = ({}, {}, {})
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            for name, v in grids.items():
                v = np.asarray(v, dtype=float)
                ok = v.ndim == 2 and v.shape[1] >= 4 and bool(np.all(np.isfinite(v)))
                vals = ((float(az.ess(v, method="bulk")), float(az.ess(v, method="tail")), float(az.rhat(v)))
                        if ok else (np.nan,) * 3)
                for table, value in zip(tables, vals):
                    table[name] = value
        return tables

    def sin_cos(self, b):
        e = np.swapaxes(self.expi(b), -1, -2)
        return np.stack([e.imag, e.real], axis=-1).reshape(e.shape[:-1] + (2 * b.shape[-1],))

    def sorted_frequencies(theta, b1_max):
        theta = np.atleast_2d(theta)
        ok = np.all(np.diff(theta, axis=1) >= 0, axis=1)
        count = np.sum(theta <= b1_max, axis=1)
        with np.errstate(divide="ignore"):
            return np.where(ok & (count > 0), np.log(np.maximum(count, 1)), -np.inf)

    monkeypatch.setattr(MarginalTarget, "_log_marginal", MarginalTarget._log_marginal_solve)
    monkeypatch.setattr(MixtureProposal, "log_q", log_q)
    monkeypatch.setattr(MixtureProposal, "_known_log_q", lambda self, coords: None)
    monkeypatch.setattr(chain_mod, "_vectorised_sampler", lambda emcee: emcee.EnsembleSampler)
    monkeypatch.setattr(sp_mod, "_arviz_diagnostics", diagnostics)
    monkeypatch.setattr(model_mod._IntegerTimes, "sin_cos", sin_cos)
    monkeypatch.setattr(post_mod, "sorted_frequencies", sorted_frequencies)


_COMPARED = ["a1", "b1", "b3", "sigma", "impact_frame", "neg_amplitude"]


def _summaries(fit, seeds):
    """``(seed, quantity, [median, lo, hi, r_hat, log ess_bulk])`` of short posteriors."""
    out = []
    for s in seeds:
        sm = stroke_posterior(fit, seed=s, max_steps=3000, max_draws=400).summary.loc[_COMPARED]
        out.append(np.column_stack([sm["median"], sm["lo"], sm["hi"], sm["r_hat"], np.log(sm["ess_bulk"])]))
    return np.array(out)


@pytest.mark.slow
def test_fast_sampler_agrees_with_the_plain_one_within_monte_carlo_error(monkeypatch):
    """Issue 23: the speed-ups keep the posterior. Unpaired: 12 seeds of each sampler per
    stroke; every interval end, median, r_hat and log ESS agree within 5 standard errors of
    the difference of their means (the spread over the seeds), and the mean squared z over
    all of them is at most 2 (about 1 when equal; a posterior tempered by 0.8, intervals 12 %
    wider, gave z up to 5.9 and a mean z^2 of 3.5 in a trial); paired: the same seed gives
    the same summaries (the draws are the same numbers)."""
    fits = [_stroke(seed=0), _stroke(TRUTH * [1, 1.1, 1, 0.7, 1, 1, 1.5, 1, 1], sigma=1.0, seed=1)]
    fast = [_summaries(f, range(100, 112)) for f in fits]
    with monkeypatch.context() as m:
        _plain_sampler(m)
        plain = [_summaries(f, range(200, 212)) for f in fits]
        plain_paired = [_summaries(f, [100]) for f in fits]
    z = []
    for a, b, p in zip(fast, plain, plain_paired):
        se = np.sqrt((a.var(axis=0, ddof=1) + b.var(axis=0, ddof=1)) / a.shape[0])
        z.append(np.abs(a.mean(axis=0) - b.mean(axis=0)) / np.maximum(se, 1e-12 * np.abs(b.mean(axis=0))))
        np.testing.assert_allclose(a[0], p[0], rtol=1e-6)
    z = np.array(z)
    assert np.all(z <= 5) and np.mean(z ** 2) <= 2, z.round(1)
