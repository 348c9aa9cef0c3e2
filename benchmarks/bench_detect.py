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

Phone recordings (issue 22, item 4; :mod:`puttstat.synth.phone`: a yellow marker on a textured
still scene, 1280x720 at 120 fps, 12 strokes of the six players with address rests of 0.1-0.2 s,
libx264 ``veryfast``), nothing set by hand:

* ``decode only``: PyAV decoding the same file alone, frame and slice threads, no conversion;
* ``puttstat auto``: what ``puttstat detect VIDEO`` runs: :func:`puttstat.autodetect.find_marker`
  (the first second, loop filter skipped), :func:`~puttstat.detect.detect_video` with its choice
  (ROI crops only converted), the stroke axis and :func:`~puttstat.segmentation.find_strokes`.

Goals (exit 1 if missed): ``puttstat auto`` >= 0.8 x ``decode only`` frames/s (best of 3, run in
turn), every stroke found with its start within 50 ms, the marker within 0.5 px RMS. Then, for
accuracy only, other phones: portrait 720x1280 at 60 fps (strokes along y, magenta), 1920x1080 at
240 fps (blue) and 1280x720 at 120 fps with a slanted axis (30 degrees, green); per-stroke start
errors are printed for each. ``--phone-only`` / ``--paper-only`` run one part.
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


PHONE_RATIO_GOAL = 0.8
START_GOAL_S = 0.05
RMS_GOAL_PX = 0.5
#: the other phones: (label, width, height, fps, axis degrees, colour, strokes)
OTHER_PHONES = [("portrait 720x1280 60 fps, axis y", 720, 1280, 60.0, 90.0, "magenta", 4),
                ("1920x1080 240 fps", 1920, 1080, 240.0, 0.0, "blue", 3),
                ("1280x720 120 fps, axis 30 deg", 1280, 720, 120.0, 30.0, "green", 4)]
PLAYERS = ["P1", "P2", "P3", "P4", "P5", "P6"]


def render_phone(folder: Path, name: str, n_strokes: int, *, width=1280, height=720, fps=120.0, angle=0.0,
                 colour="yellow", seed=2):
    from puttstat.synth.phone import COLOURS, PhoneScene, render_phone_video

    scene = PhoneScene(width=width, height=height, angle_deg=angle, marker_rgb=COLOURS[colour],
                       px_per_cm=5.0 * min(width, height) / 720)
    players = (PLAYERS * 4)[:n_strokes]
    return render_phone_video(folder / name, players, scene=scene, fps=fps, seed=seed)


def auto_detect(path: Path):
    """What ``puttstat detect VIDEO`` runs without --roi/--rgb-*: the choice, the track, the strokes."""
    from puttstat.autodetect import along_axis, find_marker, track_axis
    from puttstat.detect import detect_video
    from puttstat.segmentation import find_strokes

    choice = find_marker(path)
    track = detect_video(path, choice.settings())
    along = along_axis(track.x_px, track.y_px, track_axis(track.x_px, track.y_px))
    return choice, track, find_strokes(along, fps=track.fps)


def phone_accuracy(v, track, strokes) -> tuple[bool, str]:
    """(goals met, one line): RMS of the marker, strokes found, start errors in ms."""
    ok = track.detected
    rms = float(np.sqrt(np.mean((track.x_px[ok] - v.x_px[ok]) ** 2 + (track.y_px[ok] - v.y_px[ok]) ** 2)))
    truth = np.array(v.trajectory.start_frames)
    starts = np.array([s.start_frame for s in strokes])
    errs = (starts - truth) / v.fps * 1000 if starts.size == truth.size else np.array([np.inf])
    met = starts.size == truth.size and np.all(np.abs(errs) <= START_GOAL_S * 1000) and rms <= RMS_GOAL_PX
    line = (f"marker RMS {rms:.3f} px, missing {int((~ok).sum())} of {track.n_frames}; strokes found "
            f"{starts.size} of {truth.size}; start errors ms: {' '.join(f'{e:+.0f}' for e in errs)}")
    return bool(met), line


def bench_phone(quick: bool, repeats: int) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        v = render_phone(Path(tmp), "phone.mp4", 4 if quick else 12)
        n = v.x_px.size
        print(f"bench_detect: phone: rendered {n} frames 1280x720 120 fps h264 in {time.perf_counter() - t0:.1f} s")
        t_dec, t_auto = [], []
        for _ in range(repeats):                   # in turn, so both see the same machine load
            t_dec.append(best_of(lambda: decode_only(v.path), 1)[0])
            t, (choice, track, strokes) = best_of(lambda: auto_detect(v.path), 1)
            t_auto.append(t)
        print(f"phone: {choice.describe()}")
        fps_dec, fps_auto = n / min(t_dec), n / min(t_auto)
        ratio = fps_auto / fps_dec
        print(f"{'phone 1280x720':<16}{'frames/s':>10}\n{'decode only':<16}{fps_dec:>10.0f}\n"
              f"{'puttstat auto':<16}{fps_auto:>10.0f}   ratio {ratio:.2f} (goal >= {PHONE_RATIO_GOAL})")
        met, line = phone_accuracy(v, track, strokes)
        print(f"phone 1280x720 120 fps: {line}")
        met = met and ratio >= PHONE_RATIO_GOAL
        if not quick:
            for label, w, h, fps, angle, colour, k in OTHER_PHONES:
                o = render_phone(Path(tmp), f"{w}x{h}_{int(fps)}.mp4", k, width=w, height=h, fps=fps,
                                 angle=angle, colour=colour, seed=3)
                choice, track, strokes = auto_detect(o.path)
                m, line = phone_accuracy(o, track, strokes)
                print(f"phone {label}: {choice.colour}, axis {choice.axis_deg:.1f} deg; {line}")
                met = met and m
    print(f"phone goals (ratio >= {PHONE_RATIO_GOAL}, starts within {START_GOAL_S * 1000:.0f} ms, "
          f"RMS <= {RMS_GOAL_PX} px): {'met' if met else 'MISSED'}")
    return met


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 600 frames, one repeat")
    ap.add_argument("--frames", type=int, default=None, help="minimum frames (default 2000)")
    ap.add_argument("--repeats", type=int, default=None)
    part = ap.add_mutually_exclusive_group()
    part.add_argument("--phone-only", action="store_true", help="only the phone recordings")
    part.add_argument("--paper-only", action="store_true", help="only the paper's 480x360 recording")
    args = ap.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    ok = True
    if not args.phone_only:
        ok = bench_paper(args.frames or (600 if args.quick else 2000), repeats, args.quick)
    if not args.paper_only:
        ok = bench_phone(args.quick, repeats) and ok
    return 0 if ok or args.quick else 1


def bench_paper(min_frames: int, repeats: int, quick: bool) -> bool:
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
        return False
    met = fps["puttstat"] >= GOAL_FPS
    print(f"goal puttstat >= {GOAL_FPS:.0f} frames/s: {'met' if met else 'MISSED'}"
          f" ({fps['puttstat']:.0f}; ratio to naive {fps['puttstat'] / fps['naive']:.2f})")
    return met or quick


if __name__ == "__main__":
    sys.exit(main())
