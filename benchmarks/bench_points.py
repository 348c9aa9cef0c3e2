"""Point-cloud registration benchmark: success rate and time per case, side by side.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_points.py            # 100 cases (PSO on 10)
    python benchmarks/bench_points.py --quick    # 20 cases (PSO on 3)

The cases follow the microscope paper's section 4.4.1 (:mod:`microcal.synth.points`):
100 points in [0, 300]^2, 25 % dropout, Gaussian noise 1 px, 50 extra points, rotation in
+-20 degrees and translation in +-20 px. A case succeeds when the RMS distance between the
estimated and the true transform of A is under 2 px. Every number is measured in this run:

* ``robust``: :func:`microcal.points.fit_points` (the default: rotation search with
  translation voting, trimmed ICP);
* ``icp``: plain ICP from the identity (anchor);
* ``pycpd``: coherent point drift (``pycpd.RigidRegistration``; bench-only anchor; it fits
  a scale too). Tuned on seeds 0-9 so that it works at all: coordinates normalised by A's
  mean and standard deviation and outlier weight w = 0.9 (raw coordinates: 0 of 10 for
  every w tried; normalised with w = 0.5: 4 of 10);
* ``pso``: the paper's PSO and loss (NP = 50, c1 = 2, c2 = 0.3, w = 0.9, 30 % clamp,
  1000 iterations), on fewer cases; the paper reports about 5 s per match.

Goal: ``robust`` succeeds in at least 99 % of the cases with a median under 50 ms (exit 1
if missed; the time goal is not enforced with ``--quick``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

GOAL_SUCCESS = 0.99
GOAL_MEDIAN_S = 0.050


def _pycpd(a: np.ndarray, b: np.ndarray):
    from pycpd import RigidRegistration  # bench-only anchor

    m, sd = a.mean(0), a.std()                 # pycpd needs normalised coordinates here
    reg = RigidRegistration(X=(b - m) / sd, Y=(a - m) / sd, w=0.9)
    reg.register()
    s, R, t = reg.get_registration_parameters()
    return lambda p: (s * ((p - m) / sd) @ R + t) * sd + m


def _ours(a, b, method, seed):
    from microcal.points import fit_points

    r = fit_points(a, b, method=method, seed=seed)
    return r.apply


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n = args.cases or (20 if args.quick else 100)
    n_pso = 3 if args.quick else 10

    from microcal.synth.points import registration_case
    from swarmfit.rng import child_seeds
    from swarmfit.study import blas_one_thread

    cases = [registration_case(seed=s) for s in child_seeds(args.seed, "registration cases", n)]
    fit_seeds = child_seeds(args.seed, "registration fits", n)
    methods = {"robust": (lambda a, b, s: _ours(a, b, "robust", s), n),
               "icp": (lambda a, b, s: _ours(a, b, "icp", s), n),
               "pycpd": (lambda a, b, s: _pycpd(a, b), n),
               "pso (paper)": (lambda a, b, s: _ours(a, b, "pso", s), n_pso)}
    rows = {}
    with blas_one_thread():
        for name, (fn, count) in methods.items():
            ok, times = 0, []
            for k, case in enumerate(cases[:count]):
                t0 = time.perf_counter()
                apply = fn(case.a, case.b, fit_seeds[k])
                times.append(time.perf_counter() - t0)
                err = np.sqrt(np.mean(np.sum((apply(case.a) - case.true_apply(case.a)) ** 2, axis=1)))
                ok += err < 2.0
            rows[name] = (ok, count, float(np.median(times)))
    anchor = rows["pycpd"][2]
    print(f"registration, {n} cases (dropout 25 %, noise 1 px, 50 extra points); success = RMS < 2 px")
    print(f"    {'method':<14}{'success':>12}{'median_s':>11}{'x pycpd':>9}")
    for name, (ok, count, med) in rows.items():
        print(f"    {name:<14}{ok:>7d}/{count:<4d}{med:11.4f}{med / anchor:9.2f}")
    print("    paper (section 4.4.2): 100 % at about 5 s per match")
    ok, count, med = rows["robust"]
    met = ok / count >= GOAL_SUCCESS and (args.quick or med < GOAL_MEDIAN_S)
    print(f"    goal robust >= {GOAL_SUCCESS:.0%} success at a median under {GOAL_MEDIAN_S * 1000:.0f} ms: "
          f"{'met' if met else 'MISSED'}{' (time not enforced with --quick)' if args.quick else ''}")
    return 0 if met else 1


if __name__ == "__main__":
    raise SystemExit(main())
