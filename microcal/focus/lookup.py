"""The height-from-focus lookup table and its inverse (focus position to height).

The microscope paper (Ryan et al. 2022, section 3) stores the fitted calibration as a
lookup table "with any preferred number of points"; here each row also carries the 90 %
credible band of the curve and the 90 % prediction band of a new measurement, and the
inverse query turns a focus position into a height with an interval.

Examples
--------
>>> from microcal.synth.focus import calibration_table
>>> from microcal.focus.fit import fit_focus
>>> lk = lookup_table(fit_focus(calibration_table(120, seed=0).table, 3), step=0.1)
>>> out = height_from_steps(lk, 100.0)
>>> out["lo"] < out["height_mm"] < out["hi"]
True
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from swarmfit.errors import UserInputError

from .fit import Calibration

__all__ = ["lookup_table", "height_from_steps"]


def lookup_table(fit: Calibration, step: float = 0.01, bands: dict | None = None,
                 grid: np.ndarray | None = None) -> pd.DataFrame:
    """The lookup table over the calibrated heights every ``step`` mm.

    Parameters
    ----------
    fit : Calibration
    step : float
        Height resolution (mm).
    bands : dict, optional
        Precomputed ``focus_steps, lo, hi, pred_lo, pred_hi`` on ``grid`` (a posterior's);
        default the analytic bands.
    grid : ndarray, optional
        The heights of ``bands``.

    Returns
    -------
    DataFrame
        Columns ``height_mm, focus_steps, lo, hi, pred_lo, pred_hi``.

    Examples
    --------
    >>> from microcal.synth.focus import calibration_table
    >>> from microcal.focus.fit import fit_focus
    >>> fit = fit_focus(calibration_table(100, seed=2).table, order=3)
    >>> lookup_table(fit, step=0.5).columns.tolist()
    ['height_mm', 'focus_steps', 'lo', 'hi', 'pred_lo', 'pred_hi']
    """
    if not (np.isfinite(step) and step > 0):
        raise UserInputError(f"step: expected a positive height step in mm, got {step!r}", parameter="step")
    lo, hi = fit.height_range
    if grid is None:
        n = int(np.floor((hi - lo) / step + 1e-9)) + 1
        if n < 2:
            raise UserInputError(f"step: {step} mm is wider than the calibrated range {lo:g}..{hi:g} mm",
                                 parameter="step")
        if n > 10_000_000:
            raise UserInputError(f"step: {step} mm gives {n} rows; choose a coarser step", parameter="step")
        grid = lo + step * np.arange(n)
    b = fit.bands(grid) if bands is None else bands
    frame = pd.DataFrame({"height_mm": grid, **{k: np.asarray(b[k]) for k in
                                                ("focus_steps", "lo", "hi", "pred_lo", "pred_hi")}})
    return frame


def _invert(x: np.ndarray, grid: np.ndarray, value: float) -> float:
    """The grid point where the monotone ``x(grid)`` reaches ``value`` (linear interpolation)."""
    if x[-1] < x[0]:
        x, grid = x[::-1], grid[::-1]
    return float(np.interp(value, x, grid))


def height_from_steps(lookup: pd.DataFrame, focus_steps: float, where: str = "lookup") -> dict:
    """Height of an object from its focus position, with a 90 % interval.

    The height is the inverse of the fitted curve; the interval inverts the prediction
    band (the heights whose 90 % prediction interval contains ``focus_steps``: the
    classical inverse-prediction interval), clipped to the calibrated range.

    Parameters
    ----------
    lookup : DataFrame
        A :func:`lookup_table`.
    focus_steps : float
    where : str
        File name for messages.

    Returns
    -------
    dict
        ``height_mm, lo, hi``.

    Examples
    --------
    >>> lk = pd.DataFrame({"height_mm": [0.0, 1.0, 2.0], "focus_steps": [0.0, 10.0, 20.0],
    ...                    "lo": [-1, 9, 19], "hi": [1, 11, 21], "pred_lo": [-2, 8, 18], "pred_hi": [2, 12, 22]})
    >>> height_from_steps(lk, 10.0)
    {'height_mm': 1.0, 'lo': 0.8, 'hi': 1.2}
    """
    if not np.isfinite(focus_steps):
        raise UserInputError(f"focus_steps: expected a finite number, got {focus_steps!r}", parameter="focus_steps")
    grid = lookup["height_mm"].to_numpy(float)
    curve = lookup["focus_steps"].to_numpy(float)
    low, high = float(min(curve[0], curve[-1])), float(max(curve[0], curve[-1]))
    if not low <= focus_steps <= high:
        raise UserInputError(f"{where}: focus position {focus_steps:g} steps is outside the calibrated "
                             f"range {low:.3f}..{high:.3f} steps ({grid[0]:g}..{grid[-1]:g} mm)")
    h = _invert(curve, grid, focus_steps)
    a = _invert(lookup["pred_hi"].to_numpy(float), grid, focus_steps)
    b = _invert(lookup["pred_lo"].to_numpy(float), grid, focus_steps)
    lo, hi = min(a, b), max(a, b)
    return {"height_mm": round(h, 10), "lo": round(lo, 10), "hi": round(hi, 10)}
