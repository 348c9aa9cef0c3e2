"""Reading and writing numeric CSV tables a user names, with one-line errors.

Examples
--------
>>> import tempfile, os
>>> p = os.path.join(tempfile.mkdtemp(), "pts.csv")
>>> _ = open(p, "w").write("x,y\\n1,2\\n3,4\\n")
>>> read_columns(p, ["x", "y"]).tolist()
[[1.0, 2.0], [3.0, 4.0]]
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import InputFileNotFound, UserInputError
from .io import atomic_path

__all__ = ["read_columns", "write_columns", "numeric_columns"]


def read_columns(path: str | os.PathLike, columns: Sequence[str], *, what: str = "CSV file",
                 min_rows: int = 1) -> np.ndarray:
    """The named numeric columns of a CSV file, as a ``(rows, len(columns))`` float array.

    Column names are matched after stripping spaces and case. Other columns are ignored.

    Parameters
    ----------
    path : path
    columns : sequence of str
    what : str
        What the file is, for messages ("points file", "ruler").
    min_rows : int
        Fewest rows accepted.

    Returns
    -------
    ndarray

    Raises
    ------
    InputFileNotFound
        No such file.
    UserInputError
        Unreadable, a missing column, a non-numeric or non-finite value (naming the row),
        fewer than ``min_rows`` rows.
    """
    import pandas as pd  # heavy; only readers need it

    path = Path(path)
    if not path.is_file():
        raise InputFileNotFound(f"{path}: no such {what}")
    try:
        frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise UserInputError(f"{path}: unreadable {what} ({str(exc).splitlines()[0]})") from None
    out = numeric_columns(frame, columns, str(path), what)
    if len(out) < min_rows:
        raise UserInputError(f"{path}: {len(out)} rows in the {what}; at least {min_rows} needed")
    return out


def numeric_columns(frame, columns: Sequence[str], where: str, what: str = "table") -> np.ndarray:
    """The named columns of a table read as text, checked to be finite numbers.

    Column names are matched after stripping spaces and case; other columns are ignored.
    Rows are numbered from 1 for the first data row (the header is not counted).

    Parameters
    ----------
    frame : pandas.DataFrame
        Cells as read from a file (strings or numbers).
    columns : sequence of str
    where : str
        The file name, for messages.
    what : str
        What the file is, for messages.

    Returns
    -------
    ndarray, shape (rows, len(columns))

    Raises
    ------
    UserInputError
        A missing column, or a cell that is not a finite number (naming row and column).

    Examples
    --------
    >>> import pandas as pd
    >>> numeric_columns(pd.DataFrame({"X ": ["1", "2"], "y": ["3", "4"]}), ["x", "y"], "a.csv").tolist()
    [[1.0, 3.0], [2.0, 4.0]]
    >>> numeric_columns(pd.DataFrame({"x": ["1", "nan"]}), ["x"], "a.csv")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: a.csv: row 2: x is 'nan' (not a finite number)
    """
    names = {str(c).strip().lower(): c for c in frame.columns}
    missing = [c for c in columns if c.lower() not in names]
    if missing:
        raise UserInputError(f"{where}: missing column {', '.join(map(repr, missing))} in the {what} "
                             f"(expected columns {', '.join(columns)}; found "
                             f"{', '.join(str(c).strip() for c in frame.columns) or 'none'})")
    out = np.empty((len(frame), len(columns)))
    for j, c in enumerate(columns):
        for i, v in enumerate(frame[names[c.lower()]].tolist()):
            try:
                out[i, j] = float(v)
            except (TypeError, ValueError):
                raise UserInputError(f"{where}: row {i + 1}: {c} {v!r} is not a number") from None
            if not np.isfinite(out[i, j]):
                raise UserInputError(f"{where}: row {i + 1}: {c} is {v!r} (not a finite number)")
    return out


def write_columns(path: str | os.PathLike, columns: Sequence[str], values: np.ndarray) -> Path:
    """Write ``values`` (rows x columns) as a CSV with a header, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (replaced atomically).
    columns : sequence of str
        Header names.
    values : array_like
        Numbers, reshaped to ``(rows, len(columns))``; every one finite.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    UserInputError
        A value is NaN or infinite (nothing is written).

    Examples
    --------
    >>> import tempfile, os
    >>> p = write_columns(os.path.join(tempfile.mkdtemp(), "o.csv"), ["x", "y"], np.ones((1, 2)))
    >>> p.read_text()
    'x,y\\n1.0,1.0\\n'
    """
    values = np.asarray(values, dtype=float).reshape(-1, len(columns))
    if not np.all(np.isfinite(values)):
        raise UserInputError(f"{path}: refusing to write non-finite values")
    lines = [",".join(columns)] + [",".join(repr(float(v)) for v in row) for row in values]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)
