"""``swarmfit bench rastrigin``: the golf paper's Rastrigin experiment (section 6.1, Fig. 10).

Writes ``DIR/rastrigin_runs.csv`` (one row per run), ``DIR/rastrigin_summary.csv`` (per
method: median and IQR of the best at the paper's budget of 500 iterations x 500
particles = 2.5e5 evaluations and at 3e5 evaluations, median evaluations and time),
``DIR/rastrigin_curves.csv`` and ``DIR/rastrigin.png`` (median best-so-far against
evaluations), and prints the summary. ``swarmfit bench coco`` runs methods over BBOB and
writes runtime ECDFs.
See :mod:`swarmfit.benchmarks.golf_rastrigin`.
"""
from __future__ import annotations

import argparse

from ..benchmarks import coco
from ..benchmarks import golf_rastrigin as gr
from ..errors import UserInputError
from .framework import positive_int


def _int_list(text: str) -> list[int]:
    """``"1-3,8"`` -> ``[1, 2, 3, 8]``."""
    out: list[int] = []
    try:
        for part in text.split(","):
            lo, sep, hi = part.strip().partition("-")
            out.extend(range(int(lo), int(hi) + 1) if sep else [int(lo)])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers like 1-24 or 1,2,8, got {text!r}") from None
    if not out:
        raise argparse.ArgumentTypeError(f"empty list {text!r}")
    return out


def register(sub) -> None:
    """Add ``bench`` (``rastrigin``, ``coco``) to the ``swarmfit`` sub-commands.

    Parameters
    ----------
    sub : argparse subparsers action
        The ``swarmfit`` sub-commands; ``bench rastrigin`` and ``bench coco`` are added to it.
    """
    p = sub.add_parser("bench", help="reproduce a benchmark experiment")
    bsub = p.add_subparsers(dest="experiment", required=True, parser_class=type(p))
    r = bsub.add_parser("rastrigin", help="golf paper section 6.1 / Fig. 10: Rastrigin-30 at equal budgets")
    r.add_argument("-o", "--output", default="bench-output", metavar="DIR",
                   help="folder for rastrigin_{runs,summary,curves}.csv and rastrigin.png (default %(default)s)")
    r.add_argument("--trials", type=positive_int, default=100, help="runs per method (paper: 100)")
    r.add_argument("--slow-trials", type=positive_int, default=10,
                   help="runs for slow methods: nlopt, scipy, CMA-ES (default %(default)s)")
    r.add_argument("--iterations", type=positive_int, default=500,
                   help="PSO iterations of the paper's budget (default %(default)s)")
    r.add_argument("--particles", type=positive_int, default=500,
                   help="PSO particles of the paper's budget (default %(default)s)")
    r.add_argument("--max-evals", type=positive_int, default=None,
                   help="evaluations per run (default max(3e5, iterations x particles))")
    r.add_argument("--dim", type=positive_int, default=30, help="dimension (default %(default)s)")
    r.add_argument("--methods", nargs="+", default=None, metavar="METHOD",
                   help="methods to run (default: pso dpso clpso, CMA-ES, nlopt:GN_CRS2_LM as installed)")
    r.add_argument("--executor", default="processes",
                   help="serial, processes, dask or a Dask scheduler address (default %(default)s)")
    r.add_argument("--workers", type=positive_int, default=None, help="worker processes (default: CPU count)")
    r.add_argument("--seed", type=int, default=0, help="study seed (default %(default)s)")
    r.add_argument("--quiet", action="store_true", help="no progress on stderr")
    r.set_defaults(func=_run_rastrigin)

    c = bsub.add_parser("coco", help="COCO/BBOB runtime ECDFs of any methods (no COCO files written)")
    c.add_argument("-o", "--output", default="bench-output", metavar="DIR",
                   help="folder for coco_hits.csv, coco_ecdf.csv, coco_ecdf.png (default %(default)s)")
    c.add_argument("--methods", nargs="+", required=True, metavar="METHOD")
    c.add_argument("--functions", type=_int_list, default=list(range(1, 25)), metavar="LIST",
                   help="BBOB functions, e.g. 1-24 or 1,2,8 (default 1-24)")
    c.add_argument("--dims", type=_int_list, default=[2, 5], metavar="LIST", help="dimensions (default 2,5)")
    c.add_argument("--instances", type=_int_list, default=[1, 2, 3], metavar="LIST", help="instances (default 1-3)")
    c.add_argument("--budget", type=positive_int, default=1000, help="evaluations per dimension (default 1000)")
    c.add_argument("--runs", type=positive_int, default=1, help="runs per problem (default 1)")
    c.add_argument("--executor", default="processes")
    c.add_argument("--workers", type=positive_int, default=None)
    c.add_argument("--seed", type=int, default=0)
    c.set_defaults(func=_run_coco)


def _run_rastrigin(args) -> int:
    if args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    gr.check_output_dir(args.output)  # before any work
    experiment = gr.run_experiment(
        args.methods, trials=args.trials, slow_trials=args.slow_trials, dim=args.dim,
        iterations=args.iterations, particles=args.particles, max_evals=args.max_evals, seed=args.seed,
        executor=args.executor, n_workers=args.workers,
        progress=None if args.quiet else gr.print_progress)
    paths = gr.write_outputs(experiment, args.output)
    print(f"Rastrigin D={experiment.dim}, budget {experiment.final_budget} evaluations per run; "
          f"'paper' = {args.iterations} iterations x {args.particles} particles = {experiment.paper_budget}")
    print(gr.format_summary(experiment.summary))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _run_coco(args) -> int:
    gr.check_output_dir(args.output)
    result = coco.run_coco(args.methods, functions=args.functions, dimensions=args.dims,
                           instances=args.instances, budget_multiplier=args.budget, runs=args.runs,
                           seed=args.seed, executor=args.executor, n_workers=args.workers)
    paths = gr.write_all(args.output, {
        "coco_hits.csv": lambda p: result.hits.to_csv(p, index=False),
        "coco_ecdf.csv": lambda p: result.ecdf.to_csv(p, index=False),
        "coco_ecdf.png": lambda p: coco.plot_ecdf(result, p),
    })
    print(f"BBOB functions {args.functions}, instances {args.instances}, budget {args.budget} x dimension; "
          f"fraction of (function, instance, run, target) tuples reached:")
    print(result.final_fraction().to_string(index=False))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
