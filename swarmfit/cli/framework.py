"""The command-line framework shared by ``swarmfit``, ``puttstat`` and ``microcal``.

A tool is a :class:`CommandLine`: a program name, a package whose modules each add one or
more sub-commands (``register(subparsers)``, setting ``func(args) -> int``) and the list of
those modules. Every tool then behaves the same way:

- usage mistakes are one line on stderr and exit code 2 (:class:`Parser`);
- user mistakes raised by a command (:class:`swarmfit.errors.UserInputError`, a missing
  file) are one line and exit code 2, anything else is ``PROG: internal error: MESSAGE;
  rerun with --debug for the traceback`` and exit code 1 (:func:`swarmfit.cli.run.run_cli`);
- ``--debug`` (before or after the command) prints the traceback, ``--version`` the version;
- every command gets ``-q/--quiet`` (nothing on stderr but errors: no progress, no notes, no
  warnings) and ``-v/--verbose`` (more detail: commands add theirs, and the framework ends
  with the command's wall time on stderr), added once here (:func:`add_verbosity_options`)
  to each command's parser that does not define them itself; commands print their chatter
  through :func:`note` and :func:`detail`, which honour them;
- ``--help`` ends with the command's runnable examples (:func:`examples` builds the epilog,
  kept verbatim, one command per line);
- running a command imports only the module that registers it when the command is named
  like its module or its first word is (``focus-stack`` in ``focus``): a fast start for
  ``puttstat attribute``; ``--help`` imports them all, which stays cheap because a command
  module imports the library (numpy, pandas, scipy) only inside the function that runs it
  (``tests/swarmfit/test_startup.py``), and ``PROG --version`` imports none;
- a listed module that does not exist (yet) is skipped;
- one vocabulary (:mod:`swarmfit.cli.vocabulary`): a deprecated option name warns once on stderr
  (``PROG: warning: --old is deprecated: use --new``), ``-`` is stdin or stdout where a command
  declares it (``declare_paths(stdio=...)``) and refused elsewhere, and ``PROG --print-completion
  bash|zsh`` prints a completion script.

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
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, NoReturn, Sequence

from ..errors import UserInputError
from ..io import check_writable
from ..outputs import check_apart, claim_folder
from ..signals import stop_signals_as_interrupt
from .run import report_internal_error, report_interrupt, run_cli
from .vocabulary import STDIO, add_completion_option, deprecated_flags, stdio_files

__all__ = ["Parser", "CommandLine", "EXECUTION_FLAGS", "positive_int",
           "examples", "add_verbosity_options", "note", "detail",
           "is_quiet", "is_verbose", "leaf_parsers", "PathRoles", "declare_paths", "guard_paths", "add_force_option"]


#: the flags of the execution settings (:class:`swarmfit.execution.Execution`), the same in every
#: tool: a library error naming one of these parameters names the flag on the command line
EXECUTION_FLAGS = {"executor": "--executor", "scheduler": "--scheduler", "workers": "--workers", "force": "--force"}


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

    def format_help(self) -> str:
        """The help, with the epilog (the examples) kept line by line instead of re-wrapped.

        Returns
        -------
        str
            Usage, description, options, then the epilog verbatim.
        """
        epilog, self.epilog = self.epilog, None
        try:
            text = super().format_help()
        finally:
            self.epilog = epilog
        if epilog:
            text = text.rstrip("\n") + "\n\n" + epilog.strip("\n") + "\n"
        return text


def examples(*commands: str, note: str | None = None) -> str:
    """The epilog of a command's ``--help``: ``Example:`` (or ``Examples:``) and one runnable
    command per line, then an optional note.

    Parameters
    ----------
    *commands : str
        Complete command lines, program name first.
    note : str, optional
        A sentence after the examples (for example why a command has no ``--json``).

    Returns
    -------
    str
        The epilog, for ``add_parser(..., epilog=...)``.

    Examples
    --------
    >>> print(examples("swarmfit methods", "swarmfit methods --json"))
    Examples:
      swarmfit methods
      swarmfit methods --json
    """
    head = "Example:" if len(commands) == 1 else "Examples:"
    text = "\n".join([head, *(f"  {c}" for c in commands)])
    return f"{text}\n\n{note}" if note else text


def leaf_parsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Every command parser below ``parser`` (those without sub-commands), by command path.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A tool's parser.

    Returns
    -------
    dict
        ``"bench rastrigin"`` -> its parser, in the order ``--help`` lists them.

    Examples
    --------
    >>> cli = CommandLine("swarmfit", "Optimisers.", "swarmfit.cli", ("methods",), "0.1.0")
    >>> list(leaf_parsers(cli.build_parser()))
    ['methods']
    """
    found: dict[str, argparse.ArgumentParser] = {}
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for action in subs:
        for name, child in action.choices.items():
            below = leaf_parsers(child)
            found.update({f"{name} {k}": v for k, v in below.items()} if below else {name: child})
    return found


