"""The golf paper's outlier rule and signature table (Sect. 6.2, Figs. 11-14, Table 2)."""
import math
import statistics

import numpy as np
import pytest

from puttstat.phases import phases_batch
from puttstat.signature import (
    PHASE_NAMES,
    SIGNATURE_COLUMNS,
    Ellipse,
    average_curve,
    average_curve_phases,
    ellipse_pairs,
    model_curve,
    paper_outliers,
    phases_from_curve,
    player_ellipses,
    player_signature,
    signature_table,
)
from swarmfit.errors import UserInputError


def constructed_trials():
    """8 trials, K = 3, built so each trial's count of ellipses left is known by hand.

    All trials share one base parameter set except:
    trial 7: a1 and a2 doubled          -> outside (a1,b1), (a1,c1), (a2,b2), (a2,c2): 4
    trial 6: b3 moved                    -> outside (a3,b3): 1
    trials 4, 5: c1 moved                -> outside (a1,c1)
    trial 5: c2 and c3 moved too         -> outside (a1,c1), (a2,c2), (a3,c3): 3
    trial 4: c2 moved too                -> outside (a1,c1), (a2,c2): 2
    """
    base = np.array([[10.0, 0.02, 0.0], [5.0, 0.03, 0.0], [2.0, 0.04, 0.0]])
    p = np.repeat(base[None], 8, axis=0)
    p[7, 0, 0], p[7, 1, 0] = 20.0, 10.0
    p[6, 2, 1] = 0.045
    p[4, 0, 2] = p[5, 0, 2] = 1.0
    p[4, 1, 2] = p[5, 1, 2] = 1.0
    p[5, 2, 2] = 1.0
    return p


def brute_force_counts(p):
    """Independent reimplementation with the statistics module and explicit loops."""
    n, K, _ = p.shape
    counts = [0] * n
    for k in range(K):
        for j in (1, 2):
            xs = [float(v) for v in p[:, k, 0]]
            ys = [float(v) for v in p[:, k, j]]
            mx, my = statistics.mean(xs), statistics.mean(ys)
            sx, sy = statistics.stdev(xs), statistics.stdev(ys)
            for i in range(n):
                zx = 0.0 if xs[i] == mx else (math.inf if sx == 0 else (xs[i] - mx) / sx)
                zy = 0.0 if ys[i] == my else (math.inf if sy == 0 else (ys[i] - my) / sy)
                if zx * zx + zy * zy > 1:
                    counts[i] += 1
    return counts


def test_constructed_case_counts_and_outliers_match_the_paper_rule():
    p = constructed_trials()
    flags = paper_outliers(p)
    expected = [0, 0, 0, 0, 2, 3, 1, 4]
    assert flags.n_outside.tolist() == expected
    assert flags.n_outside.tolist() == brute_force_counts(p)
    # "outside at least three out of the six ellipses" -> outlier
    assert flags.outlier.tolist() == [False] * 5 + [True, False, True]
    assert flags.min_outside == 3 and flags.outside.shape == (8, 6)
    # which ellipses: order (a1,b1), (a1,c1), (a2,b2), (a2,c2), (a3,b3), (a3,c3)
    assert flags.outside[7].tolist() == [True, True, True, True, False, False]
    assert flags.outside[5].tolist() == [False, True, False, True, False, True]
    assert flags.outside[6].tolist() == [False, False, False, False, True, False]


def test_constructed_case_ellipses_are_mean_and_sample_sd():
    p = constructed_trials()
    e = player_ellipses(p)
    assert [x.names for x in e] == [n for n, _ in ellipse_pairs(3)]
    # a1: seven 10s and one 20 -> mean 11.25, sample sd sqrt(12.5)
    assert e[0].centre[0] == pytest.approx(11.25)
    assert e[0].semi_axes[0] == pytest.approx(math.sqrt(12.5))
    # b1 is the same in every trial: a degenerate (zero) semi-axis
    assert e[0].centre[1] == pytest.approx(0.02) and e[0].semi_axes[1] == 0.0
    # c1: six 0s and two 1s -> mean 0.25, sd sqrt(1.5 / 7)
    assert e[1].centre[1] == pytest.approx(0.25)
    assert e[1].semi_axes[1] == pytest.approx(math.sqrt(1.5 / 7))


def test_ellipse_boundary_is_inside_and_zero_axis_is_a_line():
    e = Ellipse(("a1", "b1"), (0.0, 0.0), (2.0, 4.0))
    assert e.contains(np.array([[2.0, 0.0], [0.0, 4.0], [2.0001, 0.0]])).tolist() == [True, True, False]
    line = Ellipse(("a1", "b1"), (0.0, 1.0), (2.0, 0.0))
    assert line.contains(np.array([[1.0, 1.0], [1.0, 1.0001]])).tolist() == [True, False]


