"""The figures of a study report (``puttstat report``), drawn from a saved study with the
house style of :mod:`reports.style`: trial fits with their 90 % posterior bands (golf
paper Figs. 5-8), the per-sinusoid ellipse panels with both outlier rules (Figs. 11-13),
the average trajectories (Fig. 14), posterior diagnostics (corner plot, tau and
acceptance), the attribution evaluation (confusion matrix, reliability diagram) and the
optimiser comparison (distributions across runs, time-to-target curves).

Every function takes plain arrays and tables and returns a :class:`reports.Figure`; call
them inside ``with reports.style.style():`` (the report builder does).

Examples
--------
>>> import numpy as np
>>> from reports.style import style
>>> t = np.arange(0.0, 200.0)
>>> with style():
...     fig = trial_panels([{"label": "P1 trial01", "frames": t, "x_cm": np.sin(t / 30),
...                          "params": np.array([1.0, 1 / 30, 0.0]), "draws": None}], "A fit.")
>>> fig.svg.startswith("<svg")
True
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from reports import Figure
from reports.style import PALETTE, figure

from .signature import model_curve

__all__ = ["curve_band", "trial_panels", "ellipse_figure", "average_figure", "corner_figure",
           "diagnostics_figure", "confusion_figure", "reliability_figure", "distribution_figure",
           "time_to_target_figure", "small_multiples", "BAND_PROB", "RASTER_DPI", "SMALL_MULTIPLES_DPI"]

#: the credible level of the bands
BAND_PROB = 0.90
#: resolution of the dense data drawn as one image inside a figure's SVG (points, bands, posterior
#: draws; axes, ticks and text stay vector)
RASTER_DPI = 150
#: the same for the small multiples of every trial (180 panels in six figures of a 6 x 30 study)
SMALL_MULTIPLES_DPI = 110


def curve_band(params, draws, t, prob: float = BAND_PROB):
    """The fitted curve on ``t`` and the central ``prob`` band of the posterior curves.

    Parameters
    ----------
    params : array (3K,)
        The point fit.
    draws : array (n, 3K) or None
        Posterior draws.
    t : array
        Frames.
    prob : float

    Returns
    -------
    (ndarray, ndarray or None, ndarray or None)
        Curve, lower and upper band (None without draws).

    Examples
    --------
    >>> c, lo, hi = curve_band([2.0, 0.5, 0.0], np.array([[1.9, 0.5, 0.0], [2.1, 0.5, 0.0]]), [np.pi])
    >>> float(c[0]), round(float(lo[0]), 3), round(float(hi[0]), 3)
    (2.0, 1.91, 2.09)
    """
    params = np.asarray(params, dtype=float)
    curve = model_curve(params.reshape(-1, 3), t)
    if draws is None or len(draws) < 2:
        return curve, None, None
    d = np.asarray(draws, dtype=float)
    many = model_curve(d.reshape(len(d), -1, 3), t)
    lo, hi = np.quantile(many, [(1 - prob) / 2, (1 + prob) / 2], axis=0)
    return curve, lo, hi


def _grid_shape(n: int, ncols: int) -> tuple[int, int]:
    ncols = max(1, min(ncols, n))
    return math.ceil(n / ncols), ncols


def _fixed_grid(nrows: int, ncols: int, width: float, height: float, *, left=0.07, right=0.99, bottom=0.06,
                top=0.96, wspace=0.1, hspace=0.4, **kwargs):
    """A panel grid with fixed margins instead of the house figure's constrained layout
    (which measures every tick label of every panel: seconds for a grid of 30 panels)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False, **kwargs)
    fig.subplots_adjust(left=left, right=right, bottom=bottom, top=top, wspace=wspace, hspace=hspace)
    return fig, axes


