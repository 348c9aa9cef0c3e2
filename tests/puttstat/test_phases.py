import math

import numpy as np
import pytest

from puttstat.phases import PHASE_NAMES, PhaseError, phases_batch, stroke_phases
from swarmfit.errors import UserInputError


def test_single_sinusoid_known_answer():
    # x = -A sin(pi t / P): top at P/2, impact at P, finish at 3P/2
    A, P = 12.0, 90.0
    x = np.array([A, math.pi / P, -math.pi])
    ph = stroke_phases(x, fps=210, t_max=150)
    assert ph["backswing_frames"] == pytest.approx(45.0, abs=1e-6)
    assert ph["neg_amplitude"] == pytest.approx(-12.0, abs=1e-9)
    assert ph["downswing_frames"] == pytest.approx(45.0, abs=1e-6)
    assert ph["impact_frame"] == pytest.approx(90.0, abs=1e-6)
    assert ph["follow_through_frames"] == pytest.approx(45.0, abs=1e-6)
    assert ph["pos_amplitude"] == pytest.approx(12.0, abs=1e-9)
    assert ph["putt_frames"] == pytest.approx(135.0, abs=1e-6)
    assert ph["time_s"] == pytest.approx(135.0 / 210)
    assert ph["impact_speed"] == pytest.approx(A * math.pi / P * 210 / 100, rel=1e-9)
    assert set(ph) == set(PHASE_NAMES)


def test_asymmetric_two_sinusoid_curve_against_dense_brute_force():
    x = np.array([15.0, 0.025, -3.0, 4.0, 0.045, 1.0])
    t = np.arange(0, 220, 1e-3)
    y = 15 * np.sin(0.025 * t - 3.0) + 4 * np.sin(0.045 * t + 1.0)
    ph = stroke_phases(x, t_max=220)
    i_top = np.argmin(y)
    assert ph["backswing_frames"] == pytest.approx(t[i_top], abs=2e-3)
    assert ph["neg_amplitude"] == pytest.approx(y[i_top], abs=1e-6)
    up = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0) & (np.arange(t.size - 1) > i_top))[0]
    assert ph["impact_frame"] == pytest.approx(t[up], abs=2e-3)
    i_fin = up + np.argmax(y[up:])
    assert ph["putt_frames"] == pytest.approx(t[i_fin], abs=2e-3)
    assert ph["pos_amplitude"] == pytest.approx(y[i_fin], abs=1e-6)
    assert ph["impact_frame"] == pytest.approx(ph["backswing_frames"] + ph["downswing_frames"])


def test_batch_equals_single_and_is_finite():
    rng = np.random.default_rng(0)
    base = np.array([15.0, 0.025, -3.0, 4.0, 0.045, 1.0, 1.0, 0.03, 0.0])
    X = base * (1 + 0.05 * rng.standard_normal((50, 9)))
    r = phases_batch(X, 210, 220)
    for k in PHASE_NAMES:
        assert np.all(np.isfinite(r[k]))
    for i in (0, 17, 49):
        if r["valid"][i]:
            one = stroke_phases(X[i], 210, 220)
            for k in PHASE_NAMES:
                assert one[k] == pytest.approx(r[k][i], abs=1e-9)


def test_edge_cases_status_and_fallbacks():
    up_only = np.array([10.0, math.pi / 200, 0.0])          # never negative on [0, 90]
    no_return = np.array([10.0, math.pi / 200, -math.pi])  # negative until t = 200
    rising = np.array([10.0, math.pi / 100, -math.pi])     # finish beyond window 120
    r = phases_batch(np.stack([up_only, no_return, rising]), 210, 120)
    assert r["status"].tolist() == [1, 2, 3]
    assert r["valid"].tolist() == [False, False, True]
    for k in PHASE_NAMES:
        assert np.all(np.isfinite(r[k]))
    assert r["impact_frame"][1] == 120 and r["follow_through_frames"][1] == 0
    with pytest.raises(PhaseError, match="s.csv: .*no backswing"):
        stroke_phases(up_only, 210, 90, name="s.csv")
    with pytest.raises(PhaseError, match="never comes back"):
        stroke_phases(no_return, 210, 120)
    ph = stroke_phases(rising, 210, 120)
    assert ph["putt_frames"] == pytest.approx(120)


def test_bad_window_and_params():
    with pytest.raises(UserInputError, match="fps"):
        phases_batch(np.array([1.0, 0.1, 0.0]), fps=0)
    with pytest.raises(UserInputError, match="NaN"):
        phases_batch(np.array([np.nan, 0.1, 0.0]))


@pytest.mark.parametrize("components, t_max, step", [(3, 220.0, 0.25), (1, 150.0, 0.25),
                                                     (2, 300.0, 0.5), (4, 97.3, 0.3)])
def test_single_row_path_equals_vectorised_rows(components, t_max, step):
    # a one-row batch takes the scalar Newton path; many rows take the vectorised one
    from puttstat.model import bounds
    rng = np.random.default_rng(components)
    B = bounds(components)
    X = rng.uniform(B[:, 0], B[:, 1], size=(60, B.shape[0]))
    X[:10, 0::3] *= -1                                 # any sign convention
    many = phases_batch(X, 210.0, t_max, step=step)
    assert len(set(many["status"].tolist())) >= 2      # several kinds of curves
    for i in range(X.shape[0]):
        one = phases_batch(X[i], 210.0, t_max, step=step)
        assert one["status"][0] == many["status"][i]
        for k in PHASE_NAMES + ("t_top", "t_impact", "t_finish"):
            assert one[k][0] == pytest.approx(many[k][i], rel=1e-12, abs=1e-9), k


def test_phases_written_with_units_read_back_under_either_name():
    """Issue 25 item 6: outputs name the phases with units; readers take the new and the old names."""
    from puttstat.phases import PHASE_NAMES, PHASE_OUTPUT_NAMES, phase_output_name, phases_from_output

    assert phase_output_name("time_s") == "putt_duration_s" and phase_output_name("impact_speed") == "impact_speed_m_s"
    written = {phase_output_name(k): float(i) for i, k in enumerate(PHASE_NAMES)}
    assert len(set(written)) == len(PHASE_NAMES) and "time_s" not in written
    assert phases_from_output(written) == {k: float(i) for i, k in enumerate(PHASE_NAMES)}
    old = {k: float(i) for i, k in enumerate(PHASE_NAMES)}
    assert phases_from_output(old) == old
    assert set(PHASE_OUTPUT_NAMES) == set(PHASE_NAMES)
