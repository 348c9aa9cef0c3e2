import numpy as np
import pytest

from puttstat import model
from puttstat.phases import phases_batch
from puttstat.synth import players as P
from swarmfit.errors import UserInputError

_PHASES = ("backswing_frames", "neg_amplitude", "downswing_frames", "impact_frame",
           "follow_through_frames", "pos_amplitude", "putt_frames")
#: the players whose Table 2 downswing had to be lengthened, and by how much at most
_LENGTHENED = {"P1": 1.02, "P3": 1.16}


def _shape(x, t_max):
    ph = phases_batch(x, 210.0, t_max)
    return ph, P.forward_press(x, float(ph["backswing_frames"][0]), step=0.1)


_NAMES = [p.name for p in P.players()]


@pytest.fixture(scope="module")
def shapes():
    """Each player's phases and forward press, computed once for the module."""
    return {p.name: _shape(p.params, p.t_max) for p in P.players()}


@pytest.mark.parametrize("name", _NAMES)
def test_player_curve_has_its_target_phases(shapes, name):
    target = P.player(name).target
    ph, _ = shapes[name]
    assert int(ph["status"][0]) == 0
    for k in _PHASES:
        assert abs(ph[k][0] - target[k]) <= 1e-3 * abs(target[k]), (k, ph[k][0], target[k])


@pytest.mark.parametrize("name", _NAMES)
def test_player_target_is_table2_with_the_downswing_lengthened_only_where_documented(name):
    p = P.player(name)
    assert p.target["downswing_factor"] == pytest.approx(_LENGTHENED.get(name, 1.0))
    for k in ("backswing_frames", "neg_amplitude", "follow_through_frames", "pos_amplitude"):
        assert p.target[k] == p.table2[k], k


@pytest.mark.parametrize("name", [n for n in _NAMES if _LENGTHENED.get(n, 1.0) <= 1 + P.PHASE_TOLERANCE])
def test_player_phases_are_table2_within_the_tolerance(shapes, name):
    row, (ph, _) = P.player(name).table2, shapes[name]
    for k in _PHASES:
        assert abs(ph[k][0] - row[k]) <= P.PHASE_TOLERANCE * abs(row[k]) + 1e-9, k
    assert abs(ph["time_s"][0] - row["time_s"]) <= P.PHASE_TOLERANCE * row["time_s"] + 0.005


@pytest.mark.parametrize("name", _NAMES)
def test_player_starts_at_address_and_moves_forward_monotonically(shapes, name):
    """Back from the address, then forward to the finish without a forward press."""
    p, (ph, fp) = P.player(name), shapes[name]
    assert abs(model.curve(p.params, np.array([0.0]))[0]) < 1e-9
    assert fp <= P.PLAYER_FORWARD_PRESS + 1e-3, fp
    t = np.arange(ph["backswing_frames"][0], ph["putt_frames"][0], 0.1)
    X = model.curve(p.params, t)
    assert np.max(np.maximum.accumulate(X) - X) <= P.PLAYER_FORWARD_PRESS + 1e-3


@pytest.mark.parametrize("name", _NAMES)
def test_player_has_no_large_cancelling_sinusoids(name):
    """Amplitudes off the 35 cm bound, total amplitude at most 1.75 times the stroke's
    width (P5, P6: 1.69; the old P3: 2.85)."""
    p = P.player(name)
    assert p.params[0::3].max() <= P.PLAYER_AMPLITUDE
    assert p.params[0::3].sum() <= 1.75 * (p.table2["pos_amplitude"] - p.table2["neg_amplitude"])


@pytest.mark.parametrize("name", _NAMES)
def test_player_turns_at_the_top_and_the_finish(shapes, name):
    """No flat plateau: the curvature against the template's."""
    p, (ph, _) = P.player(name), shapes[name]
    target = p.target
    B, E = ph["backswing_frames"][0], ph["putt_frames"][0]
    c_top, c_fin = model.curve_derivative(p.params, np.array([B, E]), order=2)
    assert c_top >= P.PLAYER_SHARPNESS * -target["neg_amplitude"] * (np.pi / B) ** 2 / 2 - 1e-9
    F = target["follow_through_frames"]
    assert -c_fin >= P.PLAYER_SHARPNESS * target["pos_amplitude"] * (np.pi / (2 * F)) ** 2 - 1e-9


@pytest.mark.parametrize("name", _NAMES)
def test_player_is_inside_the_bounds_and_canonical(name):
    lo, hi = model.bounds(3).T
    x = P.player(name).params
    assert np.all(x >= lo) and np.all(x <= hi)
    np.testing.assert_allclose(model.canonical(x), x)


def test_old_players_had_forward_presses_the_new_ones_do_not():
    """The vectors of solver version 1 (P1, P3): forward presses of 3.4 and 1.4 cm."""
    old = {"P1": [31.430934844932366, 0.018671401077035844, -1.4866681937035986, 25.975834257396784,
                  0.034748068189720226, 0.9905437754496491, 9.606937238551293, 0.05, 1.6194810431135434],
           "P3": [22.89547675719222, 0.02796508443350084, -1.7261898476162354, 34.99999999997648,
                  0.043626904365172005, 0.3686158922193168, 22.93485717387182, 0.05, 2.688716038271525]}
    for name, x in old.items():
        _, fp = _shape(np.array(x), P.player(name).t_max)
        assert fp > 1.0, name
        _, fp_new = _shape(P.player_params(name), P.player(name).t_max)
        assert fp_new <= P.PLAYER_FORWARD_PRESS + 1e-3


