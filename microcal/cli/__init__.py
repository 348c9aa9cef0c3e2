"""The ``microcal`` command line.

Each sub-command group lives in its own module of this package named in
:data:`COMMAND_MODULES`, which provides ``register(subparsers)``: it adds its parsers and sets
``func(args) -> int``. Modules listed that do not exist (yet) are skipped. The parser, the
error convention (user mistakes one line and exit code 2, an internal error one line and exit
code 1, ``--debug`` for the traceback), ``--version`` and the lazy per-command import come from
:mod:`swarmfit.cli.framework`, shared by every tool of the project.
"""
from __future__ import annotations

import sys
from typing import Sequence

from swarmfit._version import distribution_version
from swarmfit.cli.framework import CommandLine, Parser

__all__ = ["COMMAND_MODULES", "FLAGS", "CLI", "build_parser", "main"]

#: sub-command modules, in the order ``microcal --help`` lists them
COMMAND_MODULES = ("focus", "colour", "match", "points", "distortion", "calibrate", "report", "demo")

#: the library parameters its errors name (``UserInputError(..., parameter=...)``) -> the flag that sets
#: them, beside the execution settings': ``microcal focus-fit --order 7`` says ``--order: expected 3, 4, 5
#: or auto, got '7'`` where :func:`microcal.focus.fit_focus` says ``order: ...``
FLAGS = {"method": "--method", "order": "--order", "step": "--step", "likelihood": "--likelihood",
         "focus_steps": "--focus-steps", "roi": "--roi", "measure": "--measure", "interpolation": "--interpolation",
         "window": "--window", "cycles": "--max-iter", "channel": "--channel", "grid": "--grid", "overlap": "--overlap",
         "encoding": "--encoding", "reference_encoding": "--reference-encoding", "outliers": "--outliers",
         "model": "--model", "pitch": "--pitch-px"}

CLI = CommandLine(prog="microcal", description="Digital-microscope calibration after the PSO "
                  "microscope paper: height from focus, colour correction, template matching "
                  "and stitching, point-cloud registration, lens distortion, camera calibration.",
                  package=__name__, modules=COMMAND_MODULES, version=distribution_version, flags=FLAGS)


def build_parser(only: str | None = None) -> Parser:
    """The ``microcal`` parser with every sub-command module that exists (or just ``only``).

    Parameters
    ----------
    only : str, optional
        Register only this command module.

    Returns
    -------
    Parser
        The parser.

    Examples
    --------
    >>> build_parser().prog
    'microcal'
    """
    return CLI.build_parser(only)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``microcal`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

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
    >>> main(["--version"])  # doctest: +SKIP
    microcal 0.1.0
    """
    return CLI.main(argv)


if __name__ == "__main__":
    sys.exit(main())
