"""Rastrigin-30 at equal evaluation budgets: the golf paper's section 6.1 / Fig. 10 experiment.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_rastrigin.py             # 100 trials (10 for slow methods)
    python benchmarks/bench_rastrigin.py --quick     # smoke run

Uses the same code path as ``swarmfit bench rastrigin``
(:mod:`swarmfit.benchmarks.golf_rastrigin`): pso (golf preset), dpso (paper defaults),
clpso, CMA-ES and an nlopt global method, each run ``--trials`` times with common seeds
for ``max(3e5, 500 x 500)`` evaluations, and reports the median best after the paper's
500 PSO iterations x 500 particles (2.5e5 evaluations) and at 3e5 evaluations. Beside
them, measured in the same run, the anchor: pyswarms' ``GlobalBestPSO`` with the paper's
PSO parameters (500 particles, w = 0.85, c1 = c2 = 1, velocity clamp 0.5), read at 500 and
600 iterations (2.5e5 and 3e5 evaluations). Goal: our best swarm variant's median <= 10
at 3e5 evaluations. Also reported: whether DPSO beats PSO (the paper's claim), with a
two-sided Mann-Whitney U test.

Writes ``rastrigin_runs.csv``, ``rastrigin_summary.csv``, ``rastrigin_curves.csv`` and
``rastrigin.png`` (as ``swarmfit bench rastrigin``) and ``rastrigin_bench.csv`` (the printed
table, anchor included) into ``--output`` (default ``bench-output``).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd
from pyswarms_anchor import isolated_pyswarms

from swarmfit.benchmarks import golf_rastrigin as gr
from swarmfit.benchmarks.functions import rastrigin_fun
from swarmfit.execution import execution_for
from swarmfit.io import write_files_atomic
from swarmfit.optimisers import resolve
from swarmfit.rng import legacy_seed

GOAL_MEDIAN = 10.0
ANCHOR = "pyswarms GlobalBestPSO"


# ------------------------------------------------------------------ the anchor
def pyswarms_trial(args: tuple[int, int, int, int, tuple[int, ...]]) -> tuple[list[float], float]:
    """One pyswarms GlobalBestPSO run; its best after each of ``checkpoints`` iterations.

    pyswarms draws from numpy's global generator (seeded here, restored after) and writes
    ``report.log`` into the working folder (a temporary one: :func:`isolated_pyswarms`).
    """
    seed, dim, particles, iterations, checkpoints = args
    with isolated_pyswarms() as ps:
        np.random.seed(legacy_seed(seed))
        t0 = time.perf_counter()
        opt = ps.single.GlobalBestPSO(
            n_particles=particles, dimensions=dim, options={"c1": 1.0, "c2": 1.0, "w": 0.85},
            bounds=(np.full(dim, -5.12), np.full(dim, 5.12)), velocity_clamp=(-0.5, 0.5))
        opt.optimize(rastrigin_fun, iters=iterations, verbose=False)
        seconds = time.perf_counter() - t0
    history = np.minimum.accumulate(np.asarray(opt.cost_history, dtype=float))
    return [float(history[min(c, len(history)) - 1]) for c in checkpoints], seconds


def anchor_row(seeds: list[int], dim: int, particles: int, paper_budget: int, final_budget: int,
               workers: int | None) -> dict:
    """Summary row of the pyswarms anchor in the columns of :func:`gr.summarise`."""
    checkpoints = (max(1, paper_budget // particles), max(1, final_budget // particles))
    jobs = [(s, dim, particles, checkpoints[1], checkpoints) for s in seeds]
    import multiprocessing as mp

    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count(), mp_context=ctx) as pool:
        results = list(pool.map(pyswarms_trial, jobs))
    best = np.array([r[0] for r in results])
    row = {"method": ANCHOR, "trials": len(seeds)}
    for k, (label, budget) in enumerate((("paper", checkpoints[0] * particles),
                                         ("final", checkpoints[1] * particles))):
        q25, q50, q75 = np.quantile(best[:, k], [0.25, 0.5, 0.75])
        row.update({f"{label}_budget": budget, f"median_{label}": q50, f"q25_{label}": q25,
                    f"q75_{label}": q75, f"iqr_{label}": q75 - q25})
    row.update({"median_nfev": float(checkpoints[1] * particles), "median_nit": float(checkpoints[1]),
                "median_time_s": float(np.median([r[1] for r in results]))})
    return row


# --------------------------------------------------------------------- verdicts
def _is_swarm(method: str) -> bool:
    try:
        return resolve(method).module in ("pso", "dpso")
    except Exception:
        return False


def verdicts(experiment: gr.RastriginExperiment) -> tuple[list[str], bool]:
    """Lines on the goal and on DPSO vs PSO; and whether the goal is met."""
    from scipy.stats import mannwhitneyu

    s = experiment.summary.set_index("method")
    fb = experiment.final_budget
    lines = []
    swarms = [m for m in s.index if _is_swarm(m)]
    ok = False
    if swarms:
        best = min(swarms, key=lambda m: s.loc[m, "median_final"])
        ok = bool(s.loc[best, "median_final"] <= GOAL_MEDIAN)
        lines.append(f"goal: best swarm variant median <= {GOAL_MEDIAN:g} at {fb:g} evaluations: "
                     f"{best} {s.loc[best, 'median_final']:.3g} -> {'goal met' if ok else 'GOAL MISSED'}")
    else:
        lines.append("goal: no swarm method ran -> GOAL NOT CHECKED")
    if "dpso" in s.index:
        lines.append(f"note: DPSO's swarms grow, so its iterations are not PSO's: it made a median of "
                     f"{s.loc['dpso', 'median_nit']:.0f} iterations in {fb:g} evaluations; every method "
                     f"is compared at equal evaluations")
    if "pso" in s.index and "dpso" in s.index:
        at = experiment.study.best_at([experiment.paper_budget, fb])
        for label, budget in (("paper budget", experiment.paper_budget), ("final budget", fb)):
            a = at[(at["method"] == "dpso") & (at["at_nfev"] == budget)]["best"].to_numpy()
            b = at[(at["method"] == "pso") & (at["at_nfev"] == budget)]["best"].to_numpy()
            p = mannwhitneyu(a, b, alternative="two-sided").pvalue if min(len(a), len(b)) > 1 else np.nan
            better = np.median(a) < np.median(b)
            lines.append(f"paper's claim 'DPSO beats PSO' at the {label} ({budget:g} evals): dpso median "
                         f"{np.median(a):.3g} vs pso {np.median(b):.3g} -> dpso {'better' if better else 'NOT better'}"
                         f" (Mann-Whitney p = {p:.2g}, {len(a)} vs {len(b)} trials)")
    return lines, ok


# ------------------------------------------------------------------------ main
def main(argv: list[str] | None = None) -> int:
    """Run, write the outputs, print the table; 0 when the goal is met (or under --quick), 1 otherwise."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100, help="runs per method (default 100, as the paper)")
    ap.add_argument("--slow-trials", type=int, default=10, help="runs for slow methods such as nlopt (default 10)")
    ap.add_argument("--anchor-trials", type=int, default=None, help="pyswarms runs (default: --trials)")
    ap.add_argument("--methods", nargs="+", default=None, help="default: pso dpso clpso, CMA-ES, nlopt global")
    ap.add_argument("--executor", default="processes")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", default="bench-output")
    ap.add_argument("--quick", action="store_true", help="smoke run: 3 trials (2 slow), 3e4 evaluations")
    args = ap.parse_args(argv)
    dim, particles, iterations, max_evals = 30, 500, 500, None
    trials, slow = args.trials, args.slow_trials
    if args.quick:
        trials, slow, iterations, max_evals = 3, 2, 50, 30_000
    anchor_trials = args.anchor_trials or trials

    gr.check_output_dir(args.output)
    t0 = time.perf_counter()
    experiment = gr.run_experiment(args.methods, trials=trials, slow_trials=slow, dim=dim,
                                   iterations=iterations, particles=particles, max_evals=max_evals,
                                   seed=args.seed,
                                   execution=execution_for(args.executor, workers=args.workers,
                                                           progress=gr.print_progress))
    t_study = time.perf_counter() - t0
    paths = gr.write_outputs(experiment, args.output)
    t1 = time.perf_counter()
    seeds = [int(s) for s in experiment.study.table.drop_duplicates("run").sort_values("run")["seed"]][:anchor_trials]
    if len(seeds) < anchor_trials:
        from swarmfit.rng import spawn_seeds

        seeds = spawn_seeds(spawn_seeds(args.seed, 1)[0], anchor_trials)
    anchor = anchor_row(seeds, dim, particles, experiment.paper_budget, experiment.final_budget, args.workers)
    t_anchor = time.perf_counter() - t1

    table = pd.concat([experiment.summary, pd.DataFrame([anchor])], ignore_index=True)
    paths += write_files_atomic(args.output, {"rastrigin_bench.csv": lambda p: table.to_csv(p, index=False)})
    print(f"Rastrigin-{dim} (golf paper section 6.1 / Fig. 10), median best over trials; paper budget = "
          f"{iterations} iterations x {particles} particles = {experiment.paper_budget:g} evaluations")
    print(gr.format_summary(table))
    lines, ok = verdicts(experiment)
    for line in lines:
        print("  " + line)
    print(f"  anchor {ANCHOR} measured in this run ({anchor['trials']} trials, {t_anchor:.0f} s); "
          f"study {t_study:.0f} s on executor {experiment.study.executor}")
    print("  wrote " + ", ".join(str(p) for p in paths))
    if args.quick:
        print("  (--quick smoke run: budget and trials too small for the goal; exit code ignores it)")
        return 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
