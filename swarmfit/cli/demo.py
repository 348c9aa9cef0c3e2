"""``swarmfit demo -o DIR``: a short showcase of the engine (``make demo``).

Runs the installed methods among pso, dpso, clpso, CMA-ES, an nlopt local and an nlopt
global method and random search on Rastrigin-10 and Rosenbrock-10 with
:func:`swarmfit.repeat` (same seeds for every method), prints a summary table and writes
``DIR/demo_runs.csv``, ``DIR/demo_summary.csv`` and ``DIR/demo_convergence.png``.
"""
from __future__ import annotations

import argparse
import json

from ..errors import UserInputError
from ..io import write_files_atomic
from .framework import declare_paths, examples, note, positive_int
from .vocabulary import print_json

#: Candidate methods (label -> (method, options)); the installed ones run.
DEMO_METHODS = {
    "pso (golf)": ("pso", {"preset": "golf"}),
    "dpso": ("dpso", None),
    "clpso": ("clpso", None),
    "cma": ("cma", None),
    "nlopt:GN_CRS2_LM": ("nlopt:GN_CRS2_LM", None),
    "nlopt:LN_BOBYQA": ("nlopt:LN_BOBYQA", None),
    "random": ("random", None),
}
SOLVED = 1e-6


def _dimension(text: str) -> int:
    value = positive_int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"Rosenbrock needs a dimension >= 2, got {text!r}")
    return value


def register(sub) -> None:
    """Add ``demo`` to the ``swarmfit`` sub-commands.

    Parameters
    ----------
    sub : argparse subparsers action
        The ``swarmfit`` sub-commands; ``demo`` is added to it.
    """
    p = sub.add_parser("demo", help="a short showcase: several methods on Rastrigin and Rosenbrock",
                       description="Run the installed methods among pso, dpso, clpso, CMA-ES, nlopt and random "
                                   "search on Rastrigin and Rosenbrock with the same seeds, print the summary "
                                   "and write demo_runs.csv, demo_summary.csv and demo_convergence.png.",
                       epilog=examples("swarmfit demo -o demo-output/engine",
                                       "swarmfit demo -o demo-quick --runs 3 --max-evals 2000 --dim 5 "
                                       "--executor serial --json"))
    p.add_argument("-o", "--output", default="demo-output", metavar="DIR",
                   help="folder for demo_runs.csv, demo_summary.csv, demo_convergence.png")
    p.add_argument("--runs", type=positive_int, default=10, help="seeded runs per method and problem (default 10)")
    p.add_argument("--max-evals", type=positive_int, default=20_000, help="evaluations per run (default 20000)")
    p.add_argument("--dim", type=_dimension, default=10, help="dimension of both problems, >= 2 (default 10)")
    p.add_argument("--executor", default="processes", help="serial, processes or a Dask address")
    p.add_argument("--seed", type=int, default=0, help="study seed: every run's seed derives from it (default 0)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: the summary rows and the files written")
    p.set_defaults(func=_run)
    declare_paths(p, folders=["output"])


def _methods() -> tuple[dict[str, str], dict[str, dict | None]]:
    from ..benchmarks.golf_rastrigin import usable

    chosen = {label: spec for label, spec in DEMO_METHODS.items() if usable(spec[0])}
    return {k: v[0] for k, v in chosen.items()}, {k: v[1] for k, v in chosen.items()}


def _plot(study, path, max_evals: int) -> None:
    import matplotlib  # heavy: only when the figure is drawn
    import numpy as np

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    grid = np.unique(np.geomspace(1, max_evals, 120).round().astype(np.int64))
    curves = study.curves(grid)
    fig, axes = plt.subplots(1, len(study.problems), figsize=(5.2 * len(study.problems), 4.2), squeeze=False)
    try:
        for ax, problem in zip(axes[0], study.problems):
            for m in study.methods:
                c = curves[(curves["method"] == m) & (curves["problem"] == problem)]
                med, lo, hi = (np.maximum(c[k].to_numpy(), 1e-16) for k in ("median", "lo", "hi"))
                (line,) = ax.plot(c["nfev"], med, label=m)
                ax.fill_between(c["nfev"], lo, hi, color=line.get_color(), alpha=0.15, linewidth=0)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_title(f"{problem}: median best so far, IQR band ({study.runs} seeds)", fontsize=9)
            ax.set_xlabel("objective evaluations")
        axes[0][0].set_ylabel("best so far")
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(path, format="png", dpi=100)
    finally:
        plt.close(fig)


def _format(summary) -> str:
    cols = ["method", "problem", "runs", "median", "q25", "q75", "min", "success_rate", "median_nfev",
            "median_time_s"]
    s = summary[cols].rename(columns={"success_rate": f"solved(<{SOLVED:g})", "median_time_s": "time/run s"})
    return s.to_string(index=False, float_format=lambda v: f"{v:.4g}")


def _run(args) -> int:
    from ..benchmarks import rastrigin, rosenbrock
    from ..benchmarks.golf_rastrigin import check_output_dir
    from ..execution import execution_for
    from ..study import repeat, table_for_csv

    if args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    check_output_dir(args.output)
    methods, options = _methods()
    skipped = [label for label in DEMO_METHODS if label not in methods]
    if skipped:
        note(args, f"not installed, skipped: {', '.join(skipped)}")
    note(args, f"{len(methods)} methods x Rastrigin-{args.dim}, Rosenbrock-{args.dim} x "
         f"{args.runs} seeds, {args.max_evals} evaluations per run ({args.executor})")
    study = repeat(methods, [rastrigin(args.dim), rosenbrock(args.dim)], args.runs, seed=args.seed,
                   max_evals=args.max_evals, options=options, execution=execution_for(args.executor))
    summary = study.summary(threshold=SOLVED)
    paths = write_files_atomic(args.output, {
        "demo_runs.csv": lambda p: table_for_csv(study.table, study.param_names).to_csv(p, index=False),
        "demo_summary.csv": lambda p: summary.to_csv(p, index=False),
        "demo_convergence.png": lambda p: _plot(study, p, args.max_evals),
    })
    if args.json:
        print_json(args, {"summary": json.loads(summary.to_json(orient="records")), "skipped": skipped,
                          "output": [str(p) for p in paths]})
        return 0
    print(_format(summary))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
