"""One command-line vocabulary for ``swarmfit``, ``puttstat`` and ``microcal`` (issue 25 item 5).

- lists (:func:`add_list_option`): ``--methods pso cma`` and ``--methods pso,cma`` are the same;
- one name per concept: an old name stays as a hidden alias that warns once
  (:func:`add_deprecated_alias`; the framework prints ``PROG: warning: --old is deprecated: use
  --new`` on stderr, none with ``--quiet``);
- no option that does nothing: a flag that used to be "accepted for uniformity" is refused in
  one line with exit code 2 (:func:`refuse_options`);
- ``-`` is standard input for an input file and standard output for an output file, where the
  command declares it (``declare_paths(..., stdio={"output": ".json"})``): :func:`stdio_files`
  stands a temporary file in for ``-`` while the command runs, then copies it to standard output
  (the command's own printing goes to stderr meanwhile); anywhere else ``-`` is refused;
- shell completion (:func:`add_completion_option`): ``PROG --print-completion bash|zsh``;
- :data:`SEED_DEFAULT`: ``--seed`` defaults to 0 on every command;
- :func:`add_report_option`: ``--report`` on every command that fits one thing with
  uncertainties or a posterior prints :func:`swarmfit.fit_report.fit_report`'s text
  (:func:`check_report` refuses it beside ``--json``);
- :func:`print_json`: every ``--json`` object starts with ``schema_version``
  (:data:`swarmfit.io.JSON_SCHEMA_VERSION`) and carries the ``seed`` of a command that takes one.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser()
>>> _ = add_list_option(p, "--methods", help="methods")
>>> p.parse_args(["--methods", "pso,cma", "nelder-mead"]).methods
['pso', 'cma', 'nelder-mead']
"""
from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterator, Mapping

from ..errors import UserInputError
from ..io import JSON_SCHEMA_VERSION, json_document

__all__ = ["SEED_DEFAULT", "STDIO", "JSON_SCHEMA_VERSION", "COMPLETION_SHELLS", "json_document", "print_json",
           "ListAction", "split_list", "one_of", "add_list_option", "add_deprecated_alias", "deprecated_flags",
           "refuse_options", "stdio_files", "shown_path", "written_to", "add_completion_option",
           "add_report_option", "check_report"]

#: the default of ``--seed`` on every command: the same command gives the same numbers
SEED_DEFAULT = 0

#: the path that means standard input (an input) or standard output (an output)
STDIO = "-"

#: the shells ``--print-completion`` writes a script for
COMPLETION_SHELLS = ("bash", "zsh")

#: where :func:`add_deprecated_alias`'s action records the old names used (``args.<this>``)
_DEPRECATED = "deprecated_flags"


def split_list(values: str | list[str], item: Callable[[str], object] = str) -> list:
    """The items of a list option: each word split at commas, empty pieces dropped.

    Parameters
    ----------
    values : str or list of str
        The words as typed (``["pso,cma", "nelder-mead"]``).
    item : callable
        Converts one piece; a list it returns is spliced in (``1-3`` -> ``[1, 2, 3]``).

    Returns
    -------
    list
        The items, in order.

    Examples
    --------
    >>> split_list(["pso,cma", "nelder-mead"])
    ['pso', 'cma', 'nelder-mead']
    >>> split_list("1, 2,8", item=int)
    [1, 2, 8]
    """
    words = [values] if isinstance(values, str) else list(values)
    out: list = []
    for word in words:
        for piece in str(word).split(","):
            piece = piece.strip()
            if piece:
                value = item(piece)
                out += value if isinstance(value, list) else [value]
    return out


def one_of(choices) -> Callable[[str], str]:
    """An ``item`` for :func:`add_list_option` that accepts only ``choices``.

    Parameters
    ----------
    choices : sequence of str
        The allowed items.

    Returns
    -------
    callable
        ``item(text) -> text``, raising :class:`argparse.ArgumentTypeError` for anything else.

    Examples
    --------
    >>> one_of(("aspect", "k3"))("k3")
    'k3'
    """
    allowed = tuple(choices)

    def item(text: str) -> str:
        if text not in allowed:
            raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from {', '.join(allowed)})")
        return text

    return item


