"""Checks on the set of files a command is given: the same file twice is named, not counted twice.

Two names are the same file when they lead to the same inode (``os.path.samefile``): a symbolic
or hard link, ``./a.png`` against ``a.png``, a path through another folder. A name that does not
exist is left to the reader, which names it.

Examples
--------
>>> import tempfile, os
>>> d = tempfile.mkdtemp()
>>> _ = open(os.path.join(d, "a.csv"), "w").write("x\\n1\\n")
>>> check_distinct_files([os.path.join(d, "a.csv"), os.path.join(d, ".", "a.csv")], "point clouds")
Traceback (most recent call last):
...
swarmfit.errors.UserInputError: ...a.csv: given twice as point clouds (the same file as ...a.csv)
"""
from __future__ import annotations

import os
from typing import Sequence

from .errors import UserInputError

__all__ = ["same_file", "check_distinct_files"]


def _identity(path: str | os.PathLike) -> tuple | None:
    """(device, inode) of the file ``path`` leads to, or None when it cannot be read."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """True when ``a`` and ``b`` name one existing file (links and ``./`` followed).

    Parameters
    ----------
    a, b : str or os.PathLike
        Two paths.

    Returns
    -------
    bool
        False when either does not exist.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> _ = open(os.path.join(d, "a"), "w").write("")
    >>> same_file(os.path.join(d, "a"), os.path.join(d, "..", os.path.basename(d), "a"))
    True
    """
    ia = _identity(a)
    return ia is not None and ia == _identity(b)


def check_distinct_files(paths: Sequence[str | os.PathLike], what: str = "inputs") -> None:
    """Refuse a list of input files in which one file appears twice.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        The inputs, in the order given.
    what : str
        What they are, for the message ("tiles", "images of the focus stack").

    Raises
    ------
    UserInputError
        ``LATER: given twice as WHAT (the same file as EARLIER)``, for the first repeat.

    Examples
    --------
    >>> check_distinct_files(["no/such/a.png", "no/such/a.png"])   # missing: left to the reader
    """
    seen: dict[tuple, str] = {}
    for p in paths:
        key = _identity(p)
        if key is None:
            continue
        if key in seen:
            raise UserInputError(f"{p}: given twice as {what} (the same file as {seen[key]})")
        seen[key] = str(p)
