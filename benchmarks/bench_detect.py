"""Detection benchmark: frames per second, decode + detect, on a 480x360 h264 recording.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_detect.py            # full: >= 2000 frames, best of 3
    python benchmarks/bench_detect.py --quick    # smoke run (600 frames, goal not enforced)

Every number is measured in this run, on the same rendered recording
(:mod:`puttstat.synth.video`: 480x360 at 210 fps like the golf paper's camera,
Sect. 3.2, several strokes, hidden frames, red specks; libx264 ``veryfast``, yuv420p):

* ``decode only``: PyAV decoding with frame threads, no conversion (a ceiling);
* ``naive``: the straightforward per-frame implementation the issue describes and
  measured at about 300 frames/s: PyAV decode (default settings), ``to_ndarray("rgb24")``,
  threshold the ROI, ``skimage.measure.label`` all blobs, ``regionprops``, keep the
  largest blob of at least ``min_area`` pixels, redness-weighted centroid;
* ``puttstat``: :func:`puttstat.detect.detect_video` (threaded decode, RGBA frames,
  ROI crops batched 64 at a time, one wrapping-subtraction range test, labelling only
  the in-range bounding box of a batch, cheap rejection).

The naive and the batched detector must agree (same missing frames, positions equal to
1e-9 px) or the benchmark fails. Goal: ``puttstat`` >= 1000 frames/s (exit 1 if missed);
the ratio to ``naive`` is printed.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from timing import best_of

GOAL_FPS = 1000.0


def render_recording(folder: Path, min_frames: int, seed: int = 1):
    from puttstat.synth.video import default_trajectory, random_hidden, render_video

    n_strokes = 1
    while True:
        tr = default_trajectory(n_strokes, seed=seed)
        if tr.x_px.size >= min_frames:
            break
        n_strokes += 1
    hidden = random_hidden(tr.x_px.size, seed=seed, n_runs=12)
    return render_video(folder / "bench.mp4", tr.x_px, hidden=hidden, seed=seed, preset="veryfast")


def decode_only(path: Path) -> int:
    import av

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        s.thread_type = "AUTO"
        return sum(1 for _ in c.decode(s))


def naive_detect(path: Path, roi, rgb_min, rgb_max, min_area: int = 8):
    """Per frame: decode, threshold ROI, label all blobs, regionprops, largest blob."""
    import av
    from skimage.measure import label, regionprops

    x0, y0, x1, y1 = roi
    lo, hi = np.array(rgb_min), np.array(rgb_max)
    xs, ys = [], []
    with av.open(str(path)) as c:
        for frame in c.decode(video=0):
            rgb = frame.to_ndarray(format="rgb24")
            crop = rgb[y0:y1, x0:x1]
            mask = np.all((crop >= lo) & (crop <= hi), axis=-1)
            f = crop.astype(float)
            redness = np.maximum(f[..., 0] - 0.5 * (f[..., 1] + f[..., 2]), 1.0)
            regions = [r for r in regionprops(label(mask, connectivity=2), intensity_image=redness)
                       if r.area >= min_area]
            if not regions:
                xs.append(np.nan)
                ys.append(np.nan)
                continue
            best = max(regions, key=lambda r: r.area)  # first of the largest, raster order
            cy, cx = best.centroid_weighted
            xs.append(cx + x0)
            ys.append(cy + y0)
    return np.array(xs), np.array(ys)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 600 frames, one repeat")
    ap.add_argument("--frames", type=int, default=None, help="minimum frames (default 2000)")
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args(argv)
    min_frames = args.frames or (600 if args.quick else 2000)
    repeats = args.repeats or (1 if args.quick else 3)

    from puttstat.detect import DetectorSettings, detect_video

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        v = render_recording(Path(tmp), min_frames)
        n = v.x_px.size
        print(f"bench_detect: rendered {n} frames 480x360 h264 in {time.perf_counter() - t0:.1f} s")
        settings = DetectorSettings(roi=v.roi, rgb_min=v.rgb_min, rgb_max=v.rgb_max)
        t_dec, n_dec = best_of(lambda: decode_only(v.path), repeats)
        t_naive, (nx, ny) = best_of(lambda: naive_detect(v.path, v.roi, v.rgb_min, v.rgb_max), repeats)
        t_ours, track = best_of(lambda: detect_video(v.path, settings), repeats)

    assert n_dec == n == track.n_frames == nx.size, (n_dec, n, track.n_frames, nx.size)
    same_missing = np.array_equal(np.isnan(nx), ~track.detected)
    ok = track.detected
    max_diff = float(np.max(np.abs(nx[ok] - track.x_px[ok]))) if ok.any() else 0.0
    rms = float(np.sqrt(np.mean((track.x_px[ok] - v.x_px[ok]) ** 2)))
    fps = {"decode only": n / t_dec, "naive": n / t_naive, "puttstat": n / t_ours}
    print(f"{'method':<14}{'frames/s':>10}{'x naive':>9}")
    for name, f in fps.items():
        print(f"{name:<14}{f:>10.0f}{f / fps['naive']:>9.2f}")
    print(f"agreement with naive: same missing frames {same_missing}, max |dx| {max_diff:.2e} px; "
          f"RMS error vs truth {rms:.3f} px; missing {int((~ok).sum())} "
          f"(hidden {int(v.hidden.sum())})")
    if not same_missing or max_diff > 1e-9:
        print("bench_detect: FAILED: the batched detector disagrees with the naive one")
        return 1
    met = fps["puttstat"] >= GOAL_FPS
    print(f"goal puttstat >= {GOAL_FPS:.0f} frames/s: {'met' if met else 'MISSED'}"
          f" ({fps['puttstat']:.0f}; ratio to naive {fps['puttstat'] / fps['naive']:.2f})")
    if args.quick:
        return 0
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
