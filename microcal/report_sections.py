"""The sections of the calibration report (:func:`microcal.report.build_report`), one function per
task, from its saved results (:class:`microcal.report.Saved`): result tables, figures, and the methods
compared across repeated runs (:func:`runs_comparison`: box plots and ECDFs of each error from the saved
``runs`` tables, with :func:`summary_table`). :data:`SECTIONS` maps each task to its function; every
figure and table says in its caption what it shows and from what data.

Examples
--------
>>> import pandas as pd
>>> summary_table(pd.DataFrame({"loss": [1.0, 3.0]}), ["loss"])[["quantity", "mean"]].values.tolist()
[['loss', 2.0]]
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
import pandas as pd

from reports import Figure, Note, Paragraph, Table
from reports.document import agree
from reports.style import PALETTE, figure, style
from swarmfit.errors import UserInputError

from .images import read_image

if TYPE_CHECKING:  # annotations only: report.py imports this module
    from .report import Saved

__all__ = ["SECTIONS", "RUN_METRICS", "runs_comparison", "summary_table"]

#: error columns of the runs tables compared across runs, by task (column, label)
RUN_METRICS = {
    "focus-fit": [("loss", "loss"), ("max_deviation_steps", "max deviation from the best run (steps)")],
    "colour": [("total_abs_error_255", "total abs error (0-255)"), ("delta_e00_mean", "mean CIEDE2000")],
    "match": [("position_error_px", "distance from the best run's position (px)"), ("loss", "loss")],
    "register-points": [("rms", "rms over inliers (px)"), ("inliers", "inliers")],
    "distortion": [("loss", "loss"), ("max_px_error", "max pixel error"), ("mean_px_error", "mean pixel error")],
}


# ----------------------------------------------------------------------- shared parts
def summary_table(frame: pd.DataFrame, columns: Sequence[str], group: str | None = None) -> pd.DataFrame:
    """Mean, standard deviation, min, median and max of ``columns`` (per ``group`` when given).

    Parameters
    ----------
    frame : DataFrame
    columns : sequence of str
    group : str, optional
        Column naming the method of each row.

    Returns
    -------
    DataFrame
        One row per (group, column).

    Examples
    --------
    >>> f = pd.DataFrame({"m": ["a", "a", "b"], "loss": [1.0, 3.0, 2.0]})
    >>> summary_table(f, ["loss"], "m")[["method", "mean", "max"]].values.tolist()
    [['a', 2.0, 3.0], ['b', 2.0, 2.0]]
    """
    rows = []
    groups = frame.groupby(group, sort=False) if group else [("", frame)]
    for key, part in groups:
        for col in columns:
            v = pd.to_numeric(part[col], errors="coerce").dropna().to_numpy(float)
            if v.size == 0:
                continue
            rows.append({"method": key, "quantity": col, "runs": int(v.size), "mean": float(v.mean()),
                         "sd": float(v.std(ddof=1)) if v.size > 1 else float("nan"), "min": float(v.min()),
                         "median": float(np.median(v)), "max": float(v.max())})
    out = pd.DataFrame(rows)
    return out if group else out.drop(columns="method")


def _horizontal(ax) -> dict:
    """Horizontal boxes: ``orientation`` from matplotlib 3.10, ``vert`` (deprecated there) before."""
    import inspect

    return {"orientation": "horizontal"} if "orientation" in inspect.signature(ax.boxplot).parameters \
        else {"vert": False}


def _ecdf(ax, values: np.ndarray, label: str, colour: str) -> None:
    v = np.sort(values)
    ax.step(np.concatenate([[v[0]], v]), np.arange(v.size + 1) / v.size, where="post", label=label,
            color=colour)


def _split_constant(frames: dict[str, pd.DataFrame], metrics) -> tuple[list, list[str]]:
    """Per metric the methods whose runs differ (to draw), and a sentence for every method whose
    runs all agree to the tables' four significant digits (a box or ECDF of them would be empty)."""
    drawn, same = [], []
    numbers = {name: k for k, name in enumerate(frames, start=1)}
    for col, lab in metrics:
        data = {k: pd.to_numeric(f[col], errors="coerce").dropna().to_numpy(float)
                for k, f in frames.items() if col in f.columns}
        varying = {k: v for k, v in data.items() if v.size and not agree(v)}
        same += [f"{lab}: all {v.size} run(s) of {k} give {v[0]:.4g} (spread 0)."
                 for k, v in data.items() if v.size and agree(v)]
        if varying:
            drawn.append((col, lab, {numbers[k]: (k, v) for k, v in varying.items()}))
    return drawn, same


