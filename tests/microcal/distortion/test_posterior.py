"""The distortion model's posterior (microcal.distortion.posterior): its length intervals cover the truth."""
import numpy as np
import pytest

from microcal.distortion.fit import fit_distortion
from microcal.distortion.model import norm_radius
from microcal.distortion.posterior import distortion_posterior
from microcal.distortion.undistort import DistortionModel, ruler_lengths
from microcal.synth.distortion import synthetic_grid, synthetic_ruler


@pytest.mark.slow
def test_90_percent_length_intervals_cover_the_truth_at_the_nominal_rate():
    """10 charts x 8 rulers: the share of 90 % intervals holding the true length lies within
    about 3 binomial standard deviations of 0.9 (sd 0.034 for 80 intervals) and below 0.99
    (so intervals are not simply too wide); a 20-chart run while building gave 0.90. The
    same for the corrected coordinates of the ruler end points. Each posterior runs 600
    steps (what its former 1 s budget gave on an idle machine; a step budget, so the draws
    do not depend on the machine's load)."""
    covered, total, widths, point_hits, point_total = 0, 0, [], 0, 0
    for seed in range(10):
        g = synthetic_grid(9, 9, 100.0, seed=600 + seed)
        fit = fit_distortion(g.detected, g.reference, g.size)
        draws, _ = distortion_posterior(g.detected, g.reference, g.size, fit, seed=seed, max_time=None,
                                        max_steps=600)
        model = DistortionModel(fit.params, g.size, norm_radius(*g.size), draws)
        ruler = synthetic_ruler(g.params, g.size, n=8, seed=700 + seed)
        L = ruler_lengths(model, ruler["distorted"])
        covered += int(np.sum((L["lo_px"] <= ruler["length"]) & (ruler["length"] <= L["hi_px"])))
        total += len(ruler["length"])
        ends = ruler["distorted"].reshape(-1, 2)              # corrected end points, per coordinate
        lo, hi = model.correct_interval(ends)
        truth = ruler["true"].reshape(-1, 2)
        point_hits += int(np.sum((lo <= truth) & (truth <= hi)))
        point_total += truth.size
        widths.append(np.median(L["hi_px"] - L["lo_px"]))
    assert 0.79 <= covered / total <= 0.99
    assert 0.79 <= point_hits / point_total <= 0.99          # 320 coordinate intervals
    assert 0.01 < np.median(widths) < 0.5
