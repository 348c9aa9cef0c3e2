"""Sub-pixel refinement (microcal.subpixel) on real photographs at known 0.25 px offsets."""
import itertools
import sys

import numpy as np
import pytest

from microcal.matching import match_stacks
from microcal.subpixel import refine_position
from microcal.synth.matching import subpixel_case

OFFSETS = list(itertools.product((0.0, 0.25, 0.5, 0.75), repeat=2))   # 16 (dx, dy) per photograph


def _errors(name, noise=0.01, smooth=0.0, seed0=0):
    """(error vectors, standard errors) of the default search over OFFSETS, one seed each."""
    errs, ses = [], []
    for k, shift in enumerate(OFFSETS):
        case = subpixel_case(name, shift, noise=noise, smooth=smooth, seed=seed0 + k)
        r = match_stacks(case.template, case.image)
        errs.append(np.subtract(r.position, (case.x, case.y)))
        ses.append(r.position_se)
    return np.array(errs), ses


@pytest.mark.parametrize("name", ["camera", "astronaut", "coins", "grass", "gravel"])
def test_refined_positions_are_within_a_few_hundredths_of_a_pixel(name):
    errs, _ = _errors(name)
    dist = np.hypot(errs[:, 0], errs[:, 1])
    # measured over these 16 offsets: medians 0.005-0.008 px, worst 0.037 px (astronaut); the
    # integer search alone is 0.35 px off at the median
    assert np.median(dist) <= 0.03
    assert dist.max() <= 0.12


def test_smooth_photographs_are_within_five_hundredths_at_the_median():
    dist = np.concatenate([np.hypot(*_errors(name, smooth=1.5, seed0=100)[0].T) for name in ("moon", "camera")])
    assert np.median(dist) <= 0.05   # measured: 0.015


def test_at_least_as_accurate_as_upsampled_phase_correlation_on_the_same_inputs():
    from skimage.registration import phase_cross_correlation

    ours, theirs = [], []
    for name, (k, shift) in itertools.product(("camera", "coins", "grass"), enumerate(OFFSETS)):
        case = subpixel_case(name, shift, seed=200 + k)
        r = match_stacks(case.template, case.image)
        h, w = case.template.shape[:2]
        window = case.image[r.y:r.y + h, r.x:r.x + w, 0]
        found, _, _ = phase_cross_correlation(window, case.template[..., 0], upsample_factor=100)
        ours.append(np.hypot(r.position[0] - case.x, r.position[1] - case.y))
        theirs.append(np.hypot(r.x + found[1] - case.x, r.y + found[0] - case.y))
    assert np.median(ours) <= np.median(theirs)


def test_standard_errors_follow_the_spread_of_the_errors():
    z = []
    for name in ("astronaut", "grass", "gravel"):
        errs, ses = _errors(name, noise=0.03, seed0=300)
        z += [e / s for e, s in zip(errs, ses) if s is not None and min(s) > 0]
    z = np.concatenate(z)
    # measured: the z-scores' sd is 0.8-1.1 on these photographs at noise sd 0.03
    assert len(z) >= 80 and 0.5 < np.std(z) < 2.0


def test_an_edge_without_corners_is_refined_across_it_only():
    x = np.arange(60, dtype=np.float64)
    image = np.tile(0.5 + 0.4 * np.tanh((x - 30.3) / 2.0), (40, 1))[..., None]   # vertical edge
    template = image[10:30, 20:40].copy()
    r = refine_position(image, template, 21, 10)
    assert abs(r.x - 20.0) < 0.02 and abs(r.y - 10.0) < 1e-6   # y: where it started
    assert r.se_x is None and "no curvature" in r.note


def test_a_swarm_worse_than_the_exact_search_is_replaced_and_said():
    rng = np.random.default_rng(0)
    image = rng.random((60, 80, 1))
    template = image[30:42, 50:66] + rng.normal(0, 0.02, (12, 16, 1))
    said = 0
    for seed in range(6):
        raw = match_stacks(template, image, "pso", seed=seed, cycles=2, check=False, subpixel=False)
        checked = match_stacks(template, image, "pso", seed=seed, cycles=2)
        assert (checked.x, checked.y) == (50, 30)
        if (raw.x, raw.y) != (50, 30):
            said += 1
            assert "is worse than the exact search's (50, 30)" in checked.note
        else:
            assert checked.note == ""
    assert said >= 1   # the check had something to do


def test_the_ncc_search_needs_no_import_inside_its_timing():
    assert "scipy.signal" in sys.modules and "microcal.matching" in sys.modules
