"""Colour-correction benchmark: CCM methods on a glare chart and on the paper's Table 5.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_colour.py            # 10 glare charts, 10 PSO seeds
    python benchmarks/bench_colour.py --quick    # 3 and 3

Side by side, every number measured in this run:

(a) **Glare chart**: 24 patches, a known matrix, two patches corrupted by glare. For
    the pseudo-inverse (the anchor), the exact trimmed fit (2 outliers), PSO with outlier
    rejection (Table 7 settings, 2 outliers) and colour-science's Cheung 2004 (3x3) and
    Finlayson 2015 (root-polynomial, degree 2) corrections: median time, the maximum
    entry error of the 3x3 methods against the truth, the mean CIEDE2000 over the clean
    patches. Goal: trimmed names both glare patches and is within 0.02 per entry.
(b) **Table 5**: total absolute 0-255 error of pinv and of 0 and 1 allowed outliers
    (the paper: 310 -> 274).
"""
from __future__ import annotations

import argparse

import numpy as np
from timing import best_of


def _delta_e(pred_linear, ref_linear):
    """Mean CIEDE2000 between the linear values, as microcal colour reports it."""
    from microcal.colour import delta_e00

    return float(np.mean(delta_e00(ref_linear, pred_linear)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--charts", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n = args.charts or (3 if args.quick else 10)

    import colour  # colour-science, bench-only anchor

    from microcal.colour import colour_metrics, fit_colour, table5
    from microcal.synth.colour import colour_chart
    from swarmfit.rng import child_seeds

    rows = {k: {"time": [], "err": [], "de": [], "named": 0}
            for k in ("pinv", "trimmed", "pso", "Cheung 2004", "Finlayson 2015")}
    pso_seeds = child_seeds(args.seed, "pso fits", n)
    for i, chart_seed in enumerate(child_seeds(args.seed, "glare charts", n)):
        chart = colour_chart(seed=chart_seed, glare=2)
        M, R = chart.measured, chart.reference
        clean = np.setdiff1d(np.arange(24), np.array(chart.glare_patches) - 1)
        for name in rows:
            if name in ("pinv", "trimmed", "pso"):
                k = 0 if name == "pinv" else 2
                t, fit = best_of(lambda: fit_colour(M, R, name, k, seed=pso_seeds[i]), 1 if name == "pso" else 3)
                pred = M @ fit.ccm.T
                rows[name]["err"].append(np.max(np.abs(fit.ccm - chart.ccm)))
                rows[name]["named"] += [d + 1 for d in fit.dropped] == chart.glare_patches
            else:
                kw = {"degree": 2} if name == "Finlayson 2015" else {}
                t, pred = best_of(lambda: colour.colour_correction(M, M, R, method=name, **kw))
                if name == "Cheung 2004":
                    C = np.linalg.lstsq(M, pred, rcond=None)[0].T
                    rows[name]["err"].append(np.max(np.abs(C - chart.ccm)))
            rows[name]["time"].append(t)
            rows[name]["de"].append(_delta_e(pred[clean], R[clean]))
    anchor = np.median(rows["pinv"]["time"])
    print(f"(a) glare chart (24 patches, 2 with glare), {n} charts")
    print(f"    {'method':<16}{'time_s':>10}{'x pinv':>9}{'max entry err':>15}{'dE00 clean':>12}{'glare named':>13}")
    for name, r in rows.items():
        err = f"{np.mean(r['err']):15.4f}" if r["err"] else f"{'-':>15}"
        named = f"{r['named']:>10d}/{n}" if name in ("pinv", "trimmed", "pso") else f"{'-':>13}"
        print(f"    {name:<16}{np.median(r['time']):10.5f}{np.median(r['time']) / anchor:9.1f}{err}"
              f"{np.mean(r['de']):12.3f}{named}")
    ok = rows["trimmed"]["named"] == n and max(rows["trimmed"]["err"]) < 0.02
    print(f"    goal trimmed names both glare patches and is within 0.02 per entry: {'met' if ok else 'MISSED'}")

    m, r = table5()
    e = {k: colour_metrics(fit_colour(m, r, "trimmed", k).ccm, m, r)["total_abs_error_255"] for k in (0, 1)}
    print(f"(b) Table 5: total abs 0-255 error pinv {e[0]:.1f} (paper 310), one outlier {e[1]:.1f} "
          f"(paper 274); decrease {100 * (1 - e[1] / e[0]):.1f} % (paper 11.3 %)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
