"""Template matching benchmark (microscope paper, section 4.2-4.3, Table 4).

    python benchmarks/bench_match.py            # full
    python benchmarks/bench_match.py --quick    # smoke run (fewer repeats and cycles)

On the paper's geometry (a 105 x 180 template in a 640 x 360 image, cut from
scikit-image's ``rocket`` photograph at Table 4's truth (258, 112), template noise
sd 0.02), measured in this run:

* ours ``sea`` (the default: the exact SAD minimum by successive elimination) on the
  grey, value and HSV channels, median of repeats;
* scikit-image's ``match_template`` (normalised cross-correlation) on the same channel
  in float32; for HSV, summed over the three channels (one call each) as the issue's
  reference figure, and the single 3-channel call;
* ours ``exhaustive`` (the brute-force SAD), ``pyramid`` and ``ncc``;
* Table 4: 10 seeded runs of the paper's PSO with c2 fixed and variable (5000 cycles);
* pyswarms' global-best PSO on the same SAD (50 particles, c1 0.9, c2 0.5, w 0.9).

Sub-pixel accuracy (issue 21 item 1): grey crops of real photographs (scikit-image's camera,
astronaut, coins, moon, brick, grass, gravel; opencv-doc's baboon, fruits, building, aero1 where
installed), each at the 16 offsets (dx, dy) in {0, 0.25, 0.5, 0.75}^2; the shifted photograph
is made by a Fourier shift of the photograph mirrored to twice its size
(:func:`microcal.synth.matching.subpixel_case`; template noise sd 0.01). On the same inputs:
ours (``sea`` + :mod:`microcal.subpixel`), scikit-image's
``phase_cross_correlation(upsample_factor=100)`` of the template against the image window at
``match_template``'s integer peak, and ``match_template`` with a three-point parabola per axis
about its peak. "Smooth" photographs are the same photographs blurred by a Gaussian of sigma
1.5 px before the shift.

Stitching a grid (issue 21 item 2): 3 x 3 grids of 150 x 130 grey tiles cut from real photographs
(camera, astronaut; opencv-doc's baboon, fruits, building, aero1 where installed) at known
sub-pixel positions (grid steps at 10, 15 and 20 % overlap plus a jitter of up to 3 px per axis;
:func:`microcal.synth.matching.grid_case`), two seeds each, placed by ``stitch(grid=(3, 3))``;
the error of each tile's position with the common translation removed.

Goals (exit 1 if missed): our default exact search (with its sub-pixel refinement) faster than
``match_template`` on the same channel, for grey, value and HSV, and at the true position; per
photograph, our median sub-pixel error <= 1.0x phase_cross_correlation's; <= 0.05 px at the
median on every smooth photograph; every grid's tile RMS <= 0.1 px and no tile worse than 0.5 px.
"""
from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np
from pyswarms_anchor import isolated_pyswarms
from timing import median_of


def _skimage_time(image_c, template_c, repeats, per_channel: bool):
    from skimage.feature import match_template

    img, tpl = image_c.astype(np.float32), template_c.astype(np.float32)

    def run():
        if per_channel:
            maps = [match_template(img[..., k], tpl[..., k]) for k in range(img.shape[2])]
            return np.unravel_index(int(np.argmax(sum(maps))), maps[0].shape)
        m = match_template(img, tpl)
        m = m[..., 0] if m.ndim == 3 else m
        return np.unravel_index(int(np.argmax(m)), m.shape)

    return median_of(run, repeats)


def _pyswarms_search(image_c, template_c, iterations, seed):
    from microcal.matching import sad_at

    ph, pw = image_c.shape[0] - template_c.shape[0] + 1, image_c.shape[1] - template_c.shape[1] + 1

    def cost(u):
        xs = np.rint(np.clip(u[:, 0], 0, 1) * (pw - 1)).astype(int)
        ys = np.rint(np.clip(u[:, 1], 0, 1) * (ph - 1)).astype(int)
        return sad_at(image_c, template_c, ys, xs)

    with isolated_pyswarms() as ps:
        np.random.seed(seed)  # pyswarms draws from numpy's global state (restored on exit)
        opt = ps.single.GlobalBestPSO(n_particles=50, dimensions=2, options={"c1": 0.9, "c2": 0.5, "w": 0.9},
                                      bounds=(np.zeros(2), np.ones(2)))
        t0 = time.perf_counter()
        _, pos = opt.optimize(cost, iters=iterations, verbose=False)
        elapsed = time.perf_counter() - t0
    return elapsed, (int(np.rint(pos[0] * (pw - 1))), int(np.rint(pos[1] * (ph - 1))))


OPENCV_DATA = Path("/usr/share/doc/opencv-doc/examples/data")
SUBPIXEL_PHOTOS = ("camera", "astronaut", "coins", "moon", "brick", "grass", "gravel")
OPENCV_PHOTOS = ("baboon.jpg", "fruits.jpg", "building.jpg", "aero1.jpg")
OFFSETS = list(itertools.product((0.0, 0.25, 0.5, 0.75), repeat=2))


