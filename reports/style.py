"""One matplotlib style for every figure of every report.

Build a report's figures inside ``with style():`` and make each with :func:`figure`
(colour-blind-safe Okabe-Ito cycle, light grid, no top or right spines, sizes for a
report column): rcParams apply to text and lines as they are drawn, so the whole
figure code runs inside the context.

Examples
--------
>>> with style():
...     fig, ax = figure()
...     _ = ax.plot([0, 1], [0, 1])
>>> _ = ax.plot([0, 1], [0, 1])
>>> from reports.document import Figure
>>> Figure.from_matplotlib(fig, "A line.").svg.startswith("<svg")
True
"""
from __future__ import annotations

from typing import Any

__all__ = ["PALETTE", "RC", "figure", "style"]

#: Okabe & Ito (2008) colour-blind-safe palette
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000")

#: the rcParams of the house style
RC: dict[str, Any] = {
    "figure.figsize": (6.4, 3.6),
    "figure.dpi": 100,
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.labelsize": 9,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.color": "#dddddd",
    "grid.linewidth": 0.6,
    "legend.frameon": False,
    "legend.fontsize": 8,
    "lines.linewidth": 1.4,
    "lines.markersize": 4,
    "savefig.transparent": False,
    "svg.fonttype": "path",
    # tick labels say the values themselves: no "1e-8+1.8458882" offset over an axis (issue 23)
    "axes.formatter.useoffset": False,
    "axes.formatter.limits": (-9, 9),   # nor a "1e6" multiplier: plain numbers up to 1e9
    # titles at the top of their axes: with no top ticks and no offset text (above) the automatic
    # placement never moves them, and it measures every tick label of the y axis at each draw
    "axes.titley": 1.0,
}


def style():
    """A context manager applying the house style (``matplotlib.rc_context``).

    Returns
    -------
    contextmanager
    """
    import matplotlib as mpl  # heavy; only when figures are made
    from cycler import cycler

    return mpl.rc_context({**RC, "axes.prop_cycle": cycler(color=list(PALETTE))})


def figure(nrows: int = 1, ncols: int = 1, *, width: float = 6.4, height: float | None = None, **kwargs):
    """A new figure and axes (``matplotlib.pyplot.subplots``); call it inside :func:`style`.

    Parameters
    ----------
    nrows, ncols : int
        Panel grid.
    width, height : float
        Inches (height defaults to 3.6 per row, capped at 9).
    **kwargs
        Passed to ``subplots`` (``sharex``, ``squeeze``, ...).

    Returns
    -------
    (Figure, Axes or array of Axes)
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if height is None:
        height = 3.6 if nrows == 1 else min(9.0, 2.4 * nrows)
    return plt.subplots(nrows, ncols, figsize=(width, height), constrained_layout=True, **kwargs)
