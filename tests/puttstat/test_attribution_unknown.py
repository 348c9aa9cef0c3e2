"""puttstat.attribution.unknown: the plain pooled Mahalanobis baseline."""
import numpy as np
import pytest
from _attribution_data import shared_covariance_world

from puttstat.attribution.unknown import pooled_mahalanobis_unknown


@pytest.fixture(scope="module")
def flagged():
    X, y = shared_covariance_world(0, 60)
    Xt, _ = shared_covariance_world(1, 200)
    return pooled_mahalanobis_unknown(X, np.searchsorted(np.unique(y), y), Xt, rate=0.05, seed=0)


def test_pooled_mahalanobis_flags_above_its_threshold(flagged):
    d2, flags, thr = flagged
    assert d2.shape == (1200,) and np.array_equal(flags, d2 > thr)


def test_pooled_mahalanobis_flags_its_stated_share(flagged):
    assert 0.02 <= flagged[1].mean() <= 0.09
