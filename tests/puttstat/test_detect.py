"""Tests of puttstat.detect on rendered putting videos with known truth (golf paper, Sect. 4)."""
from __future__ import annotations

import numpy as np
import pytest
from _synthcache import frames_as_pngs, multi_stroke_video, session_video, start_errors

from puttstat.detect import (
    Detector,
    DetectorSettings,
    check_roi,
    detect_frames,
    detect_video,
    parse_roi,
    parse_triplet,
    preview_image,
)
from puttstat.segmentation import find_strokes
from puttstat.video import open_video
from swarmfit.errors import UserInputError


@pytest.fixture(scope="session")
def h264_track(h264):
    return detect_video(h264.path, _settings(h264))


def _settings(v, **kw):
    return DetectorSettings(roi=v.roi, rgb_min=v.rgb_min, rgb_max=v.rgb_max, **kw)


def test_rms_error_under_half_a_pixel(h264, h264_track):
    ok = h264_track.detected
    err = h264_track.x_px[ok] - h264.x_px[ok]
    assert np.sqrt(np.mean(err ** 2)) < 0.5
    assert np.sqrt(np.mean((h264_track.y_px[ok] - h264.y_px[ok]) ** 2)) < 0.5


def test_missing_exactly_where_hidden(h264, h264_track):
    assert h264.hidden.sum() >= 6
    np.testing.assert_array_equal(~h264_track.detected, h264.hidden)
    assert np.isnan(h264_track.x_px[h264.hidden]).all()   # recorded missing, not interpolated


def test_specks_present_in_range_but_never_detected(h264, h264_track):
    det = Detector(_settings(h264))
    frames = open_video(h264.path).frames()
    first = next(frames)
    sp = h264.specks.astype(int)
    # the specks survive compression as in-range pixels in some places (so the test can fail)
    x0, y0, x1, y1 = h264.roi
    inside = (sp[:, 0] >= x0) & (sp[:, 0] < x1) & (sp[:, 1] >= y0) & (sp[:, 1] < y1)
    mask = det.in_range(first[y0:y1, x0:x1])
    assert mask[sp[inside, 1] - y0, sp[inside, 0] - x0].sum() >= 3
    ok = h264_track.detected
    d = np.hypot(h264_track.x_px[ok, None] - sp[None, :, 0], h264_track.y_px[ok, None] - sp[None, :, 1])
    assert d.min() > 5.0


def test_all_strokes_found_with_right_start_frames(h264, h264_track):
    strokes = find_strokes(h264_track.x_px, fps=h264_track.fps)
    truth = h264.trajectory.start_frames
    assert len(strokes) == len(truth)
    bounds = truth[1:] + [h264.x_px.size]
    for s, t, nxt in zip(strokes, truth, bounds):
        assert abs(s.start_frame - t) <= 1
        assert s.direction == 1   # default trajectory: backswing toward smaller x
        peak = t + int(np.argmax(h264.x_px[t:nxt]))   # true follow-through peak
        assert s.start_frame < peak < s.end_frame < nxt
        # ... and the return is (mostly) not part of the stroke
        assert h264.x_px[s.end_frame] - h264.x_px[t] > 0.6 * (h264.x_px[peak] - h264.x_px[t])


def test_video_and_its_png_frames_give_the_same_numbers(h264, synth_root):
    """PNG frames hold the decoded video's pixels exactly (lossless), so the numbers must
    be identical, not merely close. (Re-encoding PNGs into a new compressed video would
    change pixels; that is not what "the same frames" means.) A 40-frame window around
    a hidden frame, during motion, keeps the PNG writing cheap."""
    hid = np.flatnonzero(h264.hidden)
    h = int(hid[hid > 20][0])
    start, stop = h - 20, h + 20
    folder = frames_as_pngs(h264, synth_root, start, stop)
    from_pngs = detect_video(folder, _settings(h264), fps=210)
    frames = open_video(h264.path).frames(start=start)
    from_video = detect_frames((next(frames) for _ in range(stop - start)), _settings(h264))
    assert from_pngs.n_frames == stop - start and (~from_pngs.detected).sum() >= 1
    np.testing.assert_array_equal(from_pngs.x_px, from_video.x_px)
    np.testing.assert_array_equal(from_pngs.y_px, from_video.y_px)
    np.testing.assert_array_equal(from_pngs.area, from_video.area)