def _comparison_figure(drawn: list):
    """Box plots (top) and ECDFs (bottom) of each drawn metric; methods numbered as in the legend."""
    from matplotlib.ticker import MaxNLocator  # heavy; only when figures are made

    with style():
        fig, axes = figure(2, len(drawn), width=3.2 * len(drawn) + 0.4, height=5.0, squeeze=False)
        labels: dict[str, object] = {}
        for j, (_, lab, data) in enumerate(drawn):
            axes[0, j].boxplot([v for _, v in data.values()], widths=0.5, **_horizontal(axes[0, j]))
            axes[0, j].set_yticks(range(1, len(data) + 1), [str(n) for n in data])
            axes[0, j].set_ylabel("method" if j == 0 else "")
            axes[0, j].set_xlabel(lab)
            for n, (name, v) in data.items():
                _ecdf(axes[1, j], v, f"{n}: {name}", PALETTE[(n - 1) % len(PALETTE)])
            axes[1, j].set_xlabel(lab)
            axes[1, j].set_ylabel("fraction of runs")
            labels.update(zip(*reversed(axes[1, j].get_legend_handles_labels())))
        for ax in axes.ravel():
            ax.xaxis.set_major_locator(MaxNLocator(4))
        order = sorted(labels, key=lambda t: int(t.split(":", 1)[0]))
        axes[1, 0].legend([labels[t] for t in order], order, loc="lower right")
    return fig


def runs_comparison(frames: dict[str, pd.DataFrame], metrics: Sequence[tuple[str, str]], what: str) -> list:
    """Box plots and ECDFs of each error column across the runs of each method, and a summary table.

    Methods whose runs all agree to four significant digits are said in a sentence instead of
    drawn (value, spread 0); a metric no method varies in has no panel.

    Parameters
    ----------
    frames : dict of str to DataFrame
        The runs table of each method (label to table).
    metrics : sequence of (column, label)
    what : str
        What was fitted (for the captions).

    Returns
    -------
    list of Paragraph, Figure and Table
    """
    metrics = [(c, lab) for c, lab in metrics if any(c in f.columns for f in frames.values())]
    if not metrics:
        return []
    drawn, same = _split_constant(frames, metrics)
    blocks: list = []
    n = sum(len(f) for f in frames.values())
    if drawn:
        blocks.append(Figure.from_matplotlib(_comparison_figure(drawn), (
            f"{what}: distribution of {', '.join(lab for _, lab, _ in drawn)} across {n} saved seeded runs of "
            f"{len(frames)} method(s); box plots (top: median, quartiles, 1.5 IQR whiskers; methods numbered "
            f"as in the legend) and empirical CDFs (bottom) of the methods whose runs differ, from the saved "
            f"runs tables.")))
    if same:
        blocks.append(Paragraph(f"{what}, runs that all agree (not drawn): " + " ".join(same)))
    long = pd.concat([f.assign(_method=k) for k, f in frames.items()], ignore_index=True)
    blocks.append(Table(summary_table(long, [c for c, _ in metrics], "_method"),
                        f"{what}: summary of each error over the repeated runs of each method (mean, sample "
                        f"standard deviation, min, median, max), from the saved runs tables."))
    return blocks


def _runs_tables(items: list[Saved], columns: dict[str, str], what: str, paper: str) -> list:
    """Per-run tables (one per method) in the style of the paper's tables, and the comparison."""
    blocks, frames = [], {}
    for s in items:
        if "runs" not in s.task.tables():
            continue
        runs = s.task.table("runs")
        frames[s.label] = runs
        keep = [c for c in columns if c in runs.columns]
        shown = runs[keep].rename(columns=columns)
        shown.insert(0, "run", np.arange(1, len(runs) + 1))
        blocks.append(Table(shown, f"{what}, {s.label}: every seeded run (in the style of the microscope "
                                   f"paper's {paper}), from {s.task.path / 'runs.csv'}."))
    if not frames:
        return [Note(f"{what}: no repeated runs saved (run the command with --runs N to compare runs).")]
    return runs_comparison(frames, RUN_METRICS.get(items[0].task.task, []), what) + blocks


def _source(s: Saved) -> str:
    return f"{s.task.path / 'result.json'}"


# ----------------------------------------------------------------------- focus
def _focus_stack_section(items: list[Saved]) -> list:
    blocks = []
    for s in items:
        r = s.task.result
        scores = np.asarray(r["scores"], float)
        with style():
            fig, ax = figure(height=2.8)
            ax.plot(np.arange(scores.size), scores, "o-", label="focus measure")
            ax.axvline(r["peak"], color=PALETTE[3], ls="--", label=f"sub-step peak {r['peak']:.3f}")
            ax.set_xlabel("image index in the stack")
            ax.set_ylabel(f"{r['measure']} score")
            ax.legend()
        blocks.append(Figure.from_matplotlib(fig, f"Focus stack {s.label}: {r['measure']} score of each of the "
                                             f"{scores.size} images and the interpolated peak, from {_source(s)}."))
    return blocks


