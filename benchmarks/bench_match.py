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

Goal (exit 1 if missed): our default exact search faster than ``match_template`` on
the same channel, for grey, value and HSV, and at the true position.
"""
from __future__ import annotations

import argparse
import sys
import time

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
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
