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
from .io import atomic_path, is_stream, read_text_input, stream_name

__all__ = ["LARGEST_MAGNITUDE", "read_columns", "read_text_table", "write_columns", "numeric_columns",
           "check_magnitude", "check_unique_columns"]

#: the largest magnitude accepted in a numeric table: squares and products of two values (normal
#: equations, distances, variances) stay finite (1e150 ** 2 = 1e300 < 1.8e308) with a factor of 1e8
#: to spare for sums over many rows. Far beyond any measurement; a reader whose values are raised
#: to higher powers (a polynomial's design matrix) passes a tighter ``largest``.
LARGEST_MAGNITUDE = 1e150


def read_columns(path, columns: Sequence[str], *, what: str = "CSV file",
                 min_rows: int = 1) -> np.ndarray:
    """The named numeric columns of a CSV file, as a ``(rows, len(columns))`` float array.

    Column names are matched after stripping spaces and case. Other columns are ignored.

    Parameters
    ----------
    path : str, os.PathLike or file object
        The file, or an open file (``sys.stdin``, ``io.StringIO``).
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
        Unreadable, a missing or duplicated column, a non-numeric, non-finite or too large value
        (naming the row and column), fewer than ``min_rows`` rows.
    """
    name = stream_name(path) if is_stream(path) else str(path)
    frame = read_text_table(path, what)
    out = numeric_columns(frame, columns, name, what)
    if len(out) < min_rows:
        raise UserInputError(f"{name}: {len(out)} rows in the {what}; at least {min_rows} needed")
    return out


def read_text_table(path, what: str = "CSV file"):
    """A CSV file's cells as text, the header's names kept as written (duplicates included).

    pandas renames a repeated column (the second ``x`` becomes ``x.1``), which would hide it;
    here the first line is read as the header itself, so :func:`numeric_columns` sees both.
    Blank lines are skipped; spaces after a comma are dropped.

    Parameters
    ----------
    path : str, os.PathLike or file object
        The file, or an open file (``sys.stdin``, ``io.StringIO``).
    what : str
        What the file is, for messages ("points file", "ruler file").

    Returns
    -------
    pandas.DataFrame
        Every cell a string; columns named by the header as written (possibly repeated).

    Raises
    ------
    InputFileNotFound
        No such file.
    UserInputError
        Empty, not text, or rows longer than the header.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "dup.csv")
    >>> _ = open(p, "w").write("x,y,x\\n1,2,3\\n")
    >>> list(read_text_table(p).columns)
    ['x', 'y', 'x']
    >>> import io
    >>> read_text_table(io.StringIO("a,b\\n1,2\\n")).values.tolist()
    [['1', '2']]
    """
    import pandas as pd  # heavy; only readers need it

    if is_stream(path):
        import io

        path, text = read_text_input(path, what)
        source = io.StringIO(text)
    else:
        path = source = Path(path)
        if not path.is_file():
            raise InputFileNotFound(f"{path}: no such {what}")
    try:
        cells = pd.read_csv(source, dtype=str, keep_default_na=False, skipinitialspace=True, header=None)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise UserInputError(f"{path}: unreadable {what} ({str(exc).splitlines()[0]})") from None
    frame = cells.iloc[1:].reset_index(drop=True)
    frame.columns = [str(c) for c in cells.iloc[0].tolist()]
    return frame


