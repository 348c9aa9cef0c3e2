"""``swarmfit bench rastrigin``: the golf paper's Rastrigin experiment (section 6.1, Fig. 10).

Writes ``DIR/rastrigin_runs.csv`` (one row per run), ``DIR/rastrigin_summary.csv`` (per
method: median and IQR of the best at the paper's budget of 500 iterations x 500
particles = 2.5e5 evaluations and at 3e5 evaluations, median evaluations and time),
``DIR/rastrigin_curves.csv`` and ``DIR/rastrigin.png`` (median best-so-far against
evaluations), and prints the summary. ``swarmfit bench coco`` runs methods over BBOB and
writes runtime ECDFs. ``swarmfit bench run`` is the general repeated-run study (any methods
on the standard functions), resumable from its output folder and runnable on a Dask
cluster (:mod:`swarmfit.runner`).
See :mod:`swarmfit.benchmarks.golf_rastrigin`.
"""
from __future__ import annotations

import argparse
import json
import sys

from ..errors import UserInputError
from ..execution import execution_for
from ..io import write_files_atomic
from ..runner import Checkpoint
from .execution_options import add_execution_options, execution_from_args
from .framework import declare_paths, examples, is_quiet, positive_int
from .vocabulary import add_deprecated_alias, add_list_option, print_json


def _int_range(text: str) -> list[int]:
    """One item of an integer list: ``"8"`` -> ``[8]``, ``"1-3"`` -> ``[1, 2, 3]``."""
    lo, sep, hi = text.strip().partition("-")
    try:
        values = list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers like 1-24 or 1,2,8, got {text!r}") from None
    if not values:
        raise argparse.ArgumentTypeError(f"empty range {text!r}")
    return values


def register(sub) -> None:
    """Add ``bench`` (``rastrigin``, ``coco``) to the ``swarmfit`` sub-commands.

    Parameters
    ----------
    sub : argparse subparsers action
        The ``swarmfit`` sub-commands; ``bench rastrigin`` and ``bench coco`` are added to it.
    """
    p = sub.add_parser("bench", help="reproduce a benchmark experiment",
                       epilog=examples("swarmfit bench rastrigin -o bench-output",
                                       "swarmfit bench coco --methods pso cma -o bench-output"))
    bsub = p.add_subparsers(dest="experiment", required=True, parser_class=type(p))
    r = bsub.add_parser("rastrigin", help="golf paper section 6.1 / Fig. 10: Rastrigin-30 at equal budgets",
                        description="The golf paper's Rastrigin experiment (section 6.1, Fig. 10): every method "
                                    "at equal evaluation budgets over seeded runs; writes the runs, the summary, "
                                    "the convergence curves and their figure.",
                        epilog=examples("swarmfit bench rastrigin -o bench-output",
                                        "swarmfit bench rastrigin -o bench-quick --trials 3 --slow-trials 2 --dim 5 "
                                        "--iterations 20 --particles 20 --max-evals 1000 --methods pso random "
                                        "--executor serial --json"))
    r.add_argument("-o", "--output", default="bench-output", metavar="DIR",
                   help="folder for rastrigin_{runs,summary,curves}.csv, rastrigin.png and the saved runs "
                        "(rastrigin.runs/: the same command resumes; default %(default)s)")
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
    add_list_option(r, "--methods", default=None, metavar="METHOD",
                   help="methods to run (default: pso dpso clpso, CMA-ES, nlopt:GN_CRS2_LM as installed)")
    add_execution_options(r, default_executor="processes")
    r.add_argument("--seed", type=int, default=0, help="study seed (default %(default)s)")
    r.add_argument("--json", action="store_true", help="print one JSON object: the summary rows and the files written")
    r.set_defaults(func=_run_rastrigin)
    declare_paths(r, folders=["output"])

    _register_run(bsub)

    c = bsub.add_parser("coco", help="COCO/BBOB runtime ECDFs of any methods (no COCO files written)",
                        description="Run methods over BBOB functions, instances and dimensions and write the "
                                    "hits, the runtime ECDFs and their figure.",
                        epilog=examples("swarmfit bench coco --methods pso cma -o bench-output",
                                        "swarmfit bench coco --methods pso random --functions 1,8 --dims 2 "
                                        "--instances 1 --max-evals-per-dim 50 --executor serial -o bench-quick --json"))
    c.add_argument("-o", "--output", default="bench-output", metavar="DIR",
                   help="folder for coco_hits.csv, coco_ecdf.csv, coco_ecdf.png (default %(default)s)")
    add_list_option(c, "--methods", required=True, metavar="METHOD", help="swarmfit methods (swarmfit methods)")
    add_list_option(c, "--functions", item=_int_range, default=list(range(1, 25)), metavar="N",
                    help="BBOB functions, e.g. 1-24, 1,2,8 or 1 2 8 (default 1-24)")
    add_list_option(c, "--dims", item=_int_range, default=[2, 5], metavar="D", help="dimensions (default 2,5)")
    add_list_option(c, "--instances", item=_int_range, default=[1, 2, 3], metavar="N",
                    help="instances (default 1-3)")
    c.add_argument("--max-evals-per-dim", type=positive_int, default=1000, metavar="N",
                   help="evaluations per run and dimension: a run in dimension D stops after N x D (default 1000)")
    add_deprecated_alias(c, "--budget", "--max-evals-per-dim")
    c.add_argument("--runs", type=positive_int, default=1, help="runs per problem (default 1)")
    c.add_argument("--executor", default="processes")
    c.add_argument("--workers", type=positive_int, default=None)
    c.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    c.add_argument("--json", action="store_true", help="print one JSON object: the fractions reached and the files")
    c.set_defaults(func=_run_coco)
    declare_paths(c, folders=["output"])


