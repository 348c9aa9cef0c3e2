"""The ``microcal`` command line.

Each sub-command group lives in its own module of this package, which provides
``register(subparsers)``: it adds its parsers and sets ``func(args) -> int``.
Modules listed in :data:`COMMAND_MODULES` that do not exist (yet) are skipped.
User mistakes become one line on stderr and exit code 2 (:func:`swarmfit.io.run_cli`).
"""
from __future__ import annotations

import argparse
import importlib
import sys

from swarmfit.io import run_cli

#: sub-command modules, in the order ``microcal --help`` lists them
COMMAND_MODULES = ("focus", "colour", "match", "points", "distortion", "report")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse already exits 2; keep it to one line
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``microcal`` parser with every sub-command module that exists."""
    parser = _Parser(prog="microcal", description="Digital-microscope calibration after the PSO "
                     "microscope paper: height from focus, colour correction, template matching "
                     "and stitching, point-cloud registration, lens distortion.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``microcal`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    args = build_parser().parse_args(argv)
    return run_cli(lambda: args.func(args), "microcal")


if __name__ == "__main__":
    sys.exit(main())