def add_verbosity_options(parser: argparse.ArgumentParser) -> None:
    """Add ``-q/--quiet`` and ``-v/--verbose`` to a command's parser (those of its option
    strings it does not define itself).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        One command's parser.

    Examples
    --------
    >>> p = Parser(prog="tool")
    >>> add_verbosity_options(p)
    >>> p.parse_args(["-q"]).quiet, p.parse_args(["--verbose"]).verbose
    (True, True)
    """
    own = parser._option_string_actions
    for strings, dest, text in ((("-q", "--quiet"), "quiet", "nothing on stderr but errors: no progress, "
                                 "no notes, no warnings"),
                                (("-v", "--verbose"), "verbose", "more detail on stderr (steps, timings)")):
        if strings[1] in own:
            continue
        parser.add_argument(*(s for s in strings if s not in own), dest=dest, action="store_true", help=text)


def is_quiet(args: argparse.Namespace) -> bool:
    """``--quiet`` was given (False for a namespace without it).

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_quiet(argparse.Namespace(quiet=True)), is_quiet(argparse.Namespace())
    (True, False)
    """
    return bool(getattr(args, "quiet", False))


def is_verbose(args: argparse.Namespace) -> bool:
    """``--verbose`` was given and ``--quiet`` was not.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_verbose(argparse.Namespace(verbose=True, quiet=False))
    True
    """
    return bool(getattr(args, "verbose", False)) and not is_quiet(args)


def note(args: argparse.Namespace, message: str, prog: str | None = None) -> None:
    """A note for the user on stderr (``PROG: note: MESSAGE``), unless ``--quiet``.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments.
    message : str
        One line.
    prog : str, optional
        Prefix (default the program name of ``args.command_line``).

    Examples
    --------
    >>> note(argparse.Namespace(quiet=True), "not shown")
    """
    if not is_quiet(args):
        print(f"{prog or _prog(args)}: note: {message}", file=sys.stderr, flush=True)


def detail(args: argparse.Namespace, message: str, prog: str | None = None) -> None:
    """A detail on stderr (``PROG: MESSAGE``), only with ``--verbose``.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments.
    message : str
        One line.
    prog : str, optional
        Prefix (default the program name of ``args.command_line``).

    Examples
    --------
    >>> detail(argparse.Namespace(verbose=False), "not shown")
    """
    if is_verbose(args):
        print(f"{prog or _prog(args)}: {message}", file=sys.stderr, flush=True)


