"""Shared test helpers: rendered test videos, made once per test process (detection
tests), practice sessions of the synthetic players and the check of their stroke starts,
and the bad-cloud-file check of the CLI commands that read stroke clouds."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from puttstat.synth.video import (
    Scene,
    SynthVideo,
    default_trajectory,
    random_hidden,
    render_frames,
    render_video,
    session_trajectory,
)

_CACHE: dict = {}


def multi_stroke_video(root: Path, *, codec: str = "h264", n_strokes: int = 2, seed: int = 7,
                       direction: int = 1):
    """A short (~800 frame) multi-stroke h264 (or MJPEG) recording with hidden frames."""
    key = ("multi", codec, n_strokes, seed, direction)
    if key not in _CACHE:
        tr = default_trajectory(n_strokes, seed=seed, rest_s=(0.35, 0.4), back_s=(0.55, 0.7),
                                return_s=(0.2, 0.3), direction=direction)
        hidden = random_hidden(tr.x_px.size, seed=seed, n_runs=6, max_run=4)
        ext = "mp4" if codec == "h264" else "avi"
        path = Path(root) / f"multi_{codec}_{n_strokes}_{seed}_{direction}.{ext}"
        v = render_video(path, tr.x_px, hidden=hidden, seed=seed, codec=codec, preset="ultrafast")
        v.trajectory = tr
        _CACHE[key] = v
    return _CACHE[key]


#: players of the session tests: every Table 2 player appears
SESSION_PLAYERS = ("P1", "P2", "P3", "P4", "P5", "P6")
#: a small scene for long sessions (the paper's width, a strip of 100 rows), 5 px/cm
SESSION_SCENE = Scene(width=480, height=100)
SESSION_Y_PX = 48.0
SESSION_PX_PER_CM = 5.0
#: PNG sessions: a 40-row strip without specks (PNG writing and reading cost per pixel)
PNG_SCENE = Scene(width=480, height=40, n_specks=0)
PNG_Y_PX = 24.0


def first_rest_s(seed: int) -> float:
    """The first address rest of the session tests: uniform in 0-0.1 s (a stroke that starts
    in the first 0.1 s of the file), at least two frames at 210 fps (one frame at address
    is no rest: nothing tells the address from the stroke's first frame)."""
    return max(2 / 210, 0.1 * float(np.random.default_rng(seed).random()))


def session(seed: int, n_strokes: int = 7, *, rest_s=(0.08, 2.0), first_rest_s=None,
            direction: int = 1):
    """A practice session of ``n_strokes`` strokes of players drawn from all six (each at
    least once when ``n_strokes >= 6``), rests log-uniform in ``rest_s`` seconds."""
    key = ("session", seed, n_strokes, rest_s, first_rest_s, direction)
    if key not in _CACHE:
        rng = np.random.default_rng(seed)
        names = list(rng.permutation(SESSION_PLAYERS))
        names = (names + list(rng.choice(SESSION_PLAYERS, max(0, n_strokes - 6))))[:n_strokes]
        tr = session_trajectory(names, seed=seed, px_per_cm=SESSION_PX_PER_CM, rest_s=rest_s,
                                first_rest_s=first_rest_s, direction=direction)
        tr.players = [str(n) for n in names]
        _CACHE[key] = tr
    return _CACHE[key]


def _png_folder(root: Path, stem: str, tr, hidden: np.ndarray, seed: int) -> SynthVideo:
    """Frames of ``tr`` rendered in a strip of 40 rows straight to lossless PNGs."""
    import imageio.v3 as iio

    folder = Path(root) / stem
    folder.mkdir()
    frames = render_frames(tr.x_px, y_px=PNG_Y_PX, hidden=hidden, scene=PNG_SCENE, seed=seed)
    for i, f in enumerate(frames):
        iio.imwrite(folder / f"f{i}.png", f, compress_level=1)
    lo, hi = float(tr.x_px.min()), float(tr.x_px.max())
    roi = (int(max(0, lo - 40)), 0, int(min(PNG_SCENE.width, hi + 40)), PNG_SCENE.height)
    return SynthVideo(path=folder, truth_path=None, x_px=tr.x_px,
                      y_px=np.full(tr.x_px.size, PNG_Y_PX), hidden=hidden,
                      specks=np.zeros((0, 2)), roi=roi, rgb_min=PNG_SCENE.rgb_min,
                      rgb_max=PNG_SCENE.rgb_max, fps=tr.fps)


def session_video(root: Path, seed: int, *, png: bool = False, **kw) -> SynthVideo:
    """:func:`session` rendered in the small scene with a few hidden frames: an h264
    video, or (``png``) its frames written straight to a folder of lossless PNGs."""
    key = ("session_video", seed, png, tuple(sorted(kw.items())))
    if key not in _CACHE:
        tr = session(seed, **kw)
        hidden = random_hidden(tr.x_px.size, seed=seed, n_runs=8, max_run=3)
        stem = f"session_{seed}_{len(_CACHE)}"
        if png:
            v = _png_folder(root, stem, tr, hidden, seed)
        else:
            v = render_video(Path(root) / f"{stem}.mp4", tr.x_px, y_px=SESSION_Y_PX, hidden=hidden,
                             scene=SESSION_SCENE, seed=seed, preset="ultrafast", truth=False)
        v.trajectory = tr
        _CACHE[key] = v
    return _CACHE[key]


def start_errors(strokes, truth_x: np.ndarray, truth_starts, noise_sd: float | None,
                 max_early: int = 3) -> np.ndarray:
    """Start errors (frames, found - true) of the strokes found in a session, after checking
    that every stroke was found once and nothing else: one stroke per true start, in order.

    A start more than ``max_early`` frames early fails. With ``noise_sd``, a start more than 3 frames
    late fails unless the true putter stayed within 4 ``noise_sd`` of its address up to
    the found start (a first movement, such as a forward press of a few tenths of a pixel,
    that the detection noise hides)."""
    found = [s.start_frame for s in strokes]
    assert len(found) == len(truth_starts), (found, list(truth_starts))
    errors = np.array(found) - np.array(truth_starts)
    for s, t, err in zip(strokes, truth_starts, errors):
        assert err >= -max_early, (t, err)
        if err > 3 and noise_sd is not None:
            hidden_move = float(np.max(np.abs(truth_x[t:s.start_frame + 1] - truth_x[t])))
            assert hidden_move < 4 * noise_sd, (t, err, hidden_move)
    return errors


def frames_as_pngs(video, root: Path, start: int, stop: int) -> Path:
    """Decoded frames ``start:stop`` of ``video`` saved as PNGs (lossless) in a folder,
    named ``frame<i>.png`` without zero padding (natural sort must order them)."""
    import imageio.v3 as iio

    from puttstat.video import open_video

    key = ("pngs", str(video.path), start, stop)
    if key not in _CACHE:
        d = Path(root) / f"{video.path.stem}_png_{start}_{stop}"
        d.mkdir()
        for i, f in enumerate(open_video(video.path).frames(start=start)):
            if start + i >= stop:
                break
            iio.imwrite(d / f"frame{start + i}.png", f, compress_level=1)
        _CACHE[key] = d
    return _CACHE[key]


def still_video(root: Path, n: int = 40):
    """A short recording of the putter at rest (no stroke)."""
    key = ("still", n)
    if key not in _CACHE:
        x = np.full(n, 240.0)
        _CACHE[key] = render_video(Path(root) / "still.mp4", x, hidden=np.zeros(n, bool), seed=3,
                                   preset="ultrafast")
    return _CACHE[key]


def assert_bad_cloud_exits_2(tmp_path: Path, capsys, body: str, needle: str, command: str,
                             *options: str) -> None:
    """``puttstat <command> bad.csv <options>`` on a cloud file holding ``body`` must exit 2
    with one ``puttstat: error: `` line that names the file and contains ``needle``."""
    from puttstat.cli import main

    path = tmp_path / "bad.csv"
    path.write_text(body)
    rc = main([command, str(path), *options])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("puttstat: error: ") and len(err.strip().splitlines()) == 1
    assert "bad.csv" in err and needle in err


def shared_once(tmp_path_factory, name: str, build):
    """``build(folder)`` once per test session, shared by the pytest-xdist workers: the first
    worker to ask builds it under a file lock and pickles the result, the others load it (an
    expensive module fixture then costs one build however its tests are spread)."""
    import fcntl
    import os
    import pickle

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the session's folder, common to the workers
    folder = base / f"shared-{name}"
    done = folder / "result.pkl"
    with open(base / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            folder.mkdir(exist_ok=True)
            result = build(folder)
            with open(done, "wb") as fh:
                pickle.dump(result, fh)
            return result
    with open(done, "rb") as fh:
        return pickle.load(fh)


def phone_video(root: Path, *, colour: str = "yellow", width: int = 320, height: int = 180,
                angle_deg: float = 0.0, players=("P3", "P5"), seed: int = 4, fps: float = 120.0):
    """A small phone-like recording (:mod:`puttstat.synth.phone`): 2 strokes at 120 fps, rests
    0.1-0.2 s, a marker of ``colour`` on a textured still scene, 3 px/cm (the behaviour under
    test does not depend on the frame size; 1280x720 is benchmarks/bench_detect.py's)."""
    from puttstat.synth.phone import COLOURS, PhoneScene, render_phone_video

    key = ("phone", colour, width, height, angle_deg, tuple(players), seed, fps)
    if key not in _CACHE:
        scene = PhoneScene(width=width, height=height, angle_deg=angle_deg, px_per_cm=3.0,
                           marker_radius=4.0, head_size=(36.0, 14.0), marker_rgb=COLOURS[colour])
        path = Path(root) / f"phone_{colour}_{width}x{height}_{int(angle_deg)}_{seed}_{int(fps)}.mp4"
        _CACHE[key] = render_phone_video(path, players, scene=scene, fps=fps, seed=seed, preset="ultrafast")
    return _CACHE[key]
