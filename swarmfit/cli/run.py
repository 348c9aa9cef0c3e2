"""The command-line error convention shared by every tool: :func:`run_cli` runs a command's body,
user mistakes are one line and exit code 2, the environment's failures one line and exit code 1,
anything else an internal error (:func:`report_internal_error`, exit code 1), Ctrl-C, SIGTERM and
SIGHUP one line and 128 + the signal's number (:func:`report_interrupt`).

The framework (:mod:`swarmfit.cli.framework`) runs every command through :func:`run_cli`.
"""
from __future__ import annotations

import contextlib
import os
import sys
import traceback
from typing import Callable, Mapping

from ..errors import InputFileNotFound, Terminated, UserInputError
from ..extras import EXTRAS, MissingExtraError
from ..signals import StopSignals, exit_code, signal_name, stop_signals_as_interrupt

__all__ = ["run_cli", "report_internal_error", "report_interrupt"]


def _user_line(exc: UserInputError, flags: Mapping[str, str]) -> str:
    """The first line of a user's mistake, a parameter named by its flag."""
    text = exc.for_command_line(flags).strip()
    return text.splitlines()[0] if text else type(exc).__name__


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


def run_cli(body: Callable[[], int | None], prog: str, debug: bool = False,
            flags: Mapping[str, str] | None = None) -> int:
    """Run a CLI body under the exit-code convention of every command line.

    User mistakes become one line on stderr and exit code 2 (a library's error about a parameter
    names the command line's flag instead, from ``flags``:
    :meth:`swarmfit.errors.UserInputError.for_command_line`); any other exception is an
    internal error: one line and exit code 1 (:func:`report_internal_error`); the environment's
    failures (a full disk, a vanished file: an :class:`OSError` naming a path) are one line
    ``PROG: error: PATH: CAUSE`` and exit code 1; Ctrl-C is exit code 130 (with
    :class:`swarmfit.errors.Interrupted`, its line says what is saved and how to resume). SIGTERM
    and SIGHUP stop the body as Ctrl-C does (:func:`swarmfit.signals.stop_signals_as_interrupt`),
    with exit code 143 and 129.

    Parameters
    ----------
    body : callable
        The command; returns its exit code (``None`` means 0).
    prog : str
        Name of the program, the prefix of every error line.
    debug : bool
        Print the traceback before the line (the ``--debug`` flag).
    flags : Mapping[str, str], optional
        The command line's flags by the library parameter they set (``{"scheduler": "--scheduler"}``).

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
    >>> def scheduler_body():
    ...     raise UserInputError("scheduler: expected an address like tcp://host:8786", parameter="scheduler")
    >>> with contextlib.redirect_stderr(err):
    ...     code = run_cli(scheduler_body, "swarmfit", flags={"scheduler": "--scheduler"})
    >>> err.getvalue().splitlines()[-1]
    'swarmfit: error: --scheduler: expected an address like tcp://host:8786'
    """
    with stop_signals_as_interrupt() as stop:
        return _run_body(body, prog, debug, stop, flags or {})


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


def _run_body(body: Callable[[], int | None], prog: str, debug: bool, stop: StopSignals,
              flags: Mapping[str, str]) -> int:
    try:
        code = int(_optional_modules_named(body, stop))
        sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
        return code
    except (UserInputError, InputFileNotFound, FileNotFoundError, IsADirectoryError, NotADirectoryError,
            PermissionError) as exc:
        msg = _first_line(exc) if not isinstance(exc, UserInputError) else _user_line(exc, flags)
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
    except Exception as exc:
        return _other_failure(exc, prog, debug, stop)


def _optional_modules_named(body: Callable[[], int | None], stop: StopSignals) -> int:
    """Run ``body``; an optional package (:data:`swarmfit.extras.EXTRAS`) it finds missing is the
    user's to install: a :class:`~swarmfit.extras.MissingExtraError` naming the ``pip install`` line."""
    try:
        return body() or 0
    except ModuleNotFoundError as exc:
        top = (exc.name or "").split(".")[0]
        if stop.received is not None or top not in EXTRAS:
            raise
        raise MissingExtraError(top, "this command") from exc


def _other_failure(exc: Exception, prog: str, debug: bool, stop: StopSignals) -> int:
    """An exception that is not the user's mistake: a failure, or the stop signal in disguise."""
    if stop.received is None:
        return _report_failure(exc, prog, debug)
    # the stop signal came first, and a library turned its KeyboardInterrupt into another error
    # (raised inside a C extension's initialisation it becomes "ImportError: initialization failed")
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    return report_interrupt(Terminated(stop.received), prog, stop)


def _report_failure(exc: Exception, prog: str, debug: bool) -> int:
    """One line for an exception that is neither the user's mistake nor an interrupt: the
    environment's failure (an :class:`OSError`: a full disk, a vanished file, a read-only file
    system; exit 1) or an internal error (exit 1)."""
    if not isinstance(exc, OSError):  # the last resort: never a raw traceback
        return report_internal_error(exc, prog, debug)
    if debug:
        traceback.print_exception(exc, file=sys.stderr)
    name = getattr(exc, "filename", None)
    print(f"{prog}: error: {f'{name}: {exc.strerror}' if name is not None and exc.strerror else _first_line(exc)}",
          file=sys.stderr)
    return 1