def _focus_curve_figure(lookup: pd.DataFrame, points: pd.DataFrame | None, band: str):
    with style():
        fig, (ax, res) = figure(2, 1, height=5.2, sharex=True)
        h = lookup["height_mm"]
        ax.fill_between(h, lookup["pred_lo"], lookup["pred_hi"], color=PALETTE[5], alpha=0.3,
                        label="90% prediction band")
        ax.fill_between(h, lookup["lo"], lookup["hi"], color=PALETTE[0], alpha=0.5, label=f"90% {band} band")
        ax.plot(h, lookup["focus_steps"], color=PALETTE[0], label="lookup curve")
        if points is not None:
            out = points["outlier"].astype(bool)
            ax.plot(points["height_mm"][~out], points["focus_steps"][~out], ".", color="k", ms=3,
                    label="calibration points")
            ax.plot(points["height_mm"][out], points["focus_steps"][out], "x", color=PALETTE[3], ms=6,
                    label="flagged outliers")
            half = (lookup["pred_hi"] - lookup["pred_lo"]) / 2
            inl = points["residual"][~out].abs()
            limit = 1.3 * max(float(inl.max()) if len(inl) else 1.0, float(half.max()))
            res.plot(points["height_mm"][~out], points["residual"][~out], ".", color="k", ms=3)
            clipped = points["residual"][out].clip(-limit, limit)
            res.plot(points["height_mm"][out], clipped, "x", color=PALETTE[3], ms=6)
            for hx, v, c in zip(points["height_mm"][out], points["residual"][out], clipped):
                if v != c:
                    res.annotate(f"{v:.3g}", (hx, c), textcoords="offset points", xytext=(4, -3 if c > 0 else 3),
                                 fontsize=7, color=PALETTE[3], va="top" if c > 0 else "bottom")
            res.axhline(0, color=PALETTE[0], lw=0.8)
            res.fill_between(h, -half, half, color=PALETTE[5], alpha=0.3)
            res.set_ylim(-1.08 * limit, 1.08 * limit)
        ax.set_ylabel("focus position (steps)")
        res.set_ylabel("residual (steps)")
        res.set_xlabel("height (mm)")
        ax.legend(loc="upper left")
    return fig


def _focus_fit_section(items: list[Saved]) -> list:
    blocks, rows = [], []
    for s in items:
        r = s.task.result
        rows.append({"result": s.label, "order": r["order"], "method": r["method"], "points": r["n_points"],
                     "inliers": r["n_inliers"], "rms (steps)": r["rms_residual"], "max (steps)": r["max_residual"],
                     "sigma": r["sigma"], "outlier rows": " ".join(map(str, r["outliers"])) or "none",
                     "bands": r.get("band_source", "analytic")})
        lookup = s.task.table("lookup")
        points = s.task.table("points") if "points" in s.task.tables() else None
        band = "credible" if r.get("band_source") == "posterior" else "confidence"
        caption = (f"Focus calibration {s.label}: the order-{r['order']} {r['method']} lookup curve with its 90% "
                   f"{band} band ({r.get('band_source', 'analytic')}) and 90% prediction band (top), and the "
                   f"residuals of the calibration points (bottom; outliers beyond the axis drawn at its edge with "
                   f"their value); crosses are the flagged outlier rows, from "
                   f"{s.task.path / 'lookup.csv'} and points.csv.")
        blocks.append(Figure.from_matplotlib(_focus_curve_figure(lookup, points, band), caption))
        if points is None:
            blocks.append(Note(f"{s.label}: the calibration points were not saved (saved by an older "
                               f"focus-fit); the residual panel is empty."))
        if r.get("order_selection"):
            blocks.append(Table(pd.DataFrame(r["order_selection"]), f"{s.label}: polynomial order selection "
                                f"(10-fold cross-validated RMSE, AIC, BIC; cf. the paper's Table 1), from "
                                f"{_source(s)}."))
    blocks.insert(0, Table(pd.DataFrame(rows), "Focus calibration fits: polynomial order, method, points and "
                           "inliers, residual RMS and maximum over the inliers, residual sigma, the flagged "
                           "outlier rows (1-based) and the band source, from each result.json."))
    return blocks + _runs_tables(items, {"seed": "seed", "loss": "loss", "max_deviation_steps":
                                         "max deviation (steps)", "fit_time_s": "time (s)"},
                                 "Focus calibration", "Tables 2-3")


def _focus_map_images(s: Saved) -> tuple[np.ndarray, np.ndarray] | None:
    """The saved depth map and all-in-focus image (every n-th pixel of big ones), or None when not saved."""
    import tifffile

    depth_file, image_file = s.task.path / "depth.tiff", s.task.path / "all_in_focus.png"
    if not (depth_file.is_file() and image_file.is_file()):
        return None
    depth, image = tifffile.imread(depth_file), read_image(image_file)
    step = max(1, int(np.ceil(max(depth.shape) / 400)))
    return depth[::step, ::step], image[::step, ::step]


