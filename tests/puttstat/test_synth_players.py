import numpy as np
import pytest

from puttstat import model
from puttstat.phases import phases_batch
from puttstat.synth import players as P
from swarmfit.errors import UserInputError


def test_six_players_match_table2_within_stated_tolerance():
    tol = P.PHASE_TOLERANCE
    for p in P.players():
        row = p.table2
        ph = phases_batch(p.params, 210.0, p.t_max)
        assert int(ph["status"][0]) == 0, p.name
        for k in ("backswing_frames", "downswing_frames", "impact_frame",
                  "follow_through_frames", "putt_frames"):
            assert abs(ph[k][0] - row[k]) <= tol["frames"] * (2 if k in (
                "downswing_frames", "follow_through_frames") else 1), (p.name, k, ph[k][0], row[k])
        for k in ("neg_amplitude", "pos_amplitude"):
            assert abs(ph[k][0] - row[k]) <= tol["cm"], (p.name, k)
        assert abs(ph["time_s"][0] - row["time_s"]) <= 0.01
        # inside the paper's bounds and canonical
        lo, hi = model.bounds(3).T
        assert np.all(p.params >= lo) and np.all(p.params <= hi)
        np.testing.assert_allclose(model.canonical(p.params), p.params)


def test_table2_rows_are_consistent():
    for row in P.table2():
        assert row["impact_frame"] == row["backswing_frames"] + row["downswing_frames"]
        assert row["putt_frames"] == row["impact_frame"] + row["follow_through_frames"]
        assert abs(row["putt_frames"] / 210 - row["time_s"]) < 0.006


@pytest.mark.slow
def test_solver_reproduces_stored_parameters():
    row = P.table2()[4]
    x = P.solve_player_params(row)
    # the solve is ill-conditioned: rounding differences move parameters by ~1e-5 relative
    np.testing.assert_allclose(x, P.player_params(row["player"]), rtol=1e-3, atol=1e-6)
    a = phases_batch(x, 210.0, 134.0)
    b = phases_batch(P.player_params(row["player"]), 210.0, 134.0)
    for k in ("backswing_frames", "impact_frame", "neg_amplitude", "pos_amplitude"):
        assert abs(a[k][0] - b[k][0]) < 1e-3


def test_trial_variation_is_about_the_requested_size_and_seeded():
    rng = np.random.default_rng(5)
    X = np.array([P.sample_player_params("P2", rng, variation=0.10) for _ in range(40)])
    ph = phases_batch(X, 210.0, 260.0)
    assert np.all(ph["status"] == 0)
    rel = np.std(np.log(ph["backswing_frames"] / 82.0))
    assert 0.05 < rel < 0.16
    rel_amp = np.std(np.log(ph["neg_amplitude"] / -19.6))
    assert 0.05 < rel_amp < 0.16
    a = P.sample_player_params("P2", 11)
    b = P.sample_player_params("P2", 11)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(P.sample_player_params("P2", 3, variation=0.0), P.player_params("P2"))


def test_synth_stroke_gaps_noise_and_truth():
    rng = np.random.default_rng(3)
    x = P.player_params("P1")
    cloud, truth = P.synth_stroke(x, rng, noise_sigma=(0.6, 1.0), gap_fraction=(0.05, 0.20))
    n_all = int(truth["t_max"]) + 1
    assert 0.6 <= truth["sigma"] <= 1.0
    assert 0.04 <= truth["gap_fraction"] <= 0.21
    assert len(cloud) == n_all - len(truth["missing"])
    assert cloud.frame[0] == 0 and np.all(np.diff(cloud.frame) > 0)
    # the clustered gap sits near impact
    imp = truth["phases"]["impact_frame"]
    miss = np.asarray(truth["missing"])
    assert np.any(np.abs(miss - imp) <= 3)
    resid = cloud.x_cm - model.curve(x, cloud.frame.astype(float))
    assert 0.4 < resid.std() < 1.3
    assert abs(truth["t_max"] - (191 + 15)) <= 2
    assert abs(truth["phases"]["impact_frame"] - 112) <= 1.5


def test_synth_stroke_bad_arguments():
    with pytest.raises(UserInputError, match="noise_sigma"):
        P.synth_stroke(P.player_params("P1"), 0, noise_sigma=(1.0, 0.5))
    with pytest.raises(UserInputError, match="no well-formed stroke"):
        P.synth_stroke(np.array([5.0, 0.005, 0.5, 0, 0.03, 0, 0, 0.04, 0]), 0)
    with pytest.raises(UserInputError, match="unknown player"):
        P.player("P9")


def test_synth_stroke_at_another_frame_rate_is_the_same_physical_stroke():
    x = P.player_params("P3")
    c210, t210 = P.synth_stroke(x, np.random.default_rng(5), noise_sigma=0.0, gap_fraction=0.0)
    c120, t120 = P.synth_stroke(x, np.random.default_rng(5), noise_sigma=0.0, gap_fraction=0.0, fps=120.0)
    assert c120.fps == 120.0 and t120["fps"] == 120.0
    np.testing.assert_allclose(t120["params"][1::3], t210["params"][1::3] * 210 / 120)
    # phases agree in seconds and in cm
    for k in ("time_s", "neg_amplitude", "pos_amplitude", "impact_speed"):
        assert t120["phases"][k] == pytest.approx(t210["phases"][k], rel=1e-3, abs=1e-3), k
    assert t120["phases"]["impact_frame"] / 120 == pytest.approx(t210["phases"]["impact_frame"] / 210, rel=1e-3)
    assert c120.frame[-1] == pytest.approx(c210.frame[-1] * 120 / 210, abs=1.0)