def test_table2_rows_are_consistent():
    for row in P.table2():
        assert row["impact_frame"] == row["backswing_frames"] + row["downswing_frames"]
        assert row["putt_frames"] == row["impact_frame"] + row["follow_through_frames"]
        assert abs(row["putt_frames"] / 210 - row["time_s"]) < 0.006


def test_table2_rows_without_a_realistic_stroke_in_the_box_are_lengthened():
    """P3's Table 2 phases allow no realistic stroke in the paper's box: the smallest
    forward press over the whole frequency grid is above 1.5 cm."""
    row = P.table2()[2]
    target = {k: row[k] for k in _PHASES}
    G = P._frequency_grid(24)
    beta = P._exact_beta(G, target)
    fin = np.all(np.isfinite(beta), axis=1)
    sh = P.stroke_shape(G[fin], beta[fin], target)
    usable = sh["stroke"] & (sh["amplitude"] <= model.A_MAX)
    assert usable.any()
    assert np.min(sh["forward_press"][usable]) > 1.5


@pytest.mark.slow
def test_solver_reproduces_stored_parameters():
    for row in (P.table2()[4], P.table2()[0]):
        x, target = P.solve_player_params(row)
        np.testing.assert_allclose(x, P.player_params(row["player"]), rtol=1e-9, atol=1e-12)
        assert target == pytest.approx(P.player_targets(row["player"]))


def test_trial_variation_is_about_the_requested_size_and_seeded():
    rng = np.random.default_rng(5)
    X = np.array([P.sample_player_params("P2", rng, variation=0.10) for _ in range(40)])
    ph = phases_batch(X, 210.0, 260.0)
    assert np.all(ph["status"] == 0)
    # 40 draws: the sd of a log-normal sd estimate is ~0.1 / sqrt(80) = 0.011
    rel = np.std(np.log(ph["backswing_frames"] / 82.0))
    assert 0.065 < rel < 0.135
    rel_amp = np.std(np.log(ph["neg_amplitude"] / -19.6))
    assert 0.065 < rel_amp < 0.135
    a = P.sample_player_params("P2", 11)
    b = P.sample_player_params("P2", 11)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(P.sample_player_params("P2", 3, variation=0.0), P.player_params("P2"))


@pytest.mark.slow
def test_trials_start_at_address_without_forward_press_and_redraws_are_measured(monkeypatch):
    """30 trials per player at 10 % variation: every returned trial starts at address,
    has a forward press of at most 0.5 cm on synth_stroke's window and is accepted by
    synth_stroke; the redraw rate and the accepted trials' variation are as documented."""
    calls = {"n": 0}
    solve = P._solve_trial

    def counting(*args):
        calls["n"] += 1
        return solve(*args)

    monkeypatch.setattr(P, "_solve_trial", counting)
    rng = np.random.default_rng(2024)
    n = 30
    for p in P.players():
        calls["n"] = 0
        logs = []
        for _ in range(n):
            x = P.sample_player_params(p.name, rng)
            cloud, truth = P.synth_stroke(x, rng)
            assert abs(model.curve(x, np.array([0.0]))[0]) < 1e-9
            assert truth["forward_press"] <= P.MAX_FORWARD_PRESS, p.name
            _, fp = _shape(x, truth["t_max"])
            assert fp <= P.MAX_FORWARD_PRESS + 1e-3, (p.name, fp)
            logs.append([np.log(truth["phases"][k] / p.target[k]) for k in
                         ("backswing_frames", "downswing_frames", "follow_through_frames",
                          "neg_amplitude", "pos_amplitude")])
        redraw = 1 - n / calls["n"]
        # documented: 34-40 % for P1, P3, P5, P6, at most 2 % for P2 and P4 (30 trials:
        # a 40 % rate is seen as 25-55 %, 2 % as at most ~12 %)
        assert redraw < (0.12 if p.name in ("P2", "P4") else 0.6), (p.name, redraw)
        logs = np.array(logs)
        # accepted trials keep most of the variation (sd 7-11 %; 30 trials: +-0.013) and
        # stay centred within 6 % (mean's se 0.018)
        sd = logs.std(axis=0)
        assert np.all((sd > 0.045) & (sd < 0.14)), (p.name, sd)
        assert np.all(np.abs(logs.mean(axis=0)) < 0.1), (p.name, logs.mean(axis=0))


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
    assert truth["forward_press"] <= P.PLAYER_FORWARD_PRESS + 1e-3


def test_sample_and_synth_stroke_check_the_same_window():
    """A trial checked with another tail is checked on the window synth_stroke uses with
    that tail (stroke_window), so synth_stroke never refuses a sampled trial."""
    rng = np.random.default_rng(8)
    for tail in (5, 15, 30):
        for name in ("P3", "P6"):
            x = P.sample_player_params(name, rng, tail_frames=tail)
            _, truth = P.synth_stroke(x, rng, tail_frames=tail)
            assert truth["t_max"] == P.stroke_window(x, tail_frames=tail)
            assert truth["forward_press"] <= P.MAX_FORWARD_PRESS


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
