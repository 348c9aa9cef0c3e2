"""``puttstat report MODEL_DIR -o REPORT.html|REPORT.pdf``: the document of a saved study.

Builds the report of a folder written by ``puttstat study`` (and, when saved there,
``compare_optimisers.json`` and ``compare_models.json``) without refitting anything
(:mod:`puttstat.report`); the format follows the extension of ``-o``: one
self-contained HTML file or a PDF. The file is written atomically.
"""
from __future__ import annotations

import argparse
import time

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.cli.vocabulary import print_json
from swarmfit.errors import UserInputError
from swarmfit.extras import require
from swarmfit.io import check_writable

#: the defaults of puttstat.report_summary.CRITERIA, written out (that module imports numpy and
#: the reports package: --help stays fast; tests/puttstat/test_cli_report.py compares them)
_TOLERANCE_HELP = ("attribution: held-out accuracy >= 0.9; unknown: flagged rate of held-out players >= 0.5; "
                   "fits: median MSE (cm²) <= 1; posterior: share of converged chains >= 0.9; optimisers: "
                   "success rate of the study's method >= 0.9; models: share of strokes choosing the study's "
                   "K >= 0.5")


def register(subparsers) -> None:
    """Add ``report`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "report", help="HTML or PDF report of a saved study (fits, outliers, Table 2, attribution)",
        description="Build the report of a study folder written by 'puttstat study'. Page 1 is a summary: each "
                    "part's result, its uncertainty, its comparison and a pass/fail verdict against a tolerance "
                    "(--tolerance). Then attribution evaluation, unknown players, signatures (Table 2), "
                    "posterior diagnostics, optimiser and model comparisons when saved, data, trial fits with "
                    "posterior bands, outlier ellipses, average trajectories, every trial and the run metadata "
                    "(appendices). Nothing is refitted. The format follows the extension of -o.",
        epilog=examples("puttstat report model -o putting.html", "puttstat report model -o putting.pdf --json",
                        "puttstat report model -o putting.pdf --tolerance attribution=0.95 --tolerance fits=0.8",
                        note="The report is the file written; --json prints a one-line summary of it "
                             "(path, format, sections, seconds)."))
    p.add_argument("model_dir", metavar="MODEL_DIR", help="folder written by puttstat study")
    p.add_argument("-o", "--output", metavar="REPORT", required=True, help="REPORT.html or REPORT.pdf")
    p.add_argument("--trial", metavar="PLAYER/TRIAL", default=None,
                   help="trial of the corner plot (default: the one with the largest autocorrelation time)")
    p.add_argument("--tolerance", action="append", default=[], metavar="PART=VALUE",
                   help="tolerance of a part of the summary (repeatable; defaults: " + _TOLERANCE_HELP + ")")
    p.add_argument("--json", action="store_true", help="print a one-line JSON summary of the report written")
    p.set_defaults(func=run)
    declare_paths(p, inputs=["model_dir"], files=["output"])


def run(args: argparse.Namespace) -> int:
    """Run ``puttstat report`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat report``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    require(["jinja2", "typst"], 'puttstat report')
    from pathlib import Path

    from reports import FORMATS, write_report
    from reports.summary import parse_tolerances

    from ..report import build_report  # lazy: it imports pandas and matplotlib; --help stays fast
    from ..report_summary import CRITERIA

    suffix = Path(args.output).suffix.lower()
    if suffix not in FORMATS:
        raise UserInputError(f"-o {args.output}: the report must end in .html or .pdf")
    try:
        tolerances = parse_tolerances(args.tolerance, CRITERIA)
    except ValueError as exc:
        raise UserInputError("--" + str(exc)) from None
    check_writable(args.output, folder=False)
    t0 = time.perf_counter()
    doc = build_report(args.model_dir, trial=args.trial, tolerances=tolerances)
    out = write_report(doc, args.output)
    if args.json:
        print_json(args, {"output": str(out), "format": FORMATS[suffix], "sections": [s.title for s in doc.sections],
                          "build_time_s": time.perf_counter() - t0})
        return 0
    print(f"report written to {out} ({len(doc.sections)} sections, "
          f"{time.perf_counter() - t0:.1f} s)")
    return 0
