"""Engine benchmark: swarm overhead against pyswarms, and Rastrigin-30 quality at 3e5 evaluations.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_engine.py            # full: 15 trials per method
    python benchmarks/bench_engine.py --quick    # smoke run

Two tables, every number measured in this run:

(a) **Overhead**: wall time per evaluation on Rastrigin-30 of our ``pso`` (golf preset:
    500 particles), ``dpso`` (paper defaults) and ``clpso``, divided by that of pyswarms'
    ``GlobalBestPSO`` (the anchor, ratio 1). ``pso`` runs with the same particles,
    coefficients and iterations as the anchor; ``dpso`` (whose population changes) and
    ``clpso`` (40 particles) run for the same number of evaluations. Goal: ratio <= 1.0 for
    ``pso`` and ``dpso``. Each timing is the best of ``--repeats`` runs.
(b) **Quality**: Rastrigin-30 (standard form ``sum(x^2 - 10 cos(2 pi x) + 10)`` on
    [-5.12, 5.12]^30), median (and quartiles) of the best value after 3e5 evaluations over
    ``--trials`` seeded runs, for our swarm variants and the pyswarms anchor (golf
    parameters, 600 iterations of 500 particles). Goal: our best swarm variant has a
    median <= 10.

pyswarms draws from numpy's global generator and configures logging with a
``report.log`` file in the working folder; it runs inside
:func:`pyswarms_anchor.isolated_pyswarms` (temporary folder, logging and global random state
restored), seeded explicitly.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from pyswarms_anchor import isolated_pyswarms

import swarmfit
from swarmfit.rng import legacy_seed, spawn_seeds

D = 30
BOUNDS = [(-5.12, 5.12)] * D
BUDGET = 300_000
GOAL_RATIO = 1.0
GOAL_MEDIAN = 10.0

#: our variants in table (b): label -> (method, options)
VARIANTS = {
    "pso (golf preset)": ("pso", {"preset": "golf"}),
    "dpso (paper 6.1)": ("dpso", None),
    "pso lbest-ring": ("pso", {"preset": "lbest-ring"}),
    "clpso": ("clpso", None),
}


def rastrigin(X: np.ndarray) -> np.ndarray:
    """Standard Rastrigin, vectorised over rows."""
    return (X * X - 10.0 * np.cos(2.0 * np.pi * X) + 10.0).sum(axis=1)


# ------------------------------------------------------------------ pyswarms
def pyswarms_run(seed: int, particles: int, iters: int) -> tuple[float, int, float]:
    """pyswarms GlobalBestPSO with the golf paper's PSO coefficients; (best, nfev, seconds)."""
    nfev = 0

    def counted(X):
        nonlocal nfev
        nfev += X.shape[0]
        return rastrigin(X)

    lo, hi = np.full(D, -5.12), np.full(D, 5.12)
    with isolated_pyswarms() as ps:
        np.random.seed(legacy_seed(seed))
        t0 = time.perf_counter()
        opt = ps.single.GlobalBestPSO(n_particles=particles, dimensions=D,
                                      options={"c1": 1.0, "c2": 1.0, "w": 0.85}, bounds=(lo, hi),
                                      velocity_clamp=(-0.5, 0.5))
        best, _ = opt.optimize(counted, iters=iters, verbose=False)
        dt = time.perf_counter() - t0
    return float(best), nfev, dt


# ---------------------------------------------------------------- overhead
def _timed(fn) -> tuple[float, float, int]:
    """(wall seconds, CPU seconds of this process, evaluations) of ``fn() -> nfev``."""
    w0, c0 = time.perf_counter(), time.process_time()
    nfev = fn()
    return time.perf_counter() - w0, time.process_time() - c0, nfev


def overhead_table(iters: int, repeats: int) -> list[dict]:
    """Per-evaluation time of each engine relative to pyswarms.

    The engines are run in turn, ``repeats`` rounds, and each keeps its fastest round, so
    a load change on a shared machine hits all of them alike. Wall time is the goal's
    measure; CPU time of this process is printed beside it (robust to other processes).
    """
    n = 500
    evals = n * iters

    def engine(method, options, max_evals):
        return lambda s: swarmfit.minimize(rastrigin, BOUNDS, method=method, seed=s, options=options,
                                           max_evals=max_evals).nfev

    cases = {
        "pyswarms GlobalBestPSO": lambda s: pyswarms_run(s, n, iters)[1],
        "pso (golf, 500 particles)": engine("pso", {"preset": "golf", "max_iter": iters}, None),
        "dpso (paper 6.1)": engine("dpso", None, evals),
        "clpso (40 particles)": engine("clpso", None, evals),
        "(objective alone)": lambda s: _time_objective(n, iters),
    }
    best = {k: (np.inf, np.inf) for k in cases}
    for s in range(repeats):
        for label, fn in cases.items():
            wall, cpu, nfev = _timed(lambda: fn(s))
            w, c = best[label]
            best[label] = (min(w, wall / nfev), min(c, cpu / nfev))
    aw, ac = best["pyswarms GlobalBestPSO"]
    return [{"engine": k, "s_per_eval": w, "ratio": w / aw, "cpu_ratio": c / ac}
            for k, (w, c) in best.items()]