def test_mjpeg_mirrored_recording(synth_root):
    """MJPEG in AVI, camera on the other side (backswing toward larger x)."""
    v = multi_stroke_video(synth_root, codec="mjpeg", seed=5, direction=-1)
    tr = detect_video(v.path, _settings(v))
    ok = tr.detected
    assert np.sqrt(np.mean((tr.x_px[ok] - v.x_px[ok]) ** 2)) < 0.5
    np.testing.assert_array_equal(~ok, v.hidden)
    strokes = find_strokes(tr.x_px, fps=tr.fps)
    assert len(strokes) == len(v.trajectory.start_frames)
    for s, t in zip(strokes, v.trajectory.start_frames):
        assert abs(s.start_frame - t) <= 1 and s.direction == -1


@pytest.mark.parametrize("batch", [1, 7, 64])
def test_batches_give_identical_results(h264, h264_track, batch):
    frames = open_video(h264.path).frames()
    few = [next(frames) for _ in range(150)]
    tr = detect_frames(few, _settings(h264), batch=batch)
    np.testing.assert_array_equal(tr.x_px, h264_track.x_px[:150])


# ------------------------------------------------------------------ exact small cases
def _frame(h=40, w=60):
    return np.zeros((h, w, 3), np.uint8)


RED = (220, 20, 20)
S = DetectorSettings(roi=(0, 0, 60, 40), rgb_min=(150, 0, 0), rgb_max=(255, 80, 80))


def test_min_area_boundary_and_connectivity():
    f = _frame()
    f[5, 5:12] = RED  # 7 pixels: too small
    assert np.isnan(Detector(S).detect(f)[0])
    f[5, 12] = RED    # 8 pixels
    x, y, a = Detector(S).detect(f)
    assert (x, y, a) == (8.5, 5.0, 8)
    g = _frame()      # 8 pixels touching only diagonally: one blob (8-connectivity)
    for i in range(8):
        g[10 + i, 20 + i] = RED
    assert Detector(S).detect(g)[2] == 8


def test_rgb_range_is_inclusive():
    f = _frame()
    f[10:13, 10:13] = (150, 80, 80)   # exactly at the range ends
    assert Detector(S).detect(f)[2] == 9
    f[10:13, 10:13] = (149, 80, 80)
    assert np.isnan(Detector(S).detect(f)[0])


def test_subpixel_weighted_centroid():
    f = _frame()
    f[10:13, 10:13] = RED
    f[10:13, 13] = (160, 20, 20)      # dimmer red column on the right: weight 140 vs 200
    x, y, a = Detector(S).detect(f)
    expect = (3 * 200 * (10 + 11 + 12) + 3 * 140 * 13) / (9 * 200 + 3 * 140)
    assert a == 12 and x == pytest.approx(expect) and y == pytest.approx(11.0)
    xu = Detector(DetectorSettings(roi=S.roi, rgb_min=S.rgb_min, rgb_max=S.rgb_max,
                                   weight="uniform")).detect(f)[0]
    assert xu == pytest.approx(11.5)


def test_roi_offsets_and_limits():
    f = _frame()
    f[30:33, 50:53] = RED
    assert np.isnan(Detector(DetectorSettings(roi=(0, 0, 40, 40), rgb_min=S.rgb_min,
                                              rgb_max=S.rgb_max)).detect(f)[0])
    x, y, _ = Detector(DetectorSettings(roi=(45, 25, 60, 40), rgb_min=S.rgb_min,
                                        rgb_max=S.rgb_max)).detect(f)
    assert (x, y) == (51.0, 31.0)


