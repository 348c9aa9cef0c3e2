"""One lens shared by several views (microcal.distortion.views)."""
import numpy as np
import pytest

from microcal.distortion.fit import fit_distortion
from microcal.distortion.model import apply_model
from microcal.distortion.views import fit_shared_lens, group_views
from microcal.synth.distortion import random_params, synthetic_grid
from swarmfit.errors import UserInputError


def _views(seed: int, n: int = 4, noise_px: float = 0.1):
    """``n`` charts of one lens (strong barrel, centre off the middle), each with its own homography."""
    rng = np.random.default_rng(seed)
    lens = random_params(rng, k1=-0.04)[9:]
    grids = []
    for _ in range(n):
        x = random_params(rng)
        x[9:] = lens
        grids.append(synthetic_grid(7, 11, 110.0, params=x, seed=rng, noise_px=noise_px))
    return grids, lens


def test_noise_free_views_give_back_the_lens_and_every_homography():
    grids, lens = _views(0, noise_px=0.0)
    fit = fit_shared_lens([g.detected for g in grids], [g.reference for g in grids], grids[0].size)
    assert fit.max_px_error < 1e-6 and fit.n_points == 4 * 77
    assert np.allclose(fit.lens[:2], lens[:2], rtol=1e-5) and np.allclose(fit.lens[4:], lens[4:], atol=1e-4)
    for k, g in enumerate(grids):
        assert np.abs(apply_model(fit.view_params(k), g.detected, g.size) - g.reference).max() < 1e-6


@pytest.mark.parametrize("seed", range(6))
def test_sharing_the_lens_pins_the_centre_better_than_one_view(seed):
    """With 0.1 px noise the shared fit's optical centre is nearer the truth than the mean one-view
    fit's, and its loss is at least the sum of the one-view losses (it has fewer parameters)."""
    grids, lens = _views(10 + seed)
    fit = fit_shared_lens([g.detected for g in grids], [g.reference for g in grids], grids[0].size)
    singles = [fit_distortion(g.detected, g.reference, g.size) for g in grids]
    err_shared = np.hypot(*(fit.lens[4:] - lens[4:]))
    err_single = np.mean([np.hypot(*(f.params[13:] - lens[4:])) for f in singles])
    assert err_shared < err_single
    assert fit.loss >= sum(f.loss for f in singles) * (1 - 1e-9)
    assert np.all(fit.view_rms_px < 0.2)


def test_group_views_and_bad_views():
    names, index = group_views([3, 3, 1, 3, 1])
    assert names == ["3", "1"] and index.tolist() == [0, 0, 1, 0, 1]
    g = synthetic_grid(5, 5, 150.0, seed=1)
    with pytest.raises(UserInputError, match="view b: 5 point pairs"):
        fit_shared_lens([g.detected, g.detected[:5]], [g.reference, g.reference[:5]], g.size, labels=["a", "b"])
