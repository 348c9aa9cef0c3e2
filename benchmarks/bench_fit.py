"""Stroke-fit benchmark: the default fit's time and reliability against global anchors.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_fit.py            # 30 strokes, anchors on 6 of them (one per player)
    python benchmarks/bench_fit.py --quick    # 6 strokes, anchors on 1

On synthetic strokes of the six Table 2 players (noise sigma 0.6-1.0 cm, 5-20 % gaps plus
a clustered gap at impact; :func:`puttstat.synth.players.synth_stroke`), in one run, with
BLAS limited to one thread:

* **ours**: :func:`puttstat.fit.fit_stroke` with its defaults (``"varpro"``): median and
  90th percentile ms per stroke, each stroke's time the median of ``--repeats`` runs (a
  fit takes milliseconds: one run is at the mercy of the machine's hiccups); then the
  median CPU time and the mean CPU time of each stage (grid, theta polish, final polish,
  the rest: :class:`StageClock`) with the load average, since a shared machine's wall
  times swing with its load;
* **reference optimum** of each stroke: the best MSE of every run below and of
  :func:`puttstat.fit.reference_mse` (a dense default search and an independent dense
  search polishing in all parameters, other seeds);
* **anchors** on the first strokes, on the plain 9-D MSE problem: scipy least-squares
  multistart (10 starts, analytic Jacobian), nlopt MLSL + L-BFGS, pyswarms GlobalBestPSO
  (500 particles, 200 iterations), CMA-ES (pycma), our PSO (golf preset) and DPSO, each
  with a time cap;

Success = final MSE within +0.1 % of the stroke's reference optimum. Printed: per method
median time, success rate, median MSE ratio to the optimum, and time ratio to scipy
multistart. For the speed-up, ours is timed again on each anchor stroke right before the
anchors run on it (median of ``--repeats`` runs), so that a drift of the machine's speed
during the run touches both sides alike.

Goals: ours median <= 20 ms per stroke at >= 99 % success, and >= 100x faster than scipy
multistart at equal (or better) success. Exit code 1 when a goal is missed.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from pyswarms_anchor import isolated_pyswarms

from swarmfit.rng import child_seeds, legacy_seed, spawn_seeds

GOAL_MS = 20.0
GOAL_SUCCESS = 0.99
GOAL_SPEEDUP = 100.0
TOL = 1e-3


def strokes(n: int, seed: int):
    from puttstat.synth.players import players, sample_player_params, synth_stroke

    names = [p.name for p in players()]
    out = []
    for i, s in enumerate(spawn_seeds(seed, n)):
        rng = np.random.default_rng(s)
        cloud, truth = synth_stroke(sample_player_params(names[i % 6], rng), rng)
        out.append((names[i % 6], cloud))
    return out


def _time_ours(cloud, seed: int, repeats: int, cpu: list | None = None):
    """Median wall time of ``repeats`` identical fits and the fit (same seed, same result);
    the median CPU time (``time.process_time``) is appended to ``cpu`` when given."""
    from puttstat.fit import fit_stroke

    times, cpus, fit = [], [], None
    for _ in range(max(1, repeats)):
        t0, c0 = time.perf_counter(), time.process_time()
        f = fit_stroke(cloud, seed=seed)
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        if fit is not None and f.mse != fit.mse:
            raise AssertionError("the same seed gave different fits")
        fit = f
    if cpu is not None:
        cpu.append(float(np.median(cpus)))
    return float(np.median(times)), fit


#: the stages of the default fit timed by :class:`StageClock` (functions of
#: ``swarmfit.optimisers.varpro``): the frequency grid, the theta polish, the final polish
STAGES = {"_grid_stage": "grid", "theta_polish": "theta polish", "polish": "final polish"}


class StageClock:
    """CPU seconds spent in each stage of the variable projection fit while active: the
    stage functions of ``swarmfit.optimisers.varpro`` (:data:`STAGES`) are wrapped with
    ``time.process_time`` for the duration of the ``with`` block and restored after it.

    Examples
    --------
    >>> from puttstat.synth.players import player_params, synth_stroke
    >>> from puttstat.fit import fit_stroke
    >>> cloud, _ = synth_stroke(player_params("P3"), np.random.default_rng(0))
    >>> with StageClock() as clock:
    ...     _ = fit_stroke(cloud, seed=1)
    >>> sorted(clock.seconds) == sorted(STAGES.values()), all(v > 0 for v in clock.seconds.values())
    (True, True)
    """

    def __init__(self):
        self.seconds = {label: 0.0 for label in STAGES.values()}
        self._saved: dict = {}

    def _wrap(self, fn, label: str):
        def timed(*args, **kwargs):
            c0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[label] += time.process_time() - c0
        return timed

    def __enter__(self):
        from swarmfit.optimisers import varpro

        for name, label in STAGES.items():
            self._saved[name] = getattr(varpro, name)
            setattr(varpro, name, self._wrap(self._saved[name], label))
        return self

    def __exit__(self, *exc):
        from swarmfit.optimisers import varpro

        for name, fn in self._saved.items():
            setattr(varpro, name, fn)
        self._saved.clear()
        return False


def fit_seeds(seed: int, n: int) -> list[int]:
    """The seed of every stroke's fits: ours in :func:`run_ours` and :func:`run_anchors`, and the anchors'."""
    return child_seeds(seed, "stroke fits", n)


def run_ours(clouds, seed: int, repeats: int = 3):
    """Ours on every stroke: per stroke the median wall and CPU time of ``repeats`` fits,
    the MSE, the evaluations and the CPU seconds per fit of each stage (:class:`StageClock`)."""
    from puttstat.fit import fit_stroke

    fit_stroke(clouds[0][1], seed=seed)  # warm-up (imports, caches)
    rows = []
    for (_, c), s in zip(clouds, fit_seeds(seed, len(clouds))):
        cpu: list = []
        with StageClock() as clock:
            t, f = _time_ours(c, s, repeats, cpu)
        stages = {k: v / max(1, repeats) for k, v in clock.seconds.items()}
        rows.append({"time_s": t, "cpu_s": cpu[0], "mse": f.mse, "nfev": f.nfev, "stages": stages})
    return rows


def stage_line(rows) -> str:
    """One line: the median CPU time per fit and the mean CPU time of each stage (ms)."""
    cpu = np.array([r["cpu_s"] for r in rows])
    parts = [f"{label} {1000 * np.mean([r['stages'][label] for r in rows]):.2f}" for label in STAGES.values()]
    rest = np.mean(cpu) - sum(np.mean([r["stages"][label] for r in rows]) for label in STAGES.values())
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"ours CPU: median {1000 * np.median(cpu):.1f} ms/stroke; mean per stage (ms): "
            f"{', '.join(parts)}, rest {1000 * rest:.2f} (load average {load:.1f} on {os.cpu_count()} cores)")


def reference(clouds, seed: int):
    from puttstat.fit import reference_mse

    return np.array([reference_mse(c.frame, c.x_cm, seed=s, effort=2)
                     for (_, c), s in zip(clouds, child_seeds(seed, "reference searches", len(clouds)))])


def _pyswarms(problem, seed: int, iters: int = 200, particles: int = 500):
    with isolated_pyswarms() as ps:  # temporary working folder for its report.log
        np.random.seed(legacy_seed(seed))
        opt = ps.single.GlobalBestPSO(n_particles=particles, dimensions=problem.dim,
                                      options={"c1": 0.5, "c2": 0.3, "w": 0.9},
                                      bounds=(problem.lower, problem.upper))
        cost, _ = opt.optimize(problem.fun, iters=iters, verbose=False)
    return float(cost)


ANCHORS = {
    "scipy multistart (10, jac)": ("scipy:least_squares-multistart", None),
    "nlopt MLSL+L-BFGS": ("nlopt:G_MLSL_LDS+LD_LBFGS", None),
    "pyswarms 500x200": ("pyswarms", None),
    "CMA-ES": ("cma", None),
    "our PSO (golf)": ("pso", {"preset": "golf"}),
    "our DPSO (golf)": ("dpso", None),
}


def run_anchors(clouds, seed: int, cap: float, repeats: int = 5):
    """Every anchor on every stroke, each stroke's anchors preceded by a timing of ours
    on it (``rows["ours"]``: median of ``repeats`` runs)."""
    import swarmfit
    from puttstat import model

    rows = {k: [] for k in ("ours", *ANCHORS)}
    for (_, c), s in zip(clouds, fit_seeds(seed, len(clouds))):
        t, f = _time_ours(c, s, repeats)
        rows["ours"].append({"time_s": t, "mse": f.mse})
        p = model.stroke_problem(c.frame, c.x_cm)
        for label, (method, opts) in ANCHORS.items():
            t0 = time.perf_counter()
            if method == "pyswarms":
                fun = _pyswarms(p, s)
            else:
                r = swarmfit.minimize(p, method=method, seed=s, options=opts, max_time=cap)
                fun = r.fun
            rows[label].append({"time_s": time.perf_counter() - t0, "mse": fun})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 strokes, anchors on 1")
    ap.add_argument("--strokes", type=int, default=None)
    ap.add_argument("--anchors", type=int, default=None, help="strokes the anchors run on")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs of ours per stroke (median)")
    ap.add_argument("--cap", type=float, default=8.0, help="time cap (s) of each anchor run")
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args(argv)
    n = args.strokes or (6 if args.quick else 30)
    n_anchor = args.anchors or (1 if args.quick else 6)

    from swarmfit.study import blas_one_thread

    with blas_one_thread():
        t0 = time.perf_counter()
        clouds = strokes(n, args.seed)
        ours = run_ours(clouds, args.seed, args.repeats)
        ref = reference(clouds, args.seed)
        anchors = run_anchors(clouds[:n_anchor], args.seed, args.cap, max(args.repeats, 5))
        ours_anchor = anchors.pop("ours")
    best = ref.copy()
    best = np.minimum(best, [r["mse"] for r in ours])
    for label, rows in anchors.items():
        for i, r in enumerate(rows):
            best[i] = min(best[i], r["mse"])

    t_ours = np.array([r["time_s"] for r in ours])
    ok_ours = np.array([r["mse"] <= b * (1 + TOL) for r, b in zip(ours, best)])
    print(f"bench_fit: {n} synthetic Table 2 strokes, anchors on {n_anchor} (cap {args.cap:g} s), "
          f"one BLAS thread, {time.perf_counter() - t0:.0f} s in all")
    print(f"ours (varpro default): median {1000 * np.median(t_ours):.1f} ms/stroke, "
          f"p90 {1000 * np.quantile(t_ours, 0.9):.1f} ms, success {ok_ours.mean():.1%} "
          f"(median {np.median([r['nfev'] for r in ours]):.0f} evaluations)")
    print(stage_line(ours))
    ms_key = "scipy multistart (10, jac)"
    t_ms = np.median([r["time_s"] for r in anchors[ms_key]])
    t_ours_anchor = np.median([r["time_s"] for r in ours_anchor])
    print(f"{'method':<28} {'median s':>9} {'success':>8} {'MSE/opt':>8} {'time / scipy-ms':>16}")
    print(f"{'ours (same strokes)':<28} {t_ours_anchor:9.4f} {ok_ours[:n_anchor].mean():8.0%} "
          f"{np.median([r['mse'] / b for r, b in zip(ours[:n_anchor], best)]):8.4f} "
          f"{t_ours_anchor / t_ms:16.4f}")
    succ = {}
    for label, rows in anchors.items():
        t = np.median([r["time_s"] for r in rows])
        s = np.mean([r["mse"] <= best[i] * (1 + TOL) for i, r in enumerate(rows)])
        succ[label] = s
        ratio = np.median([r["mse"] / best[i] for i, r in enumerate(rows)])
        print(f"{label:<28} {t:9.3f} {s:8.0%} {ratio:8.4f} {t / t_ms:16.3f}")
    speedup = t_ms / t_ours_anchor
    g1 = np.median(t_ours) * 1000 <= GOAL_MS and ok_ours.mean() >= GOAL_SUCCESS
    g2 = speedup >= GOAL_SPEEDUP and ok_ours[:n_anchor].mean() >= succ[ms_key]
    print(f"goal: median <= {GOAL_MS:g} ms at >= {GOAL_SUCCESS:.0%} success: "
          f"{1000 * np.median(t_ours):.1f} ms, {ok_ours.mean():.1%}: {'met' if g1 else 'MISSED'}")
    print(f"goal: >= {GOAL_SPEEDUP:g}x faster than scipy multistart at equal success: "
          f"{speedup:.0f}x: {'met' if g2 else 'MISSED'}")
    return 0 if (g1 and g2) else 1


if __name__ == "__main__":
    sys.exit(main())
