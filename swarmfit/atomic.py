"""Atomic file output: a file is written under a temporary name beside it and renamed into place,
with the user's umask (or the replaced file's mode); a failure of the environment names the output,
never the temporary. :mod:`swarmfit.io` re-exports every public name.

Examples
--------
>>> import json, tempfile, os
>>> target = os.path.join(tempfile.mkdtemp(), "a.json")
>>> _ = write_json_atomic(target, {"a": 1})
>>> json.loads(open(target).read())
{'a': 1}
"""
from __future__ import annotations

import contextlib
import json
import os
import stat
import tempfile
from pathlib import Path
from typing import Iterator

from .errors import OutputFailure, UserInputError
from .signals import signals_deferred

__all__ = ["check_writable", "current_umask", "atomic_path", "write_text_atomic", "write_json_atomic",
           "output_failure", "refused_temporary"]


def check_writable(path: str | os.PathLike, folder: bool | None = None) -> Path:
    """Fail early, with a one-line message, when ``path`` cannot be written.

    Parameters
    ----------
    path : str | os.PathLike
        File path.
    folder : bool, optional
        ``False``: ``path`` is a file to write, so an existing folder there (or a name ending
        with ``/``) is an error; ``True``: a folder to write, so an existing file there is an
        error; ``None``: either.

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
    if folder is False and os.fspath(path).endswith(("/", os.sep)):
        raise UserInputError(f"{os.fspath(path)}: cannot write output: the name ends with '/' (a folder), "
                             f"expected a file name")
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


def current_umask() -> int:
    """The process's umask (read without changing it where the system tells it).

    Returns
    -------
    int

    Examples
    --------
    >>> 0 <= current_umask() <= 0o777
    True
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def output_failure(exc: OSError, target: Path, tmp: Path | None = None) -> OutputFailure:
    """``exc`` (the environment refused: a full disk, a permission, ...) naming the output the
    user asked for instead of our temporary name (or nothing, as a failed ``write`` does).

    Parameters
    ----------
    exc : OSError
        What the system said.
    target : Path
        The output the user asked for.
    tmp : Path, optional
        Our temporary file or folder for it (a name below it maps to the same name below ``target``).

    Returns
    -------
    OutputFailure

    Examples
    --------
    >>> import errno
    >>> str(output_failure(OSError(errno.ENOSPC, "No space left on device"), Path("out/m.json")))
    'out/m.json: cannot write output: No space left on device'
    """
    name = os.fspath(exc.filename) if exc.filename is not None else None
    if name is None or tmp is None:
        name = os.fspath(target)
    elif name.startswith(os.fspath(tmp)):
        name = os.fspath(target) + name[len(os.fspath(tmp)):]
    cause = exc.strerror or str(exc) or type(exc).__name__
    return OutputFailure(exc.errno, f"cannot write output: {cause}", name)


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
    path = check_writable(path, folder=False)
    suffix = suffix if suffix is not None else path.suffix
    mode = _file_mode(path)
    tmp_path = None
    try:
        with signals_deferred():   # Ctrl-C or SIGTERM inside mkstemp would leave the file behind
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent or ".")
            os.close(fd)
            tmp_path = Path(tmp)
            os.chmod(tmp_path, mode)  # mkstemp makes 0600: a replaced file keeps its mode, a new one the umask's
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException as exc:
        if tmp_path is not None:
            with contextlib.suppress(FileNotFoundError):
                tmp_path.unlink()
        if refused_temporary(exc, tmp_path):
            raise output_failure(exc, path, tmp_path) from None
        raise


def refused_temporary(exc: BaseException, tmp: Path | None) -> bool:
    """Whether ``exc`` is the environment refusing to write our temporary ``tmp`` (a full disk:
    no file name; a permission: the temporary's name; no temporary yet: making it failed), not
    an error about an input.

    Parameters
    ----------
    exc : BaseException
        What the block raised.
    tmp : Path or None
        Our temporary (None: not made yet).

    Returns
    -------
    bool

    Examples
    --------
    >>> import errno
    >>> refused_temporary(OSError(errno.ENOSPC, "No space left on device"), Path(".a.json.x.tmp"))
    True
    >>> refused_temporary(FileNotFoundError(2, "No such file", "input.csv"), Path(".a.json.x.tmp"))
    False
    """
    if not isinstance(exc, OSError) or isinstance(exc, OutputFailure):
        return False
    return tmp is None or exc.filename is None or os.fspath(exc.filename).startswith(os.fspath(tmp))


def _file_mode(path: Path) -> int:
    """The mode a file written at ``path`` gets: the replaced file's, else ``0o666`` less the umask."""
    try:
        return stat.S_IMODE(path.stat().st_mode) if path.is_file() else 0o666 & ~current_umask()
    except OSError:
        return 0o666 & ~current_umask()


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
