"""Tests of puttstat.synth.video: trajectories, drawing, encoding, truth files."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from puttstat.synth.video import Scene, default_trajectory, random_hidden, render_frames, render_video, speck_centres
from puttstat.video import open_video


@pytest.mark.parametrize("direction", [1, -1])
def test_default_trajectory_starts_and_direction(direction):
    tr = default_trajectory(3, seed=4, direction=direction)
    x = tr.x_px
    assert len(tr.start_frames) == 3
    for s, a in zip(tr.start_frames, tr.address_px):
        assert x[s] == a and np.ptp(x[s - 5:s + 1]) == 0   # at rest up to the start
        assert x[s + 1] != a
        back = x[s + 1:s + 120] - a
        # the first excursion goes toward smaller x for direction=1
        assert np.sign(back[np.argmax(np.abs(back))]) == -direction
    np.testing.assert_array_equal(x, default_trajectory(3, seed=4, direction=direction).x_px)
    assert not np.array_equal(x, default_trajectory(3, seed=5, direction=direction).x_px)


def _redness_centroid(frame, y0, y1):
    f = frame[y0:y1].astype(float)
    red = (f[..., 0] > 150) & (f[..., 1] < 100) & (f[..., 2] < 100)
    w = np.where(red, f[..., 0] - 0.5 * (f[..., 1] + f[..., 2]), 0.0)
    ys, xs = np.mgrid[y0:y1, 0:frame.shape[1]]
    if not red.any():
        return np.nan, np.nan, 0
    return (w * xs).sum() / w.sum(), (w * ys).sum() / w.sum(), red.sum()


def test_render_frames_draws_marker_at_truth_and_hides_it():
    x = np.linspace(200.0, 203.0, 7)
    hidden = np.zeros(7, bool)
    hidden[3] = True
    frames = list(render_frames(x, y_px=250.0, hidden=hidden, seed=1))
    assert len(frames) == 7 and frames[0].shape == (360, 480, 3) and frames[0].dtype == np.uint8
    for i, f in enumerate(frames):
        cx, cy, n = _redness_centroid(f, 240, 261)
        if hidden[i]:
            assert n == 0
        else:
            assert abs(cx - x[i]) < 0.1 and abs(cy - 250.0) < 0.2 and n > 20
    again = list(render_frames(x, y_px=250.0, hidden=hidden, seed=1))
    assert all(np.array_equal(a, b) for a, b in zip(frames, again))


def test_motion_blur_smears_the_marker_at_speed():
    slow = list(render_frames(np.full(3, 240.0), seed=2))[1]
    fast = list(render_frames(np.array([230.0, 240.0, 250.0]), seed=2))[1]

    def width(f):  # columns holding reddish pixels on the marker row
        f = f.astype(int)
        red = f[248:253, :, 0] - f[248:253, :, 1] > 40
        cols = np.flatnonzero(red.any(axis=0))
        return cols[-1] - cols[0]
    assert width(fast) >= width(slow) + 3
    # blur spreads the marker; it does not add or remove red
    red = [np.clip(f[240:261, 200:280, 0].astype(int) - f[240:261, 200:280, 1], 0, None).sum()
           for f in (slow, fast)]
    assert abs(red[1] - red[0]) < 0.05 * red[0]


def test_specks_are_smaller_than_min_area_and_red():
    scene = Scene()
    x = np.full(3, 240.0)
    f = next(render_frames(x, seed=9, scene=scene))
    pix = speck_centres(scene, 9, x).astype(int)
    assert len(pix) >= scene.n_specks
    vals = f[pix[:, 1], pix[:, 0]].astype(int)
    assert (vals[:, 0] > 180).mean() > 0.9 and (vals[:, 1] < 80).mean() > 0.9


def test_random_hidden_is_seeded():
    a = random_hidden(500, seed=1)
    assert a.sum() >= 6 and np.array_equal(a, random_hidden(500, seed=1))


@pytest.mark.parametrize("codec, ext", [("h264", "mp4"), ("mjpeg", "avi")])
def test_render_video_writes_video_and_truth(tmp_path, codec, ext):
    x = np.linspace(230.0, 250.0, 30)
    hidden = np.zeros(30, bool)
    hidden[10] = True
    v = render_video(tmp_path / f"v.{ext}", x, hidden=hidden, seed=0, codec=codec, preset="ultrafast")
    info = open_video(v.path).info
    assert (info.width, info.height, info.fps) == (480, 360, 210.0)
    assert sum(1 for _ in open_video(v.path).frames()) == 30
    rows = list(csv.DictReader(open(v.truth_path)))
    assert len(rows) == 30 and rows[10]["hidden"] == "1" and float(rows[29]["x_px"]) == 250.0
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    x0, y0, x1, y1 = v.roi
    assert x0 < 230 and x1 > 250 and y0 < 250 < y1
