"""The ``swarmfit`` command line: ``methods``, ``demo``, ``bench``.

Each sub-command lives in a module of this package named in :data:`COMMAND_MODULES`, which
provides ``register(subparsers)`` setting ``func(args) -> int``. The parser, the error
convention (exit codes 2 and 1, ``--debug``), ``--version`` and the lazy per-command import
are those of every tool of the project: :mod:`swarmfit.cli.framework`; the options of the commands
that run units (``--executor``, ``--workers``, ``--scheduler``, ``--force``), read back as one
:class:`swarmfit.execution.Execution`, are :mod:`swarmfit.cli.execution_options`; the vocabulary
every command shares (list options, deprecated aliases, refused flags, ``-`` for stdin and stdout,
shell completion) is :mod:`swarmfit.cli.vocabulary`.
"""
from __future__ import annotations

import sys
from typing import Sequence

from swarmfit._version import distribution_version

from .framework import CommandLine, Parser

__all__ = ["COMMAND_MODULES", "CLI", "build_parser", "main"]

#: sub-command modules, in the order ``swarmfit --help`` lists them
COMMAND_MODULES = ("methods", "demo", "bench")

CLI = CommandLine(prog="swarmfit", description="Swarm and classical optimisers, repeated-run studies.",
                  package=__name__, modules=COMMAND_MODULES, version=distribution_version)


def build_parser(only: str | None = None) -> Parser:
    """The ``swarmfit`` parser (see :meth:`CommandLine.build_parser`).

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
    >>> build_parser().parse_args(["methods"]).command
    'methods'
    """
    return CLI.build_parser(only)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``swarmfit`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code.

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
    >>> main(["methods"])  # doctest: +ELLIPSIS
    random
    pso
    ...
    cma:<ALGORITHM>
    0
    """
    return CLI.main(argv)


if __name__ == "__main__":
    sys.exit(main())