def _parabola(m: np.ndarray) -> tuple[float, float, int, int]:
    """match_template's peak with a three-point parabola per axis: (x, y, integer x, integer y)."""
    i, j = np.unravel_index(int(np.argmax(m)), m.shape)

    def vertex(a, b, c):
        d = a - 2 * b + c
        return 0.0 if d == 0 else 0.5 * (a - c) / d

    dy = vertex(m[i - 1, j], m[i, j], m[i + 1, j]) if 0 < i < m.shape[0] - 1 else 0.0
    dx = vertex(m[i, j - 1], m[i, j], m[i, j + 1]) if 0 < j < m.shape[1] - 1 else 0.0
    return j + dx, i + dy, int(j), int(i)


def _subpixel_errors(name: str, smooth: float, offsets) -> dict[str, list[float]]:
    """Errors (px) of ours, phase_cross_correlation and match_template + parabola, and times (s)."""
    from skimage.feature import match_template
    from skimage.registration import phase_cross_correlation

    from microcal.matching import match_stacks
    from microcal.synth.matching import subpixel_case

    out: dict[str, list[float]] = {"ours": [], "pcc": [], "parabola": [], "ours_s": [], "mt_s": []}
    for k, shift in enumerate(offsets):
        case = subpixel_case(name, shift, smooth=smooth, seed=k)
        r = match_stacks(case.template, case.image)
        t0 = time.perf_counter()
        m = match_template(case.image[..., 0].astype(np.float32), case.template[..., 0].astype(np.float32))
        px, py, ix, iy = _parabola(m)
        mt_s = time.perf_counter() - t0
        h, w = case.template.shape[:2]
        found, _, _ = phase_cross_correlation(case.image[iy:iy + h, ix:ix + w, 0], case.template[..., 0],
                                              upsample_factor=100)
        out["ours"].append(float(np.hypot(r.position[0] - case.x, r.position[1] - case.y)))
        out["pcc"].append(float(np.hypot(ix + found[1] - case.x, iy + found[0] - case.y)))
        out["parabola"].append(float(np.hypot(px - case.x, py - case.y)))
        out["ours_s"].append(r.time_s)
        out["mt_s"].append(mt_s)
    return out


def subpixel_section(quick: bool) -> bool:
    """Print the sub-pixel table; True when its goals hold."""
    names = list(SUBPIXEL_PHOTOS) + [str(OPENCV_DATA / f) for f in OPENCV_PHOTOS if (OPENCV_DATA / f).exists()]
    offsets = OFFSETS[::4] if quick else OFFSETS
    print(f"\nsub-pixel accuracy: {len(offsets)} offsets per photograph, median error px "
          f"(ours / phase_cross_correlation x100 / match_template + parabola), worst, median ms")
    print(f"{'photograph':<16} {'smooth':>6} {'ours':>7} {'pcc':>7} {'parab':>7} {'ratio':>6} "
          f"{'worst':>7} {'ours ms':>8} {'mt ms':>7}")
    ok = True
    for name, smooth in itertools.product(names, (0.0, 1.5)):
        e = _subpixel_errors(name, smooth, offsets)
        ours, pcc = float(np.median(e["ours"])), float(np.median(e["pcc"]))
        good = ours <= pcc and (smooth == 0 or ours <= 0.05)
        ok &= good
        print(f"{Path(name).name:<16} {smooth:>6.1f} {ours:7.3f} {pcc:7.3f} {np.median(e['parabola']):7.3f} "
              f"{ours / pcc:6.2f} {max(e['ours']):7.3f} {np.median(e['ours_s']) * 1e3:8.1f} "
              f"{np.median(e['mt_s']) * 1e3:7.1f}{'' if good else '  GOAL MISSED'}")
    return ok


