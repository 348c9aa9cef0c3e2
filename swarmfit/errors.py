"""Exceptions a user can cause, and the ones the engine uses to stop a search.

User mistakes raise subclasses of :class:`ValueError` or :class:`FileNotFoundError`
whose message names the file, field or row; the command-line tools turn them into
one line on stderr and exit code 2 (see :func:`swarmfit.cli.run.run_cli`), a
parameter's name replaced by the command line's flag (:meth:`UserInputError.for_command_line`).
"""
from __future__ import annotations

import signal
from typing import Mapping


class UserInputError(ValueError):
    """Bad input that the user can fix (a file, a field, a row, an argument).

    A library names its own parameters, never a command-line flag: an error about a parameter
    starts with the parameter's name and says which one it is, ``UserInputError("scheduler:
    expected an address like tcp://host:8786, got 'h'", parameter="scheduler")``. A command line
    maps its parameters to its flags: :meth:`for_command_line` replaces the leading name by the
    flag, and :func:`swarmfit.cli.run.run_cli` prints that with the mapping of the command line
    (``CommandLine(flags={"grid": "--grid"})`` of :mod:`swarmfit.cli.framework`, which adds the
    execution settings' flags), so the command's user reads ``--scheduler: expected ...`` and
    the library's user reads ``scheduler: expected ...``. A parameter the command line does not
    map, or a message that does not start with it, is printed as it is.

    Parameters
    ----------
    *args
        The message (one line, naming the file, field, row or parameter), as for :class:`ValueError`.
    parameter : str, optional
        The parameter the message starts with.

    Examples
    --------
    >>> e = UserInputError("grid: expected COLSxROWS, got '5-5'", parameter="grid")
    >>> str(e), e.parameter
    ("grid: expected COLSxROWS, got '5-5'", 'grid')
    >>> e.for_command_line({"grid": "--grid"})
    "--grid: expected COLSxROWS, got '5-5'"
    >>> UserInputError("data.csv: row 3: x is not a number").for_command_line({"grid": "--grid"})
    'data.csv: row 3: x is not a number'
    """

    #: the parameter the message names first (``None``: a file, a field or a row)
    parameter: str | None = None

    def __init__(self, *args, parameter: str | None = None):
        super().__init__(*args)
        if parameter is not None:
            self.parameter = parameter   # in the instance's __dict__: kept when pickled (a worker's error)

    def for_command_line(self, flags: Mapping[str, str]) -> str:
        """The message as a command line says it: the leading parameter replaced by its flag.

        Parameters
        ----------
        flags : Mapping[str, str]
            Parameter name -> the command line's flag (``{"scheduler": "--scheduler"}``).

        Returns
        -------
        str
            The message, with ``flags[parameter]`` in place of the parameter it starts with
            (followed by ``:``, a space or nothing); else the message unchanged.

        Examples
        --------
        >>> UserInputError("min_rest_s must be positive", parameter="min_rest_s").for_command_line(
        ...     {"min_rest_s": "--min-rest"})
        '--min-rest must be positive'
        """
        text = str(self)
        flag = flags.get(self.parameter) if self.parameter else None
        if flag is None or not text.startswith(self.parameter) or text[len(self.parameter):][:1] not in ("", ":", " "):
            return text
        return flag + text[len(self.parameter):]


class InputFileNotFound(FileNotFoundError):
    """A file named by the user does not exist."""

    def __str__(self) -> str:  # FileNotFoundError's default str is noisy
        return self.args[0] if self.args else "file not found"


class OutputFailure(OSError):
    """The environment refused to write an output (a full disk, a permission, a read-only
    file system): the message names the output the user asked for and the cause.

    The command lines print it as one line and exit with code 1 (:func:`swarmfit.cli.run.run_cli`).

    Examples
    --------
    >>> import errno
    >>> str(OutputFailure(errno.ENOSPC, "cannot write output: No space left on device", "out/model.json"))
    'out/model.json: cannot write output: No space left on device'
    """

    def __str__(self) -> str:
        return f"{self.filename}: {self.strerror}" if self.filename is not None else str(self.strerror)


class ObjectiveError(UserInputError):
    """The objective misbehaved (wrong shape, NaN) or raised.

    ``result`` holds the best point found before the failure, so no work is lost.

    Parameters
    ----------
    message : str
        What went wrong, naming the objective's output or exception.
    result : swarmfit.result.Result, optional
        The best point found before the failure.
    """

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM, SIGHUP) during long work: what is saved and how to resume (the message says both).

    A :class:`KeyboardInterrupt`, so code that does not know it still stops; the command
    lines print its message as one line and exit with code 130 (143 after SIGTERM, 129 after
    SIGHUP: :func:`swarmfit.cli.run.run_cli`).

    Parameters
    ----------
    message : str
        The line for the user (what is saved, how to resume).
    saved : int
        Units saved (complete) when the work stopped.
    total : int
        Units of the whole job.

    Examples
    --------
    >>> e = Interrupted("interrupted: 3 of 10 units saved in out; run the same command again to resume",
    ...                 saved=3, total=10)
    >>> e.saved, e.total, isinstance(e, KeyboardInterrupt)
    (3, 10, True)
    """

    def __init__(self, message: str, saved: int = 0, total: int = 0):
        super().__init__(message)
        self.saved = saved
        self.total = total

    def __str__(self) -> str:
        return self.args[0] if self.args else "interrupted"


class Terminated(KeyboardInterrupt):
    """A termination signal (SIGTERM, SIGHUP) received by a command line: it stops as on Ctrl-C.

    Raised in the main thread by the handler of :func:`swarmfit.signals.stop_signals_as_interrupt`;
    a :class:`KeyboardInterrupt`, so long work cancels its pending units and keeps the finished
    ones as on Ctrl-C, and the command exits with code 128 + ``signum`` (143 for SIGTERM).

    Parameters
    ----------
    signum : int
        The signal's number.

    Examples
    --------
    >>> e = Terminated(signal.SIGTERM)
    >>> e.signum == signal.SIGTERM, isinstance(e, KeyboardInterrupt), str(e)
    (True, True, 'terminated by SIGTERM')
    """

    def __init__(self, signum: int):
        super().__init__(int(signum))
        self.signum = int(signum)

    def __str__(self) -> str:
        try:
            name = signal.Signals(self.signum).name
        except ValueError:
            name = f"signal {self.signum}"
        return f"terminated by {name}"


class StopSearch(Exception):
    """Raised by the evaluator when a stop rule fires; optimisers let it propagate.

    Parameters
    ----------
    reason : str
        The stop rule that fired (one of :data:`swarmfit.result.STOP_REASONS`).
    """

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason
