"""``microcal demo``: every calibration task on its synthetic or bundled case, ending with the
calibration report (see :mod:`microcal.cli.demo_run`)."""
from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

from swarmfit.cli.framework import declare_paths, examples, is_quiet, positive_int
from swarmfit.cli.vocabulary import print_json
from swarmfit.errors import UserInputError
from swarmfit.extras import require
from swarmfit.io import check_writable

__all__ = ["register", "run_demo_command"]


def register(subparsers) -> None:
    """Add ``demo`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser(
        "demo", help="every task on its synthetic or bundled case, ending with the report (make demo)",
        description="Write synthetic cases with known truth (focus stack and calibration table, the paper's "
                    "Table 4 template, tiles, point clouds, a dot-grid image and a ruler) and the paper's "
                    "Table 5 chart; run every task with our default method (saved in DIR/ours) and the "
                    "paper's PSO (DIR/paper) with repeated seeded runs; write the calibration report as "
                    "DIR.html and DIR.pdf. Prints one line per step and a summary against the truth; every "
                    "command's output is kept in DIR/logs and its command line in DIR/commands.txt.",
        epilog=examples("microcal demo -o demo-output/calibration",
                        "microcal demo --quick -o demo-quick-calibration --json"))
    p.add_argument("-o", "--output", default="demo-output/calibration", metavar="DIR")
    p.add_argument("--report", default=None, metavar="STEM",
                   help="the reports are STEM.html and STEM.pdf (default: DIR.html and DIR.pdf, beside DIR)")
    p.add_argument("--seed", type=int, default=0, help="seed of the cases and of every run (default 0)")
    # the numbers of microcal.cli.demo_run FULL, QUICK, which import pandas (tests/swarmfit/test_startup.py compares)
    p.add_argument("--runs", type=positive_int, default=None,
                   help="seeded runs per task and method (default 10, 3 with --quick)")
    p.add_argument("--quick", action="store_true",
                   help="the same tasks with smaller cases, fewer runs and shorter swarms (well under a minute)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (the folder, the reports and every command's result); the "
                        "steps' transcript goes to stderr instead of stdout")
    p.set_defaults(func=run_demo_command)
    declare_paths(p, folders=["output"])


def run_demo_command(args) -> int:
    """Run the demo into ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal demo``.

    Returns
    -------
    int
        0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    require(["jinja2", "typst"], 'microcal demo')
    from .demo_run import run_demo  # lazy: the demo imports pandas and scipy; --help stays fast

    if args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    check_writable(args.output)
    stem = Path(args.report) if args.report else Path(args.output)
    for suffix in (".html", ".pdf"):
        check_writable(stem.with_name(stem.name + suffix), folder=False)
    demo = dict(seed=args.seed, quick=args.quick, runs=args.runs, report=stem, force=args.force)
    if args.json:           # stdout keeps only the JSON: the transcript on stderr (dropped with --quiet)
        target = io.StringIO() if is_quiet(args) else sys.stderr
        with contextlib.redirect_stdout(target):
            res = run_demo(args.output, **demo)
        print_json(args, {"output": str(res.folder), "reports": [str(res.html), str(res.pdf)], "seed": args.seed,
                          "quick": bool(args.quick), "results": res.results})
    else:
        run_demo(args.output, **demo)
    return 0