class ListAction(argparse.Action):
    """An argparse action for a list option: one or more words, each split at commas.

    Use with ``nargs="+"`` (what :func:`add_list_option` sets up); ``item`` converts each piece
    and a :class:`ValueError` or :class:`argparse.ArgumentTypeError` it raises is a usage error.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> _ = p.add_argument("--dims", nargs="+", action=ListAction, item=int)
    >>> p.parse_args(["--dims", "2", "5,10"]).dims
    [2, 5, 10]
    """

    def __init__(self, option_strings, dest, item: Callable[[str], object] = str, **kwargs):
        """
        Parameters
        ----------
        option_strings, dest, **kwargs
            As for :class:`argparse.Action` (``nargs`` defaults to ``"+"``).
        item : callable
            Converts one piece (a list it returns is spliced in).
        """
        kwargs.setdefault("nargs", "+")
        super().__init__(option_strings, dest, **kwargs)
        self.item = item

    def __call__(self, parser, namespace, values, option_string=None):
        try:
            items = split_list(values, self.item)
        except (ValueError, argparse.ArgumentTypeError) as exc:
            raise argparse.ArgumentError(self, str(exc)) from None
        if not items:
            raise argparse.ArgumentError(self, "expected at least one item")
        setattr(namespace, self.dest, items)


def add_list_option(parser: argparse.ArgumentParser, *flags: str, item: Callable[[str], object] = str,
                    **kwargs) -> argparse.Action:
    """Add a list option: ``--flag a b``, ``--flag a,b`` and ``--flag a,b c`` all give ``[a, b, ...]``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    *flags : str
        The option strings (``"--methods"``).
    item : callable
        Converts one item (``int``; may return a list, spliced in).
    **kwargs
        As for ``add_argument`` (``default``, ``help``, ``metavar``, ``required``, ``dest``).

    Returns
    -------
    argparse.Action
        The option's action.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> _ = add_list_option(p, "--problems", default=None)
    >>> p.parse_args(["--problems", "sphere-5", "ackley-5,rastrigin-10"]).problems
    ['sphere-5', 'ackley-5', 'rastrigin-10']
    """
    return parser.add_argument(*flags, action=ListAction, item=item, **kwargs)


class _DeprecatedAlias(argparse.Action):
    """A hidden old name: stores as the new option would and records ``(old, new)`` for the warning."""

    def __init__(self, option_strings, dest, target: argparse.Action, new: str, **kwargs):
        super().__init__(option_strings, dest, nargs=target.nargs, help=argparse.SUPPRESS,
                         default=argparse.SUPPRESS, type=target.type, choices=target.choices)
        self.target, self.new = target, new

    def __call__(self, parser, namespace, values, option_string=None):
        self.target(parser, namespace, values, option_string)
        used = list(getattr(namespace, _DEPRECATED, None) or [])
        if (option_string, self.new) not in used:
            used.append((option_string, self.new))
        setattr(namespace, _DEPRECATED, used)


def add_deprecated_alias(parser: argparse.ArgumentParser, old: str, new: str) -> None:
    """Keep ``old`` as a hidden alias of the option ``new`` (added before): it sets the same value
    and the framework warns once (``PROG: warning: OLD is deprecated: use NEW``).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    old : str
        The old option string (``"--budget"``).
    new : str
        The option string it stands for (``"--max-evals"``).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> _ = p.add_argument("--max-evals", type=int, default=10)
    >>> add_deprecated_alias(p, "--budget", "--max-evals")
    >>> args = p.parse_args(["--budget", "5"])
    >>> args.max_evals, deprecated_flags(args)
    (5, [('--budget', '--max-evals')])
    """
    target = parser._option_string_actions[new]
    parser.add_argument(old, dest=target.dest, action=_DeprecatedAlias, target=target, new=new)


def deprecated_flags(args: argparse.Namespace) -> list[tuple[str, str]]:
    """The deprecated names the command line used, as ``(old, new)`` pairs, each once.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    list of tuple

    Examples
    --------
    >>> deprecated_flags(argparse.Namespace())
    []
    """
    return list(getattr(args, _DEPRECATED, None) or [])


