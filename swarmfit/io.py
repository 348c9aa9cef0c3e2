"""Atomic file output: files, folders and several files at once, never half-written.

The command-line error convention (``run_cli``, the internal-error printer) lives with the command
lines, in :mod:`swarmfit.cli.run`.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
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
from .errors import InputFileNotFound, OutputFailure, UserInputError
from .outputs import MANIFEST, claim_folder, foreign_entries, owned_entries, record_entries, write_manifest
from .signals import signals_deferred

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
    "is_stream",
    "stream_name",
    "read_text_input",
    "JSON_SCHEMA_VERSION",
    "OLD_TIME_KEY",
    "json_document",
    "with_time_key",
]

#: the version of the layout of every ``--json`` object (and of the JSON files the commands write
#: through :func:`json_document`): raised when a key is renamed or removed (``docs/data-formats.md``)
JSON_SCHEMA_VERSION = 3

#: the bare key of a compute time before schema version 3, which names what was timed
#: (``fit_time_s``, ``sampling_time_s``, ``map_time_s``, ...)
OLD_TIME_KEY = "time_s"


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


def is_stream(source) -> bool:
    """``source`` is an open file object (it has ``read``), not a path.

    Parameters
    ----------
    source : path or file object

    Returns
    -------
    bool

    Examples
    --------
    >>> import io
    >>> is_stream(io.StringIO("x")), is_stream("a.csv")
    (True, False)
    """
    return hasattr(source, "read") and callable(source.read)


def stream_name(source) -> str:
    """How messages name a file object: its ``name`` (``<stdin>``), else ``<stream>``.

    Parameters
    ----------
    source : file object

    Returns
    -------
    str

    Examples
    --------
    >>> import io
    >>> stream_name(io.StringIO("x"))
    '<stream>'
    """
    name = getattr(source, "name", None)
    return str(name) if isinstance(name, (str, os.PathLike)) else "<stream>"


def read_text_input(source, what: str = "file", encoding: str = "utf-8") -> tuple[str, str]:
    """The text of an input given as a path or an open file object (text or binary), and its name.

    Parameters
    ----------
    source : str, os.PathLike or file object
        What the user named: a path, or a stream such as ``sys.stdin`` or ``io.StringIO``.
    what : str
        What the file is, for messages.
    encoding : str
        Of a path or a binary stream (``utf-8-sig`` drops a byte-order mark).

    Returns
    -------
    (str, str)
        The name for messages (the path, or the stream's ``name``) and the text.

    Raises
    ------
    InputFileNotFound
        No such file.
    UserInputError
        Not text in ``encoding``.

    Examples
    --------
    >>> import io
    >>> read_text_input(io.BytesIO(b"x,y\\n1,2\\n"), "CSV file")
    ('<stream>', 'x,y\\n1,2\\n')
    """
    if is_stream(source):
        name, data = stream_name(source), source.read()
    else:
        name = str(source)
        path = Path(source)
        if not path.is_file():
            raise InputFileNotFound(f"{name}: no such {what}")
        data = path.read_bytes()
    if isinstance(data, bytes):
        try:
            data = data.decode(encoding)
        except UnicodeDecodeError:
            raise UserInputError(f"{name}: not a text {what}") from None
    elif encoding == "utf-8-sig":
        data = data.removeprefix("\ufeff")
    return name, data


def read_json(path, what: str = "file"):
    """Read a JSON file a user named; a missing or corrupted one is a one-line error.

    Parameters
    ----------
    path : str, os.PathLike or file object
        File path, or an open file (``sys.stdin``, ``io.StringIO``).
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
    name, text = read_text_input(path, what)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise UserInputError(f"{name}: corrupted {what} (not valid JSON: {exc})") from None


def json_document(obj: dict, seed=None) -> dict:
    """``obj`` with ``schema_version`` first and, when ``seed`` is given and ``obj`` has no ``seed``
    key (None there says the seed was not used), ``seed``.

    Parameters
    ----------
    obj : dict
        What the command reports.
    seed : int, optional
        The seed the command ran with.

    Returns
    -------
    dict
        A new dict (``obj`` is not changed).

    Examples
    --------
    >>> json_document({"fun": 0.5}, seed=0)
    {'schema_version': 3, 'fun': 0.5, 'seed': 0}
    """
    out = {"schema_version": JSON_SCHEMA_VERSION, **{k: v for k, v in obj.items() if k != "schema_version"}}
    if seed is not None and "seed" not in out:
        out["seed"] = seed
    return out


def with_time_key(obj, key: str = "fit_time_s"):
    """A saved result (a dict, or a table's DataFrame) in the current layout: the bare ``time_s``
    of files written before schema version 3 renamed ``key``, the name of what was timed.

    Parameters
    ----------
    obj : dict or pandas.DataFrame
        A result as read from a file.
    key : str
        The current name of its compute time.

    Returns
    -------
    dict or pandas.DataFrame
        ``obj`` itself when it has ``key`` or no ``time_s``, else a renamed copy (same order).

    Examples
    --------
    >>> with_time_key({"loss": 1.0, "time_s": 0.5})
    {'loss': 1.0, 'fit_time_s': 0.5}
    >>> with_time_key({"fit_time_s": 0.5}, "fit_time_s")
    {'fit_time_s': 0.5}
    """
    if key in obj or OLD_TIME_KEY not in obj:
        return obj
    if isinstance(obj, Mapping):
        return {(key if k == OLD_TIME_KEY else k): v for k, v in obj.items()}
    return obj.rename(columns={OLD_TIME_KEY: key})
