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

__all__ = ["read_columns", "write_columns"]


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
        frame = pd.read_csv(path, skipinitialspace=True)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError, ValueError) as exc:
        raise UserInputError(f"{path}: unreadable {what} ({str(exc).splitlines()[0]})") from None
    names = {str(c).strip().lower(): c for c in frame.columns}
    missing = [c for c in columns if c.lower() not in names]
    if missing:
        raise UserInputError(f"{path}: {what} has no column {', '.join(missing)} "
                             f"(expected columns {', '.join(columns)}; found {', '.join(map(str, frame.columns))})")
    out = np.empty((len(frame), len(columns)))
    for j, c in enumerate(columns):
        values = pd.to_numeric(frame[names[c.lower()]], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise UserInputError(f"{path}: row {bad[0] + 2}: {c} is not a finite number")
        out[:, j] = values
    if len(out) < min_rows:
        raise UserInputError(f"{path}: {len(out)} rows in the {what}; at least {min_rows} needed")
    return out


def write_columns(path: str | os.PathLike, columns: Sequence[str], values: np.ndarray) -> Path:
    """Write ``values`` (rows x columns) as a CSV with a header, atomically.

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
