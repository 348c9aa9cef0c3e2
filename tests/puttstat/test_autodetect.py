"""Tests of puttstat.autodetect: the marker found on its own in phone-like recordings with known truth
(issue 22, item 4). Small frames: the search and the detection do not depend on the size; the full
1280x720 goals are benchmarks/bench_detect.py's."""
from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest
from _synthcache import phone_video

from puttstat.autodetect import (
    COLOUR_NAMES,
    MarkerNotFound,
    along_axis,
    colour_name,
    find_marker,
    parse_axis,
    parse_colour,
    track_axis,
)
from puttstat.detect import detect_video
from puttstat.segmentation import find_strokes
from puttstat.synth.phone import PhoneScene, phone_frames
from puttstat.synth.video import write_video
from swarmfit.errors import UserInputError

CASES = {  # colour, frame size, stroke axis, frame rate: landscape, portrait along y, a slanted axis
    "yellow landscape 120 fps": dict(colour="yellow"),
    "magenta portrait 90 deg": dict(colour="magenta", width=180, height=320, angle_deg=90.0),
    "green 20 deg 60 fps": dict(colour="green", angle_deg=20.0, fps=60.0),
}


@pytest.fixture(scope="module", params=list(CASES))
def found(request, synth_root):
    kw = CASES[request.param]
    v = phone_video(synth_root, **kw)
    choice = find_marker(v.path)
    return kw, v, choice, detect_video(v.path, choice.settings())


def test_the_marker_is_found_with_its_colour_and_region(found):
    kw, v, choice, _ = found
    assert choice.colour == kw["colour"]
    x0, y0, x1, y1 = choice.roi
    assert (v.x_px >= x0).all() and (v.x_px < x1).all() and (v.y_px >= y0).all() and (v.y_px < y1).all()
    assert choice.frames <= round(1.0 * v.fps) and choice.seen >= 5    # the first second was enough
    line = choice.describe()
    assert "\n" not in line and f"({kw['colour']})" in line and f"region {x0},{y0}-{x1},{y1}" in line


def test_every_frame_detected_within_half_a_pixel(found):
    _, v, _, track = found
    assert track.detected.all()
    err = np.hypot(track.x_px - v.x_px, track.y_px - v.y_px)
    assert np.sqrt(np.mean(err ** 2)) < 0.5


def test_the_stroke_axis_and_every_stroke_start(found):
    kw, v, _, track = found
    axis = track_axis(track.x_px, track.y_px)
    d = abs(axis - kw.get("angle_deg", 0.0)) % 180
    assert min(d, 180 - d) < 1.0
    strokes = find_strokes(along_axis(track.x_px, track.y_px, axis), fps=track.fps)
    truth = np.array(v.trajectory.start_frames)
    starts = np.array([s.start_frame for s in strokes])
    assert starts.size == truth.size
    assert np.all(np.abs(starts - truth) / v.fps <= 0.05)     # within 50 ms


def test_a_hint_of_another_hue_finds_nothing_the_right_one_the_marker(synth_root):
    v = phone_video(synth_root, colour="yellow")
    assert find_marker(v.path, colour=parse_colour("yellow")).colour == "yellow"
    with pytest.raises(MarkerNotFound, match=r"no moving saturated blob of the hue of 40,80,230 found in "
                                             rf"{v.x_px.size} frames"):
        find_marker(v.path, colour=parse_colour("blue"))


def test_a_still_scene_has_no_marker(tmp_path):
    """Saturated discs that never move (the scene's objects, the marker at rest) are no marker."""
    scene = PhoneScene(width=160, height=96, n_objects=3)
    path = write_video(tmp_path / "still.mp4", phone_frames(np.zeros(40), scene=scene, seed=1), fps=120,
                       preset="ultrafast")
    with pytest.raises(MarkerNotFound) as exc:
        find_marker(path)
    assert isinstance(exc.value, UserInputError)
    assert exc.value.where == str(path) and "found in 40 frames" in exc.value.what
    assert "roi, rgb_min, rgb_max" in str(exc.value)


def test_a_folder_of_images(tmp_path):
    scene = PhoneScene(width=160, height=96, px_per_cm=3.0, marker_radius=4.0, head_size=(36.0, 14.0),
                       marker_rgb=COLOUR_NAMES["orange"])
    s = 40 * np.sin(np.linspace(0, 2 * np.pi, 60))
    for i, f in enumerate(phone_frames(s, scene=scene, seed=2)):
        iio.imwrite(tmp_path / f"f{i:03d}.png", f)
    choice = find_marker(tmp_path)
    assert choice.colour == "orange" and abs(choice.axis_deg) < 2
    track = detect_video(tmp_path, choice.settings(), fps=60)
    truth = 80 + s
    assert track.detected.all() and np.sqrt(np.mean((track.x_px - truth) ** 2)) < 0.3


def test_parse_colour_and_axis():
    assert parse_colour(" RED ") == COLOUR_NAMES["red"] and parse_colour("10,20,240") == (10, 20, 240)
    for bad, words in (("beige", "not a colour name"), ("120,120,125", "nearly grey"), ("1,2", "R,G,B"),
                       ("1,2,300", "0..255")):
        with pytest.raises(UserInputError, match=words):
            parse_colour(bad)
    assert [parse_axis(t) for t in ("X", "y", "auto", None, "-90", "45", "270")] == [0.0, 90.0, None, None, 90.0,
                                                                                      45.0, 90.0]
    for bad in ("z", "nan", "inf"):
        with pytest.raises(UserInputError, match="axis"):
            parse_axis(bad)
    assert colour_name((200, 30, 40)) == "red" and colour_name((60, 220, 90)) == "green"


def test_track_axis_ignores_missing_frames_and_along_axis_keeps_x():
    t = np.linspace(-50, 50, 101)
    x, y = 300 + t * np.cos(np.radians(30)), 200 + t * np.sin(np.radians(30))
    x[::7] = np.nan
    assert abs(track_axis(x, y) - 30) < 1e-9
    s = along_axis(x, y, 30.0)
    ok = np.isfinite(x)
    np.testing.assert_allclose(np.diff(s[ok]) / np.diff(t[ok]), 1.0)
    np.testing.assert_array_equal(along_axis(x, y, 0.0), x)
    assert track_axis([1.0, np.nan], [2.0, 3.0]) == 0.0
