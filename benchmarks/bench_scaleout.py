"""Scale-out benchmark: a repeated-run study on a Dask LocalCluster, 2 workers against 1.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_scaleout.py            # full: 24 runs of about 0.5 s each
    python benchmarks/bench_scaleout.py --quick    # smoke run: 8 shorter runs

The study: PSO (golf preset, 500 particles) and DPSO (paper defaults) on Rastrigin-10,
``--runs`` seeded runs each of ``--max-evals`` evaluations (:func:`swarmfit.repeat` on the
runner, :mod:`swarmfit.runner`). Every number is measured in this run:

- the anchor: the same study on a LocalCluster of **1** single-threaded worker process;
- the study on a LocalCluster of **2** single-threaded worker processes;
- the speed-up (1-worker wall time / 2-worker wall time). Goal: >= 1.8 on a 2-core machine;
- whether the two tables are identical (every column but ``time_s``) and equal to the
  serial table computed in this process: the runs carry their seeds, so the executor must
  not change a number.

Each cluster is started as :mod:`swarmfit.runner` starts its own (one BLAS thread, no
statistical profiler and no forced heap trimming in the workers: ``WORKER_CONFIG``) and
before its clock starts (starting one takes seconds, once per command, not per unit); each
run is long enough (about half a second of CPU) that the scheduling cost per unit
(milliseconds) is small. On a machine shared with other work the speed-up is capped by the
cores actually free: the load average is printed beside it.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time

import pandas as pd

import swarmfit
from swarmfit.benchmarks import rastrigin
from swarmfit.execution import Execution
from swarmfit.rng import child_seed
from swarmfit.runner import NO_DASHBOARD, WORKER_CONFIG, single_threaded_blas

GOAL_SPEEDUP = 1.8
METHODS = {"pso": "pso", "dpso": "dpso"}
OPTIONS = {"pso": {"preset": "golf"}, "dpso": None}


def _study(scheduler, runs: int, max_evals: int, seed: int):
    """The study on the Dask client ``scheduler``, or serially for ``"serial"``."""
    execution = Execution() if scheduler == "serial" else Execution(executor="dask", scheduler=scheduler)
    return swarmfit.repeat(METHODS, rastrigin(10), runs=runs, seed=seed, max_evals=max_evals, options=OPTIONS,
                           execution=execution, keep_traces=False)


def _comparable(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=["time_s"]).reset_index(drop=True)


def timed_on_cluster(workers: int, runs: int, max_evals: int, seed: int) -> tuple[float, pd.DataFrame]:
    """Wall time of the study on a fresh LocalCluster of ``workers`` (started before the clock)."""
    import dask
    from distributed import Client, LocalCluster

    with single_threaded_blas(), dask.config.set(WORKER_CONFIG), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                         scheduler_kwargs=NO_DASHBOARD, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        _study(client, 1, 1000, child_seed(seed, "warm-up"))  # workers import swarmfit before the clock
        t0 = time.perf_counter()
        study = _study(client, runs, max_evals, seed)
        return time.perf_counter() - t0, study.table


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="8 runs of 1e5 evaluations (smoke run)")
    ap.add_argument("--runs", type=int, default=None, help="runs per method (default 12; quick 4)")
    ap.add_argument("--max-evals", type=int, default=None, help="evaluations per run (default 3e5; quick 1e5)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    runs = args.runs or (4 if args.quick else 12)
    max_evals = args.max_evals or (100_000 if args.quick else 300_000)

    t0 = time.perf_counter()
    serial = _study("serial", runs, max_evals, args.seed).table
    t_serial = time.perf_counter() - t0
    t1, one = timed_on_cluster(1, runs, max_evals, args.seed)
    t2, two = timed_on_cluster(2, runs, max_evals, args.seed)
    speedup = t1 / t2
    same = _comparable(one).equals(_comparable(two)) and _comparable(one).equals(_comparable(serial))
    n = len(serial)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"Repeated-run study: {', '.join(METHODS)} on rastrigin-10, {runs} runs each ({n} units), "
          f"{max_evals:g} evaluations per run; {os.cpu_count()} cores, 1-minute load {load:.2f} at the end")
    print(f"  serial, this process       {t_serial:7.2f} s  ({t_serial / n:.2f} s per run)")
    print(f"  Dask LocalCluster 1 worker {t1:7.2f} s  (anchor)")
    print(f"  Dask LocalCluster 2 workers{t2:7.2f} s")
    print(f"  speed-up 2 vs 1 workers    {speedup:7.2f}   (goal >= {GOAL_SPEEDUP})")
    print(f"  tables identical (serial, 1 worker, 2 workers; all columns but time_s): {'yes' if same else 'NO'}")
    if not same:
        return 1
    return 0 if speedup >= GOAL_SPEEDUP else 2


if __name__ == "__main__":
    sys.exit(main())