class _Refused(argparse.Action):
    """A hidden flag the command does not take: a one-line usage error saying why."""

    def __init__(self, option_strings, dest, reason: str, **kwargs):
        super().__init__(option_strings, argparse.SUPPRESS, nargs="?", help=argparse.SUPPRESS,
                         default=argparse.SUPPRESS)
        self.reason = reason

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(f"{option_string}: {self.reason}")


def refuse_options(parser: argparse.ArgumentParser, *flags: str, reason: str) -> None:
    """Refuse flags the command has no use for (one line, exit code 2), hidden from ``--help``.

    For flags that other commands take and a user may well try here (``--seed`` on a
    deterministic command): saying why beats both ignoring them and "unrecognized arguments".

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    *flags : str
        The refused option strings.
    reason : str
        Why (``"nothing in colour-apply is random"``).

    Examples
    --------
    >>> from swarmfit.cli.framework import Parser
    >>> p = Parser(prog="microcal colour-apply")
    >>> refuse_options(p, "--seed", "--runs", reason="nothing here is random")
    >>> p.parse_args(["--seed", "1"])
    Traceback (most recent call last):
    ...
    SystemExit: 2
    """
    for flag in flags:
        parser.add_argument(flag, action=_Refused, reason=reason)


def add_report_option(parser: argparse.ArgumentParser, what: str = "the fit") -> None:
    """``--report``: print :func:`swarmfit.fit_report.fit_report`'s plain-text report (lmfit's
    layout) instead of the summary line; :func:`check_report` refuses it beside ``--json``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser (one that fits one thing with uncertainties or a posterior).
    what : str
        What is reported, for the help text.

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_report_option(p)
    >>> p.parse_args(["--report"]).report
    True
    """
    parser.add_argument("--report", action="store_true",
                        help=f"a plain-text report of {what} (values, standard errors, intervals, correlations; "
                             "with --posterior also the posterior's, with ArviZ's diagnostics)")


def check_report(args: argparse.Namespace) -> None:
    """Refuse ``--report`` with ``--json`` (one line; both would print on stdout).

    Parameters
    ----------
    args : argparse.Namespace

    Examples
    --------
    >>> check_report(argparse.Namespace(report=True, json=True))
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: --report: give --json or --report, not both
    """
    if getattr(args, "report", False) and getattr(args, "json", False):
        raise UserInputError("--report: give --json or --report, not both")


def print_json(args: argparse.Namespace, obj: dict, **dumps) -> None:
    """Print a command's ``--json`` object on one line: :func:`json_document` with the command's
    ``--seed`` (if it takes one).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``seed`` read when present).
    obj : dict
        What the command reports.
    **dumps
        Passed to :func:`json.dumps` (``allow_nan=False``, ``indent``).

    Examples
    --------
    >>> print_json(argparse.Namespace(seed=3), {"x": 1})
    {"schema_version": 3, "x": 1, "seed": 3}
    """
    import json

    print(json.dumps(json_document(obj, getattr(args, "seed", None)), **dumps), flush=True)


def _copy_stdin(suffix: str, folder: Path) -> Path:
    path = folder / f"stdin{suffix}"
    with open(path, "wb") as fh:
        source = getattr(sys.stdin, "buffer", None)
        if source is not None:
            shutil.copyfileobj(source, fh)
        else:                                            # a text stream (tests' io.StringIO)
            fh.write(sys.stdin.read().encode())
    return path


def _copy_to_stdout(path: Path, stdout) -> None:
    data = path.read_bytes()
    sink = getattr(stdout, "buffer", None)
    if sink is not None:
        stdout.flush()
        sink.write(data)
        sink.flush()
    else:
        stdout.write(data.decode())
    stdout.flush()