def _prog(args: argparse.Namespace) -> str:
    line = getattr(args, "command_line", None) or ["?"]
    return " ".join(line[:2]) if len(line) > 1 else line[0]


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
class PathRoles:
    """Which of a command's arguments are paths it reads, files it writes and folders it writes.

    Attributes
    ----------
    inputs : tuple of str
        Argument names (``dest``) holding input files or folders (a path or a list of them).
    files : tuple of str
        Argument names holding output files.
    folders : tuple of str
        Argument names holding output folders.
    either : tuple of str
        Argument names holding an output that is a file or a folder, depending on other options.
    stdio : tuple of (str, str)
        Argument names (of ``inputs`` or ``files``) where ``-`` means stdin or stdout, each with
        the suffix of its file format (``("output", ".json")``).
    labels : tuple of (str, str)
        Argument name -> how an error names it (its flag, or its metavar for a positional).
    """

    inputs: tuple[str, ...] = ()
    files: tuple[str, ...] = ()
    folders: tuple[str, ...] = ()
    either: tuple[str, ...] = ()
    stdio: tuple[tuple[str, str], ...] = ()
    labels: tuple[tuple[str, str], ...] = ()

    def label(self, name: str) -> str:
        """How an error names an argument.

        Parameters
        ----------
        name : str
            The argument's ``dest``.

        Returns
        -------
        str
            Its flag (``--output``), a positional's metavar, else ``name``.
        """
        return dict(self.labels).get(name, name)


def declare_paths(parser: argparse.ArgumentParser, *, inputs: Sequence[str] = (), files: Sequence[str] = (),
                  folders: Sequence[str] = (), either: Sequence[str] = (),
                  stdio: Mapping[str, str] | None = None) -> PathRoles:
    """Tell the framework which arguments of a command are inputs and outputs.

    Before the command runs, :func:`guard_paths` refuses an output equal to an input, inside an
    input folder or containing an input, an output file name ending with ``/``, and an existing
    output folder holding files this toolkit did not write (unless ``--force``), and ``-`` for an
    argument not in ``stdio``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    inputs, files, folders, either : sequence of str
        Argument names (``dest``) of the inputs, the output files, the output folders and the
        outputs that are a file or a folder.
    stdio : Mapping[str, str], optional
        The inputs and output files where ``-`` means stdin or stdout, each with the suffix its
        format needs (``{"output": ".json"}``): :func:`swarmfit.cli.vocabulary.stdio_files`.

    Returns
    -------
    PathRoles
        What was declared (also the parser's default ``path_roles``).

    Examples
    --------
    >>> p = Parser(prog="tool")
    >>> _ = p.add_argument("data"); _ = p.add_argument("-o", "--output")
    >>> declare_paths(p, inputs=["data"], folders=["output"]).folders
    ('output',)
    """
    stdio = dict(stdio or {})
    if set(stdio) - set(inputs) - set(files):
        raise ValueError(f"stdio names {sorted(set(stdio) - set(inputs) - set(files))}: not an input or output file")
    labels = {a.dest: a.option_strings[-1] if a.option_strings else a.metavar if isinstance(a.metavar, str)
              else a.dest for a in parser._actions}
    for action in parser._actions:         # --help says where '-' is stdin or stdout
        if action.dest in stdio and action.help != argparse.SUPPRESS:
            where = "stdin" if action.dest in inputs else "stdout"
            action.help = f"{action.help}; - for {where}" if action.help else f"- for {where}"
    roles = PathRoles(tuple(inputs), tuple(files), tuple(folders), tuple(either), tuple(stdio.items()),
                      tuple(labels.items()))
    parser.set_defaults(path_roles=roles)
    return roles


def add_force_option(parser: argparse.ArgumentParser) -> None:
    """``--force`` for a command that writes an output folder (:func:`declare_paths`) and has
    none of its own: write into a folder holding files this toolkit did not write.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A command's parser.

    Examples
    --------
    >>> p = Parser(prog="tool"); _ = p.add_argument("-o", "--output")
    >>> _ = declare_paths(p, folders=["output"]); add_force_option(p)
    >>> p.parse_args(["-o", "out", "--force"]).force
    True
    """
    roles = parser.get_default("path_roles")
    if roles is None or not (roles.folders or roles.either):
        return
    if any(a.dest == "force" for a in parser._actions):
        return
    parser.add_argument("--force", action="store_true",
                        help="write into an output folder holding files this toolkit did not write (they are "
                             "kept: only its own files are ever replaced)")