def test_several_blobs_largest_then_nearest_to_previous():
    big, small = _frame(), _frame()
    d = Detector(S)
    f = _frame()
    f[5:9, 5:9] = RED       # 16 px at (6.5, 6.5)
    f[30:33, 40:43] = RED   # 9 px at (41, 31)
    assert d.detect(f)[:2] == (6.5, 6.5)          # no previous: the largest
    g = _frame()
    g[30:33, 40:43] = RED
    assert d.detect(g)[:2] == (41.0, 31.0)         # only one
    assert d.detect(f)[:2] == (41.0, 31.0)         # both: nearest to the previous one
    # after more than track_gap missing frames the previous position is forgotten
    for _ in range(S.track_gap + 1):
        d.detect(_frame())
    assert d.detect(f)[:2] == (6.5, 6.5)
    # the same sequence through one batch gives the same answers
    seq = np.stack([f, g, f] + [_frame()] * (S.track_gap + 1) + [f])
    xb, yb, _ = Detector(S).detect_rois(seq)
    assert xb[[0, 1, 2, -1]].tolist() == [6.5, 41.0, 41.0, 6.5]
    del big, small


def test_settings_validation():
    with pytest.raises(UserInputError, match="min > max in channel G"):
        DetectorSettings(roi=(0, 0, 5, 5), rgb_min=(0, 200, 0), rgb_max=(255, 100, 255))
    with pytest.raises(UserInputError, match="^min_area must be a positive integer"):
        DetectorSettings(roi=(0, 0, 5, 5), rgb_min=(0, 0, 0), rgb_max=(1, 1, 1), min_area=0)
    with pytest.raises(UserInputError, match="not inside"):
        check_roi((0, 0, 500, 10), 480, 360)
    with pytest.raises(UserInputError, match="not inside"):
        check_roi((10, 10, 10, 20), 480, 360)
    with pytest.raises(UserInputError):
        parse_triplet("1,2", "rgb-min")
    with pytest.raises(UserInputError):
        parse_triplet("1,2,300", "rgb-min")
    with pytest.raises(UserInputError):
        parse_roi("1,2,3,x")


def test_marker_never_found_and_roi_outside(h264):
    with pytest.raises(UserInputError, match="marker never found"):
        detect_video(h264.path, DetectorSettings(roi=(0, 0, 50, 50), rgb_min=(150, 0, 0),
                                                 rgb_max=(255, 100, 100)))
    with pytest.raises(UserInputError, match="not inside"):
        detect_video(h264.path, DetectorSettings(roi=(0, 0, 481, 50), rgb_min=(150, 0, 0),
                                                 rgb_max=(255, 100, 100)))


def test_preview_draws_roi_and_marker():
    f = _frame()
    f[10:13, 10:13] = RED
    img, (x, y, a) = preview_image(f, DetectorSettings(roi=(2, 2, 50, 30), rgb_min=S.rgb_min,
                                                       rgb_max=S.rgb_max))
    assert (x, y, a) == (11.0, 11.0, 9)
    assert tuple(img[2, 20]) == (255, 255, 0)        # ROI outline
    assert tuple(img[11, 11]) == (255, 0, 255)       # centroid cross
    assert tuple(img[10, 10]) == (0, 255, 255)       # in-range pixel
    assert tuple(f[2, 20]) == (0, 0, 0)              # input untouched


def test_threaded_decoding_changes_nothing(h264, h264_track):
    plain = detect_video(h264.path, _settings(h264), threaded=False, batch=17)
    np.testing.assert_array_equal(plain.x_px, h264_track.x_px)
    np.testing.assert_array_equal(plain.area, h264_track.area)


def test_decoding_errors_reach_the_caller(tmp_path):
    import imageio.v3 as iio

    f = _frame()
    f[10:13, 10:13] = RED
    for i in range(70):
        iio.imwrite(tmp_path / f"f{i}.png", f)
    iio.imwrite(tmp_path / "f70.png", _frame(20, 20))   # wrong size, in the second batch
    with pytest.raises(UserInputError, match="f70.png"):
        detect_video(tmp_path, S)


