"""Model files, corrected images, ruler lengths and their posterior intervals
(microcal.distortion.undistort), validated against synthetic rulers of known length."""
import numpy as np
import pytest

from microcal.distortion import fit_distortion, identity_params, norm_radius
from microcal.distortion.undistort import (
    DistortionModel,
    check_in_frame,
    check_point_spread,
    load_model,
    model_json,
    ruler_lengths,
    undistort_image,
)
from microcal.synth.distortion import synthetic_grid, synthetic_ruler
from swarmfit.errors import UserInputError


def test_corrected_lengths_recover_the_truth_within_0_3_px_over_charts():
    worst = 0.0
    for seed in range(5):
        g = synthetic_grid(19, 19, 50.0, seed=400 + seed)
        fit = fit_distortion(g.detected, g.reference, g.size)
        ruler = synthetic_ruler(g.params, g.size, n=12, seed=500 + seed)
        L = ruler_lengths(DistortionModel(fit.params, g.size, norm_radius(*g.size)), ruler["distorted"])
        worst = max(worst, np.abs(L["corrected_px"] - ruler["length"]).max())
        assert np.abs(L["raw_px"] - ruler["length"]).max() > 1.0          # the lens matters
    assert worst < 0.3


def test_intervals_need_draws_and_use_the_level():
    g = synthetic_grid(5, 5, 150.0, seed=9)
    fit = fit_distortion(g.detected, g.reference, g.size)
    seg = np.array([[600.0, 500.0, 1300.0, 560.0]])
    plain = ruler_lengths(DistortionModel(fit.params, g.size, norm_radius(*g.size)), seg)
    assert set(plain) == {"raw_px", "corrected_px"}
    draws = np.repeat(fit.params[None], 20, axis=0)
    draws[:, 0] += np.linspace(-1e-3, 1e-3, 20)
    m = DistortionModel(fit.params, g.size, norm_radius(*g.size), draws)
    wide, narrow = ruler_lengths(m, seg, level=0.9), ruler_lengths(m, seg, level=0.5)
    assert wide["lo_px"][0] < narrow["lo_px"][0] < narrow["hi_px"][0] < wide["hi_px"][0]


def test_model_file_round_trip_and_errors(tmp_path):
    import json

    from swarmfit.errors import UserInputError

    g = synthetic_grid(5, 5, 150.0, seed=10)
    fit = fit_distortion(g.detected, g.reference, g.size)
    path = tmp_path / "m.json"
    path.write_text(json.dumps(model_json(fit, draws=np.ones((3, 15)))))
    m = load_model(path)
    assert np.array_equal(m.params, fit.params) and m.size == g.size and m.draws.shape == (3, 15)
    doc = json.loads(path.read_text())
    del doc["params"]["k2"]
    path.write_text(json.dumps(doc))
    with pytest.raises(UserInputError, match="incomplete distortion model"):
        load_model(path)


def test_undistort_image_refuses_another_size_and_keeps_dtype():
    from swarmfit.errors import UserInputError

    m = DistortionModel(identity_params(), (64, 48), norm_radius(64, 48))
    im = (np.arange(48 * 64) % 251).astype(np.uint8).reshape(48, 64)
    out = undistort_image(im, m)
    assert out.dtype == np.uint8 and np.array_equal(out, im)
    with pytest.raises(UserInputError, match="fitted on 64x48"):
        undistort_image(im[:40], m)


def test_points_far_outside_the_models_image_are_named_by_row_and_column():
    inside = np.array([[-60.0, -40.0, 120.0, 90.0], [0.0, 0.0, 64.0, 48.0]])
    check_in_frame(inside, (64, 48), "r.csv", ["x1", "y1", "x2", "y2"])
    for j, name in enumerate(["x1", "y1", "x2", "y2"]):
        bad = inside.copy()
        bad[1, j] = 1e8
        with pytest.raises(UserInputError, match=rf"^r.csv: row 2: {name} is 1e\+08 px, far outside the 64x48 image"):
            check_in_frame(bad, (64, 48), "r.csv", ["x1", "y1", "x2", "y2"])


def test_fit_points_that_cannot_determine_the_model_are_refused():
    g = synthetic_grid(seed=0)
    check_point_spread(g.detected, "det.csv")
    with pytest.raises(UserInputError, match="^det.csv: only 3 distinct points; the distortion model needs at least 8"):
        check_point_spread(np.repeat(g.detected[:3], 4, axis=0), "det.csv")
    line = np.column_stack([np.arange(10.0), 5.0 + 0 * np.arange(10.0)])
    with pytest.raises(UserInputError, match="^det.csv: all 10 points lie on one line"):
        check_point_spread(line, "det.csv")
