"""The ``puttstat`` command line.

Each sub-command lives in a module of this package named in :data:`COMMAND_MODULES`, which
provides ``register(subparsers)``: it adds its parser and sets ``func(args) -> int``. The
parser, the error convention (user mistakes one line and exit code 2, an internal error one
line and exit code 1, ``--debug`` for the traceback), ``--version`` and the lazy per-command
import (``puttstat attribute`` imports only its own module) come from
:mod:`swarmfit.cli.framework`, shared by every tool of the project. Beside the commands:
:mod:`puttstat.cli.demo_run` (what ``puttstat demo`` runs) and :mod:`puttstat.cli.evaluation` (the script
``python -m puttstat.cli.evaluation``, the attribution model against baselines on synthetic strokes).
"""
from __future__ import annotations

import sys
from typing import Sequence

from swarmfit._version import distribution_version
from swarmfit.cli.framework import CommandLine, Parser

__all__ = ["COMMAND_MODULES", "FLAGS", "CLI", "build_parser", "main"]

#: sub-command modules, in the order ``puttstat --help`` lists them
COMMAND_MODULES = ("detect", "fit", "models", "study", "attribute", "report", "demo")

#: the library parameters its errors name -> the flag that sets them (beside the execution settings'):
#: ``puttstat fit --components 0`` says ``--components: expected an integer 1..4, got 0``
FLAGS = {"components": "--components", "max_components": "--max-components", "fps": "--fps",
         "px_per_cm": "--px-per-cm", "reference_px": "--reference-px", "reference_mm": "--reference-mm",
         "reference_px / reference_mm": "--reference-px / --reference-mm",
         "min_area": "--min-area", "min_rest_s": "--min-rest", "trial": "--trial"}

CLI = CommandLine(prog="puttstat", description="Golf putting: detection, stroke fits, optimiser and "
                  "model comparison, player signatures and attribution.",
                  package=__name__, modules=COMMAND_MODULES, version=distribution_version, flags=FLAGS)


def build_parser(only: str | None = None) -> Parser:
    """The ``puttstat`` parser, or (``only``) one with just that command module.

    Parameters
    ----------
    only : str, optional
        Register only this command module: running a command then imports only its module.

    Returns
    -------
    Parser
        The parser.

    Examples
    --------
    >>> build_parser("fit").parse_args(["fit", "a.csv"]).clouds
    ['a.csv']
    """
    return CLI.build_parser(only)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``puttstat`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name.

    Returns
    -------
    int
        0 on success, 2 for the user's mistakes, 1 for an internal error.

    Examples
    --------
    >>> main(["fit", "no-such-stroke.csv"])  # doctest: +SKIP
    2
    """
    return CLI.main(argv)


if __name__ == "__main__":
    sys.exit(main())
