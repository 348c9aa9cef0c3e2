"""``microcal report RESULTS_DIR [RESULTS_DIR...] -o REPORT.html|REPORT.pdf [--title T]``.

The calibration report (:mod:`microcal.report`) of results saved by the microcal commands'
``--save DIR``, as one self-contained HTML file or a PDF (format from the extension). Several
folders put the same task saved by different methods side by side. A missing or unreadable
results folder is one line naming it, exit code 2, nothing written.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.cli.vocabulary import print_json
from swarmfit.errors import UserInputError
from swarmfit.extras import require
from swarmfit.io import check_writable

__all__ = ["register", "run_report"]


#: the defaults of microcal.report_summary.CRITERIA, written out (that module imports pandas and the
#: reports package: --help stays fast; tests/microcal/test_cli_report.py compares them)
_TOLERANCE_HELP = ("focus-stack: peak distance from the stack's ends (images) >= 1; focus-map: median confidence "
                   ">= 0.25; focus-fit: rms residual (steps) <= 2; colour: mean CIEDE2000 <= 3; match: largest "
                   "distance of a run from the best (px) <= 1.5; stitch: placement residual (px) <= 1; "
                   "register-points: rms over inliers (px) <= 2; distortion: mean pixel error (px) <= 0.5; "
                   "measure: median 90% half-width (px) <= 1; calibrate: rms reprojection error (px) <= 0.5")


def register(subparsers) -> None:
    """Add ``report`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser("report", help="HTML or PDF calibration report of saved results",
                              description="Build the calibration report of results folders written by the "
                                          "microcal commands' --save DIR (no refitting). Page 1 is a summary: "
                                          "each saved result, how sure it is, the other methods' value and a "
                                          "pass/fail verdict against a tolerance (--tolerance). Then methods "
                                          "compared "
                                          "across repeated runs, colour swatches, the focus lookup curve, "
                                          "distortion residuals, ruler lengths, matching and registration "
                                          "accuracy; run metadata in an appendix.",
                              epilog=examples("microcal report results -o calibration.html",
                                              "microcal report results -o calibration.pdf --tolerance colour=2",
                                              "microcal report results -o calibration.pdf --json",
                                              note="The report is the file written; --json prints a one-line "
                                                   "summary of it (path, format, sections, figures, seconds)."))
    p.add_argument("results", nargs="+", metavar="RESULTS_DIR")
    p.add_argument("-o", "--output", required=True, metavar="REPORT.html|REPORT.pdf")
    p.add_argument("--title", default="Microscope calibration report")
    p.add_argument("--tolerance", action="append", default=[], metavar="TASK=VALUE",
                   help="tolerance of a task in the summary (repeatable; defaults: " + _TOLERANCE_HELP + ")")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run_report)
    declare_paths(p, inputs=["results"], files=["output"])


def run_report(args: argparse.Namespace) -> int:
    """``microcal report``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal report``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    require(["jinja2", "typst"], 'microcal report')
    from reports import FORMATS, Figure, write_report  # lazy: the report and its renderers import numpy,
    from reports.summary import parse_tolerances

    from ..report import build_report  # pandas, matplotlib and jinja2; --help stays fast
    from ..report_summary import CRITERIA

    output = Path(args.output)
    if output.suffix.lower() not in FORMATS:
        raise UserInputError(f"{output}: report must end in .html or .pdf")
    try:
        tolerances = parse_tolerances(args.tolerance, CRITERIA)
    except ValueError as exc:
        raise UserInputError("--" + str(exc)) from None
    check_writable(output)
    t0 = time.perf_counter()
    doc = build_report(args.results, title=args.title, tolerances=tolerances)
    write_report(doc, output)
    sections = [s.title for s in doc.sections]
    out = {"output": str(output), "format": FORMATS[output.suffix.lower()], "sections": sections,
           "figures": doc.count(Figure), "build_time_s": time.perf_counter() - t0}
    if args.json:
        print_json(args, out)
    else:
        print(f"wrote {output} ({out['format']}, {len(sections)} sections, {out['figures']} figures, "
              f"{out['build_time_s']:.1f} s)")
    return 0
