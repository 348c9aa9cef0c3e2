"""Column names with units in the tables a study writes (issue 25 item 6).

Inside the library a stroke's quantities keep their short names (``a1``, ``b1``, ``impact_speed``,
:data:`puttstat.phases.PHASE_NAMES`); the files name them with their units: ``a1_cm``,
``b1_rad_per_frame``, ``c1_rad``, ``mse_cm2``, the phases as :data:`puttstat.phases.PHASE_OUTPUT_NAMES`
(``impact_speed_m_s``, ``putt_duration_s``, ...), and a standard deviation as the quantity's name
then ``_sd`` (``impact_speed_m_s_sd``). :func:`written_name` gives a file's name,
:func:`library_names` turns a table read back (this layout or the one before, without units)
into the library's names.

Examples
--------
>>> written_name("b2"), written_name("impact_speed_sd"), written_name("player")
('b2_rad_per_frame', 'impact_speed_m_s_sd', 'player')
"""
from __future__ import annotations

import re

from .phases import PHASE_OUTPUT_NAMES

__all__ = ["written_name", "library_name", "library_names"]

#: the unit of each sinusoid parameter: amplitude (cm), angular frequency (rad/frame), phase (rad)
_PARAM_UNITS = {"a": "cm", "b": "rad_per_frame", "c": "rad"}
_OTHER_UNITS = {"mse": "mse_cm2"}


def written_name(name: str) -> str:
    """The column name a file uses for the library's ``name`` (the unit appended where there is one).

    Parameters
    ----------
    name : str
        A library name: ``a1``, ``b3``, ``mse``, a phase, any of them followed by ``_sd``, or another
        column (returned unchanged).

    Returns
    -------
    str

    Examples
    --------
    >>> written_name("a1"), written_name("mse"), written_name("time_s")
    ('a1_cm', 'mse_cm2', 'putt_duration_s')
    """
    if name.endswith("_sd") and name != "_sd":
        base = name[:-3]
        return f"{written_name(base)}_sd" if written_name(base) != base else name
    param = re.fullmatch(r"([abc])(\d+)", name)
    if param:
        return f"{name}_{_PARAM_UNITS[param.group(1)]}"
    return PHASE_OUTPUT_NAMES.get(name, _OTHER_UNITS.get(name, name))


def library_name(column: str) -> str:
    """The library's name of a file's column (either layout): the inverse of :func:`written_name`.

    Parameters
    ----------
    column : str
        A column as a file names it.

    Returns
    -------
    str

    Examples
    --------
    >>> library_name("b1_rad_per_frame"), library_name("b1"), library_name("impact_speed_m_s_sd")
    ('b1', 'b1', 'impact_speed_sd')
    """
    if column.endswith("_sd"):
        base = library_name(column[:-3])
        return f"{base}_sd"
    param = re.fullmatch(r"([abc])(\d+)_(cm|rad_per_frame|rad)", column)
    if param and _PARAM_UNITS[param.group(1)] == param.group(3):
        return f"{param.group(1)}{param.group(2)}"
    inverse = {v: k for k, v in {**PHASE_OUTPUT_NAMES, **_OTHER_UNITS}.items()}
    return inverse.get(column, column)


def library_names(frame):
    """A table read from a file with its columns renamed to the library's names (either layout).

    Parameters
    ----------
    frame : pandas.DataFrame
        As read (``fits.csv`` of this layout or the one before it).

    Returns
    -------
    pandas.DataFrame
        The same table, columns renamed.

    Examples
    --------
    >>> import pandas as pd
    >>> list(library_names(pd.DataFrame(columns=["player", "a1_cm", "mse_cm2", "impact_speed"])).columns)
    ['player', 'a1', 'mse', 'impact_speed']
    """
    return frame.rename(columns={c: library_name(str(c)) for c in frame.columns})
