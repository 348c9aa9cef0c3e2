"""Robust Mahalanobis distances and their simulated cutoff (issue 10, part 4)."""
import math

import numpy as np
import pytest
from scipy.stats import chi2

from puttstat.robust import mcd_cutoff, mcd_distances, robust_outlier_flags


def _flag_rates(n, d, groups, rate, seed):
    rng = np.random.default_rng(seed)
    out = []
    for g in range(groups):
        A = rng.normal(size=(d, d)) + 3 * np.eye(d)  # any affine image of a Gaussian
        Z = rng.normal(size=(n, d)) @ A.T + rng.normal(size=d) * 10
        d2, cut, method = robust_outlier_flags(Z, rate=rate, seed=g)
        assert method == "mcd"
        out.append(np.mean(d2 > cut))
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize("n,d", [(30, 5), (20, 3)])
def test_false_flag_rate_is_the_stated_one_on_gaussian_samples(n, d):
    rates = _flag_rates(n, d, groups=150, rate=0.025, seed=n + d)
    se = rates.std(ddof=1) / math.sqrt(len(rates))
    assert abs(rates.mean() - 0.025) <= 3 * se, (rates.mean(), se)
    assert 0.01 <= rates.mean() <= 0.05


def test_cutoff_depends_on_the_rate_and_beats_the_chi_square_on_small_samples():
    assert mcd_cutoff(30, 5, 0.01) > mcd_cutoff(30, 5, 0.025) > mcd_cutoff(30, 5, 0.1)
    # the plain chi-square cut misstates the rate at n = 30: the simulated one does not
    rng = np.random.default_rng(0)
    d2 = mcd_distances(rng.normal(size=(100, 30, 5)), rng)
    assert abs(np.mean(d2 > mcd_cutoff(30, 5)) - 0.025) < 0.01
    assert abs(np.mean(d2 > chi2.ppf(0.975, 5)) - 0.025) > abs(np.mean(d2 > mcd_cutoff(30, 5)) - 0.025)


def test_several_outliers_do_not_mask_each_other():
    rng = np.random.default_rng(4)
    hits = 0
    for g in range(30):
        Z = rng.normal(size=(30, 5))
        u = rng.normal(size=(3, 5))
        Z[:3] = 8.0 * u / np.linalg.norm(u, axis=1, keepdims=True)  # 3 outliers 8 sd away
        d2, cut, _ = robust_outlier_flags(Z, seed=g)
        hits += int(np.all(d2[:3] > cut))
    assert hits == 30


def test_small_samples_fall_back():
    rng = np.random.default_rng(1)
    d2, cut, method = robust_outlier_flags(rng.normal(size=(9, 5)))
    assert method == "classical" and np.isfinite(cut) and d2.shape == (9,)
    # in-sample distances are bounded by (n - 1)^2 / n; the exact Beta cutoff lies below it
    assert cut < 64 / 9
    d2, cut, method = robust_outlier_flags(rng.normal(size=(5, 5)))
    assert method == "none" and cut == math.inf and not np.any(d2 > cut)


def test_same_seed_same_distances():
    Z = np.random.default_rng(2).normal(size=(30, 5))
    assert np.array_equal(robust_outlier_flags(Z, seed=3)[0], robust_outlier_flags(Z, seed=3)[0])