def trial_panels(trials: Sequence[dict], caption: str, *, ncols: int = 3, panel_height: float = 1.9,
                 marker_size: float = 2.0, alt: str = "", shared: bool = False) -> Figure:
    """Points, fitted curve and 90 % posterior band of each trial, one panel each.

    Parameters
    ----------
    trials : sequence of dict
        ``label``, ``frames``, ``x_cm``, ``params`` and ``draws`` (or None).
    caption : str
    ncols : int
    panel_height : float
        Inches per row.
    marker_size : float
    alt : str
    shared : bool
        Common axes (tick labels on the outer panels only, no grid) and fixed margins: small
        multiples of many trials, drawn fast (one canvas for all panels instead of a matplotlib
        axes each, see :func:`small_multiples`). The points, curves and bands are drawn as one
        image inside the SVG (:data:`RASTER_DPI`, :data:`SMALL_MULTIPLES_DPI` when shared);
        axes, ticks and titles stay vector.

    Returns
    -------
    reports.Figure
    """
    nrows, ncols = _grid_shape(len(trials), ncols)
    height = min(8.6, panel_height * nrows + 0.3)
    if shared:
        fig = small_multiples([_panel_data(tr) for tr in trials], ncols, height, marker_size)
        return Figure.from_matplotlib(fig, caption, alt=alt, dpi=SMALL_MULTIPLES_DPI, tight=False)
    fig, axes = figure(nrows, ncols, height=height, squeeze=False)
    for ax, tr in zip(axes.flat, trials):
        d = _panel_data(tr)
        if d["lo"] is not None:
            ax.fill_between(d["t"], d["lo"], d["hi"], color=PALETTE[1], alpha=0.45, lw=0, label="90% band",
                            rasterized=True)
        ax.plot(d["frames"], d["x"], ".", color=PALETTE[0], ms=marker_size, label="points", rasterized=True)
        ax.plot(d["t"], d["curve"], color=PALETTE[3], lw=1.0, label="fit", rasterized=True)
        ax.set_title(d["label"], fontsize=7 if nrows > 2 else 9, pad=2)
        ax.tick_params(labelsize=6 if nrows > 2 else 8)
    for ax in list(axes.flat)[len(trials):]:
        ax.set_visible(False)
    axes[0, 0].set_ylabel("x (cm)")
    axes[-1, 0].set_xlabel("frame")
    if nrows <= 2:
        axes[0, 0].legend(fontsize=7, loc="best")
    return Figure.from_matplotlib(fig, caption, alt=alt, dpi=RASTER_DPI)


def _panel_data(tr: dict) -> dict:
    """A trial's points, and its curve and band on 240 frames, with its label."""
    frames = np.asarray(tr["frames"], dtype=float)
    t = np.linspace(0.0, float(frames.max()), 240)
    curve, lo, hi = curve_band(tr["params"], tr.get("draws"), t)
    return {"label": str(tr["label"]), "frames": frames, "x": np.asarray(tr["x_cm"], dtype=float), "t": t,
            "curve": curve, "lo": lo, "hi": hi}


def _limits(lows, highs, margin: float = 0.05) -> tuple[float, float]:
    """The union of each panel's data range widened by ``margin`` of it (matplotlib's autoscale
    of each panel, then the common limits over them)."""
    lows, highs = np.asarray(lows, dtype=float), np.asarray(highs, dtype=float)
    pad = margin * (highs - lows)
    lo, hi = float(np.min(lows - pad)), float(np.max(highs + pad))
    return (lo - 0.5, hi + 0.5) if hi <= lo else (lo, hi)