def _focus_map_figure(depth: np.ndarray, image: np.ndarray, measure: str):
    with style():
        fig, (left, right) = figure(1, 2, height=3.0)
        shown = left.imshow(depth, cmap="viridis", interpolation="nearest")
        fig.colorbar(shown, ax=left, label="depth (stack index)", shrink=0.85)
        left.set_title(f"height map ({measure})")
        right.imshow(image, cmap="gray" if image.ndim == 2 else None, interpolation="nearest")
        right.set_title("all-in-focus image")
        for ax in (left, right):
            ax.grid(False)
            ax.set_xticks([])
            ax.set_yticks([])
    return fig


def _focus_map_section(items: list[Saved]) -> list:
    blocks = []
    for s in items:
        r = s.task.result
        lo, hi = r["depth_range"]
        facts = (f"{len(r['files'])} images, {r['measure']} measure over a {r['window']} px window: depth "
                 f"{lo:.3f} to {hi:.3f} (stack index, sub-step), median confidence {r['confidence_median']:.3f}")
        maps = _focus_map_images(s)
        if maps is None:
            blocks.append(Paragraph(f"Focus map {s.label}: {facts} (the maps were not saved with it), from "
                                    f"{_source(s)}."))
            continue
        blocks.append(Figure.from_matplotlib(_focus_map_figure(*maps, r["measure"]), (
            f"Focus map {s.label}: the per-pixel height map (left; each pixel's sharpest frame with a three-point "
            f"Gaussian peak) and the all-in-focus image (right, each pixel from its sharpest frame); {facts}; "
            f"from {_source(s)}.")))
    return blocks


# ----------------------------------------------------------------------- colour
def _swatch_figure(patches: pd.DataFrame):
    n = len(patches)
    with style():
        fig, (ax, bar) = figure(2, 1, width=6.4, height=4.6)
        for k, role in enumerate(("measured", "corrected", "reference")):
            rgb = np.clip(patches[[f"{role}_r", f"{role}_g", f"{role}_b"]].to_numpy(float), 0, 1)
            ax.imshow(rgb[None], extent=(-0.5, n - 0.5, 2.5 - k - 0.45, 2.5 - k + 0.45), aspect="auto",
                      interpolation="nearest")
        ax.set_xlim(-0.5, n - 0.5)
        ax.set_ylim(-0.1, 3.1)
        ax.set_yticks([2.5, 1.5, 0.5], ["measured", "corrected", "reference"])
        ax.set_xticks(range(n), patches["patch"].astype(int), fontsize=6)
        ax.grid(False)
        drop = patches["dropped"].astype(bool).to_numpy() if "dropped" in patches else np.zeros(n, bool)
        colours = [PALETTE[3] if d else PALETTE[0] for d in drop]
        bar.bar(range(n), patches["delta_e00"], color=colours)
        bar.set_xticks(range(n), patches["patch"].astype(int), fontsize=6)
        bar.set_xlim(-0.5, n - 0.5)
        bar.set_xlabel("patch")
        bar.set_ylabel("CIEDE2000")
    return fig


def _ccm_table(r: dict) -> pd.DataFrame:
    ccm = np.asarray(r["ccm"], float)
    rows = []
    for i, out in enumerate("RGB"):
        for j, inp in enumerate(r.get("terms", "rgb")):    # a model beside the 3x3 has more terms
            row = {"entry": f"{out} from {inp}", "value": ccm[i, j]}
            for key in ("posterior", "bootstrap"):
                if isinstance(r.get(key), dict) and "ccm_lo" in r[key]:
                    row[f"{key} 90% lo"] = np.asarray(r[key]["ccm_lo"], float)[i, j]
                    row[f"{key} 90% hi"] = np.asarray(r[key]["ccm_hi"], float)[i, j]
            rows.append(row)
    return pd.DataFrame(rows)


