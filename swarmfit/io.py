"""Atomic file output and the command-line error convention shared by all tools."""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Callable, Iterator

from .errors import InputFileNotFound, UserInputError
from .signals import StopSignals, exit_code, signal_name, signals_deferred, stop_signals_as_interrupt

__all__ = [
    "atomic_path",
    "atomic_dir",
    "write_text_atomic",
    "write_json_atomic",
    "check_writable",
    "read_json",
    "run_cli",
    "report_internal_error",
    "report_interrupt",
]


def check_writable(path: str | os.PathLike, folder: bool | None = None) -> Path:
    """Fail early, with a one-line message, when ``path`` cannot be written.

    Parameters
    ----------
    path : str | os.PathLike
        File path.
    folder : bool, optional
        ``False``: ``path`` is a file to write, so an existing folder there is an error;
        ``True``: a folder to write, so an existing file there is an error; ``None``: either.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> check_writable(os.path.join(d, "out.csv")).name
    'out.csv'
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UserInputError(f"{path}: cannot write output: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UserInputError(f"{path}: cannot write output: folder {parent} is not writable")
    if folder is False and path.is_dir():
        raise UserInputError(f"{path}: cannot write output: it is a folder, expected a file name")
    if folder is True and path.exists() and not path.is_dir():
        raise UserInputError(f"{path}: cannot write output: it is a file, expected a folder")
    return path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary file beside ``path``; rename it onto ``path`` on success.

    Nothing is left behind when the body raises.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    suffix : str, optional
        Suffix of the temporary file (default: ``path``'s, so that writers choosing a format
        by extension see the right one).

    Yields
    ------
    Path
        The temporary file to write; renamed onto ``path`` when the block ends without error.

    Examples
    --------
    >>> import tempfile, os
    >>> target = os.path.join(tempfile.mkdtemp(), "a.txt")
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("hello")
    >>> open(target).read()
    'hello'
    """
    path = Path(path)
    check_writable(path)
    suffix = suffix if suffix is not None else path.suffix
    tmp_path = None
    try:
        with signals_deferred():   # Ctrl-C or SIGTERM inside mkstemp would leave the file behind
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent or ".")
            os.close(fd)
            tmp_path = Path(tmp)
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException:
        if tmp_path is not None:
            with contextlib.suppress(FileNotFoundError):
                tmp_path.unlink()
        raise


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; move it into place on success.

    An existing folder at ``path`` is replaced only once the new one is complete.

    Parameters
    ----------
    path : str or os.PathLike
        The folder to write.

    Yields
    ------
    Path
        The temporary folder to fill; moved onto ``path`` when the block ends without error.

    Examples
    --------
    >>> import tempfile, os
    >>> target = os.path.join(tempfile.mkdtemp(), "model")
    >>> with atomic_dir(target) as tmp:
    ...     _ = (tmp / "x.json").write_text("{}")
    >>> sorted(os.listdir(target))
    ['x.json']
    """
    path = Path(path)
    check_writable(path)
    tmp = None
    try:
        with signals_deferred():   # Ctrl-C or SIGTERM inside mkdtemp would leave the folder behind
            tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or "."))
        yield tmp
        with signals_deferred():   # nor cut the swap: the old folder moved aside, the new one not in place
            if path.exists():
                old = path.with_name(f".{path.name}.old")
                shutil.rmtree(old, ignore_errors=True)
                os.replace(path, old)
                os.replace(tmp, path)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path.

    Parameters
    ----------
    path : str | os.PathLike
        File path.
    text : str

    Returns
    -------
    Path
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json_atomic(path: str | os.PathLike, obj) -> Path:
    """Write ``obj`` as indented JSON (NaN refused) atomically.

    Parameters
    ----------
    path : str | os.PathLike
        File path.
    obj : object

    Returns
    -------
    Path
    """
    return write_text_atomic(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def read_json(path: str | os.PathLike, what: str = "file"):
    """Read a JSON file a user named; a missing or corrupted one is a one-line error.

    Parameters
    ----------
    path : str | os.PathLike
        File path.
    what : str

    Returns
    -------
    object

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "m.json")
    >>> _ = open(p, "w").write("{nope")
    >>> read_json(p, "model file")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: ...m.json: corrupted model file (not valid JSON: ...: line 1 column 2 (char 1))
    """
    path = Path(path)
    if not path.is_file():
        raise InputFileNotFound(f"{path}: no such {what}")
    try:
        return json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserInputError(f"{path}: corrupted {what} (not valid JSON: {exc})") from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0] if text else type(exc).__name__
    return f"{type(exc).__name__} {line}" if isinstance(exc, KeyError) else line


def report_internal_error(exc: BaseException, prog: str, debug: bool = False) -> int:
    """Report an unexpected exception as one line on stderr and return exit code 1.

    With ``debug`` the traceback comes first, then the line.

    Parameters
    ----------
    exc : BaseException
        The exception that escaped a command.
    prog : str
        Name of the program, the line's prefix.
    debug : bool
        Print the traceback too.

    Returns
    -------
    int
        1, the exit code of an internal error.

    Examples
    --------
    >>> import contextlib, io
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = report_internal_error(RuntimeError("boom"), "swarmfit")
    >>> code, err.getvalue()
    (1, 'swarmfit: internal error: boom; rerun with --debug for the traceback\\n')
    """
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
        print(f"{prog}: internal error: {_first_line(exc)}", file=sys.stderr)
    else:
        print(f"{prog}: internal error: {_first_line(exc)}; rerun with --debug for the traceback",
              file=sys.stderr)
    return 1


def run_cli(body: Callable[[], int | None], prog: str, debug: bool = False) -> int:
    """Run a CLI body under the exit-code convention of every command line.

    User mistakes become one line on stderr and exit code 2; any other exception is an
    internal error: one line and exit code 1 (:func:`report_internal_error`); Ctrl-C is
    exit code 130 (with :class:`swarmfit.errors.Interrupted`, its line says what is saved and
    how to resume). SIGTERM and SIGHUP stop the body as Ctrl-C does
    (:func:`swarmfit.signals.stop_signals_as_interrupt`), with exit code 143 and 129.

    Parameters
    ----------
    body : callable
        The command; returns its exit code (``None`` means 0).
    prog : str
        Name of the program, the prefix of every error line.
    debug : bool
        Print the traceback before the line (the ``--debug`` flag).

    Returns
    -------
    int
        The exit code.

    Examples
    --------
    >>> import contextlib, io
    >>> def body():
    ...     raise UserInputError("data.csv: row 3: x_cm is not a number")
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = run_cli(body, "puttstat")
    >>> code, err.getvalue()
    (2, 'puttstat: error: data.csv: row 3: x_cm is not a number\\n')
    """
    with stop_signals_as_interrupt() as stop:
        return _run_body(body, prog, debug, stop)


def report_interrupt(exc: KeyboardInterrupt, prog: str, stop: StopSignals | None = None) -> int:
    """Report Ctrl-C, SIGTERM or SIGHUP as one line on stderr and return the shell's exit code.

    The line is the exception's message (:class:`swarmfit.errors.Interrupted`: what is saved,
    how to resume; :class:`swarmfit.errors.Terminated`: ``terminated by SIGTERM``), else
    ``interrupted``.

    Parameters
    ----------
    exc : KeyboardInterrupt
        What stopped the command.
    prog : str
        Name of the program, the line's prefix.
    stop : swarmfit.signals.StopSignals, optional
        The stop signal received, if the exception does not say.

    Returns
    -------
    int
        128 + the signal's number: 130 (Ctrl-C), 143 (SIGTERM), 129 (SIGHUP).

    Examples
    --------
    >>> import contextlib, io, signal
    >>> from swarmfit.errors import Terminated
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = report_interrupt(Terminated(signal.SIGTERM), "puttstat")
    >>> code, err.getvalue()
    (143, 'puttstat: terminated by SIGTERM\\n')
    """
    line = str(exc)
    if not line:
        line = f"terminated by {signal_name(stop.received)}" if stop is not None and stop.received else "interrupted"
    print(f"{prog}: {line}", file=sys.stderr)
    return exit_code(exc, stop)


def _run_body(body: Callable[[], int | None], prog: str, debug: bool, stop: StopSignals) -> int:
    try:
        code = int(body() or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return code
    except (UserInputError, InputFileNotFound, FileNotFoundError, IsADirectoryError, NotADirectoryError,
            PermissionError) as exc:
        msg = _first_line(exc)
        if isinstance(exc, (FileNotFoundError, NotADirectoryError, PermissionError)) \
                and getattr(exc, "filename", None):
            msg = f"{exc.filename}: {exc.strerror}"
        if debug:
            traceback.print_exception(exc, file=sys.stderr)
        print(f"{prog}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP; Interrupted: units saved, how to resume
        return report_interrupt(exc, prog, stop)
    except BrokenPipeError:  # the reader went away (``| head``): stop quietly
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # the last resort: never a raw traceback
        return report_internal_error(exc, prog, debug)