def _ticks(lo: float, hi: float) -> tuple[list[float], list[str]]:
    """About four ticks inside ``[lo, hi]`` and their labels as the house style writes them
    (matplotlib's formatter, no offset)."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    ticks = [float(v) for v in MaxNLocator(4).tick_values(lo, hi) if lo <= v <= hi]
    fmt = ScalarFormatter(useOffset=False)
    fmt.create_dummy_axis()
    fmt.axis.set_view_interval(lo, hi)
    fmt.set_locs(ticks)
    return ticks, [fmt(v) for v in ticks]


def _width_pt(fig, texts: Sequence[str], size: float) -> float:
    """The widest of ``texts`` at font ``size``, in points."""
    renderer = fig.canvas.get_renderer()
    probe = fig.text(0, 0, "", fontsize=size)
    widths = [0.0]
    for s in texts:
        probe.set_text(s)
        widths.append(probe.get_window_extent(renderer).width * 72 / fig.dpi)
    probe.remove()
    return max(widths)


def _cells(fig, n: int, ncols: int, margins: tuple[float, float, float, float]):
    """Figure fractions (left, right, bottom, top) of each of ``n`` cells of a grid with these
    margins (left, right, bottom, top) and the house gaps."""
    from matplotlib.gridspec import GridSpec

    nrows = math.ceil(n / ncols)
    left, right, bottom, top = margins
    gs = GridSpec(nrows, ncols, figure=fig, left=left, right=right, bottom=bottom, top=top, wspace=0.1,
                  hspace=0.45)
    bottoms, tops, lefts, rights = gs.get_grid_positions(fig)
    return [(lefts[k % ncols], rights[k % ncols], bottoms[k // ncols], tops[k // ncols]) for k in range(n)]


def small_multiples(panels: Sequence[dict], ncols: int, height: float, marker_size: float = 1.2,
                    width: float = 6.4):
    """Panels of trials with common axes, drawn on one canvas.

    One axes over the whole figure holds every panel's data mapped into its cell of a fixed
    grid; the spines and tick marks are two line collections, the tick labels (outer panels
    only) and the titles are text. It looks as a grid of matplotlib axes with common limits
    does, at a fraction of the cost of one axes and its ticks per panel, and its margins are
    measured from the labels, so none is cropped.

    Parameters
    ----------
    panels : sequence of dict
        ``label``, ``frames``, ``x`` (points), ``t``, ``curve`` and ``lo``, ``hi`` (the band, or None).
    ncols : int
    height, width : float
        Inches.
    marker_size : float

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> t = np.arange(50.0)
    >>> fig = small_multiples([{"label": "a", "frames": t, "x": np.sin(t / 9), "t": t, "curve": np.sin(t / 9),
    ...                         "lo": None, "hi": None}] * 4, 2, 3.0)
    >>> len(fig.axes), sum(t.get_text() == "a" for t in fig.axes[0].texts)  # one canvas, four titles
    (1, 4)
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.transforms import ScaledTranslation

    n = len(panels)
    x0, x1 = _limits([0.0] * n, [max(np.nanmax(p["frames"]), p["t"][-1]) for p in panels])
    ys = [np.concatenate([p["x"], p["curve"]] + ([p["lo"], p["hi"]] if p["lo"] is not None else []))
          for p in panels]
    y0, y1 = _limits([np.nanmin(y) for y in ys], [np.nanmax(y) for y in ys])
    xt, xlab = _ticks(x0, x1)
    yt, ylab = _ticks(y0, y1)
    fig = plt.figure(figsize=(width, height))
    label_pt = 7 + _width_pt(fig, ylab, 6) + 4  # tick, pad, the widest y tick label, the label's pad
    half_last = _width_pt(fig, xlab[-1:], 6) / 2  # the last x tick label may stand at the right end
    cells = _cells(fig, n, ncols, ((label_pt + 11) / 72 / width, 1 - (half_last + 3) / 72 / width,
                                   (18 + 11) / 72 / height, 1 - 11 / 72 / height))
    canvas = fig.add_axes((0, 0, 1, 1), label="small multiples")
    canvas.set_axis_off()
    canvas.set_xlim(0, 1)
    canvas.set_ylim(0, 1)

    def shifted(dx_pt: float, dy_pt: float):
        return fig.transFigure + ScaledTranslation(dx_pt / 72, dy_pt / 72, fig.dpi_scale_trans)

    spines, marks = [], []
    tx, ty = 3.5 / 72 / width, 3.5 / 72 / height  # tick length in figure fractions
    for k, (p, (L, R, B, T)) in enumerate(zip(panels, cells)):
        def fx(v, L=L, R=R):
            return L + (np.asarray(v, dtype=float) - x0) / (x1 - x0) * (R - L)

        def fy(v, B=B, T=T):
            return B + (np.asarray(v, dtype=float) - y0) / (y1 - y0) * (T - B)

        if p["lo"] is not None:
            canvas.fill_between(fx(p["t"]), fy(p["lo"]), fy(p["hi"]), color=PALETTE[1], alpha=0.45, lw=0,
                                rasterized=True)
        canvas.plot(fx(p["frames"]), fy(p["x"]), ".", color=PALETTE[0], ms=marker_size, rasterized=True)
        canvas.plot(fx(p["t"]), fy(p["curve"]), color=PALETTE[3], lw=1.0, rasterized=True)
        spines += [[(L, B), (R, B)], [(L, B), (L, T)]]
        marks += [[(x, B), (x, B - ty)] for x in fx(xt)] + [[(L, y), (L - tx, y)] for y in fy(yt)]
        canvas.text((L + R) / 2, T, p["label"], fontsize=7, ha="center", va="baseline", transform=shifted(0, 2))
        if k + ncols >= n:  # nothing below: the x tick labels
            for x, s in zip(fx(xt), xlab):
                canvas.text(x, B, s, fontsize=6, ha="center", va="top", transform=shifted(0, -7))
        if k % ncols == 0:
            for y, s in zip(fy(yt), ylab):
                canvas.text(L, y, s, fontsize=6, ha="right", va="center_baseline", transform=shifted(-7, 0))
    canvas.add_collection(LineCollection(spines, colors="black", linewidths=0.8, capstyle="projecting",
                                         transform=fig.transFigure))
    canvas.add_collection(LineCollection(marks, colors="black", linewidths=0.8, transform=fig.transFigure))
    L, R, B, T = cells[0]
    canvas.text(L, (B + T) / 2, "x (cm)", rotation=90, ha="right", va="center", transform=shifted(-label_pt, 0))
    L, R, B, T = cells[(len(cells) - 1) // ncols * ncols]
    canvas.text((L + R) / 2, B, "frame", ha="center", va="top", transform=shifted(0, -(7 + 7 + 4)))
    return fig


def ellipse_figure(k: int, panels: Sequence[dict], players: Sequence[str], caption: str) -> Figure:
    """Figs. 11-13 for sinusoid ``k``: rows are the two outlier rules, columns the pairs
    (amplitude, frequency) and (amplitude, phase); 1-sd ellipses per player, outliers as x.

    Parameters
    ----------
    k : int
        Sinusoid (1-based), for the titles.
    panels : sequence of dict
        Per column: ``names`` (x, y), per player ``points`` (n, 2), ``centre``,
        ``semi_axes`` and ``outliers`` (a dict rule -> bool array).
    players : sequence of str
    caption : str

    Returns
    -------
    reports.Figure
    """
    from matplotlib.patches import Ellipse as EllipsePatch

    rules = ("paper", "calibrated")
    fig, axes = figure(2, 2, height=5.6, squeeze=False)
    for j, panel in enumerate(panels):
        for i, rule in enumerate(rules):
            ax = axes[i, j]
            for ci, p in enumerate(players):
                col = PALETTE[ci % len(PALETTE)]
                pts, out = panel["points"][p], panel["outliers"][rule][p]
                ax.plot(pts[~out, 0], pts[~out, 1], "o", ms=2.6, color=col, label=p, rasterized=True)
                ax.plot(pts[out, 0], pts[out, 1], "x", ms=5, mew=1.2, color=col, rasterized=True)
                w, h = 2 * np.asarray(panel["semi_axes"][p], dtype=float)
                ax.add_patch(EllipsePatch(panel["centre"][p], w, h, fill=False, color=col, lw=1.0))
            ax.set_xlabel(panel["names"][0])
            ax.set_ylabel(panel["names"][1])
            ax.set_title(f"sinusoid {k}: {panel['names'][0]}-{panel['names'][1]}, {rule} rule", fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()  # above the panels: inside, it hid points
    fig.legend(handles, labels, loc="outside upper center", ncol=min(len(labels), 8) or 1, fontsize=7)
    return Figure.from_matplotlib(fig, caption, dpi=RASTER_DPI)


def average_figure(curves: Sequence[dict], caption: str) -> Figure:
    """Fig. 14: each player's average trajectory of the inlier trials with a +-1 sd band of
    the inlier trials' curves.

    Parameters
    ----------
    curves : sequence of dict
        ``player``, ``t``, ``mean``, ``sd``, ``n``.
    caption : str

    Returns
    -------
    reports.Figure
    """
    fig, ax = figure(height=3.8)
    for ci, c in enumerate(curves):
        col = PALETTE[ci % len(PALETTE)]
        ax.fill_between(c["t"], c["mean"] - c["sd"], c["mean"] + c["sd"], color=col, alpha=0.15, lw=0,
                        rasterized=True)
        ax.plot(c["t"], c["mean"], color=col, label=f"{c['player']} ({c['n']} inliers)")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("frame")
    ax.set_ylabel("x (cm)")
    ax.legend(fontsize=7, ncol=2)
    return Figure.from_matplotlib(fig, caption, dpi=RASTER_DPI)


def corner_figure(draws: np.ndarray, names: Sequence[str], point, caption: str) -> Figure:
    """A corner plot: histograms on the diagonal, pairwise draws below it, the point fit
    as lines.

    Parameters
    ----------
    draws : array (n, d)
    names : sequence of str
    point : array (d,)
    caption : str

    Returns
    -------
    reports.Figure
    """
    d = draws.shape[1]
    fig, axes = _fixed_grid(d, d, 6.6, 6.6, left=0.08, bottom=0.08, right=0.99, top=0.99, wspace=0.08,
                            hspace=0.08)
    for i in range(d):
        for j in range(d):
            ax = axes[i, j]
            ax.grid(False)
            if j > i:
                ax.set_visible(False)
                continue
            if i == j:
                ax.hist(draws[:, i], bins=20, color=PALETTE[0], histtype="stepfilled", alpha=0.7, rasterized=True)
                ax.axvline(point[i], color=PALETTE[3], lw=0.8)
                ax.set_yticks([])
            else:
                ax.plot(draws[:, j], draws[:, i], ".", ms=1.2, color=PALETTE[0], alpha=0.6, rasterized=True)
                ax.axvline(point[j], color=PALETTE[3], lw=0.6)
                ax.axhline(point[i], color=PALETTE[3], lw=0.6)
            ax.tick_params(labelsize=4, length=2, pad=1)
            ax.locator_params(nbins=3)
            if i < d - 1:
                ax.set_xticklabels([])
            else:
                ax.set_xlabel(names[j], fontsize=7)
            if j > 0 or i == 0:
                ax.set_yticklabels([])
            else:
                ax.set_ylabel(names[i], fontsize=7)
    return Figure.from_matplotlib(fig, caption, dpi=RASTER_DPI)  # the draws as one image, the axes vector


def diagnostics_figure(tau, acceptance, ess, caption: str) -> Figure:
    """Histograms over the trials of the autocorrelation time, acceptance and ESS.

    Parameters
    ----------
    tau, acceptance, ess : arrays (n_trials,)
    caption : str

    Returns
    -------
    reports.Figure
    """
    fig, axes = figure(1, 3, height=2.4, squeeze=False)
    for ax, values, label in zip(axes[0], (tau, acceptance, ess),
                                 ("tau (steps)", "acceptance fraction", "smallest ESS")):
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        ax.hist(v, bins=min(20, max(5, len(v) // 4)), color=PALETTE[0])
        ax.set_xlabel(label)
    axes[0, 0].set_ylabel("trials")
    return Figure.from_matplotlib(fig, caption)


def confusion_figure(matrices: Sequence[tuple[str, np.ndarray]], classes: Sequence[str], caption: str) -> Figure:
    """Row-normalised confusion matrices (true player by row), counts written in the cells.

    Parameters
    ----------
    matrices : sequence of (title, array (C, C))
    classes : sequence of str
    caption : str

    Returns
    -------
    reports.Figure
    """
    n = len(matrices)
    fig, axes = figure(1, n, height=3.2 if len(classes) <= 6 else 4.0, squeeze=False)
    for ax, (title, cm) in zip(axes[0], matrices):
        cm = np.asarray(cm, dtype=float)
        share = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        ax.grid(False)
        for (i, j), v in np.ndenumerate(cm):
            ax.text(j, i, f"{int(v)}", ha="center", va="center", fontsize=7,
                    color="white" if share[i, j] > 0.6 else "black")
        ax.set_xticks(range(len(classes)), classes, fontsize=7)
        ax.set_yticks(range(len(classes)), classes, fontsize=7)
        ax.set_xlabel("predicted")
        ax.set_title(title, fontsize=9)
    axes[0, 0].set_ylabel("true player")
    return Figure.from_matplotlib(fig, caption)


def reliability_figure(curves: Sequence[tuple[str, list[dict]]], caption: str) -> Figure:
    """Reliability diagram: observed frequency against mean predicted probability per bin
    (all classes pooled), marker area by count; the diagonal is perfect calibration.

    Parameters
    ----------
    curves : sequence of (name, bins)
        ``bins``: dicts ``mean_predicted``, ``observed``, ``count``.
    caption : str

    Returns
    -------
    reports.Figure
    """
    fig, ax = figure(width=6.4, height=3.2)
    ax.plot([0, 1], [0, 1], color="0.6", lw=0.8, ls="--")
    for ci, (name, bins) in enumerate(curves):
        x = np.array([b["mean_predicted"] for b in bins])
        y = np.array([b["observed"] for b in bins])
        n = np.array([b["count"] for b in bins], dtype=float)
        col = PALETTE[ci % len(PALETTE)]
        ax.plot(x, y, "-", color=col, lw=1.0, label=name)
        ax.scatter(x, y, s=8 + 60 * n / max(n.max(), 1), color=col, zorder=3)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("mean predicted probability")
    ax.set_ylabel("observed frequency")
    ax.legend(fontsize=7)
    return Figure.from_matplotlib(fig, caption)


def _agreeing(values: np.ndarray) -> bool:
    from reports.document import agree

    return len(values) > 1 and agree(values)


def distribution_figure(groups: Sequence[tuple[str, dict[str, np.ndarray]]], ylabel: str, caption: str,
                        *, log: bool = True) -> list:
    """Box plots (with the runs as points) of a quantity per method, one panel per stroke; the
    methods whose runs all agree to four significant digits are said in a sentence instead.

    Parameters
    ----------
    groups : sequence of (stroke, {method: values})
    ylabel : str
    caption : str
    log : bool
        Logarithmic y axis (positive values only).

    Returns
    -------
    list of reports.Figure and reports.Paragraph
        The figure (absent when no method's runs differ) and the sentence (absent when all differ).
    """
    from reports import Paragraph

    same = [f"{m} on {stroke}: all {len(v)} runs {np.asarray(v, dtype=float)[0]:.4g}"
            for stroke, by_method in groups for m, v in by_method.items() if _agreeing(np.asarray(v, dtype=float))]
    groups = [(stroke, {m: v for m, v in by.items() if not _agreeing(np.asarray(v, dtype=float))})
              for stroke, by in groups]
    groups = [(stroke, by) for stroke, by in groups if by]
    out = [Paragraph(f"{ylabel}, runs that all agree (spread 0, not drawn): " + "; ".join(same) + ".")] if same \
        else []
    if not groups:
        return out
    n = len(groups)
    nrows, ncols = _grid_shape(n, 1 if n == 1 else 2)
    fig, axes = figure(nrows, ncols, height=min(8.0, 2.8 * nrows + 0.4), squeeze=False)
    for ax, (stroke, by_method) in zip(axes.flat, groups):
        names = list(by_method)
        data = [np.asarray(by_method[m], dtype=float) for m in names]
        data = [v[np.isfinite(v) & ((v > 0) if log else True)] for v in data]
        pos = [i for i, v in enumerate(data) if len(v)]
        if pos:
            ax.boxplot([data[i] for i in pos], positions=pos, widths=0.6, showfliers=False)
        for i in pos:
            jitter = np.linspace(-0.15, 0.15, len(data[i])) if len(data[i]) > 1 else np.zeros(1)
            ax.plot(i + jitter, data[i], ".", ms=3, color=PALETTE[0], alpha=0.7, rasterized=True)
        if log and pos:
            ax.set_yscale("log")
        ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=7)
        ax.set_title(str(stroke), fontsize=8)
        ax.set_ylabel(ylabel)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    return [Figure.from_matplotlib(fig, caption, dpi=RASTER_DPI), *out]


def _log_minor_labels(ax) -> None:
    """Minor ticks of a log x axis unlabelled (no crowding), except 2 and 5 times a power of
    ten when the axis spans less than a decade (it would have no labelled tick at all)."""
    from matplotlib.ticker import FuncFormatter, NullFormatter

    lo, hi = ax.get_xlim()
    if not (0 < lo < hi and hi / lo < 10):
        ax.xaxis.set_minor_formatter(NullFormatter())
        return

    def label(x, _pos):
        mantissa = x / 10 ** np.floor(np.log10(x) + 1e-9)
        return f"{x:g}" if round(mantissa, 6) in (2.0, 5.0) else ""

    ax.xaxis.set_minor_formatter(FuncFormatter(label))


def time_to_target_figure(curves: dict[str, np.ndarray], n_runs: dict[str, int], xlabel: str,
                          caption: str) -> Figure:
    """Time-to-target curves: the share of runs that reached the target by each time (an
    empirical distribution function; runs that never reach it keep the curve below 1).

    Parameters
    ----------
    curves : dict method -> array
        Times (or evaluations) to the target of the runs that reached it.
    n_runs : dict method -> int
        All runs of the method.
    xlabel : str
    caption : str

    Returns
    -------
    reports.Figure
    """
    fig, ax = figure(height=3.4)
    same = []
    for ci, (m, times) in enumerate(curves.items()):
        v = np.sort(np.asarray(times, dtype=float)[np.isfinite(times)])
        col = PALETTE[ci % len(PALETTE)]
        if len(v) == 0:
            ax.plot([], [], color=col, label=f"{m} (never)")
            continue
        if len(v) == n_runs[m] and _agreeing(v):  # every run at one value: a step, not a distribution
            ax.plot([], [], color=col, label=f"{m} (all at {v[0]:.4g})")
            same.append(f"all {len(v)} runs of {m} reach it at {v[0]:.4g} (spread 0)")
            continue
        y = np.arange(1, len(v) + 1) / max(n_runs[m], 1)
        ax.step(np.r_[v[0], v], np.r_[0.0, y], where="post", color=col, label=m,
                ls="-" if ci < len(PALETTE) else "--")
    ax.set_xscale("log")
    _log_minor_labels(ax)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("share of runs at target")
    fig.legend(loc="outside lower center", ncol=4, fontsize=6)  # below the axes: inside, it hid curves
    if same:
        caption += " Not drawn: " + "; ".join(same) + "."
    return Figure.from_matplotlib(fig, caption)