def _colour_section(items: list[Saved]) -> list:
    blocks, rows = [], []
    for s in items:
        r = s.task.result
        if "ccm" not in r:  # colour-apply: an image written, nothing to show but the file
            blocks.append(Paragraph(f"{s.label}: applied {r.get('ccm', s.task.inputs.get('ccm'))} to "
                                    f"{r.get('image')} -> {r.get('output')} ({r.get('encoding')})."))
            continue
        rows.append({"result": s.label, "method": r["method"], "encoding": r.get("encoding"),
                     "dropped patches": " ".join(map(str, r["outliers"])) or "none",
                     "total abs error (0-255)": r["total_abs_error_255"],
                     "mean CIEDE2000": r["delta_e00"]["mean"], "max CIEDE2000": r["delta_e00"]["max"]})
        patches = s.task.table("patches")
        if "measured_r" in patches.columns:
            blocks.append(Figure.from_matplotlib(_swatch_figure(patches), (
                f"Colour chart {s.label}: each patch as measured, after the matrix and the reference (top, "
                f"display sRGB), and its CIEDE2000 difference between corrected and reference (bottom; "
                f"dropped patches in orange), from {s.task.path / 'patches.csv'}.")))
        else:
            blocks.append(Note(f"{s.label}: patch colours not saved (an older microcal colour); swatches absent."))
        blocks.append(Table(patches[["patch", "delta_e00", "abs_error_255"] +
                                    (["dropped"] if "dropped" in patches else [])],
                            f"{s.label}: CIEDE2000 and absolute error (0-255 summed over channels) per patch, "
                            f"corrected against reference, from {s.task.path / 'patches.csv'}."))
        has = [k for k in ("posterior", "bootstrap") if isinstance(r.get(k), dict)]
        why = f" with 90% intervals from the {' and the '.join(has)}" if has else \
            " (no intervals saved: run microcal colour --posterior)"
        shape = "3x3" if r.get("model", "3x3") == "3x3" else f"{r['model']} ({len(r['terms'])} terms)"
        blocks.append(Table(_ccm_table(r), f"{s.label}: the {shape} colour-correction matrix (output channel from "
                                           f"input channel or term, linear RGB){why}, from {_source(s)}."))
    if rows:
        blocks.insert(0, Table(pd.DataFrame(rows), "Colour-correction fits: method, dropped patches, total "
                               "absolute error on the 0-255 scale (the paper's Tables 6 and 8 measure) and "
                               "CIEDE2000 mean and max, from each result.json."))
    fitted = [s for s in items if "ccm" in s.task.result]
    return blocks + (_runs_tables(fitted, {"seed": "seed", "loss": "loss", "total_abs_error_255":
                                           "total abs error", "delta_e00_mean": "mean CIEDE2000", "outliers":
                                           "dropped", "fit_time_s": "time (s)"}, "Colour correction", "Table 8")
                     if fitted else [])


# ----------------------------------------------------------------------- matching, stitching, points
def _with_position_error(runs: pd.DataFrame) -> pd.DataFrame:
    """``position_error_px``: distance of each run's answer from the best run's (lowest loss)."""
    best = runs.loc[runs["loss"].idxmin()]
    cx, cy = float(best["x"]), float(best["y"])
    return runs.assign(position=[f"({int(x)}, {int(y)})" for x, y in zip(runs["x"], runs["y"])],
                       position_error_px=np.hypot(runs["x"] - cx, runs["y"] - cy), time_ms=runs["fit_time_s"] * 1000)


def _match_section(items: list[Saved]) -> list:
    rows = []
    for s in items:
        r = s.task.result
        runs = _with_position_error(s.task.table("runs")) if "runs" in s.task.tables() else None
        row = {"result": s.label, "method": r["method"], "channel": r.get("channel"),
               "position (x, y)": f"({r['x']}, {r['y']})", "loss": r["loss"], "evaluations": r.get("nfev"),
               "time (ms)": 1000 * r["fit_time_s"]}
        if runs is not None:
            row.update({"runs": len(runs), "runs at best position": int((runs["position_error_px"] == 0).sum()),
                        "within 1 px": int((runs["position_error_px"] <= 1.5).sum()),
                        "max error (px)": float(runs["position_error_px"].max())})
        rows.append(row)
    blocks = [Table(pd.DataFrame(rows), "Template-matching accuracy: the position found (top-left corner of the "
                    "template, pixels; the lowest-loss run when repeated), its loss, evaluations and search time; "
                    "over repeated runs how many found that position, how many were within 1.5 px of it and "
                    "the largest distance, from each result.json and runs.csv.")]
    with_runs = [s for s in items if "runs" in s.task.tables() and len(s.task.table("runs")) > 1]
    frames = {s.label: _with_position_error(s.task.table("runs")) for s in with_runs}
    if not frames:
        return blocks + [Note("Template matching: no repeated runs saved (microcal match --runs N).")]
    blocks += runs_comparison(frames, RUN_METRICS["match"], "Template matching")
    for label, f in frames.items():
        blocks.append(Table(f[["seed", "position", "loss", "nfev", "time_ms"]].rename(
            columns={"time_ms": "time (ms)", "nfev": "evaluations"}).assign(
                run=np.arange(1, len(f) + 1))[["run", "seed", "position", "loss", "evaluations", "time (ms)"]],
            f"Template matching, {label}: the position found by every seeded run and its time (in the style "
            f"of the microscope paper's Table 4), from runs.csv."))
    return blocks


def _mosaic(s: Saved, r: dict):
    """The saved mosaic image (every 4th pixel and more for big ones), or None when not saved."""
    name = Path(str(r.get("mosaic", ""))).name
    if not name or not (s.task.path / name).is_file():
        return None
    try:
        image = read_image(s.task.path / name)
    except UserInputError:
        return None
    step = max(1, int(np.ceil(max(image.shape[:2]) / 480)))
    return image[::step, ::step], step