def _run_rastrigin(args) -> int:
    from ..benchmarks import golf_rastrigin as gr
    from ..study import normalise_methods

    if args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    out = gr.check_output_dir(args.output)  # before any work
    execution = execution_from_args(args)
    if args.methods is not None:
        normalise_methods(args.methods)       # unknown methods: before the folder is made
    settings = dict(trials=args.trials, slow_trials=args.slow_trials, dim=args.dim, iterations=args.iterations,
                    particles=args.particles, max_evals=args.max_evals, seed=args.seed)
    checkpoint = Checkpoint(out / gr.RUNS_DIR, gr.experiment_signature(args.methods, **settings),
                            force=execution.force, root=out)
    if checkpoint.resumed and not is_quiet(args):
        print(f"swarmfit bench rastrigin: resuming: {checkpoint.resumed} runs already saved in "
              f"{checkpoint.folder}", file=sys.stderr)
    experiment = gr.run_experiment(args.methods, **settings, execution=execution, checkpoint=checkpoint)
    paths = gr.write_outputs(experiment, args.output)
    if args.json:
        print_json(args, {"summary": json.loads(experiment.summary.to_json(orient="records")),
                          "final_budget": experiment.final_budget, "paper_budget": experiment.paper_budget,
                          "output": [str(p) for p in paths]})
        return 0
    print(f"Rastrigin D={experiment.dim}, budget {experiment.final_budget} evaluations per run; "
          f"'paper' = {args.iterations} iterations x {args.particles} particles = {experiment.paper_budget}")
    print(gr.format_summary(experiment.summary))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def _run_coco(args) -> int:
    from ..benchmarks import coco
    from ..benchmarks import golf_rastrigin as gr

    gr.check_output_dir(args.output)
    result = coco.run_coco(args.methods, functions=args.functions, dimensions=args.dims,
                           instances=args.instances, budget_multiplier=args.max_evals_per_dim, runs=args.runs,
                           seed=args.seed, execution=execution_for(args.executor, workers=args.workers))
    paths = write_files_atomic(args.output, {
        "coco_hits.csv": lambda p: result.hits.to_csv(p, index=False),
        "coco_ecdf.csv": lambda p: result.ecdf.to_csv(p, index=False),
        "coco_ecdf.png": lambda p: coco.plot_ecdf(result, p),
    })
    if args.json:
        print_json(args, {"final_fraction": json.loads(result.final_fraction().to_json(orient="records")),
                          "output": [str(p) for p in paths]})
        return 0
    print(f"BBOB functions {args.functions}, instances {args.instances}, budget {args.max_evals_per_dim} x dimension; "
          f"fraction of (function, instance, run, target) tuples reached:")
    print(result.final_fraction().to_string(index=False))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


