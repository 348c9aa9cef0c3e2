import numpy as np
import pandas as pd
import pytest

from microcal.focus.fit import fit_focus
from microcal.focus.lookup import height_from_steps, lookup_table
from microcal.synth.focus import calibration_table, true_steps
from swarmfit.errors import UserInputError


def test_lookup_and_inverse_are_consistent():
    cal = calibration_table(260, seed=2, n_outliers=5)
    fit = fit_focus(cal.table, order=4)
    lk = lookup_table(fit, step=0.01)
    assert np.allclose(np.diff(lk["height_mm"]), 0.01)
    assert (lk["lo"] <= lk["focus_steps"]).all() and (lk["pred_hi"] >= lk["hi"]).all()
    out = height_from_steps(lk, float(true_steps(12.0)))
    assert out["lo"] < out["height_mm"] < out["hi"]
    assert abs(out["height_mm"] - 12.0) < 0.05 and out["lo"] < 12.0 < out["hi"]
    with pytest.raises(UserInputError, match="outside the calibrated range"):
        height_from_steps(lk, 1e6)


def test_inverse_of_a_decreasing_curve():
    lk = pd.DataFrame({"height_mm": [0.0, 1.0, 2.0], "focus_steps": [20.0, 10.0, 0.0],
                       "lo": [19, 9, -1], "hi": [21, 11, 1], "pred_lo": [18, 8, -2], "pred_hi": [22, 12, 2]})
    out = height_from_steps(lk, 15.0)
    assert out == {"height_mm": 0.5, "lo": 0.3, "hi": 0.7}
    with pytest.raises(UserInputError, match="finite"):
        height_from_steps(lk, float("nan"))


def test_step_wider_than_the_range_is_refused():
    fit = fit_focus(calibration_table(60, seed=1).table, order=3)
    with pytest.raises(UserInputError, match="wider than the calibrated range"):
        lookup_table(fit, step=100.0)
    with pytest.raises(UserInputError, match="positive"):
        lookup_table(fit, step=0.0)