def numeric_columns(frame, columns: Sequence[str], where: str, what: str = "table", *,
                    largest: float = LARGEST_MAGNITUDE) -> np.ndarray:
    """The named columns of a table read as text, checked to be finite numbers of sane size.

    Column names are matched after stripping spaces and case; other columns are ignored. A used
    column that appears twice is refused (read the file with :func:`read_text_table`, which keeps
    the header as written; pandas' own reader renames the second ``x`` to ``x.1``).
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
    largest : float
        The largest magnitude accepted (:func:`check_magnitude`).

    Returns
    -------
    ndarray, shape (rows, len(columns))

    Raises
    ------
    UserInputError
        A missing or repeated column, or a cell that is not a finite number or beyond ``largest``
        (naming row and column).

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
    header = [str(c).strip() for c in frame.columns]
    check_unique_columns(header, columns, where)
    position = {name.lower(): k for k, name in enumerate(header)}
    missing = [c for c in columns if c.lower() not in position]
    if missing:
        raise UserInputError(f"{where}: missing column {', '.join(map(repr, missing))} in the {what} "
                             f"(expected columns {', '.join(columns)}; found "
                             f"{', '.join(header) or 'none'})")
    out = np.empty((len(frame), len(columns)))
    for j, c in enumerate(columns):
        for i, v in enumerate(frame.iloc[:, position[c.lower()]].tolist()):
            try:
                out[i, j] = float(v)
            except (TypeError, ValueError):
                raise UserInputError(f"{where}: row {i + 1}: {c} {v!r} is not a number") from None
            if not np.isfinite(out[i, j]):
                raise UserInputError(f"{where}: row {i + 1}: {c} is {v!r} (not a finite number)")
    check_magnitude(out, where, columns, largest=largest)
    return out


def check_unique_columns(header: Sequence[str], columns: Sequence[str], where: str) -> None:
    """Refuse a header in which one of ``columns`` appears more than once.

    Names are compared after stripping spaces and case, as the readers match them; a repeated
    column that is not used is left alone.

    Parameters
    ----------
    header : sequence of str
        The file's column names as written.
    columns : sequence of str
        The columns the reader uses.
    where : str
        The file name, for messages.

    Raises
    ------
    UserInputError
        Naming the column and its (1-based) positions.

    Examples
    --------
    >>> check_unique_columns(["x", "y", "note", "note"], ["x", "y"], "a.csv")
    >>> check_unique_columns(["x", "y", " X"], ["x", "y"], "a.csv")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: a.csv: column 'x' appears twice (columns 1 and 3)
    """
    keys = [str(h).strip().lower() for h in header]
    for c in columns:
        at = [k + 1 for k, key in enumerate(keys) if key == c.lower()]
        if len(at) > 1:
            times = "twice" if len(at) == 2 else f"{len(at)} times"
            where_at = ", ".join(map(str, at[:-1])) + f" and {at[-1]}"
            raise UserInputError(f"{where}: column {c!r} appears {times} (columns {where_at})")


def check_magnitude(values, where: str, columns: Sequence[str], *, largest: float = LARGEST_MAGNITUDE,
                    first_row: int = 1, why: str = "too large to compute with") -> None:
    """Refuse a value whose magnitude exceeds ``largest``, naming its row and column.

    Checked before any computation, so a 1e300 in a table is named, not a numpy overflow
    warning or a singular matrix later.

    Parameters
    ----------
    values : array_like, shape (rows, len(columns))
        Finite numbers.
    where : str
        The file name, for messages.
    columns : sequence of str
        The columns' names, in order.
    largest : float
        The largest magnitude accepted (default :data:`LARGEST_MAGNITUDE`).
    first_row : int
        The number of the first row in messages (1: the first data row, header not counted).
    why : str
        What such a value is, for messages (a field with a physical range says which).

    Raises
    ------
    UserInputError
        The first offending value (row-major), as ``FILE: row R: COLUMN is V (beyond ±LARGEST: WHY)``.

    Examples
    --------
    >>> check_magnitude([[1.0, 2.0], [3.0, 1e300]], "a.csv", ["x", "y"])
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: a.csv: row 2: y is 1e+300 (beyond ±1e+150: too large to compute with)
    """
    values = np.asarray(values, dtype=float).reshape(-1, len(columns))
    with np.errstate(invalid="ignore"):
        bad = np.argwhere(~(np.abs(values) <= largest))
    if bad.size:
        i, j = bad[0]
        raise UserInputError(f"{where}: row {i + first_row}: {columns[j]} is {values[i, j]:g} "
                             f"(beyond ±{largest:g}: {why})")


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
