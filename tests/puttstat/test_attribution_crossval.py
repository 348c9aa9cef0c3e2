"""puttstat.attribution.crossval: stratified folds."""
import numpy as np
import pytest

from puttstat.attribution.crossval import stratified_folds

YI = np.repeat(np.arange(3), [10, 7, 5])


@pytest.mark.parametrize("c", range(3))
def test_stratified_folds_are_balanced(c):
    counts = np.bincount(stratified_folds(YI, 5, seed=3)[YI == c], minlength=5)
    assert counts.max() - counts.min() <= 1


def test_stratified_folds_are_seeded():
    assert np.array_equal(stratified_folds(YI, 5, seed=3), stratified_folds(YI, 5, seed=3))