def _stitch_figure(r: dict, names: list[str], offs: pd.DataFrame, mosaic):
    with style():
        fig, ax = figure(height=3.2)
        if mosaic is not None:
            image, step = mosaic
            ax.imshow(image, cmap="gray" if image.ndim == 2 else None, extent=(
                -0.5, image.shape[1] * step - 0.5, image.shape[0] * step - 0.5, -0.5), interpolation="nearest")
            ax.grid(False)
        for k, (name, x, y) in enumerate(zip(names, offs["x"], offs["y"])):
            ax.plot([x], [y], "s", color=PALETTE[k % len(PALETTE)], mec="w", label=name)
            ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7,
                        color=PALETTE[k % len(PALETTE)])
        ax.plot([0, r["width"], r["width"], 0, 0], [0, 0, r["height"], r["height"], 0], color="k", lw=0.8)
        ax.set_xlim(-0.05 * r["width"], 1.05 * r["width"])
        ax.set_ylim(1.05 * r["height"], -0.05 * r["height"])
        ax.set_aspect("equal")
        ax.set_xlabel("x in the mosaic (px)")
        ax.set_ylabel("y (px)")
    return fig


def _stitch_section(items: list[Saved]) -> list:
    blocks = []
    for s in items:
        r = s.task.result
        offs = pd.DataFrame(r["offsets"])
        names = [Path(f).name for f in offs["file"]]
        mosaic = _mosaic(s, r)
        shown = (f"the saved mosaic ({Path(str(r['mosaic'])).name}, every {mosaic[1]} pixel(s)) with "
                 if mosaic is not None else "(mosaic image not saved) ")
        blocks.append(Figure.from_matplotlib(_stitch_figure(r, names, offs, mosaic), (
            f"Stitching {s.label}: {shown}the top-left corner of each input in the {r['width']}x{r['height']} px "
            f"mosaic (frame), from {_source(s)}.")))
        blocks.append(Table(offs.assign(file=names),
                            f"Stitching {s.label}: placement of each input (top-left corner in the mosaic, px); "
                            f"placement residual {r.get('residual_px', float('nan')):.3g} px, from {_source(s)}."))
    return blocks


def _register_section(items: list[Saved]) -> list:
    rows = [{"result": s.label, "method": s.task.result["method"], "theta (deg)": s.task.result["theta_deg"],
             "tx (px)": s.task.result["tx"], "ty (px)": s.task.result["ty"], "rms (px)": s.task.result["rms"],
             "inliers": s.task.result["inliers"], "time (ms)": 1000 * s.task.result["fit_time_s"]}
            for s in items]
    blocks = [Table(pd.DataFrame(rows), "Point-cloud registration accuracy: rotation and translation found "
                    "(B = R(theta) A + t), rms distance over the inlier pairs, inlier count and time, from each "
                    "result.json (the best run when repeated).")]
    return blocks + _runs_tables(items, {"seed": "seed", "theta_deg": "theta (deg)", "tx": "tx (px)", "ty": "ty (px)",
                                         "rms": "rms (px)", "inliers": "inliers", "fit_time_s": "time (s)"},
                                 "Point-cloud registration", "Table 4")


# ----------------------------------------------------------------------- distortion and measurements
def _vector_field(points: pd.DataFrame, scale_to: float = 0.06):
    det = points[["x", "y"]].to_numpy(float)
    d = points[["corrected_x", "corrected_y"]].to_numpy(float) - points[["ref_x", "ref_y"]].to_numpy(float)
    span = float(np.ptp(det, axis=0).max()) or 1.0
    gain = scale_to * span / max(float(np.hypot(*d.T).max()), 1e-12)
    with style():
        fig, ax = figure(height=4.2)
        q = ax.quiver(det[:, 0], det[:, 1], d[:, 0] * gain, d[:, 1] * gain,
                      np.hypot(*d.T), angles="xy", scale_units="xy", scale=1, cmap="viridis", width=0.004)
        fig.colorbar(q, ax=ax, label="residual (px)")
        ax.set_aspect("equal")
        ax.invert_yaxis()
        ax.set_xlabel("x (px)")
        ax.set_ylabel("y (px)")
    return fig, gain


