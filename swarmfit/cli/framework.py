"""The command-line framework shared by ``swarmfit``, ``puttstat`` and ``microcal``.

A tool is a :class:`CommandLine`: a program name, a package whose modules each add one or
more sub-commands (``register(subparsers)``, setting ``func(args) -> int``) and the list of
those modules. Every tool then behaves the same way:

- usage mistakes are one line on stderr and exit code 2 (:class:`Parser`);
- user mistakes raised by a command (:class:`swarmfit.errors.UserInputError`, a missing
  file) are one line and exit code 2, anything else is ``PROG: internal error: MESSAGE;
  rerun with --debug for the traceback`` and exit code 1 (:func:`swarmfit.io.run_cli`);
- ``--debug`` (before or after the command) prints the traceback, ``--version`` the version;
- running a command imports only the module that registers it when the command is named
  like its module or its first word is (``focus-stack`` in ``focus``): a fast start for
  ``puttstat attribute``; ``--help`` imports them all;
- a listed module that does not exist (yet) is skipped.

Examples
--------
>>> cli = CommandLine("swarmfit", "Optimisers.", "swarmfit.cli", ("methods",), "0.1.0")
>>> cli.build_parser().parse_args(["--debug", "methods"]).debug
True
"""
from __future__ import annotations

import argparse
import importlib
import sys
from dataclasses import dataclass
from typing import NoReturn, Sequence

from ..io import report_internal_error, run_cli

__all__ = ["Parser", "CommandLine", "positive_int"]


class Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` for every command: usage errors are one line,
    exit code 2, and ``--debug`` is accepted at every level.

    ``--debug`` defaults to *suppressed*, so a sub-command's parser leaves the value that the
    top-level parser set; :meth:`CommandLine.main` reads ``getattr(args, "debug", False)``.

    Parameters
    ----------
    *args, **kwargs
        As for :class:`argparse.ArgumentParser`.

    Examples
    --------
    >>> p = Parser(prog="tool")
    >>> _ = p.add_argument("--n", type=int)
    >>> p.parse_args(["--n", "3", "--debug"])
    Namespace(n=3, debug=True)
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                          help="on an internal error, print the traceback")

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE`` as one line and exit with code 2.

        Parameters
        ----------
        message : str
            What is wrong with the command line.
        """
        self.exit(2, f"{self.prog}: error: {message}\n")


def positive_int(text: str) -> int:
    """An argparse ``type``: a positive integer, else a one-line usage error.

    Parameters
    ----------
    text : str
        The argument as typed.

    Returns
    -------
    int
        The value, at least 1.

    Examples
    --------
    >>> positive_int("3")
    3
    >>> positive_int("0")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a positive integer, got '0'
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


@dataclass(frozen=True)
class CommandLine:
    """One command-line tool: its name, description, command modules and version.

    Parameters
    ----------
    prog : str
        Program name (``puttstat``), the prefix of every error line.
    description : str
        What ``PROG --help`` says first.
    package : str
        Package holding the command modules (``puttstat.cli``).
    modules : sequence of str
        Command modules in the order ``--help`` lists their commands; missing ones are skipped.
    version : str
        What ``PROG --version`` prints after the name.

    Examples
    --------
    >>> cli = CommandLine("swarmfit", "Optimisers.", "swarmfit.cli", ("methods", "nonexistent"), "0.1.0")
    >>> cli.main(["methods"])  # doctest: +ELLIPSIS
    random
    ...
    0
    """

    prog: str
    description: str
    package: str
    modules: Sequence[str]
    version: str

    def build_parser(self, only: str | None = None) -> Parser:
        """The full parser, or (``only``, a module name) one with just that module's commands.

        Parameters
        ----------
        only : str, optional
            Import and register only this command module.

        Returns
        -------
        Parser
            The parser; ``parse_args`` gives ``args.func``.

        Examples
        --------
        >>> cli = CommandLine("swarmfit", "Optimisers.", "swarmfit.cli", ("methods",), "0.1.0")
        >>> cli.build_parser().parse_args(["methods"]).command
        'methods'
        """
        return self._build(only)[0]

    def _build(self, only: str | None) -> tuple[Parser, set[str]]:
        parser = Parser(prog=self.prog, description=self.description)
        parser.add_argument("--version", action="version", version=f"{self.prog} {self.version}")
        sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
        for name in self.modules:
            if only is None or name == only:
                module = self._command_module(name)
                if module is not None:
                    module.register(sub)
        return parser, set(sub.choices)

    def _command_module(self, name: str):
        full = f"{self.package}.{name}"
        try:
            return importlib.import_module(full)
        except ModuleNotFoundError as exc:
            if exc.name != full:  # the module exists but something it imports does not
                raise
            return None

    def _parser_for(self, argv: list[str]) -> Parser:
        """Only the module of the named command when it registers that command, else all.

        A command's module is named like the command or like its first word
        (``focus-stack`` in ``focus``)."""
        command = next((a for a in argv if not a.startswith("-")), None)
        if command is not None:
            for name in dict.fromkeys((command, command.partition("-")[0])):
                if name in self.modules:
                    parser, commands = self._build(only=name)
                    if command in commands:
                        return parser
        return self._build(None)[0]

    def main(self, argv: Sequence[str] | None = None) -> int:
        """Parse ``argv`` (default ``sys.argv[1:]``), run the command, return the exit code.

        The command sees the whole command line as ``args.command_line`` (the program
        name, then ``argv``), to record with what it saves.

        Parameters
        ----------
        argv : sequence of str, optional
            The arguments after the program name.

        Returns
        -------
        int
            0 on success, 2 for the user's mistakes, 1 for an internal error, 130 on Ctrl-C.
        """
        argv = list(sys.argv[1:] if argv is None else argv)
        try:
            args = self._parser_for(argv).parse_args(argv)
        except Exception as exc:  # a command module failed to import or register
            return report_internal_error(exc, self.prog, "--debug" in argv)
        debug = getattr(args, "debug", False)
        args.command_line = [self.prog, *argv]  # what a command records with its results
        return run_cli(lambda: args.func(args), self.prog, debug=debug)