def _paths(args: argparse.Namespace, names: Sequence[str]) -> list:
    out: list = []
    for name in names:
        value = getattr(args, name, None)
        values = value if isinstance(value, (list, tuple)) else [value]
        out += [v for v in values if v is not None and str(v) not in ("", "-")]
    return out


def guard_paths(args: argparse.Namespace) -> None:
    """Check a command's declared paths (:func:`declare_paths`) before it does any work.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``path_roles`` from :func:`declare_paths`; ``force`` if the
        command has ``--force``).

    Raises
    ------
    swarmfit.errors.UserInputError
        An output equal to, inside or containing an input; an output file name ending with
        ``/``; an output folder holding files this toolkit did not write, without ``--force``.

    Examples
    --------
    >>> import argparse
    >>> args = argparse.Namespace(data="study", output="study/model", path_roles=PathRoles(("data",), (), ("output",)))
    >>> guard_paths(args)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: study/model: output inside the input folder study; choose an output outside it
    """
    roles = getattr(args, "path_roles", None)
    if roles is None:
        return
    _check_stdio(args, roles)
    files, folders, either = _paths(args, roles.files), _paths(args, roles.folders), _paths(args, roles.either)
    check_apart(files + folders + either, _paths(args, roles.inputs))
    for name in files:
        check_writable(name, folder=False)
    for name in folders + either:
        if Path(name).is_dir():
            claim_folder(name, force=bool(getattr(args, "force", False)))


def _check_stdio(args: argparse.Namespace, roles: PathRoles) -> None:
    """``-`` only where declared, and stdin read by one argument at most."""
    stdio, readers = dict(roles.stdio), []
    for name in (*roles.inputs, *roles.files, *roles.folders, *roles.either):
        value = getattr(args, name, None)
        count = value.count(STDIO) if isinstance(value, list) else int(value == STDIO)
        if not count:
            continue
        if name not in stdio:
            what = "stdout" if name not in roles.inputs else "stdin"
            raise UserInputError(f"{roles.label(name)}: '-' ({what}) is not supported here; give a file name")
        readers += [name] * (count if name in roles.inputs else 0)
    if len(readers) > 1:
        raise UserInputError(f"{roles.label(readers[-1])}: '-' (stdin) can be read once; give a file name")


def _run_command(args: argparse.Namespace) -> int | None:
    """Check the paths, then run the command, each ``-`` it declared replaced by a temporary file
    (:func:`~swarmfit.cli.vocabulary.stdio_files`: stdin copied in, stdout copied out on success)."""
    guard_paths(args)
    roles = getattr(args, "path_roles", None)
    if roles is None or not roles.stdio:
        return args.func(args)
    try:
        with stdio_files(args, dict(roles.stdio), roles.inputs, roles.files):
            code = args.func(args)
            if code:  # a failed command writes nothing on stdout
                raise _Failed(code)
    except _Failed as exc:
        return exc.code
    return code