def _distortion_section(items: list[Saved]) -> list:
    blocks, rows = [], []
    for s in items:
        r = s.task.result
        rows.append({"result": s.label, "method": r["method"], "points": r["n_points"], "loss": r["loss"],
                     "max pixel error": r["max_px_error"], "mean pixel error": r["mean_px_error"],
                     "evaluations": r.get("nfev"), "time (s)": r["fit_time_s"],
                     "on a bound": ", ".join(r.get("at_bounds") or []) or "none"})
        if "points" in s.task.tables():
            fig, gain = _vector_field(s.task.table("points"))
            blocks.append(Figure.from_matplotlib(fig, (
                f"Lens distortion {s.label}: residual of every grid point after correction (corrected minus "
                f"reference, arrows magnified {gain:.3g}x, colour the length in px) at its detected position, "
                f"from {s.task.path / 'points.csv'}.")))
        else:
            blocks.append(Note(f"{s.label}: residual points not saved (an older microcal distortion)."))
        params = pd.DataFrame({"parameter": list(r["params"]), "value": list(r["params"].values())})
        what = (f"the lens shared by {r['n_views']} views (radial k1..k4, optical centre ox, oy; each view's "
                f"homography in result.json's views)" if "views" in r else
                "the fitted 15-parameter model (homography h11..h33, radial k1..k4, optical centre ox, oy)")
        blocks.append(Table(params, f"{s.label}: {what}; paper section 6, from {_source(s)}."))
        if isinstance(r.get("posterior"), dict):
            p = r["posterior"]
            blocks.append(Paragraph(f"{s.label} posterior: {p['n_draws']} draws, sigma {p['sigma_px']:.4g} px, "
                                    f"90% point half-width median {p['point_halfwidth_90_px']['median']:.4g} px, "
                                    f"max {p['point_halfwidth_90_px']['max']:.4g} px; {p.get('message', '')}"))
    blocks.insert(0, Table(pd.DataFrame(rows), "Lens-distortion fits: loss, maximum and mean pixel error over the "
                           "grid points (the paper's Tables 11-12 measures), evaluations, time and the parameters "
                           "left on a bound of Table 10's box (PSO, CMA-ES; the least-squares fits are unbounded), "
                           "from each result.json."))
    return blocks + _runs_tables(items, {"seed": "seed", "loss": "loss", "max_px_error": "max pix error",
                                         "mean_px_error": "avg pix error", "fit_time_s": "time (s)"},
                                 "Lens distortion", "Tables 11, 12 and 14")


def _ruler_figure(lengths: pd.DataFrame):
    k = np.arange(1, len(lengths) + 1)
    with style():
        fig, ax = figure(height=3.0)
        ax.plot(k - 0.12, lengths["raw_px"], "o", color=PALETTE[1], label="raw (distorted image)")
        if "lo_px" in lengths:
            err = np.vstack([lengths["corrected_px"] - lengths["lo_px"], lengths["hi_px"] - lengths["corrected_px"]])
            ax.errorbar(k + 0.12, lengths["corrected_px"], yerr=err, fmt="s", color=PALETTE[0], capsize=3,
                        label="corrected, 90% interval")
        else:
            ax.plot(k + 0.12, lengths["corrected_px"], "s", color=PALETTE[0], label="corrected")
        ax.set_xticks(k)
        ax.set_xlabel("ruler segment")
        ax.set_ylabel("length (px)")
        ax.legend()
    return fig


def _measure_section(items: list[Saved]) -> list:
    blocks = []
    for s in items:
        if "lengths" in s.task.tables():
            lengths = s.task.table("lengths")
            why = "with 90% intervals from the model's posterior draws" if "lo_px" in lengths else \
                "(no intervals: the model was fitted without --posterior)"
            blocks.append(Figure.from_matplotlib(_ruler_figure(lengths), (
                f"Ruler lengths {s.label}: each segment measured in the distorted image and after correction, "
                f"{why}, from {s.task.path / 'lengths.csv'}.")))
            blocks.append(Table(lengths.assign(segment=np.arange(1, len(lengths) + 1))[
                ["segment", *lengths.columns]], f"Ruler lengths {s.label}: raw and corrected length per segment "
                                                f"{why}, from lengths.csv."))
        else:
            r = s.task.result
            blocks.append(Table(pd.DataFrame([{k: r.get(k) for k in ("focus_steps", "height_mm", "lo", "hi")}]),
                                f"Height {s.label}: the height (mm) at a focus position with its 90% interval "
                                f"from the calibration's prediction band, from {_source(s)}."))
    return blocks


# ----------------------------------------------------------------------- camera calibration
def _views_table(items: list[Saved]) -> pd.DataFrame:
    """One row per input image of every saved calibration: used, why not, points, RMS, leave-one-out RMS."""
    rows = []
    for s in items:
        r = s.task.result
        for v in r["views"]:
            rows.append({"result": s.label, "model": r.get("model", "pinhole"), "file": Path(v["file"]).name,
                         "used": v["used"], "points": v.get("n_points"), "rms (px)": v.get("rms_px"),
                         "leave-one-out rms (px)": v.get("lovo_rms_px"), "left out because": v.get("reason") or ""})
    return pd.DataFrame(rows)


def _intrinsics_table(r: dict) -> pd.DataFrame:
    """The fitted parameters with standard errors and 90 % intervals (+-1.645 SE, and the posterior's)."""
    values = r["intrinsics"] if r.get("model", "pinhole") == "pinhole" else r["params"]
    se = r.get("standard_errors") or {}
    post = (r.get("posterior") or {}).get("intervals", {})
    rows = []
    for name, value in values.items():
        e = se.get(name)
        row = {"parameter": name, "value": value, "standard error": e,
               "90% (+-1.645 SE)": None if e is None else f"[{value - 1.645 * e:.6g}, {value + 1.645 * e:.6g}]"}
        if post:
            lo_hi = post.get(name)
            row["90% posterior"] = None if lo_hi is None else f"[{lo_hi[0]:.6g}, {lo_hi[1]:.6g}]"
        rows.append(row)
    return pd.DataFrame(rows)


