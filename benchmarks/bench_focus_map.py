"""Focus-map benchmark: per-pixel height maps on real texture, the best measure for ``focus-stack`` (issue 21 item 3).

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_focus_map.py            # 7 photos x 4 seeds
    python benchmarks/bench_focus_map.py --quick    # 3 photos x 2 seeds

Every number is measured in this run, on real texture: scikit-image's bundled photographs
(``skimage.data``, grey, 128x128) as the scene, a 12-region height map (3 x 4 blocks, each at its own
sub-step depth drawn uniformly in 1.5..10.5) and a 13-frame defocus stack rendered from it
(:func:`microcal.synth.focus.render_depth_stack`: Gaussian defocus 0.6 px per step, 1 % noise, 8 bits).

(a) **Maps**: :func:`microcal.focus.map.focus_map` with each measure (window 9 and 15) against the
    reference an engineer would write: the modified Laplacian over the whole stack held in memory
    (float64), its argmax and a three-point Gaussian peak. Region error = |median of the map inside
    the region (a window's margin from its edges) - the region's depth|, averaged over the 12 regions,
    then over photos and seeds (mean and the spread of the per-stack means). Time: median per stack.
    Goal: the default map's mean region error <= 1.1x the reference's, its time <= 2x.
(b) **focus-stack**: one peak per region (``focus_stack``'s measures on each region as an ROI, the
    default Gaussian interpolation), the same stacks: mean |peak - depth| per measure. The most
    accurate is ``focus-stack``'s default.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

PHOTOS = ("camera", "moon", "brick", "gravel", "grass", "coffee", "chelsea")
N_FRAMES, SIZE, ROWS, COLS = 13, 128, 3, 4
GOALS = {"error_ratio": 1.1, "time_ratio": 2.0}


def _scene(name: str) -> np.ndarray:
    from skimage import color, data, transform

    img = getattr(data, name)()
    img = color.rgb2gray(img) if img.ndim == 3 else img / 255.0
    side = min(img.shape[:2])
    return transform.resize(img[:side, :side], (SIZE, SIZE), anti_aliasing=True)


def _regions(rng) -> tuple[np.ndarray, np.ndarray, list]:
    depths = rng.uniform(1.5, 10.5, size=(ROWS, COLS))
    ys, xs = np.linspace(0, SIZE, ROWS + 1).astype(int), np.linspace(0, SIZE, COLS + 1).astype(int)
    depth = np.empty((SIZE, SIZE))
    boxes = []
    for r in range(ROWS):
        for c in range(COLS):
            depth[ys[r]:ys[r + 1], xs[c]:xs[c + 1]] = depths[r, c]
            boxes.append((xs[c], ys[r], xs[c + 1], ys[r + 1], depths[r, c]))
    return depth, depths, boxes


def _region_error(depth_map: np.ndarray, boxes, margin: int) -> float:
    errs = [abs(float(np.median(depth_map[y0 + margin:y1 - margin, x0 + margin:x1 - margin])) - d)
            for x0, y0, x1, y1, d in boxes]
    return float(np.mean(errs))


def reference_map(frames, window: int) -> np.ndarray:
    """The modified Laplacian of every frame held in memory, the argmax and a three-point Gaussian peak."""
    from scipy import ndimage

    k = np.array([1.0, -2.0, 1.0])
    vol = np.stack([ndimage.uniform_filter(np.abs(ndimage.correlate1d(f, k, axis=1, mode="reflect"))
                                           + np.abs(ndimage.correlate1d(f, k, axis=0, mode="reflect")), window)
                    for f in (np.asarray(f, float) / 255.0 for f in frames)])
    i = np.clip(np.argmax(vol, axis=0), 1, vol.shape[0] - 2)
    a, b, c = (np.log(np.maximum(np.take_along_axis(vol, (i + d)[None], 0)[0], 1e-300)) for d in (-1, 0, 1))
    denom = a - 2 * b + c
    off = np.where(denom < 0, 0.5 * (a - c) / np.where(denom < 0, denom, -1), 0.0)
    return i + np.clip(off, -0.5, 0.5)


def _timed(fn, repeats: int = 3):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def _cases(photos, seeds):
    from microcal.synth.focus import render_depth_stack

    for name in photos:
        scene = _scene(name)
        for seed in seeds:
            rng = np.random.default_rng([seed, len(name)])
            depth, _, boxes = _regions(rng)
            yield name, seed, render_depth_stack(scene, depth, N_FRAMES, seed=rng), boxes


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 photos x 2 seeds")
    args = ap.parse_args(argv)
    photos, seeds = (PHOTOS[:3], range(2)) if args.quick else (PHOTOS, range(4))

    from microcal.choices import FOCUS_MEASURES
    from microcal.focus.map import MAP_DEFAULT_MEASURE, focus_map
    from microcal.focus.stack import peak_position, stack_scores

    maps = {(m, w): ([], []) for m in FOCUS_MEASURES for w in (9, 15)}
    ref = {w: ([], []) for w in (9, 15)}
    peaks = {m: [] for m in FOCUS_MEASURES}
    for name, seed, frames, boxes in _cases(photos, seeds):
        for w in (9, 15):
            out, t = _timed(lambda: reference_map(frames, w))
            ref[w][0].append(_region_error(out, boxes, w // 2))
            ref[w][1].append(t)
            for m in FOCUS_MEASURES:
                out, t = _timed(lambda: focus_map(frames, m, w).depth)
                maps[m, w][0].append(_region_error(out, boxes, w // 2))
                maps[m, w][1].append(t)
        for m in FOCUS_MEASURES:
            errs = [abs(peak_position(stack_scores(frames, m, (x0, y0, x1, y1)))[1] - d) for x0, y0, x1, y1, d in boxes]
            peaks[m].append(float(np.mean(errs)))
    n = len(ref[9][0])
    print(f"(a) height maps: {n} stacks ({len(photos)} photos x {len(seeds)} seeds), {N_FRAMES} frames "
          f"{SIZE}x{SIZE}, 12 regions; region error mean (sd of the per-stack means), median time")
    print(f"    {'map':<28}{'window':>7}{'error':>9}{'(sd)':>8}{'time_ms':>9}")
    for w in (9, 15):
        e, t = ref[w]
        print(f"    {'reference ML + Gaussian':<28}{w:>7}{np.mean(e):9.3f}{np.std(e):8.3f}{1e3 * np.median(t):9.1f}")
        for m in FOCUS_MEASURES:
            e, t = maps[m, w]
            print(f"    {'focus_map ' + m:<28}{w:>7}{np.mean(e):9.3f}{np.std(e):8.3f}{1e3 * np.median(t):9.1f}")
    err_ratio = np.mean(maps[MAP_DEFAULT_MEASURE, 9][0]) / np.mean(ref[9][0])
    time_ratio = np.median(maps[MAP_DEFAULT_MEASURE, 9][1]) / np.median(ref[9][1])
    ok = err_ratio <= GOALS["error_ratio"] and time_ratio <= GOALS["time_ratio"]
    print(f"    default ({MAP_DEFAULT_MEASURE}, window 9) / reference: error {err_ratio:.3f}x, time {time_ratio:.2f}x; "
          f"goal <= {GOALS['error_ratio']}x, <= {GOALS['time_ratio']}x: {'met' if ok else 'MISSED'}")
    print(f"(b) focus-stack peaks, one per region (ROI), {n} stacks x 12 regions: mean |peak - depth| (sd)")
    for m in sorted(FOCUS_MEASURES, key=lambda m: np.mean(peaks[m])):
        print(f"    {m:<12}{np.mean(peaks[m]):8.3f}{np.std(peaks[m]):8.3f}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
