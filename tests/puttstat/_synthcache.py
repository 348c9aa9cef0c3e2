"""Shared test helpers: rendered test videos, made once per test process (detection
tests), and the bad-cloud-file check of the CLI commands that read stroke clouds."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from puttstat.synth.video import default_trajectory, random_hidden, render_video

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