# ------------------------------------------------------------------------ bench run
RUN_FILES = ("runs.csv", "summary.csv")


def _register_run(bsub) -> None:
    q = bsub.add_parser(
        "run", help="repeated seeded runs of methods on standard functions (resumable, Dask)",
        description="Run every method RUNS times on every problem with common seeds (swarmfit.repeat); "
                    "each finished run is saved in DIR at once, so an interrupted command rerun with the "
                    "same arguments resumes where it stopped; writes DIR/runs.csv and DIR/summary.csv.",
        epilog="Examples:\n  swarmfit bench run -o out --methods pso dpso --problems rastrigin-10 --runs 20\n"
               "  swarmfit bench run -o out --methods pso cma --problems sphere-5 ackley-5 --runs 50 "
               "--executor dask --scheduler tcp://HOST:8786",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    q.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="folder for the saved runs (the checkpoint), runs.csv and summary.csv")
    add_list_option(q, "--methods", required=True, metavar="METHOD", help="swarmfit methods (swarmfit methods)")
    # the names of swarmfit.benchmarks.FUNCTIONS, which imports numpy (tests/swarmfit/test_startup.py compares)
    add_list_option(q, "--problems", required=True, metavar="NAME-DIM",
                   help="functions and dimensions, e.g. rastrigin-10 (rastrigin, sphere, rosenbrock, ackley, griewank)")
    q.add_argument("--runs", type=positive_int, default=10, help="runs per method and problem (default %(default)s)")
    q.add_argument("--max-evals", type=positive_int, default=10_000,
                   help="evaluations per run (default %(default)s)")
    q.add_argument("--target", type=float, default=None, help="stop a run once its best reaches this value")
    q.add_argument("--seed", type=int, default=0, help="study seed (default %(default)s)")
    q.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    add_execution_options(q)
    q.set_defaults(func=_run_runs)
    declare_paths(q, folders=["output"])


def _problem(text: str):
    from ..benchmarks import make_problem

    name, sep, dim = text.rpartition("-")
    if not sep or not dim.isdigit():
        raise UserInputError(f"--problems: expected NAME-DIM such as rastrigin-10, got {text!r}")
    return make_problem(name, int(dim))


def run_signature(args) -> dict:
    """What changes the results of ``bench run`` (the executor and workers do not).

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    dict
    """
    return {"command": "swarmfit bench run", "methods": list(args.methods), "problems": list(args.problems),
            "runs": args.runs, "max_evals": args.max_evals, "target": args.target, "seed": args.seed}


def _run_runs(args) -> int:
    from ..benchmarks import golf_rastrigin as gr
    from ..study import normalise_methods, repeat, table_for_csv

    if args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    problems = [_problem(p) for p in args.problems]
    execution = execution_from_args(args)
    normalise_methods(args.methods)           # unknown methods: before the folder is made
    gr.check_output_dir(args.output)
    checkpoint = Checkpoint(args.output, run_signature(args), force=execution.force)
    total = len(args.methods) * len(problems) * args.runs
    if checkpoint.resumed and not getattr(args, "quiet", False):
        print(f"swarmfit bench run: resuming: {checkpoint.resumed} of {total} runs already saved in {args.output}",
              file=sys.stderr)
    study = repeat(args.methods, problems, runs=args.runs, seed=args.seed, max_evals=args.max_evals,
                   target=args.target, execution=execution, keep_traces=False, checkpoint=checkpoint)
    summary = study.summary(threshold=args.target)
    paths = write_files_atomic(args.output, {
        "runs.csv": lambda p: table_for_csv(study.table, study.param_names).to_csv(p, index=False),
        "summary.csv": lambda p: summary.to_csv(p, index=False),
    })
    if args.json:
        print_json(args, {"output": str(args.output), "summary": json.loads(summary.to_json(orient="records"))})
        return 0
    cols = ["method", "problem", "runs", "median", "q25", "q75", "min", "median_nfev", "median_time_s"]
    print(summary[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
