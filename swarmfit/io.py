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
from typing import Callable, Iterator, Mapping

from .atomic import (
    atomic_path,
    check_writable,
    current_umask,
    output_failure,
    refused_temporary,
    write_json_atomic,
    write_text_atomic,
)
from .errors import InputFileNotFound, OutputFailure, Terminated, UserInputError
from .outputs import MANIFEST, claim_folder, foreign_entries, owned_entries, record_entries, write_manifest
from .signals import StopSignals, exit_code, signal_name, signals_deferred, stop_signals_as_interrupt

__all__ = [
    "atomic_path",
    "atomic_dir",
    "write_text_atomic",
    "write_json_atomic",
    "write_files_atomic",
    "folder_made",
    "check_writable",
    "current_umask",
    "read_json",
    "run_cli",
    "report_internal_error",
    "report_interrupt",
]


@contextlib.contextmanager
def atomic_dir(path: str | os.PathLike, *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; move its entries into place on success.

    ``path`` must be new, empty, or a folder this toolkit wrote (its manifest,
    :data:`swarmfit.outputs.MANIFEST`, lists every entry), else it is refused before the body
    runs unless ``force``. A new folder, or one holding only this toolkit's entries, is replaced
    whole, in one rename, once the new one is complete. With ``force``, a folder holding other
    files keeps them: each new entry is moved in, the entries the old manifest listed and the new
    version lacks are removed, nothing else is touched; a new entry whose name is taken by a
    file this toolkit did not write is refused before anything moves. The new manifest lists the
    new entries.

    Parameters
    ----------
    path : str or os.PathLike
        The folder to write.
    force : bool
        Write into a folder holding files this toolkit did not write (they are kept).

    Yields
    ------
    Path
        The temporary folder to fill; moved onto ``path`` when the block ends without error.

    Raises
    ------
    UserInputError
        ``path`` holds files this toolkit did not write (without ``force``), or a new entry's
        name is taken by one.
    OutputFailure
        The environment refused (a full disk, a permission), naming the output, not the
        temporary; nothing is left half-written.

    Examples
    --------
    >>> import tempfile, os
    >>> target = os.path.join(tempfile.mkdtemp(), "model")
    >>> with atomic_dir(target) as tmp:
    ...     _ = (tmp / "x.json").write_text("{}")
    >>> sorted(os.listdir(target))
    ['swarmfit-manifest.json', 'x.json']
    """
    path = claim_folder(path, force=force)
    tmp = None
    try:
        with signals_deferred():   # Ctrl-C or SIGTERM inside mkdtemp would leave the folder behind
            tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or "."))
            os.chmod(tmp, 0o777 & ~current_umask())  # mkdtemp makes 0700
        yield tmp
        entries = [n for n in os.listdir(tmp) if n != MANIFEST]
        with signals_deferred():   # nor cut the swap or merge half-way
            if foreign_entries(path):
                _merge_into(tmp, path, entries)
            else:
                write_manifest(tmp, entries)
                _swap_in(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if refused_temporary(exc, tmp):
            raise output_failure(exc, path, tmp) from None
        raise


def _swap_in(tmp: Path, path: Path) -> None:
    """Put the finished ``tmp`` at ``path`` in one rename (the old version, all ours, goes)."""
    if not path.exists():
        os.replace(tmp, path)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp-old", dir=path.parent or "."))
    os.replace(path, old / path.name)
    os.replace(tmp, path)
    shutil.rmtree(old, ignore_errors=True)


def _merge_into(tmp: Path, path: Path, entries: list[str]) -> None:
    """Move ``entries`` of ``tmp`` into ``path``, which also holds files this toolkit did not
    write: those stay; the old manifest's entries that the new version lacks go."""
    foreign = set(foreign_entries(path))
    taken = sorted(set(entries) & foreign)
    if taken:
        raise UserInputError(f"{path / taken[0]}: not written by this toolkit, so it is not replaced; "
                             f"move it away or choose another folder")
    owned = owned_entries(path) or set()
    record_entries(path, entries)                # listed before they appear: a kill leaves no stranger
    trash = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp-old", dir=path.parent or "."))
    try:
        for name in entries:
            if (path / name).is_dir() and not (path / name).is_symlink():
                os.replace(path / name, trash / name)
            os.replace(tmp / name, path / name)
        for name in sorted(owned - set(entries)):
            if (path / name).is_dir() and not (path / name).is_symlink():
                os.replace(path / name, trash / name)
            else:
                with contextlib.suppress(FileNotFoundError):
                    (path / name).unlink()
        write_manifest(path, entries)
    finally:
        shutil.rmtree(trash, ignore_errors=True)
        shutil.rmtree(tmp, ignore_errors=True)


def write_files_atomic(folder: str | os.PathLike, writers: Mapping[str, Callable[[Path], None]]) -> list[Path]:
    """Write several files into ``folder`` (made if needed): all of them or none.

    ``writers`` maps a file name to ``writer(tmp_path)``. Every file is first written to a
    temporary name beside its target; the files are renamed into place only when all of them
    are complete, and the temporaries are removed on any error. The names are recorded in the
    folder's manifest (:mod:`swarmfit.outputs`) first; a name taken by a file this toolkit did
    not write is refused before anything is written.

    Parameters
    ----------
    folder : str | os.PathLike
        The output folder (its parent must exist).
    writers : Mapping[str, Callable[[Path], None]]
        File name -> function writing that file's content to the path it is given.

    Returns
    -------
    list[Path]
        The files written, in the order of ``writers``.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> [p.name for p in write_files_atomic(d, {"a.txt": lambda p: p.write_text("a")})]
    ['a.txt']
    """
    out = check_writable(folder, folder=True)
    taken = sorted(set(writers) & set(foreign_entries(out)))
    if taken:
        raise UserInputError(f"{out / taken[0]}: not written by this toolkit, so it is not replaced; "
                             f"move it away or choose another folder")
    with folder_made(out):
        record_entries(out, writers)
        with contextlib.ExitStack() as stack:
            temps = [stack.enter_context(atomic_path(out / name)) for name in writers]
            for tmp, writer in zip(temps, writers.values()):
                writer(tmp)
    return [out / name for name in writers]


@contextlib.contextmanager
def folder_made(path: str | os.PathLike) -> Iterator[Path]:
    """Make the folder ``path`` (its parent must exist) for the block; when the block fails, a
    folder made here is removed again: nothing half-written.

    Parameters
    ----------
    path : str | os.PathLike
        The folder (it may exist already; then it is kept whatever happens).

    Yields
    ------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, os
    >>> target = os.path.join(tempfile.mkdtemp(), "out")
    >>> try:
    ...     with folder_made(target):
    ...         raise ValueError("bad input found late")
    ... except ValueError:
    ...     pass
    >>> os.path.exists(target)
    False
    """
    path = Path(path)
    made = not path.exists()
    try:
        path.mkdir(exist_ok=True)
        yield path
    except BaseException as exc:
        if made:
            shutil.rmtree(path, ignore_errors=True)
        if isinstance(exc, OSError) and exc.filename is None and not isinstance(exc, OutputFailure):
            raise output_failure(exc, path) from None
        raise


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
    except Exception as exc:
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
