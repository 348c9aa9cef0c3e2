"""A study table in a CSV file and back: the ``x`` list as one ``x_<name>`` column per parameter.

:func:`table_for_csv` (what :meth:`swarmfit.study.StudyResult.to_csv` writes), :func:`table_from_csv`
(reading it back) and :func:`x_column` (a parameter's column name); re-exported by :mod:`swarmfit.study`.

Examples
--------
>>> import pandas as pd
>>> t = pd.DataFrame({"problem": ["p"], "fun": [0.0], "x": [[1.0, 2.0]]})
>>> list(table_for_csv(t, {"p": ["a", "b"]}).columns)
['problem', 'fun', 'x_a', 'x_b']
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

__all__ = ["x_column", "table_for_csv", "table_from_csv"]


def x_column(name: str) -> str:
    """The CSV column of a parameter: ``x_<name>`` (``x_0`` for the default name ``x0``).

    Parameters
    ----------
    name : str
        A parameter name (:attr:`swarmfit.Problem.names`).

    Returns
    -------
    str

    Examples
    --------
    >>> x_column("x3"), x_column("a1")
    ('x_3', 'x_a1')
    """
    return f"x_{name[1:]}" if name[:1] == "x" and name[1:].isdigit() else f"x_{name}"


def table_for_csv(table: pd.DataFrame, param_names: Mapping[str, Sequence[str]] | None = None) -> pd.DataFrame:
    """A copy of a study table for a CSV file: ``x`` split into one column per parameter.

    The columns are ``x_<name>`` (:func:`x_column`) in the order of the parameters, the union
    over the problems; a problem without a parameter leaves its cell empty.

    Parameters
    ----------
    table : pd.DataFrame
        :attr:`StudyResult.table`.
    param_names : Mapping[str, sequence of str], optional
        Problem -> parameter names (:attr:`StudyResult.param_names`); default ``x0, x1, ...``.

    Returns
    -------
    pd.DataFrame

    Examples
    --------
    >>> t = pd.DataFrame({"problem": ["p", "q"], "fun": [0.0, 1.0], "x": [[1.0, 2.0], [3.0]]})
    >>> table_for_csv(t, {"p": ["a", "b"], "q": ["a"]}).to_dict("list")
    {'problem': ['p', 'q'], 'fun': [0.0, 1.0], 'x_a': [1.0, 3.0], 'x_b': [2.0, nan]}
    """
    names = dict(param_names or {})
    per_row = [list(names.get(p) or [f"x{i}" for i in range(len(x))]) for p, x in zip(table["problem"], table["x"])]
    columns = list(dict.fromkeys(x_column(n) for row in per_row for n in row))
    cells = {c: np.full(len(table), np.nan) for c in columns}
    for k, (row, x) in enumerate(zip(per_row, table["x"])):
        for n, v in zip(row, x):
            cells[x_column(n)][k] = float(v)
    out = table.drop(columns=["x"]).reset_index(drop=True)
    return pd.concat([out, pd.DataFrame(cells)], axis=1)


def table_from_csv(frame: pd.DataFrame) -> pd.DataFrame:
    """A study table read back from a CSV file: the ``x_<name>`` columns (or, in files written
    before them, the JSON text of ``x``) as the list ``x``.

    Parameters
    ----------
    frame : pd.DataFrame
        ``pd.read_csv`` of a ``runs.csv`` (:func:`table_for_csv`).

    Returns
    -------
    pd.DataFrame
        The columns other than ``x_*``, and ``x`` (a list of floats per row, empty cells dropped).

    Examples
    --------
    >>> t = pd.DataFrame({"fun": [0.0], "x": [[1.0, 2.0]], "problem": ["p"]})
    >>> table_from_csv(table_for_csv(t))["x"].tolist()
    [[1.0, 2.0]]
    >>> table_from_csv(pd.DataFrame({"fun": [0.0], "x": ["[1.0, 2.0]"]}))["x"].tolist()
    [[1.0, 2.0]]
    """
    import json

    out = frame.copy()
    if "x" in out:                                       # a file written before the x_<name> columns
        out["x"] = [json.loads(v) if isinstance(v, str) else v for v in out["x"]]
        return out
    xs = [c for c in out.columns if str(c).startswith("x_")]
    values = out[xs].to_numpy(dtype=float)
    out = out.drop(columns=xs)
    out["x"] = [[float(v) for v in row if np.isfinite(v)] for row in values]
    return out