def _time_objective(n: int, iters: int) -> int:
    X = np.random.default_rng(0).uniform(-5.12, 5.12, (n, D))
    for _ in range(iters):
        rastrigin(X)
    return n * iters


# ----------------------------------------------------------------- quality
def quality_table(trials: int, budget: int, seed: int = 2026) -> list[dict]:
    """Median best after ``budget`` evaluations over ``trials`` seeded runs per variant."""
    seeds = spawn_seeds(seed, trials)
    rows = []
    for label, (method, options) in VARIANTS.items():
        t0 = time.perf_counter()
        best = [swarmfit.minimize(rastrigin, BOUNDS, method=method, seed=s, options=options,
                                  max_evals=budget).fun for s in seeds]
        rows.append(_summary(label, best, time.perf_counter() - t0))
    t0 = time.perf_counter()
    best = [pyswarms_run(s, 500, budget // 500)[0] for s in seeds]
    rows.append(_summary("pyswarms GlobalBestPSO (golf)", best, time.perf_counter() - t0))
    return rows


def _summary(label: str, best: list[float], seconds: float) -> dict:
    q1, med, q3 = np.percentile(best, [25, 50, 75])
    return {"variant": label, "median": float(med), "q1": float(q1), "q3": float(q3),
            "min": float(np.min(best)), "max": float(np.max(best)), "seconds": seconds,
            "values": list(map(float, best))}


def _dpso_better_p(dpso: list[float], pso: list[float]) -> float:
    """One-sided Mann-Whitney U p-value for "DPSO's final values are lower than PSO's"."""
    from scipy.stats import mannwhitneyu

    return float(mannwhitneyu(dpso, pso, alternative="less").pvalue)


# ------------------------------------------------------------------- print
def main(argv: list[str] | None = None) -> int:
    """Measure and print both tables; return 0 when every goal is met, 1 otherwise."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=15, help="seeded runs per variant (default 15)")
    ap.add_argument("--iters", type=int, default=200, help="overhead: iterations of 500 particles")
    ap.add_argument("--repeats", type=int, default=3, help="overhead: best of this many runs")
    ap.add_argument("--quick", action="store_true", help="smoke run: 3 trials, 3e4 evaluations")
    ap.add_argument("--overhead-only", action="store_true", help="only table (a)")
    args = ap.parse_args(argv)
    trials, budget, iters = args.trials, BUDGET, args.iters
    if args.quick:
        trials, budget, iters = 3, 30_000, 40

    print(f"(a) engine overhead, Rastrigin-{D}: wall time per evaluation vs pyswarms "
          f"(500 particles x {iters} iterations; goal ratio <= {GOAL_RATIO})")
    rows = overhead_table(iters, args.repeats)
    print(f"  {'engine':32s} {'us/eval':>9s} {'ratio':>7s} {'cpu ratio':>10s}")
    for r in rows:
        print(f"  {r['engine']:32s} {1e6 * r['s_per_eval']:9.3f} {r['ratio']:7.3f} {r['cpu_ratio']:10.3f}")
    ok_a = all(r["ratio"] <= GOAL_RATIO for r in rows if r["engine"].startswith(("pso", "dpso")))
    if args.overhead_only:
        print(f"  overhead goal (pso, dpso ratio <= {GOAL_RATIO}): {'met' if ok_a else 'MISSED'}")
        return 0 if ok_a else 1

    print(f"\n(b) Rastrigin-{D}, best after {budget:.0e} evaluations, {trials} trials "
          f"(goal: best swarm variant median <= {GOAL_MEDIAN})")
    rows = quality_table(trials, budget)
    print(f"  {'variant':32s} {'median':>9s} {'q1':>9s} {'q3':>9s} {'min':>9s} {'max':>9s} {'s':>6s}")
    for r in rows:
        print(f"  {r['variant']:32s} {r['median']:9.3g} {r['q1']:9.3g} {r['q3']:9.3g} "
              f"{r['min']:9.3g} {r['max']:9.3g} {r['seconds']:6.1f}")
    ours = [r for r in rows if not r["variant"].startswith("pyswarms")]
    best = min(ours, key=lambda r: r["median"])
    ok_b = best["median"] <= GOAL_MEDIAN
    pso_row = next(r for r in rows if r["variant"].startswith("pso (golf"))
    dpso_row = next(r for r in rows if r["variant"].startswith("dpso"))
    p_value = _dpso_better_p(dpso_row["values"], pso_row["values"])
    print(f"\n  best swarm variant: {best['variant']} (median {best['median']:.3g}) -> "
          f"{'goal met' if ok_b else 'GOAL MISSED'}")
    verdict = "better" if dpso_row["median"] < pso_row["median"] and p_value < 0.05 else "NOT shown better"
    print(f"  dpso vs pso at the paper's settings: median {dpso_row['median']:.3g} vs "
          f"{pso_row['median']:.3g}, one-sided Mann-Whitney p = {p_value:.2g} -> dpso {verdict}")
    print(f"  overhead goal (pso, dpso ratio <= {GOAL_RATIO}): {'met' if ok_a else 'MISSED'}")
    if args.quick:
        print("  (--quick: 3e4 evaluations and 3 trials; the goals are meant for the full run)")
        return 0
    return 0 if (ok_a and ok_b) else 1


if __name__ == "__main__":
    sys.exit(main())