@pytest.mark.slow
@pytest.mark.parametrize("crf", [18, 30])
def test_accuracy_over_seeds_and_compression(tmp_path, crf):
    """Several seeds (noise, specks, hidden frames) at normal and heavy h264
    compression: every recording under 0.5 px RMS, missing exactly where hidden."""
    from puttstat.synth.video import default_trajectory, random_hidden, render_video

    tr = default_trajectory(1, seed=3, rest_s=(0.35, 0.4), back_s=(0.55, 0.7), return_s=(0.2, 0.3))
    x = tr.x_px[60:300]   # the moving part of a stroke
    rms = []
    for seed in range(3):
        hidden = random_hidden(x.size, seed=seed, n_runs=4)
        v = render_video(tmp_path / f"v{seed}.mp4", x, hidden=hidden, seed=seed, crf=crf,
                         preset="ultrafast", truth=False)
        t = detect_video(v.path, _settings(v))
        np.testing.assert_array_equal(~t.detected, hidden)
        ok = t.detected
        rms.append(np.sqrt(np.mean((t.x_px[ok] - x[ok]) ** 2)))
    assert max(rms) < 0.5, rms


# ------------------------------------------------------------ practice sessions
def _session_errors(v):
    """Detect a rendered session, check detection (RMS, missing exactly where hidden) and
    return the start errors of its strokes: every stroke found once, every start within
    +-3 frames of the truth, or later only behind a first movement (a forward press)
    smaller than 4 times the detection's RMS error (:func:`_synthcache.start_errors`),
    and none off by more than 6."""
    t = detect_video(v.path, _settings(v), fps=210)
    ok = t.detected
    np.testing.assert_array_equal(~ok, v.hidden)
    rms = float(np.sqrt(np.mean((t.x_px[ok] - v.x_px[ok]) ** 2)))
    assert rms < 0.5
    strokes = find_strokes(t.x_px, fps=t.fps)
    assert all(s.direction == 1 for s in strokes)
    errors = start_errors(strokes, v.x_px, v.trajectory.start_frames, rms)
    assert np.all(np.abs(errors) <= 6), errors
    return errors


def test_session_short_and_long_rests_h264(synth_root):
    """A rendered h264 practice session, 7 strokes of all six players, address rests
    log-uniform in 0.08-2 s, the first stroke 0.02 s into the file: every stroke found
    once, every start within +-3 frames (measured: all 7 within +-0; a forward press of a
    few tenths of a pixel may hide the first frames of a stroke, see :func:`_session_errors`)."""
    v = session_video(synth_root, 11, first_rest_s=0.02)
    assert min(v.trajectory.rest_s) < 0.2 and max(v.trajectory.rest_s[1:]) > 0.4
    assert v.trajectory.start_frames[0] < 21
    errors = _session_errors(v)
    assert np.all(np.abs(errors) <= 3), errors


@pytest.mark.slow
def test_session_short_and_long_rests_png_frames(synth_root):
    """The same kind of session (6 strokes, other seed, first stroke 0.09 s in) rendered
    straight to a folder of PNG frames (no video codec): every start within +-3 frames
    (measured -1..2)."""
    v = session_video(synth_root, 12, png=True, n_strokes=6, first_rest_s=0.09)
    assert v.path.is_dir() and v.trajectory.start_frames[0] < 21
    errors = _session_errors(v)
    assert np.all(np.abs(errors) <= 3), errors


@pytest.mark.slow
@pytest.mark.parametrize("seed", [21])
def test_sessions_more_seeds_h264(synth_root, seed):
    """More rendered h264 sessions (other seeds, players' orders and rests): every start
    within +-3 frames except behind a forward press hidden in the detection noise (seed
    21: P2's press of 0.54 px over 11 frames, start 4 frames late; the others within
    +-1)."""
    errors = _session_errors(session_video(synth_root, seed, n_strokes=6))
    assert np.mean(np.abs(errors) <= 3) >= 5 / 6, errors
