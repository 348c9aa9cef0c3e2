"""The summary the calibration report opens with (:func:`microcal.report.build_report`): one
row per saved result, its value with how sure it is (intervals, leave-one-out errors, the
spread over repeated runs), the same quantity of the other saved results of that task (ours
against the paper's method when both are saved) and a verdict against a tolerance
(:data:`CRITERIA`; ``microcal report --tolerance TASK=VALUE``).

Examples
--------
>>> CRITERIA["colour"].text(CRITERIA["colour"].default)
'mean CIEDE2000 ≤ 3'
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np
import pandas as pd

from reports import Section
from reports.summary import Check, Criterion, summary_section

if TYPE_CHECKING:  # annotations only
    from .report import Saved

__all__ = ["CRITERIA", "summary_checks", "calibration_summary"]

#: what each task's verdict judges, and its default tolerance
CRITERIA = {
    "focus-stack": Criterion("focus-stack", "peak distance from the stack's ends (images)", "min", 1.0),
    "focus-map": Criterion("focus-map", "median confidence", "min", 0.25, 0.0, 1.0),
    "focus-fit": Criterion("focus-fit", "rms residual (steps)", "max", 2.0),
    "colour": Criterion("colour", "mean CIEDE2000", "max", 3.0),
    "match": Criterion("match", "largest distance of a run from the best (px)", "max", 1.5),
    "stitch": Criterion("stitch", "placement residual (px)", "max", 1.0),
    "register-points": Criterion("register-points", "rms over inliers (px)", "max", 2.0),
    "distortion": Criterion("distortion", "mean pixel error (px)", "max", 0.5),
    "measure": Criterion("measure", "median 90% half-width (px)", "max", 1.0),
    "calibrate": Criterion("calibrate", "rms reprojection error (px)", "max", 0.5),
}


def _runs(s: Saved, column: str) -> np.ndarray:
    if "runs" not in s.task.tables():
        return np.array([])
    runs = s.task.table("runs")
    return pd.to_numeric(runs[column], errors="coerce").dropna().to_numpy(float) if column in runs else np.array([])


def _spread(s: Saved, column: str, unit: str = "") -> str:
    v = _runs(s, column)
    if v.size < 2:
        return "one run"
    if np.ptp(v) <= 1e-9 * max(1.0, float(np.abs(v).max())):
        return f"all {v.size} runs {v[0]:.4g}{unit} (spread 0)"
    return f"{v.size} runs: {v.min():.4g}-{v.max():.4g}{unit}"


# each measure: saved result -> (value judged, result text, how sure)
def _focus_stack(s: Saved) -> tuple:
    r = s.task.result
    n = len(r["scores"])
    d = min(r["peak"], n - 1 - r["peak"])
    return d, f"peak at image {r['peak']:.3f} of 0..{n - 1} ({r['measure']})", "one stack (no interval saved)"


def _focus_map(s: Saved) -> tuple:
    r = s.task.result
    lo, hi = r["depth_range"]
    return (r["confidence_median"], f"median depth {r.get('depth_median', float('nan')):.3f} (stack index), "
            f"median confidence {r['confidence_median']:.2f}", f"depth range {lo:.3f}-{hi:.3f}")


def _focus_fit(s: Saved) -> tuple:
    r = s.task.result
    return (r["rms_residual"], f"order {r['order']}: rms residual {r['rms_residual']:.3g} steps, "
            f"{r['n_points'] - r['n_inliers']} outlier(s)", f"sigma {r['sigma']:.3g} steps; runs' deviation "
            f"from the best: {_spread(s, 'max_deviation_steps', ' steps')}")


def _colour(s: Saved) -> tuple:
    r = s.task.result
    post = next((r[k]["delta_e00_mean"] for k in ("posterior", "bootstrap") if isinstance(r.get(k), dict)
                 and isinstance(r[k].get("delta_e00_mean"), dict)), None)
    sure = f"90% interval {post['lo']:.3g}-{post['hi']:.3g}" if post else _spread(s, "delta_e00_mean")
    if r.get("loo_delta_e00") is not None:
        sure += f"; leave-one-patch-out {r['loo_delta_e00']:.3g}"
    return (r["delta_e00"]["mean"], f"mean CIEDE2000 {r['delta_e00']['mean']:.3g} (max {r['delta_e00']['max']:.3g}), "
            f"total abs error {r['total_abs_error_255']:.1f} (0-255)", sure)


def _match(s: Saved) -> tuple:
    r = s.task.result
    runs = s.task.table("runs") if "runs" in s.task.tables() else None
    se = r.get("position_se")
    sure = f"standard error ({se[0]:.2g}, {se[1]:.2g}) px" if se else "no standard error saved"
    if runs is None or len(runs) < 2:
        return None, f"position ({r['x']}, {r['y']})", sure
    best = runs.loc[runs["loss"].idxmin()]
    dist = np.hypot(runs["x"] - float(best["x"]), runs["y"] - float(best["y"]))
    return (float(dist.max()), f"position ({r['x']}, {r['y']}); {int((dist == 0).sum())} of {len(runs)} runs "
            "there", sure)


def _stitch(s: Saved) -> tuple:
    r = s.task.result
    return (r["residual_px"], f"{len(r['offsets'])} tiles in a {r['width']}x{r['height']} px mosaic",
            f"rms residual {r.get('rms_residual_px', float('nan')):.2g} px")


def _register(s: Saved) -> tuple:
    r = s.task.result
    return (r["rms"], f"theta {r['theta_deg']:.3f} deg, t ({r['tx']:.2f}, {r['ty']:.2f}) px, rms {r['rms']:.3g} px, "
            f"{r['inliers']} inliers", f"theta over runs: {_spread(s, 'theta_deg', ' deg')}")


def _distortion(s: Saved) -> tuple:
    r = s.task.result
    p = r.get("posterior")
    sure = (f"90% point half-width median {p['point_halfwidth_90_px']['median']:.2g} px (posterior)"
            if isinstance(p, dict) and "point_halfwidth_90_px" in p else
            f"mean error over runs: {_spread(s, 'mean_px_error', ' px')}")
    return (r["mean_px_error"], f"mean pixel error {r['mean_px_error']:.3g} px, max {r['max_px_error']:.3g} px",
            sure)


def _measure(s: Saved) -> tuple:
    if "lengths" not in s.task.tables():
        r = s.task.result
        return (None, f"height {r.get('height_mm', float('nan')):.4g} mm",
                f"90% interval {r.get('lo', float('nan')):.4g}-{r.get('hi', float('nan')):.4g} mm")
    lengths = s.task.table("lengths")
    text = f"{len(lengths)} segments, median corrected length {lengths['corrected_px'].median():.4g} px"
    if "lo_px" not in lengths:
        return None, text, "no intervals (model fitted without --posterior)"
    half = float(((lengths["hi_px"] - lengths["lo_px"]) / 2).median())
    return half, text, f"median 90% half-width {half:.3g} px (posterior)"


def _calibrate(s: Saved) -> tuple:
    r = s.task.result
    return (r["rms_px"], f"{r.get('model', 'pinhole')}: rms {r['rms_px']:.3g} px, {r['n_views_used']} views",
            f"leave-one-view-out rms {r['leave_one_view_out_rms_px']:.3g} px")


#: the measure of each task
_MEASURES: dict[str, Callable] = {
    "focus-stack": _focus_stack, "focus-map": _focus_map, "focus-fit": _focus_fit, "colour": _colour,
    "match": _match, "stitch": _stitch, "register-points": _register, "distortion": _distortion,
    "measure": _measure, "calibrate": _calibrate}


def summary_checks(grouped: dict[str, list[Saved]], order: list[str]) -> list[Check]:
    """One :class:`reports.summary.Check` per saved result of a task with a criterion; it is
    compared with the same quantity of the task's other saved results (the tolerance column names it).

    Parameters
    ----------
    grouped : dict of str to list of Saved
        :func:`microcal.report.load_folders`.
    order : list of str
        Tasks in report order.

    Returns
    -------
    list of reports.summary.Check
    """
    checks = []
    for task in order:
        items = [s for s in grouped.get(task, []) if task != "colour" or "ccm" in s.task.result]
        if task not in _MEASURES or not items:
            continue
        measured = [(s, _MEASURES[task](s)) for s in items]
        for s, (value, result, sure) in measured:
            others = [f"{o.label}: {v:.3g}" for o, (v, _, _) in measured if o is not s and v is not None]
            checks.append(Check(task, s.label, result, sure, "; ".join(others) if others else
                                "no other method saved", value, "" if value is not None else
                                "not measurable from what was saved"))
    return checks


def calibration_summary(grouped: dict[str, list[Saved]], order: list[str], tolerances: dict[str, float]) -> Section:
    """The report's "Summary" section.

    Parameters
    ----------
    grouped : dict of str to list of Saved
    order : list of str
        Tasks in report order.
    tolerances : dict of str to float
        From :func:`reports.summary.parse_tolerances` with :data:`CRITERIA`.

    Returns
    -------
    reports.Section
    """
    n = sum(len(v) for v in grouped.values())
    return summary_section(summary_checks(grouped, order), CRITERIA, tolerances,
                           intro=f"{n} saved results of {len(grouped)} tasks.",
                           source="each result.json and its saved tables (runs.csv, lengths.csv)",
                           how_to_set="microcal report RESULTS_DIR -o REPORT --tolerance TASK=VALUE (repeatable)")