@contextlib.contextmanager
def stdio_files(args: argparse.Namespace, stdio: Mapping[str, str], inputs: tuple[str, ...],
                outputs: tuple[str, ...]) -> Iterator[None]:
    """While the command runs, a temporary file stands in for each ``-`` the command declared.

    An input ``-`` is standard input, copied to ``stdin.SUFFIX`` first; an output ``-`` is a
    temporary ``stdout.SUFFIX``, copied to standard output only when the command succeeded
    (nothing is written on an error) and the only thing there: meanwhile the command's own
    printing goes to stderr. Files the command writes beside its output are discarded: a command
    that names them in its output checks :func:`shown_path` first (``microcal focus-fit -o -``
    writes no lookup table).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (values replaced while the block runs, then put back).
    stdio : Mapping[str, str]
        Argument name -> the file suffix its format needs (``{"output": ".json"}``).
    inputs, outputs : tuple of str
        Which of those names are inputs and which outputs.

    Yields
    ------
    None
        While the command runs.

    Examples
    --------
    >>> ns = argparse.Namespace(output="out.json")
    >>> with stdio_files(ns, {"output": ".json"}, (), ("output",)):
    ...     ns.output
    'out.json'
    """
    used = [name for name in stdio if getattr(args, name, None) == STDIO
            or (isinstance(getattr(args, name, None), list) and STDIO in getattr(args, name))]
    if not used:
        yield
        return
    stdout = sys.stdout
    with tempfile.TemporaryDirectory(prefix="stdio-") as tmp:
        folder, saved, written = Path(tmp), {}, []
        for name in used:
            saved[name] = getattr(args, name)
            if name in inputs:
                path = str(_copy_stdin(stdio[name], folder))
                args.stdin_stand_in = path
                value = saved[name]
                setattr(args, name, [path if v == STDIO else v for v in value] if isinstance(value, list) else path)
            else:
                (folder / "out").mkdir(exist_ok=True)
                path = folder / "out" / f"stdout{stdio[name]}"
                setattr(args, name, str(path))
                args.stdout_stand_in = str(path)
                written.append(path)
        try:
            with contextlib.redirect_stdout(sys.stderr if written else stdout):
                yield
            for path in written:
                _copy_to_stdout(path, stdout)
        finally:
            for name, value in saved.items():
                setattr(args, name, value)


def shown_path(args: argparse.Namespace, path) -> str:
    """How a command names a file in what it prints: ``-`` for the stand-in of stdin or stdout, else the path.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    path : str or path
        An input as the command sees it.

    Returns
    -------
    str

    Examples
    --------
    >>> shown_path(argparse.Namespace(stdin_stand_in="/tmp/x/stdin.csv"), "/tmp/x/stdin.csv")
    '-'
    """
    stand_ins = (getattr(args, "stdin_stand_in", None), getattr(args, "stdout_stand_in", None))
    return STDIO if str(path) in stand_ins else str(path)


def written_to(args: argparse.Namespace, path) -> str:
    """Where a command says it wrote ``path``: ``stdout`` for the stand-in of ``-o -``, else the path.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    path : str or path
        The output as the command sees it.

    Returns
    -------
    str

    Examples
    --------
    >>> written_to(argparse.Namespace(stdout_stand_in="/tmp/x/stdout.json"), "/tmp/x/stdout.json")
    'stdout'
    >>> written_to(argparse.Namespace(), "camera.json")
    'camera.json'
    """
    return "stdout" if shown_path(args, path) == STDIO else str(path)


class _PrintCompletion(argparse.Action):
    """``--print-completion SHELL``: the completion script of the whole tool on stdout (shtab)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, argparse.SUPPRESS, default=argparse.SUPPRESS, choices=COMPLETION_SHELLS,
                         metavar="{bash,zsh}", help="print the shell-completion script for bash or zsh and exit "
                                                    "(e.g. PROG --print-completion bash > ~/.local/share/"
                                                    "bash-completion/completions/PROG)")

    def __call__(self, parser, namespace, values, option_string=None):
        import shtab  # lazy: only for this option

        print(shtab.complete(parser, shell=values))
        parser.exit()


def add_completion_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--print-completion bash|zsh`` to a tool's top-level parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The tool's parser (every command registered: the script completes them all).

    Examples
    --------
    >>> p = argparse.ArgumentParser(prog="tool")
    >>> add_completion_option(p)
    >>> "--print-completion" in p.format_help()
    True
    """
    parser.add_argument("--print-completion", action=_PrintCompletion)
