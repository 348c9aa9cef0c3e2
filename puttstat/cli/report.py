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


def register(subparsers) -> None:
    """Add ``report`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "report", help="HTML or PDF report of a saved study (fits, outliers, Table 2, attribution)",
        description="Build the report of a study folder written by 'puttstat study': data, trial fits with "
                    "posterior bands, optimiser and model comparisons when saved, outlier ellipses, average "
                    "trajectories, signatures (Table 2), posterior diagnostics, attribution evaluation and "
                    "run metadata. Nothing is refitted. The format follows the extension of -o.",
        epilog=examples("puttstat report model -o putting.html", "puttstat report model -o putting.pdf --json",
                        note="The report is the file written; --json prints a one-line summary of it "
                             "(path, format, sections, seconds)."))
    p.add_argument("model_dir", metavar="MODEL_DIR", help="folder written by puttstat study")
    p.add_argument("-o", "--output", metavar="REPORT", required=True, help="REPORT.html or REPORT.pdf")
    p.add_argument("--trial", metavar="PLAYER/TRIAL", default=None,
                   help="trial of the corner plot (default: the one with the largest autocorrelation time)")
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

    from ..report import build_report  # lazy: it imports pandas and matplotlib; --help stays fast

    suffix = Path(args.output).suffix.lower()
    if suffix not in FORMATS:
        raise UserInputError(f"-o {args.output}: the report must end in .html or .pdf")
    check_writable(args.output, folder=False)
    t0 = time.perf_counter()
    doc = build_report(args.model_dir, trial=args.trial)
    out = write_report(doc, args.output)
    if args.json:
        print_json(args, {"output": str(out), "format": FORMATS[suffix], "sections": [s.title for s in doc.sections],
                          "time_s": time.perf_counter() - t0})
        return 0
    print(f"report written to {out} ({len(doc.sections)} sections, "
          f"{time.perf_counter() - t0:.1f} s)")
    return 0
