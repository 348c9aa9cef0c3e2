"""Tests of puttstat.segmentation: strokes found by their shape in a track, their start
frames (the change-point fit), rests, pauses and held finishes, sessions of the synthetic
players over many seeds, noise levels, gaps and both camera sides."""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from _synthcache import first_rest_s, session, start_errors

from puttstat.segmentation import MIN_REST_S, Stroke, check_min_rest, find_strokes, stroke_cloud
from puttstat.synth.video import default_trajectory, session_trajectory
from swarmfit.errors import UserInputError


def _stroke_track(starts, n, amp=40.0, sign=-1.0, period=210, hold=0, noise=0.0, seed=0):
    """x(t) = address + sign*amp*sin(...) for one period after each start; rest elsewhere."""
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    x = np.full(n, 200.0)
    for s in starts:
        m = (t > s) & (t <= s + period)
        x[m] += sign * amp * np.sin(2 * np.pi * (t[m] - s) / period)
    return x + noise * rng.standard_normal(n)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_find_strokes_start_frames_and_direction(sign):
    starts = [100, 500, 900]
    x = _stroke_track(starts, 1300, sign=sign, noise=0.15, seed=3)
    x[[140, 141, 142, 620]] = np.nan  # gaps do not matter
    strokes = find_strokes(x)
    assert [s.start_frame for s in strokes] == starts
    for s in strokes:
        assert s.direction == (1 if sign < 0 else -1)
        assert abs(s.address_px - 200.0) < 0.1
        d = stroke_cloud(x, s, px_per_cm=2.0)
        assert d["frame"][0] == 0 and d["source_frame"][0] == s.start_frame
        # backswing negative, follow-through positive whichever way the image goes
        i_back = 210 // 4
        assert d["x_cm"][i_back] == pytest.approx(-20.0, abs=0.5)
        assert d["x_cm"][3 * 210 // 4] == pytest.approx(20.0, abs=0.5)
    # each stroke ends after its follow-through peak (s + 157.5), once the putter has come
    # back by 25 % of it (s + 181.6), before the return is complete, and before the next
    for s in strokes:
        assert abs(s.end_frame - (s.start_frame + 182)) <= 2
    for a, b in zip(strokes, strokes[1:]):
        assert a.end_frame < b.start_frame


@pytest.mark.parametrize("seed", range(5))
def test_small_noisy_strokes(seed):
    """A small stroke (20 px) with a jittery detector (sd 0.5 px): rests stay rests."""
    starts = [100, 500, 900]
    x = _stroke_track(starts, 1300, amp=10.0, noise=0.5, seed=seed)
    strokes = find_strokes(x)
    assert len(strokes) == 3
    assert all(abs(s.start_frame - t) <= 2 for s, t in zip(strokes, starts))


def test_isolated_false_detections_do_not_change_strokes():
    starts = [100, 500, 900]
    x = _stroke_track(starts, 1300, noise=0.15, seed=4)
    clean = find_strokes(x)
    x[[60, 61, 250, 450, 700, 1100]] = [300.0, 302.0, 120.0, 330.0, 90.0, 310.0]  # glints
    dirty = find_strokes(x)
    assert [(s.start_frame, s.end_frame) for s in dirty] == [(s.start_frame, s.end_frame) for s in clean]
    assert [s.start_frame for s in dirty] == starts


def test_waggle_and_return_are_not_strokes():
    n = 900
    t = np.arange(n)
    x = np.full(n, 200.0)
    # a small waggle, then a stroke that holds the finish, then a return to address
    x[(t > 50) & (t < 80)] += 3.0
    m = (t > 200) & (t <= 357)
    x[m] -= 40 * np.sin(2 * np.pi * (t[m] - 200) / 210)  # ends at +40 (finish)
    x[(t > 357) & (t <= 500)] = 240.0  # held finish
    r = (t > 500) & (t <= 560)
    x[r] = 240.0 - 40 * (t[r] - 500) / 60  # return to address
    strokes = find_strokes(x)
    assert [s.start_frame for s in strokes] == [200]
    # the held finish ends the stroke (the putter is at rest again)
    assert 360 <= strokes[0].end_frame <= 380   # the peak (357) lies inside the cloud


def test_no_stroke_in_rest_or_empty_track():
    assert find_strokes(np.full(500, 100.0)) == []
    assert find_strokes(np.full(500, np.nan)) == []


def test_stroke_cloud_without_scale_has_nan_cm():
    s = Stroke(start_frame=0, end_frame=2, address_px=1.0, direction=1)
    d = stroke_cloud(np.array([1.0, 2.0, 3.0]), s)
    assert np.isnan(d["x_cm"]).all()


# ------------------------------------------------------------ recordings that mix players
@lru_cache(maxsize=None)
def _players_track(players: tuple, seed: int):
    """x in px (5 px/cm, address 200) of one synthetic Table-2 trial per player, each
    with 90 rest frames before and after, a smooth return to address; and the true last
    address frames (as :func:`puttstat.synth.recording.recording_trajectory` builds them)."""
    from puttstat import model
    from puttstat.synth.players import sample_player_params, stroke_window

    rng = np.random.default_rng(seed)
    pieces, starts, offset = [], [], 0
    for name in players:
        params = sample_player_params(name, rng)
        end = int(stroke_window(params, tail_frames=15)) - 15      # the follow-through's peak
        stroke = model.curve(params, np.arange(end + 1, dtype=float))
        back = stroke[-1] * 0.5 * (1 + np.cos(np.linspace(0, np.pi, 80)))
        cm = np.concatenate([np.zeros(90), stroke[1:], back, np.zeros(90)])   # frame 89 is t = 0
        starts.append(offset + 89)
        pieces.append(cm)
        offset += cm.size
    return 200.0 + 5.0 * np.concatenate(pieces), tuple(starts)


MIXED = [("P1", "P3"), ("P3", "P1"), ("P1", "P1"), ("P2", "P4")]


@pytest.mark.parametrize("players", MIXED)
def test_mixed_players_reported_case(players):
    """The reported case: P3's small stroke next to P1's large one is found, its start
    within 2 frames of the truth, or later only while the true movement is still below
    the noise (4 sd; noise sd 0.2 px): the re-solved players leave address smoothly (P1
    and P3 move less than 0.05 cm = 0.25 px in their first 4 frames)."""
    sd = 0.2
    for seed in (1, 2):
        x, starts = _players_track(players, seed)
        y = x + np.random.default_rng(0).normal(0, sd, x.size)
        strokes = find_strokes(y, fps=210)
        assert len(strokes) == len(starts)
        for s, t in zip(strokes, starts):
            assert s.direction == 1
            err = s.start_frame - t
            assert err >= -4, err      # the change-point fit: -4 measured at worst (P1, seed 2)
            if err > 2:
                assert np.max(np.abs(x[t:s.start_frame + 1] - 200.0)) < 4 * sd, err


@pytest.mark.parametrize("players", MIXED)
def test_mixed_players_many_seeds_noise_gaps_both_directions(players):
    """Every stroke found with its direction, whichever way the camera looks, with noise
    and 10 % missing frames (plus a run missing at the fastest part). Starts at 0.2 px:
    never more than 4 frames early (the change-point fit of the start: over the four
    player pairs x 6 seeds x 2 sides 90 % within +-3, one start 4 early, measured), and
    when more than 2 late, only because the putter's first movement was below the noise
    (the true motion before the detected start stays below 4 noise sd); at 0.5 px never
    more than 10 late (9 measured); within +-2 frames in most strokes.
    (Before the players were re-solved, 85 % were within +-2 frames: their strokes began
    with a visible forward movement; the new ones leave address smoothly, and P1's and
    P3's first frames move less than the noise.)"""
    errors = []
    for seed in range(6):
        x, starts = _players_track(players, seed)
        for sd, gaps in ((0.2, False), (0.5, True)):
            for d in (1, -1):
                rng = np.random.default_rng(1000 * seed + 10 * (d > 0) + gaps)
                y = 200.0 + d * (x - 200.0) + rng.normal(0, sd, x.size)
                if gaps:
                    y[rng.choice(x.size, x.size // 10, replace=False)] = np.nan
                    fast = int(np.argmax(np.abs(np.diff(x))))
                    y[fast - 3:fast + 4] = np.nan
                strokes = find_strokes(y, fps=210)
                assert len(strokes) == len(starts), (seed, sd, d)
                for s, t in zip(strokes, starts):
                    assert s.direction == d
                    assert abs(s.address_px - 200.0) < 0.3
                    err = s.start_frame - t
                    if sd == 0.2:
                        assert err >= -4, (seed, d, err)
                        if err > 2:
                            missed = np.max(np.abs(x[t:s.start_frame + 1] - 200.0))
                            assert missed < 4 * sd, (seed, sd, d, err, missed)
                    else:
                        assert err <= 10, (seed, d, err)
                    errors.append(err)
                    # the cloud holds the follow-through peak; backswing negative first
                    peak = t + int(np.argmax(d * (x[t:t + 400] - 200.0)))
                    assert s.start_frame < peak < s.end_frame
                    cm = stroke_cloud(y, s, px_per_cm=5.0)["x_cm"]
                    assert np.nanargmin(cm) < np.nanargmax(cm) and np.nanmin(cm) < -5
    errors = np.array(errors)
    assert np.median(np.abs(errors)) <= 2, errors   # most strokes (62-70 % measured) within +-2


def _bump(n, start, length, amp):
    """amp * sin over one half period starting after ``start`` (0 elsewhere)."""
    t = np.arange(n) - start
    m = (t > 0) & (t < length)
    out = np.zeros(n)
    out[m] = amp * np.sin(np.pi * t[m] / length)
    return out


def test_small_stroke_next_to_a_large_one():
    """A 6 px stroke beside a 150 px one: found (no threshold relative to the track)."""
    x = _stroke_track([100], 900, amp=150.0) + _stroke_track([500], 900, amp=6.0) - 200.0
    x = x + np.random.default_rng(5).normal(0, 0.2, x.size)
    strokes = find_strokes(x)
    assert [s.start_frame for s in strokes] == [100, 500]
    assert all(s.direction == 1 for s in strokes)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_forward_press_is_part_of_the_stroke(sign):
    """A forward press (toward the target, 30 % of the backswing, larger than the
    excursion threshold) right before the backswing: the start is where the press
    begins and the direction still comes from the backswing."""
    n = 800
    press = _bump(n, 100, 30, 12.0)          # +12 px over frames 101..129
    x = 200.0 + sign * (press + (_stroke_track([130], n, amp=40.0) - 200.0))
    x = x + np.random.default_rng(2).normal(0, 0.2, n)
    strokes = find_strokes(x)
    assert len(strokes) == 1
    s = strokes[0]
    assert abs(s.start_frame - 100) <= 1
    assert s.direction == (1 if sign > 0 else -1)   # backswing toward -sign
    cm = stroke_cloud(x, s, px_per_cm=2.0)["x_cm"]
    assert cm[15] == pytest.approx(6.0, abs=0.5)            # the press, forward
    assert cm[30 + 52] == pytest.approx(-20.0, abs=0.5)     # the backswing, negative


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_small_crossing_waggle_and_push_without_backswing_are_not_strokes(sign):
    n = 1000
    x = np.zeros(n)
    x += _bump(n, 100, 20, 3.0) + _bump(n, 120, 20, -3.0)      # waggle: +-3 px
    x += _bump(n, 300, 120, 40.0) + _bump(n, 420, 20, -4.0)    # push, tiny overshoot
    x += _bump(n, 650, 20, -12.0)                               # one-sided waggle
    x = 200.0 + sign * x + np.random.default_rng(3).normal(0, 0.2, n)
    assert find_strokes(x) == []
    # ... while the same track with a real stroke added finds just that stroke
    y = x + (_stroke_track([800], n, amp=20.0, sign=sign) - 200.0)
    found = find_strokes(y)
    assert len(found) == 1 and abs(found[0].start_frame - 800) <= 1


def test_one_noisy_detection_does_not_cut_the_address():
    """A single detection 2 px off (kept by the spike filter) in a 0.45 s address fails
    the window test for a whole window; the address must still count as one."""
    x = _stroke_track([95, 500], 900, amp=30.0, noise=0.1, seed=1)
    x[45] += 2.2
    x[420] -= 2.2
    strokes = find_strokes(x)
    assert [s.start_frame for s in strokes] == [95, 500]


# ------------------------------------------------------------ sessions with short rests
def _noisy(x, sd, seed, gaps=0.0):
    rng = np.random.default_rng(seed)
    y = x + rng.normal(0, sd, x.size)
    if gaps:
        y[rng.choice(x.size, int(gaps * x.size), replace=False)] = np.nan
    return y


@pytest.mark.parametrize("kind", ["sine strokes", "players"])
def test_reported_six_strokes_with_short_rests(kind):
    """The reported recording: six practice strokes in succession, address rests of
    0.1-0.19 s, the first stroke 0.18 s into the file, detection noise 0.17 px. Before
    the shape-based segmentation (rests of 0.3 s needed) no stroke was found at all."""
    if kind == "sine strokes":
        tr = default_trajectory(6, seed=4, rest_s=(0.1, 0.19))
        first = tr.start_frames[0]
        tr.x_px, tr.start_frames = tr.x_px[first - 37:], [t - first + 37 for t in tr.start_frames]
    else:
        tr = session_trajectory(["P1", "P4", "P3", "P6", "P2", "P5"], seed=4, px_per_cm=5.0,
                                rest_s=(0.1, 0.19), first_rest_s=0.18)
    assert tr.start_frames[0] == 37           # 0.18 s at 210 fps
    y = _noisy(tr.x_px, 0.17, seed=1)
    strokes = find_strokes(y, fps=210)
    errors = start_errors(strokes, tr.x_px, tr.start_frames, 0.17)
    assert np.all(np.abs(errors) <= 3), errors
    assert all(s.direction == 1 for s in strokes)
    for s, nxt in zip(strokes, strokes[1:]):
        assert s.end_frame < nxt.start_frame


@pytest.mark.parametrize("lead", [1, 4, 10, 20])
def test_stroke_in_the_first_frames_is_found(lead):
    """A recording that starts ``lead`` frames before the backswing (less than the 0.08 s
    rest window, down to two address frames) still yields its first stroke."""
    tr = session_trajectory(["P1", "P5"], seed=lead, px_per_cm=5.0, rest_s=(0.1, 0.3),
                            first_rest_s=(lead + 1) / 210.0)
    assert tr.start_frames[0] == lead
    strokes = find_strokes(_noisy(tr.x_px, 0.17, seed=lead), fps=210)
    errors = start_errors(strokes, tr.x_px, tr.start_frames, 0.17)
    assert abs(errors[0]) <= 3


def test_pauses_inside_a_stroke_and_held_finishes_with_short_rests():
    """Pauses as long as the shortest address rest inside a stroke (0.15 s at the top of
    the backswing, a finish held 0.12-0.5 s) do not cut it, and the return after a held
    finish, followed by a 0.08 s rest, is no stroke."""
    n_rest, pieces, starts = 17, [], []
    for hold in (25, 60, 105):
        pieces.append(np.zeros(n_rest))
        starts.append(sum(p.size for p in pieces) - 1)
        back = -30 * np.sin(0.5 * np.pi * np.arange(1, 41) / 40)
        down = -30 + 80 * np.sin(0.5 * np.pi * np.arange(1, 31) / 30)
        ret = 50 * 0.5 * (1 + np.cos(np.pi * np.arange(1, 51) / 50))
        pieces += [back, np.full(32, -30.0), down, np.full(hold, 50.0), ret]
    pieces.append(np.zeros(n_rest))
    x = 200.0 + np.concatenate(pieces)
    y = _noisy(x, 0.17, seed=3)
    strokes = find_strokes(y, fps=210)
    errors = start_errors(strokes, x, starts, 0.17)
    assert np.all(np.abs(errors) <= 1), errors
    for s, t in zip(strokes, starts):
        peak = t + 1 + 40 + 32 + 30          # the first frame of the finish
        assert s.start_frame < peak <= s.end_frame
        assert y[s.end_frame] > 200 + 0.7 * 50     # the return (mostly) left out


def test_min_rest_is_in_seconds_and_validated():
    """Rests are seconds converted with the fps: the same session at 120 fps needs the
    same ``min_rest_s``; a longer ``min_rest_s`` than the session's rests finds nothing
    between them."""
    assert MIN_REST_S == 0.08
    for fps in (210.0, 120.0):
        tr = session_trajectory(["P2", "P6", "P3"], seed=2, fps=fps, px_per_cm=5.0,
                                rest_s=(0.09, 0.12), first_rest_s=0.5)
        y = _noisy(tr.x_px, 0.17, seed=2)
        assert len(find_strokes(y, fps=fps)) == 3
        # a 0.3 s minimum: only the first stroke has such an address rest, and the
        # movement from it through the later strokes is no single stroke either
        assert [s.start_frame for s in find_strokes(y, fps=fps, min_rest_s=0.3)][:1] == \
            [s.start_frame for s in find_strokes(y, fps=fps)][:1]
        assert len(find_strokes(y, fps=fps, min_rest_s=0.3)) == 1
    for bad in (0, -0.1, float("nan"), float("inf"), "x", 1e300, 601):  # 1e300 s overflowed the frame count
        with pytest.raises(UserInputError, match="min_rest_s must be"):
            check_min_rest(bad)
        with pytest.raises(UserInputError, match="min_rest_s must be"):
            find_strokes(np.zeros(100), min_rest_s=bad)


#: session seeds per camera side of the many-seed test (and of segmentation_errors.py)
SESSION_SEEDS = 24


@pytest.mark.slow
def test_sessions_many_seeds_players_noise_and_gaps():
    """Sessions of 7 strokes of all six players, rests log-uniform in 0.08-2 s, the first
    stroke 0.01-0.1 s into the file, 5 % missing frames, both camera sides, 24 seeds each
    (336 strokes per noise level): every stroke found once (nothing else), with its
    direction; the start errors' tails bounded and the share within +-3 frames at least
    the measured share less 3 binomial sd.

    The issue's +-3 frames on *every* stroke is not reachable at these noise levels by
    any estimator that does not know the stroke's curve, and this test does not claim it.
    ``python tests/puttstat/segmentation_errors.py 48`` (the same sessions, 48 seeds per
    side) measured: the start estimator 95.7 % within +-3 at 0.17 px (-7..7) and 90.3 %
    at 0.4 px (-14..10; before the change-point fit 90.5 % and 86.8 %); a fit that knows each stroke's true curve places every start
    exactly, but one that knows the true frequencies with amplitudes and phases free
    (the stroke model itself, continuous at the onset) reaches only 97.5 % (-7..6) and
    94.3 % (-20..11): the re-solved players leave the address smoothly (some after a
    forward press of a few tenths of a pixel), so the first frames of a departure carry
    little of the start. Bounds: 0.957 - 3 sqrt(0.957 x 0.043 / 336) = 0.924 and 0.903 -
    0.049 = 0.855; tails +-8 at 0.17 px and +-15 at 0.4 px."""
    within = {0.17: [], 0.4: []}
    for direction in (1, -1):
        for seed in range(SESSION_SEEDS):
            tr = session(seed, 7, first_rest_s=first_rest_s(seed), direction=direction)
            for sd, tail in ((0.17, 8), (0.4, 15)):
                y = _noisy(tr.x_px, sd, seed=100 * seed + int(10 * sd), gaps=0.05)
                strokes = find_strokes(y, fps=210)
                assert all(s.direction == direction for s in strokes)
                errors = start_errors(strokes, tr.x_px, tr.start_frames, None, max_early=tail)
                assert np.all(errors <= tail), (seed, direction, sd, errors)
                within[sd] += (np.abs(errors) <= 3).tolist()
    assert np.mean(within[0.17]) >= 0.924 and np.mean(within[0.4]) >= 0.855, \
        {sd: np.mean(w) for sd, w in within.items()}