def test_min_outside_default_is_half_of_the_ellipses():
    rng = np.random.default_rng(3)
    p = rng.normal(1.0, 0.1, size=(12, 2, 3))
    flags = paper_outliers(p)
    assert flags.min_outside == 2 and flags.outside.shape == (12, 4)
    assert np.array_equal(flags.outlier, flags.n_outside >= 2)
    with pytest.raises(UserInputError):
        paper_outliers(p, min_outside=5)


def test_bad_params_are_refused():
    with pytest.raises(UserInputError, match="shape"):
        paper_outliers(np.zeros((4, 3, 2)))
    with pytest.raises(UserInputError, match="NaN"):
        paper_outliers(np.full((4, 3, 3), np.nan))
    with pytest.raises(UserInputError, match="more than 1 trials"):
        player_ellipses(np.ones((1, 3, 3)))


def stroke_like_trials(n=20, seed=0, sd=0.04):
    rng = np.random.default_rng(seed)
    base = np.array([[20.0, 0.021, -3.0], [2.0, 0.042, -3.0], [0.5, 0.045, 0.5]])
    return base * (1 + sd * rng.standard_normal((n, 3, 3)))


def test_average_curve_is_the_mean_of_the_model_curves():
    p = stroke_like_trials(5)
    t = np.arange(0.0, 200.0)
    manual = np.mean([sum(a * np.sin(b * t + c) for a, b, c in trial) for trial in p], axis=0)
    assert np.allclose(average_curve(p, t), manual)
    assert np.allclose(model_curve(p[0], t), manual * 0 + model_curve(p[:1], t)[0])


def test_average_curve_phases_agree_with_the_sampled_curve():
    p = stroke_like_trials(12)
    exact = average_curve_phases(p, t_end=220.0)
    t = np.arange(0.0, 220.0 + 1e-9, 0.01)
    sampled = phases_from_curve(t, average_curve(p, t))
    for name in PHASE_NAMES:
        assert sampled[name] == pytest.approx(exact[name], rel=1e-3, abs=2e-3), name


def test_phases_from_curve_matches_single_trial_phases():
    p = stroke_like_trials(1)[0]
    t = np.arange(0.0, 220.0 + 1e-9, 0.01)
    ref = phases_batch(p.reshape(1, -1), t_max=220.0)
    got = phases_from_curve(t, model_curve(p, t))
    for name in PHASE_NAMES:
        assert got[name] == pytest.approx(float(ref[name][0]), rel=1e-3, abs=2e-3), name


def test_phases_from_curve_refuses_curves_without_phases():
    t = np.arange(0.0, 100.0)
    with pytest.raises(UserInputError, match="no backswing"):
        phases_from_curve(t, np.abs(np.sin(t / 30)))
    with pytest.raises(UserInputError, match="never comes back"):
        phases_from_curve(t, -np.ones_like(t) - t)


def test_signature_uses_inliers_only_and_reports_spreads():
    p = constructed_trials()
    # make the constructed trials stroke-shaped: phase c = -3 instead of 0, outliers far away
    p = p.copy()
    p[..., 2] -= 3.0
    trial_phases = {k: v for k, v in phases_batch(p.reshape(8, -1), t_max=250.0).items() if k in PHASE_NAMES}
    sig = player_signature("P9", p, trial_phases, t_end=250.0)
    inl = ~np.array([False] * 5 + [True, False, True])
    assert sig.flags.inlier.tolist() == inl.tolist()
    assert np.allclose(sig.curve, average_curve(p[inl], sig.t))
    expected = average_curve_phases(p[inl], t_end=250.0)
    assert sig.phases == pytest.approx(expected)
    for name in PHASE_NAMES:
        assert sig.spread[name] == pytest.approx(float(np.std(trial_phases[name][inl], ddof=1)))
    # moving the outliers further away changes nothing
    q = p.copy()
    q[7, 0, 0] = 34.0
    q[5, :, 2] += 0.2
    sig2 = player_signature("P9", q, None, t_end=250.0)
    assert sig2.flags.inlier.tolist() == inl.tolist()
    assert sig2.phases == pytest.approx(sig.phases)
    row = sig.row()
    assert row["n_trials"] == 8 and row["n_inliers"] == 6 and row["n_outliers"] == 2


def test_signature_table_has_the_table2_columns():
    sigs = [player_signature(f"P{i}", stroke_like_trials(10, seed=i), t_end=220.0) for i in range(3)]
    table = signature_table(sigs)
    assert list(table.columns) == list(SIGNATURE_COLUMNS)
    assert table["player"].tolist() == ["P0", "P1", "P2"]
    assert np.allclose(table["impact_frame"], table["backswing_frames"] + table["downswing_frames"])
    assert np.allclose(table["putt_frames"], table["impact_frame"] + table["follow_through_frames"])