def stitch_section(quick: bool) -> bool:
    """Print the grid-stitching table; True when its goals hold."""
    from microcal.stitching import stitch
    from microcal.synth.matching import grid_case

    names = ["camera", "astronaut"] + [str(OPENCV_DATA / f) for f in ("baboon.jpg", "fruits.jpg", "building.jpg",
                                                                      "aero1.jpg") if (OPENCV_DATA / f).exists()]
    seeds = 1 if quick else 2
    print(f"\nstitching 3x3 grids of 150x130 tiles at known sub-pixel positions ({seeds} seed(s) per overlap)")
    print(f"{'photograph':<16} {'overlap':>7} {'seed':>4} {'RMS px':>7} {'worst':>7} {'pairs':>5} "
          f"{'cut':>3} {'s':>6}")
    ok, all_rms = True, []
    for name, overlap, seed in itertools.product(names, (0.1, 0.15, 0.2), range(seeds)):
        tiles, truth = grid_case(name, overlap=overlap, seed=seed)
        t0 = time.perf_counter()
        result = stitch(tiles, grid=(3, 3), overlap=overlap)
        elapsed = time.perf_counter() - t0
        est = np.array([(t.x, t.y) for t in result.tiles])
        err = np.hypot(*((est - est.mean(axis=0)) - (truth - truth.mean(axis=0))).T)
        rms = float(np.sqrt(np.mean(err ** 2)))
        all_rms.append(rms)
        good = rms <= 0.1 and err.max() <= 0.5
        ok &= good
        cut = sum(w == 0 for w in result.weights)
        print(f"{Path(name).name:<16} {overlap:>7.2f} {seed:>4} {rms:7.3f} {err.max():7.3f} {len(result.pairs):>5} "
              f"{cut:>3} {elapsed:6.2f}{'' if good else '  GOAL MISSED'}")
    print(f"  median tile RMS over {len(all_rms)} grids: {np.median(all_rms):.3f} px, worst {max(all_rms):.3f} px")
    return ok


def swarm_check_section(case, cycles: int) -> None:
    """How often a short swarm's best is worse than the exact search, and what is reported."""
    from microcal.images import channel_stack
    from microcal.matching import match_stacks

    t, i = channel_stack(case.template, "value"), channel_stack(case.image, "value")
    replaced = wrong = 0
    for seed in range(10):
        r = match_stacks(t, i, "pso", seed=seed, cycles=cycles)
        replaced += bool(r.note.startswith("pso: its best"))
        wrong += (r.x, r.y) != (case.x, case.y)
    print(f"pso, {cycles} cycles, 10 seeds with the exact check: {replaced} replaced by the exact position "
          f"(said in note and on stderr), {wrong} reported off the truth")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    from microcal.images import channel_stack
    from microcal.matching import match_stacks, table4
    from microcal.synth.matching import TABLE4_TRUTH, template_case

    repeats = 3 if args.quick else 7
    cycles = 300 if args.quick else 5000
    case = template_case("rocket", seed=0)
    truth = (case.x, case.y)
    print(f"template {case.template.shape[1]}x{case.template.shape[0]} in image "
          f"{case.image.shape[1]}x{case.image.shape[0]}, truth {truth}")
    ok = True
    print(f"{'channel':<8} {'ours sea ms':>12} {'match_template ms':>18} {'ratio':>7} {'found':>12}")
    for channel in ("grey", "value", "hsv"):
        t, i = channel_stack(case.template, channel), channel_stack(case.image, channel)
        ours, res = median_of(lambda: match_stacks(t, i, "sea"), repeats)
        ref, ref_pos = _skimage_time(i, t, repeats, per_channel=channel == "hsv")
        found = (res.x, res.y)
        good = found == truth and ours < ref
        ok &= good
        print(f"{channel:<8} {ours * 1e3:12.1f} {ref * 1e3:18.1f} {ref / ours:7.2f} {str(found):>12}"
              f"{'' if good else '  GOAL MISSED'}")
        if channel == "hsv":
            ref3, _ = _skimage_time(i, t, repeats, per_channel=False)
            print(f"{'':<8} {'':>12} {ref3 * 1e3:18.1f}   (one 3-channel match_template call)")
    v_t, v_i = channel_stack(case.template, "value"), channel_stack(case.image, "value")
    print("\nother searches on the value channel (time of one run):")
    for method in ("pyramid", "ncc") + (() if args.quick else ("exhaustive",)):
        r = match_stacks(v_t, v_i, method)
        print(f"  {method:<10} {r.time_s * 1e3:9.1f} ms  nfev {r.nfev:>7}  found {(r.x, r.y)}")
    table = table4(case.template, case.image, TABLE4_TRUTH, runs=10, seed=0, cycles=cycles)
    print(f"\nTable 4 ({cycles} cycles, 10 seeded runs):")
    print(table[["run", "fixed_x", "fixed_y", "variable_x", "variable_y", "fixed_ms", "variable_ms"]]
          .to_string(index=False, float_format=lambda v: f"{v:.0f}"))
    print(f"  exact: fixed c2 {int(table['fixed_exact'].sum())}/10, variable c2 "
          f"{int(table['variable_exact'].sum())}/10; paper: 8/10 and 10/10 at about 365 ms")
    ps_time, ps_pos = _pyswarms_search(v_i, v_t, 100 if args.quick else 500, seed=0)
    print(f"pyswarms GlobalBestPSO ({100 if args.quick else 500} iterations): {ps_time * 1e3:.0f} ms, "
          f"found {ps_pos} ({'exact' if ps_pos == truth else 'missed'})")
    print("paper: exhaustive 2.85 s, PSO 365 ms (Intel i5 1.6 GHz)")
    swarm_check_section(case, 30)
    ok &= subpixel_section(args.quick)
    ok &= stitch_section(args.quick)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
