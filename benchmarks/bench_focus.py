"""Height-from-focus benchmark: the five-outlier calibration and the paper's Table 1.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_focus.py            # full: 10 runs, Table 1 at all nine sizes
    python benchmarks/bench_focus.py --quick    # smoke run: 3 runs, sizes 25, 250, 1000

Every number is measured in this run, side by side:

(a) **Five outliers** (microscope paper, section 3.1.2): 260 points, noise +-2 steps, five
    gross outliers, order 4. For each method -- closed-form least squares (the anchor),
    the robust default, PSO with the paper's settings, CMA-ES, nlopt BOBYQA -- the median
    fit time and the mean / max over runs of the maximum error against the true curve, and
    how many of the five outliers were flagged. The paper reports 0.24 steps (PSO).
    Goal: the robust default's mean maximum error <= 0.5 steps with all five flagged.
(b) **Table 1**: averaged maximum step error against the sample size for PSO (the
    paper's MSE objective) and closed form, next to the paper's numbers.
"""
from __future__ import annotations

import argparse

METHODS = ("lstsq", "robust", "pso", "cma", "nlopt:LN_BOBYQA")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 runs; Table 1 at three sizes")
    ap.add_argument("--runs", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    runs = args.runs or (3 if args.quick else 10)

    from microcal.focus.study import TABLE1_PAPER, TABLE1_SIZES, outlier_study, sample_size_study, summarise

    t = outlier_study(runs=runs, methods=METHODS, seed=args.seed)
    anchor = t[t["method"] == "lstsq"]["time_s"].median()
    print(f"(a) five gross outliers among 260 points, order 4, {runs} seeded tables")
    print(f"    {'method':<18}{'time_s':>9}{'x lstsq':>10}{'mean max err':>14}{'worst':>8}{'flagged 5/5':>13}")
    for method in METHODS:
        g = t[t["method"] == method]
        print(f"    {method:<18}{g['time_s'].median():9.4f}{g['time_s'].median() / anchor:10.1f}"
              f"{g['max_step_error'].mean():14.3f}{g['max_step_error'].max():8.3f}"
              f"{int((g['outliers_found'] == 5).sum()):>9d}/{len(g)}")
    robust = t[t["method"] == "robust"]
    ok = robust["max_step_error"].mean() <= 0.5 and (robust["outliers_found"] == 5).all()
    print("    paper (PSO, one table): 0.24 steps")
    print(f"    goal robust mean max error <= 0.5 steps, all flagged: {'met' if ok else 'MISSED'}")

    sizes = (25, 250, 1000) if args.quick else TABLE1_SIZES
    s = summarise(sample_size_study(sizes=sizes, runs=runs, seed=args.seed))
    paper = dict(zip(TABLE1_SIZES, TABLE1_PAPER))
    print(f"(b) Table 1: averaged max step error, {runs} runs per size (order 4, paper's MSE for PSO)")
    print(f"    {'S_Z':>6}{'paper PSO':>11}{'PSO':>8}{'lstsq':>8}{'PSO time_s':>12}")
    for size in sizes:
        row = {m: s[(s["method"] == m) & (s["size"] == size)].iloc[0] for m in ("pso", "lstsq")}
        print(f"    {size:>6}{paper[size]:>11.2f}{row['pso']['mean']:8.3f}{row['lstsq']['mean']:8.3f}"
              f"{row['pso']['time_s']:12.2f}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