class _Failed(Exception):
    """A command under :func:`stdio_files` that returned a non-zero exit code."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def _warn_deprecated(args: argparse.Namespace, prog: str) -> None:
    if is_quiet(args):
        return
    for old, new in deprecated_flags(args):
        print(f"{prog}: warning: {old} is deprecated: use {new}", file=sys.stderr, flush=True)


#: ``CommandLine.build_parser(only=...)`` naming no command module: the parser of ``PROG --version``
_NO_COMMANDS = ""


class _LazyVersion(argparse.Action):
    """``--version``: prints ``PROG VERSION`` and exits, the version computed only then."""

    def __init__(self, option_strings, version, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the program's version number and exit"):
        super().__init__(option_strings=option_strings, dest=dest, default=default, nargs=0, help=help)
        self.version = version

    def __call__(self, parser, namespace, values, option_string=None):
        version = self.version() if callable(self.version) else self.version
        print(f"{parser.prog} {version}")   # on stdout, as argparse's own version action
        parser.exit()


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
    version : str or callable
        What ``PROG --version`` prints after the name, or a function giving it (called only when
        ``--version`` is asked: :func:`swarmfit._version.distribution_version` reads metadata).
    flags : Mapping[str, str], optional
        The tool's one mapping from a library parameter to its flag (``{"trial": "--trial"}``),
        beside :data:`EXECUTION_FLAGS`: a library error about that parameter
        (:class:`swarmfit.errors.UserInputError` with ``parameter=``) names the flag instead.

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
    version: str | Callable[[], str]
    flags: Mapping[str, str] = field(default_factory=dict, hash=False)

    @property
    def all_flags(self) -> dict[str, str]:
        """:data:`EXECUTION_FLAGS` and the tool's own :attr:`flags` (which win)."""
        return {**EXECUTION_FLAGS, **self.flags}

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
        parser.add_argument("--version", action=_LazyVersion, version=self.version)
        add_completion_option(parser)
        sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
        for name in self.modules:
            if only is None or name == only:
                module = self._command_module(name)
                if module is not None:
                    module.register(sub)
        for command in leaf_parsers(parser).values():
            add_verbosity_options(command)
            add_force_option(command)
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
        """Only the module of the named command when it registers that command, none for
        ``PROG --version``, else all.

        A command's module is named like the command or like its first word
        (``focus-stack`` in ``focus``)."""
        command = next((a for a in argv if not a.startswith("-")), None)
        if command is None and "--version" in argv and not {"-h", "--help"} & set(argv):
            return self._build(only=_NO_COMMANDS)[0]  # the version string is all it needs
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
            0 on success, 2 for the user's mistakes, 1 for an internal error, 130 on Ctrl-C
            (143 on SIGTERM, 129 on SIGHUP).
        """
        argv = list(sys.argv[1:] if argv is None else argv)
        with stop_signals_as_interrupt() as stop:   # also while the command's modules import
            try:
                try:
                    args = self._parser_for(argv).parse_args(argv)
                except Exception as exc:  # a command module failed to import or register
                    return report_internal_error(exc, self.prog, "--debug" in argv)
                return self._run(args, argv)
            except KeyboardInterrupt as exc:   # outside the command's body (run_cli reports those)
                return report_interrupt(exc, self.prog, stop)

    def _run(self, args: argparse.Namespace, argv: list[str]) -> int:
        debug = getattr(args, "debug", False)
        args.command_line = [self.prog, *argv]  # what a command records with its results
        with _verbosity(args):
            _warn_deprecated(args, f"{self.prog} {args.command}")
            t0 = time.perf_counter()
            code = run_cli(lambda: _run_command(args), self.prog, debug=debug, flags=self.all_flags)
            detail(args, f"exit code {code} after {time.perf_counter() - t0:.2f} s",
                   prog=f"{self.prog} {args.command}")
        return code


class _verbosity:
    """``--quiet``: Python warnings and log records below ERROR are dropped for the command;
    ``--verbose``: INFO log records are shown. Both restored afterwards."""

    def __init__(self, args: argparse.Namespace):
        self.args = args

    def __enter__(self):
        import logging  # lazy: only a running command needs it; --help and --version start faster

        self.warnings = warnings.catch_warnings()
        self.warnings.__enter__()
        root = logging.getLogger()
        self.level = root.level
        if is_quiet(self.args):
            warnings.simplefilter("ignore")
            root.setLevel(logging.ERROR)
        elif is_verbose(self.args):
            root.setLevel(logging.INFO)
        return self

    def __exit__(self, *exc):
        import logging

        logging.getLogger().setLevel(self.level)
        self.warnings.__exit__(*exc)
        return False
