"""Tests of puttstat.synth.phone: phone-like recordings with the marker where the truth says."""
from __future__ import annotations

import csv

import numpy as np
from _synthcache import phone_video

from puttstat.synth.phone import COLOURS, PhoneScene, phone_frames


def _centroid(frame, rgb, tol=40):
    f = frame.astype(int)
    m = np.all(np.abs(f - np.array(rgb)) <= tol, axis=-1)
    yy, xx = np.nonzero(m)
    return xx.mean(), yy.mean(), m.sum()


def test_the_marker_is_drawn_at_the_truth_on_any_axis():
    for angle in (0.0, 90.0, 35.0):
        scene = PhoneScene(width=200, height=160, angle_deg=angle, exposure=0.0, n_objects=0, noise_sd=0.0,
                           marker_rgb=COLOURS["blue"])
        s = np.array([-30.0, 0.0, 25.5])
        frames = list(phone_frames(s, scene=scene, seed=3))
        u = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
        for f, si in zip(frames, s):
            x, y, n = _centroid(f, COLOURS["blue"])
            assert f.shape == (160, 200, 3) and n > 60
            assert np.hypot(x - (100 + si * u[0]), y - (80 + si * u[1])) < 0.15


def test_same_seed_same_frames_other_seed_other_scene():
    scene = PhoneScene(width=96, height=64, n_objects=2)
    a = list(phone_frames(np.zeros(2), scene=scene, seed=5))
    b = list(phone_frames(np.zeros(2), scene=scene, seed=5))
    c = next(phone_frames(np.zeros(2), scene=scene, seed=6))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert np.abs(a[0].astype(int) - c).mean() > 5


def test_rendered_recording_truth_and_rests(synth_root):
    v = phone_video(synth_root, colour="yellow")
    tr = v.trajectory
    assert v.fps == 120.0 and len(tr.start_frames) == 2 and all(0.1 <= r <= 0.2 for r in tr.rest_s[1:])
    with open(v.truth_path) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == v.x_px.size == tr.x_px.size
    np.testing.assert_allclose([float(r["x_px"]) for r in rows], 160 + tr.x_px, atol=1e-6)
    np.testing.assert_allclose([float(r["y_px"]) for r in rows], 90.0)