def _residual_figure(res: pd.DataFrame):
    """Residual vectors per view (small multiples, arrows magnified alike), and the gain."""
    files = list(dict.fromkeys(res["file"]))
    n = len(files)
    ncol = min(4, n)
    nrow = int(np.ceil(n / ncol))
    gain = 40.0 / max(float(np.hypot(res["dx"], res["dy"]).max()), 1e-12)
    with style():
        fig, axes = figure(height=2.2 * nrow + 0.4, ncols=ncol, nrows=nrow, squeeze=False)
        for ax, f in zip(axes.ravel(), files):
            v = res[res["file"] == f]
            ax.quiver(v["x"], v["y"], v["dx"] * gain, v["dy"] * gain, np.hypot(v["dx"], v["dy"]),
                      angles="xy", scale_units="xy", scale=1, cmap="viridis", width=0.006)
            ax.set_title(Path(f).name, fontsize=8)
            ax.set_aspect("equal")
            ax.invert_yaxis()
            ax.tick_params(labelsize=6)
        for ax in axes.ravel()[n:]:
            ax.set_axis_off()
    return fig, gain


def _model_comparison(items: list[Saved]) -> list:
    """Paper model against pinhole, view by view, when both were saved (each in its own folder:
    ``microcal calibrate --model pinhole --save A`` and ``--model paper --save B``, reported together)."""
    by_model = {}
    for s in items:
        by_model.setdefault(s.task.result.get("model", "pinhole"), s)
    if not {"pinhole", "paper"} <= set(by_model):   # one model saved: nothing to compare
        return []
    rms = {m: {Path(v["file"]).name: v.get("rms_px") for v in by_model[m].task.result["views"] if v["used"]}
           for m in ("pinhole", "paper")}
    files = [f for f in rms["pinhole"] if f in rms["paper"]]
    frame = pd.DataFrame({"file": files, "pinhole rms (px)": [rms["pinhole"][f] for f in files],
                          "paper rms (px)": [rms["paper"][f] for f in files]})
    frame["paper / pinhole"] = frame["paper rms (px)"] / frame["pinhole rms (px)"]
    total = {m: by_model[m].task.result for m in ("pinhole", "paper")}
    return [Table(frame, "The paper's 15-parameter model (one lens, a homography per view) against the pinhole camera "
                         "on the views both used: RMS per view in image pixels; overall "
                         f"{total['paper']['rms_px']:.4g} px against {total['pinhole']['rms_px']:.4g} px, "
                         f"from {_source(by_model['paper'])} and {_source(by_model['pinhole'])}.")]


def _calibrate_section(items: list[Saved]) -> list:
    rows = [{"result": s.label, "model": s.task.result.get("model", "pinhole"),
             "views used": s.task.result["n_views_used"], "points": s.task.result["n_points"],
             "rms (px)": s.task.result["rms_px"], "leave-one-out rms (px)": s.task.result["leave_one_view_out_rms_px"],
             "trimmed": ", ".join(Path(f).name for f in s.task.result.get("trimmed") or []) or "none",
             "on a bound": ", ".join(s.task.result.get("at_bounds") or []) or "none"} for s in items]
    blocks = [Table(pd.DataFrame(rows), "Camera calibrations: the model, views and points used, the RMS reprojection "
                    "error, the leave-one-view-out RMS (each view measured by the camera fitted without it), the "
                    "views trimmed and any parameter on a bound, from each result.json."),
              Table(_views_table(items), "Per view: used or why left out, points, RMS and leave-one-view-out RMS "
                                         "(pixels), from each result.json's views.")]
    for s in items:
        r = s.task.result
        what = ("intrinsics (fx, fy, cx, cy in px; distortion in OpenCV's order)" if r.get("model", "pinhole") ==
                "pinhole" else "lens of the paper's model (k1..k4, optical centre ox, oy)")
        blocks.append(Table(_intrinsics_table(r), f"{s.label}: the {what} with standard errors from J^T J and 90% "
                                                  f"intervals (and the posterior's with --posterior), from "
                                                  f"{_source(s)}."))
        if "residuals" in s.task.tables():
            fig, gain = _residual_figure(s.task.table("residuals"))
            blocks.append(Figure.from_matplotlib(fig, (
                f"Calibration {s.label}: residual vectors per view (model minus detection, arrows magnified "
                f"{gain:.3g}x, colour the length in px) at each detected point, from "
                f"{s.task.path / 'residuals.csv'}.")))
        else:
            blocks.append(Note(f"{s.label}: residual vectors not saved (an older microcal calibrate)."))
    return blocks + _model_comparison(items)


#: the function that builds each task's section blocks
SECTIONS = {"focus-stack": _focus_stack_section, "focus-fit": _focus_fit_section, "focus-map": _focus_map_section,
            "colour": _colour_section, "match": _match_section, "stitch": _stitch_section,
            "register-points": _register_section, "distortion": _distortion_section, "measure": _measure_section,
            "calibrate": _calibrate_section}
