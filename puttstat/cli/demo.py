"""``puttstat demo``: the putting pipeline end to end on synthetic data (see :mod:`puttstat.demo`)."""
from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path

from swarmfit.cli.framework import examples, is_quiet, positive_int
from swarmfit.io import check_writable

from ..demo import QUICK_TRIALS, run_demo


def register(subparsers) -> None:
    """Add ``demo`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "demo", help="the whole putting pipeline on synthetic data (make demo)",
        description="Write a synthetic six-player study, run puttstat study on it, render and detect "
                    "a recording, fit its strokes with posteriors and attribute them.",
        epilog=examples("puttstat demo -o demo-output/putting --trials 10",
                        "puttstat demo --quick -o demo-quick --json"))
    p.add_argument("-o", "--output", default="demo-output/putting", metavar="DIR")
    p.add_argument("--seed", type=int, default=0, help="seed of every step (default 0)")
    p.add_argument("--trials", type=positive_int, default=None,
                   help=f"trials per player (default 30, {QUICK_TRIALS} with --quick)")
    p.add_argument("--quick", action="store_true",
                   help="a short demo (under a minute): the same steps with fewer trials and "
                        "no posteriors for the study's trial fits")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (the folder and the files written); the steps' "
                        "transcript goes to stderr instead of stdout")
    p.set_defaults(func=run)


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
    check_writable(args.output)
    if args.json:           # stdout keeps only the JSON: the transcript on stderr (dropped with --quiet)
        target = io.StringIO() if is_quiet(args) else sys.stderr
        with contextlib.redirect_stdout(target):
            out = run_demo(args.output, seed=args.seed, n_trials=args.trials, quick=args.quick)
    else:
        out = run_demo(args.output, seed=args.seed, n_trials=args.trials, quick=args.quick)
    if args.json:
        folder = Path(out)
        files = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
        print(json.dumps({"output": str(folder), "seed": args.seed, "quick": bool(args.quick),
                          "files": files}))
    return 0