def test_all_outliers_fall_back_to_all_trials():
    p = stroke_like_trials(4, seed=1, sd=0.05)
    flags = paper_outliers(p, min_outside=1)
    if flags.outlier.all():
        sig = player_signature("P", p, None, t_end=220.0, min_outside=1)
        assert sig.n_inliers == 0
        assert np.allclose(sig.curve, average_curve(p, sig.t))
    else:  # construct it: two clusters, every trial far from the mean of both
        q = np.concatenate([p[:2] * 0.8, p[:2] * 1.2])
        sig = player_signature("P", q, None, t_end=220.0, min_outside=1)
        assert sig.flags.outlier.all() and sig.n_inliers == 0
        assert np.allclose(sig.curve, average_curve(q, sig.t))


# ------------------------------------------------------------------ calibrated rule (issue 10, part 4)

def _table2_trials(row, n, variation, rng):
    """Clean trials of a Table 2 player: each phase quantity times a lognormal factor (the
    synthetic players' trial-to-trial model)."""
    from puttstat.signature import OUTLIER_FEATURES

    base = np.array([row[k] for k in OUTLIER_FEATURES])
    return base * np.exp(variation * rng.standard_normal((n, len(base))))


@pytest.mark.slow
def test_calibrated_rule_flags_few_clean_trials_and_every_planted_outlier():
    """Over 6 players x 2 variations x 8 seeds: 30 clean trials plus 2 planted outliers
    (one phase quantity off by a factor exp(+-8 v), and a trial of the most different other
    player). The clean rate is 2.5 % within 3 standard errors of its spread over groups and
    inside 1-5 %; every planted outlier is flagged; the paper's rule flags far more."""
    from puttstat.signature import calibrated_outliers
    from puttstat.synth.players import table2

    rows = table2()
    rng = np.random.default_rng(10)
    rates, missed = [], 0
    for variation in (0.10, 0.15):
        for i, row in enumerate(rows):
            base = np.log(np.abs([row[k] for k in ("backswing_frames", "neg_amplitude", "downswing_frames",
                                                   "follow_through_frames", "pos_amplitude")]))
            other = max((r for r in rows if r is not row), key=lambda r: np.sum((np.log(np.abs(
                [r[k] for k in ("backswing_frames", "neg_amplitude", "downswing_frames",
                                "follow_through_frames", "pos_amplitude")])) - base) ** 2))
            for s in range(8):
                Z = _table2_trials(row, 30, variation, rng)
                far = _table2_trials(row, 1, variation, rng)
                far[0, rng.integers(5)] *= math.exp(rng.choice([-1, 1]) * 8 * variation)
                Z = np.vstack([Z, far, _table2_trials(other, 1, variation, rng)])
                flags = calibrated_outliers(Z, seed=s)
                rates.append(flags.outlier[:30].mean())
                missed += int((~flags.outlier[30:]).sum())
    rates = np.array(rates)
    se = rates.std(ddof=1) / math.sqrt(len(rates))
    assert missed == 0
    assert abs(rates.mean() - 0.025) <= 3 * se, (rates.mean(), se)
    assert 0.01 <= rates.mean() <= 0.05


def test_calibrated_rule_reads_phase_mappings_and_refuses_bad_input():
    from puttstat.signature import OUTLIER_FEATURES, calibrated_outliers

    rng = np.random.default_rng(0)
    Z = _table2_trials({k: v for k, v in zip(OUTLIER_FEATURES, (60.0, -10.0, 30.0, 50.0, 15.0))}, 20, 0.1, rng)
    flags = calibrated_outliers({k: Z[:, j] for j, k in enumerate(OUTLIER_FEATURES)}, rate=0.05)
    assert flags.method == "mcd" and flags.d2.shape == (20,) and flags.to_json()["rate"] == 0.05
    assert np.allclose(flags.d2, calibrated_outliers(Z, rate=0.05).d2)
    with pytest.raises(UserInputError, match="missing"):
        calibrated_outliers({"backswing_frames": Z[:, 0]})
    with pytest.raises(UserInputError, match="rate"):
        calibrated_outliers(Z, rate=0.6)
    with pytest.raises(UserInputError, match="NaN"):
        calibrated_outliers(np.full((20, 5), np.nan))


def test_signature_uses_the_given_rule_s_inliers():
    from puttstat.signature import player_signature

    rng = np.random.default_rng(1)
    base = np.array([[20.0, 0.021, -3.0], [2.0, 0.042, -3.0], [0.5, 0.045, 0.5]])
    trials = base * (1 + 0.03 * rng.standard_normal((20, 3, 3)))
    mask = np.zeros(20, dtype=bool)
    mask[:3] = True
    sig = player_signature("P1", trials, t_end=250, outlier=mask, rule="calibrated")
    assert sig.n_inliers == 17 and sig.row()["n_outliers"] == 3 and sig.row()["outlier_rule"] == "calibrated"
    assert np.allclose(sig.curve, player_signature("P1", trials[3:], t_end=250,
                                                   outlier=np.zeros(17, bool)).curve)
    with pytest.raises(UserInputError, match="outlier"):
        player_signature("P1", trials, t_end=250, outlier=mask[:5])
