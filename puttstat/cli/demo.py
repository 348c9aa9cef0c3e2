"""``puttstat demo``: the putting pipeline end to end on synthetic data, ending with the study's
report (see :mod:`puttstat.cli.demo_run`)."""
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


def register(subparsers) -> None:
    """Add ``demo`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "demo", help="the whole putting pipeline on synthetic data, ending with its report (make demo)",
        description="Write a synthetic six-player study (a few trials rendered as videos and detected), run "
                    "puttstat study on it, render, detect, fit and attribute a held-out recording, compare "
                    "optimisers and models on a few strokes, and write the study's report as DIR.html and "
                    "DIR.pdf. Prints one line per step and a short summary; every command's output is kept "
                    "in DIR/logs and its command line in DIR/commands.txt.",
        epilog=examples("puttstat demo -o demo-output/putting --trials 10",
                        "puttstat demo --quick -o demo-quick --json"))
    p.add_argument("-o", "--output", default="demo-output/putting", metavar="DIR")
    p.add_argument("--report", default=None, metavar="STEM",
                   help="the reports are STEM.html and STEM.pdf (default: DIR.html and DIR.pdf, beside DIR)")
    p.add_argument("--seed", type=int, default=0, help="seed of every step (default 0)")
    # the numbers of puttstat.cli.demo_run FULL, QUICK, which import pandas (tests/swarmfit/test_startup.py compares)
    p.add_argument("--trials", type=positive_int, default=None,
                   help="trials per player (default 30, 8 with --quick; at least 4)")
    p.add_argument("--quick", action="store_true",
                   help="the same steps with less data (under a minute): fewer trials and videos, no "
                        "posteriors for the study's trial fits, a smaller optimiser comparison")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (the folder, the reports, the summary rows and the files "
                        "written); the steps' transcript goes to stderr instead of stdout")
    p.set_defaults(func=run)
    declare_paths(p, folders=["output"])


def run(args) -> int:
    """Run the demo into ``args.output``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat demo``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    require(["sklearn", "jinja2", "typst"], 'puttstat demo')
    from .demo_run import run_demo  # lazy: the demo imports pandas; --help stays fast

    if args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    check_writable(args.output)
    stem = Path(args.report) if args.report else Path(args.output)
    for suffix in (".html", ".pdf"):
        check_writable(stem.with_name(stem.name + suffix), folder=False)
    demo = dict(seed=args.seed, n_trials=args.trials, quick=args.quick, report=stem, force=args.force)
    if args.json:           # stdout keeps only the JSON: the transcript on stderr (dropped with --quiet)
        target = io.StringIO() if is_quiet(args) else sys.stderr
        with contextlib.redirect_stdout(target):
            res = run_demo(args.output, **demo)
    else:
        res = run_demo(args.output, **demo)
    if args.json:
        files = sorted(str(p.relative_to(res.folder)) for p in res.folder.rglob("*") if p.is_file())
        print_json(args, {"output": str(res.folder), "reports": [str(res.html), str(res.pdf)], "seed": args.seed,
                          "quick": bool(args.quick), "summary": dict(res.rows), "files": files})
    return 0
