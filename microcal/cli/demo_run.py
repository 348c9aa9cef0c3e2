"""Every microcal task on its synthetic or bundled case, ending with the calibration report
(``microcal demo``, ``make demo``).

Cases (known truth, :mod:`microcal.synth`, or the microscope paper's bundled Table 5):

- height from focus: a rendered focus stack (its sub-step peak against the true focus) and a
  calibration table after the paper's generator (section 3.1.1) with outliers, fitted and
  compared with the true polynomial over the whole height range;
- colour correction: the paper's Table 5 (24 patches, measured and reference), one patch
  allowed to drop (the paper's 274 against its pseudo-inverse's 310, section 5);
- template matching: the paper's Table 4 setup (a 105 x 180 template in a 640 x 360 image,
  known position) and stitching three overlapping tiles of a photograph; the focus stack,
  the template and the tiles are made from real photographs shipped with scikit-image
  (``skimage.data``: camera, rocket, coffee; :data:`PHOTOS`), named in the summary;
- point registration: the paper's section 4.4.1 clouds (dropout, noise, extra points) with a
  known rotation and translation;
- lens distortion: a rendered 19 x 19 dot-grid image (section 6.4.1) fitted from the image,
  then a ruler measured before and after correction against its true length;
- camera calibration: four rendered chessboard photos (6x9 inner corners) of a known pinhole
  camera, calibrated (ours only: the paper has no camera calibration).

Each task runs twice, with repeated seeded runs (``--runs``) where the command has them:
our default method saved in ``OUT/ours`` and the paper's PSO (its settings) in
``OUT/paper``; the report puts the two side by side. Commands run in-process, their output
kept in ``OUT/logs/`` and their command lines in ``OUT/commands.txt``; the terminal gets one
line per step and a summary table against the truth. Every seed is ``seed`` or a named child
of it (:func:`swarmfit.rng.child_seed`: ``"dot grid"``, ``"focus runs"``, ...) and no
run ends on the clock: the same seed gives the same numbers. It orchestrates commands, so it
lives with the command line.

Examples
--------
>>> from microcal.cli.demo_run import FULL, QUICK
>>> QUICK.runs < FULL.runs
True
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import tifffile

from reports import write_report
from swarmfit.cli.steps import StepLog, text_table
from swarmfit.csvio import write_columns
from swarmfit.errors import UserInputError
from swarmfit.io import write_text_atomic
from swarmfit.outputs import claim_folder, record_entries
from swarmfit.rng import child_seed

from ..choices import STACK_DEFAULT_MEASURE
from ..colour import table5
from ..images import write_image
from ..report import build_report
from ..synth.colour import patch_frame
from ..synth.distortion import render_grid_image, synthetic_grid, synthetic_ruler
from ..synth.focus import PAPER_TRUTH, calibration_table, render_stack, true_steps
from ..synth.matching import TABLE4_TRUTH, template_case, tiles_case
from ..synth.points import registration_case
from . import main

#: what the demo writes into its folder (recorded in the folder's manifest before it is written)
DEMO_ENTRIES = ("commands.txt", "inputs", "logs", "models", "ours", "paper", "summary.txt")

__all__ = ["CalibrationSize", "FULL", "QUICK", "DemoCases", "make_cases", "run_demo", "summary_rows"]


#: the real photographs (shipped with scikit-image, ``skimage.data``) the cases are made from:
#: the focus stack blurs ``camera``, the template and its image come from ``rocket``, the tiles
#: from ``coffee`` (the summary's case column names them)
PHOTOS = {"stack": "camera", "template": "rocket", "tiles": "coffee"}
PHOTO_NAMES = {task: f"skimage.data.{name}" for task, name in PHOTOS.items()}


@dataclass(frozen=True)
class CalibrationSize:
    """How much the calibration demo does.

    Attributes
    ----------
    runs : int
        Seeded runs per task and method (``--runs``).
    stack_images, stack_size : int
        Images in the focus stack and their side in pixels.
    focus_points : int
        Points of the focus calibration table (the paper's 260).
    grid : int
        Dots per side of the distortion chart (the paper's 19).
    match_cycles : int
        Swarm cycles of the paper's template-matching PSO (its I_max is 5000).
    points_iterations : int
        PSO iterations of the point registration (the paper's 1000).
    distortion_cycles : int
        PSO cycles of the distortion fit (the paper's Table 9: 25000).
    """

    runs: int
    stack_images: int
    stack_size: int
    focus_points: int
    grid: int
    match_cycles: int
    points_iterations: int
    distortion_cycles: int


#: ``make demo``
FULL = CalibrationSize(runs=10, stack_images=15, stack_size=128, focus_points=260, grid=19, match_cycles=5000,
                       points_iterations=1000, distortion_cycles=5000)
#: ``make demo QUICK=1``: the same tasks with less data and fewer runs
QUICK = CalibrationSize(runs=3, stack_images=9, stack_size=64, focus_points=120, grid=11, match_cycles=1000,
                        points_iterations=300, distortion_cycles=1000)
#: the rendered stack's true focus: this far past its middle image (index units)
STACK_FOCUS_OFFSET = 0.3
#: outliers of the focus table; patches the colour fit may drop (the paper's one outlier)
FOCUS_OUTLIERS, COLOUR_OUTLIERS = 5, 1
#: the paper's total colour errors on Table 5 (section 5): pseudo-inverse, PSO with one outlier
PAPER_COLOUR_ERRORS = {"pinv": 310, "pso, one outlier": 274}
#: the chart's field (pixels) and its dots' span
IMAGE_SIZE, GRID_SPAN_PX = (1920, 1080), 800.0
#: steps of the demo: the cases, every command of :func:`_commands`, the report
STEPS = 18


@dataclass
class DemoCases:
    """The input files of every task and their truth.

    Attributes
    ----------
    folder : Path
    size : CalibrationSize
    files : dict
        Input paths by role (``stack``, ``calibration``, ``measured``, ``tiles``, ...).
    truth : dict
        What each case was made with (``stack_focus``, ``template``, ``tiles``,
        ``registration``, ``pitch``, ``ruler_px``, ...).
    """

    folder: Path
    size: CalibrationSize
    files: dict
    truth: dict


def _focus_inputs(d: Path, size: CalibrationSize, seed: int, files: dict, truth: dict) -> None:
    focus = (size.stack_images - 1) / 2 + STACK_FOCUS_OFFSET
    stack = render_stack(size.stack_images, focus, seed=seed, size=size.stack_size)
    files["stack"] = d / "stack.tif"
    tifffile.imwrite(files["stack"], np.stack(stack))
    cal = calibration_table(size.focus_points, seed=child_seed(seed, "focus calibration table"),
                            n_outliers=FOCUS_OUTLIERS)
    files["calibration"] = d / "calibration.csv"
    cal.table.to_csv(files["calibration"], index=False)
    truth.update(stack_focus=focus, focus_outliers=len(cal.outlier_rows))


def _colour_inputs(d: Path, files: dict) -> None:
    measured, reference = table5()
    files["measured"], files["reference"] = d / "table5_measured.csv", d / "table5_reference.csv"
    patch_frame(measured, "linear").to_csv(files["measured"], index=False)
    patch_frame(reference, "linear").to_csv(files["reference"], index=False)


def _matching_inputs(d: Path, seed: int, files: dict, truth: dict) -> None:
    case = template_case(PHOTOS["template"], seed=child_seed(seed, "template case"))
    files["template"], files["image"] = d / "template.png", d / "image.png"
    write_image(files["template"], case.template)
    write_image(files["image"], case.image)
    tiles, offsets = tiles_case(PHOTOS["tiles"], n=3, seed=child_seed(seed, "tiles case"))
    files["tiles"] = [d / f"tile{k + 1}.png" for k in range(len(tiles))]
    for path, tile in zip(files["tiles"], tiles):
        write_image(path, tile)
    truth.update(template=(case.x, case.y), tiles=[tuple(int(v) for v in o) for o in offsets])


def _points_inputs(d: Path, seed: int, files: dict, truth: dict) -> None:
    case = registration_case(seed=child_seed(seed, "registration case"))
    files["a"], files["b"] = d / "cloud_a.csv", d / "cloud_b.csv"
    write_columns(files["a"], ["x", "y"], case.a)
    write_columns(files["b"], ["x", "y"], case.b)
    truth["registration"] = (case.theta_deg, case.tx, case.ty)


def _distortion_inputs(d: Path, size: CalibrationSize, seed: int, files: dict, truth: dict) -> None:
    import imageio.v3 as iio  # heavy: only for the chart image

    pitch = GRID_SPAN_PX / (size.grid - 1)
    grid = synthetic_grid(size.grid, size.grid, pitch, IMAGE_SIZE, seed=child_seed(seed, "dot grid"))
    files["grid"] = d / "dot_grid.png"
    iio.imwrite(files["grid"], render_grid_image(grid, seed=child_seed(seed, "dot grid image")))
    ruler = synthetic_ruler(grid.params, grid.size, n=12, seed=child_seed(seed, "ruler"))
    files["ruler"] = d / "ruler.csv"
    write_columns(files["ruler"], ["x1", "y1", "x2", "y2"], ruler["distorted"])
    truth.update(pitch=pitch, ruler_px=float(ruler["length"][0]))


def _camera_inputs(d: Path, seed: int, files: dict, truth: dict) -> None:
    import imageio.v3 as iio  # heavy: only for the board images

    from ..synth.camera import render_chessboard, synthetic_views

    views = synthetic_views(n_views=4, seed=child_seed(seed, "camera views"), noise_px=0.0)
    files["boards"] = []
    for k, view in enumerate(views):
        files["boards"].append(d / f"board{k + 1}.png")
        iio.imwrite(files["boards"][-1], render_chessboard(view, supersample=1, seed=child_seed(seed, f"board {k}")))
    truth["camera"] = [float(v) for v in views[0].intrinsics[:4]]


def make_cases(folder: str | Path, size: CalibrationSize = FULL, *, seed: int = 0) -> DemoCases:
    """Write every task's input files into ``folder``; returns them with their truth.

    Parameters
    ----------
    folder : path
        Created when missing.
    size : CalibrationSize
    seed : int

    Returns
    -------
    DemoCases
    """
    d = Path(folder)
    d.mkdir(parents=True, exist_ok=True)
    files: dict = {}
    truth: dict = {"template": TABLE4_TRUTH}
    _focus_inputs(d, size, seed, files, truth)
    _colour_inputs(d, files)
    _matching_inputs(d, seed, files, truth)
    _points_inputs(d, seed, files, truth)
    _distortion_inputs(d, size, seed, files, truth)
    _camera_inputs(d, seed, files, truth)
    return DemoCases(d, size, files, truth)


def _commands(c: DemoCases, out: Path, seed: int) -> list[tuple[str, str, list]]:
    """``(name, label, argv)`` of every command, ours then the paper's per task (``STEPS - 2`` of them)."""
    # --force with the runs: the demo owns its folders, so runs saved there by another demo (--quick,
    # another seed) are started over instead of refused
    f, s, runs = c.files, c.size, ["--runs", str(c.size.runs), "--force"]
    ours, paper, models = str(out / "ours"), str(out / "paper"), out / "models"
    grid = f"{s.grid}x{s.grid}"
    tasks = ("focus", "colour", "match", "points", "dist")
    seeds = {name: ["--seed", str(child_seed(seed, f"{name} runs"))] for name in tasks}
    return [
        ("focus-stack", "focus stack: sub-step focus peak", ["focus-stack", f["stack"], "--save", ours]),
        ("focus-map", "focus map: per-pixel height map and all-in-focus image", [
            "focus-map", f["stack"], "-o", models / "focus_map", "--force", "--save", ours]),
        ("focus-fit", "focus calibration: robust fit with posterior bands", [
            "focus-fit", f["calibration"], *runs, *seeds["focus"], "--posterior", "-o", models / "focus.json",
            "--save", ours]),
        ("focus-fit_pso", "focus calibration: the paper's PSO (MSE loss)", [
            "focus-fit", f["calibration"], "--method", "pso", "--loss", "linear", *runs, *seeds["focus"],
            "-o", models / "focus_pso.json", "--save", paper]),
        ("colour", "colour correction of Table 5: exact trimmed fit, posterior", [
            "colour", f["measured"], f["reference"], "--encoding", "linear", "--outliers", str(COLOUR_OUTLIERS),
            "--posterior", *runs, *seeds["colour"], "-o", models / "ccm.json", "--save", ours]),
        ("colour_pso", "colour correction of Table 5: the paper's PSO", [
            "colour", f["measured"], f["reference"], "--encoding", "linear", "--outliers", str(COLOUR_OUTLIERS),
            "--method", "pso", *runs, *seeds["colour"], "-o", models / "ccm_pso.json", "--save", paper]),
        ("match", "template matching: exact successive elimination", [
            "match", f["template"], f["image"], *runs, *seeds["match"], "--save", ours]),
        ("match_pso", "template matching: the paper's PSO", [
            "match", f["template"], f["image"], "--method", "pso", "--max-iter", str(s.match_cycles), *runs,
            *seeds["match"], "--save", paper]),
        ("stitch", "stitching three tiles", ["stitch", *f["tiles"], "-o", models / "mosaic.png", "--save", ours]),
        ("register-points", "point registration: robust (deterministic)", [
            "register-points", f["a"], f["b"], *runs, "--save", ours]),
        ("register-points_pso", "point registration: the paper's PSO", [
            "register-points", f["a"], f["b"], "--method", "pso", "--max-iter", str(s.points_iterations), *runs,
            *seeds["points"], "--save", paper]),
        ("distortion", "lens distortion from the dot-grid image: LM, posterior", [
            "distortion", f["grid"], "--grid", grid, "--pitch-px", f"{c.truth['pitch']:.6g}", *runs, *seeds["dist"],
            "--posterior", "--max-time", "600", "-o", models / "distortion.json", "--save", ours]),
        ("distortion_pso", "lens distortion from the dot-grid image: the paper's PSO", [
            "distortion", f["grid"], "--grid", grid, "--pitch-px", f"{c.truth['pitch']:.6g}", "--method", "pso",
            "--max-iter", str(s.distortion_cycles), *runs, *seeds["dist"], "-o", models / "distortion_pso.json",
            "--save", paper]),
        ("measure", "ruler measured through the LM model", [
            "measure", f["ruler"], "--model", models / "distortion.json", "--save", ours]),
        ("measure_pso", "ruler measured through the PSO model", [
            "measure", f["ruler"], "--model", models / "distortion_pso.json", "--save", paper]),
        ("calibrate", "camera calibration from four rendered chessboards", [
            "calibrate", *f["boards"], "--grid", "6x9", "-o", models / "camera.json", "--save", ours]),
    ]


@dataclass
class CalibrationDemo:
    """What :func:`run_demo` made.

    Attributes
    ----------
    folder : Path
    html, pdf : Path
        The calibration report.
    summary : str
        The printed summary table.
    results : dict
        Every command's JSON output by step name.
    """

    folder: Path
    html: Path
    pdf: Path
    summary: str
    results: dict


def run_demo(out: str | Path = "demo-output/calibration", *, seed: int = 0, size: CalibrationSize | None = None,
             quick: bool = False, runs: int | None = None, report: str | Path | None = None,
             stream=None, force: bool = False) -> CalibrationDemo:
    """Run every task into ``out`` and write the calibration report; prints the summary.

    Parameters
    ----------
    out : path
        Output folder (``inputs/``, ``ours/``, ``paper/``, ``models/``, ``logs/``).
    seed : int
    size : CalibrationSize, optional
        Default :data:`QUICK` with ``quick``, else :data:`FULL`.
    quick : bool
    runs : int, optional
        Overrides ``size.runs``.
    report : path, optional
        Stem of the reports (``STEM.html``, ``STEM.pdf``); default ``out`` itself (the
        reports sit beside the folder: ``demo-output/calibration.html``).
    stream : text stream, optional
        Progress and summary (default ``sys.stdout``).
    force : bool
        Write into a folder holding files this toolkit did not write (they are kept).

    Returns
    -------
    CalibrationDemo
    """
    size = size or (QUICK if quick else FULL)
    if runs is not None:
        if runs < 1:
            raise UserInputError(f"runs: expected a positive integer, got {runs}")
        size = replace(size, runs=int(runs))
    out = claim_folder(out, force=force)   # new, empty, or a demo folder: never a user's folder
    out.mkdir(exist_ok=True)
    record_entries(out, DEMO_ENTRIES)
    (out / "models").mkdir(exist_ok=True)
    log = StepLog(out, "microcal", total=STEPS, stream=sys.stdout if stream is None else stream)
    log.say(f"microcal demo (seed {seed}, {size.runs} runs per method) -> {out}")
    with log.step("cases: focus stack and table, Table 5, Table 4 template, tiles, clouds, dot grid, boards"):
        cases = make_cases(out / "inputs", size, seed=seed)
    commands = _commands(cases, out, seed)
    results = {name: json.loads(log.run(main, [*argv, "--json"], name, label=label))
               for name, label, argv in commands}
    stem = Path(report) if report is not None else out
    with log.step("microcal report: ours and the paper's side by side, HTML and PDF"):
        doc = build_report([out / "ours", out / "paper"], title=f"Microscope calibration (microcal demo, seed {seed})")
        html = write_report(doc, stem.with_name(stem.name + ".html"))
        pdf = write_report(doc, stem.with_name(stem.name + ".pdf"))
    text = (f"\nCalibration (seed {seed}; {size.runs} runs per method where the method is random)\n"
            + text_table(summary_rows(cases, results), ["task", "case", "method", "runs", "result against the truth"],
                         indent="  ") + f"\n\nreports: {html}\n         {pdf}")
    write_text_atomic(out / "summary.txt", text.lstrip("\n") + "\n")
    log.say(text)
    return CalibrationDemo(out, html, pdf, text, results)


# ---------------------------------------------------------------------- summary
def _runs_of(result: dict) -> list[dict]:
    return result.get("runs") or [result]


def _focus_rows(cases: DemoCases, results: dict) -> list[list]:
    t = cases.truth
    peak = results["focus-stack"]["peak"]
    case = f"{cases.size.stack_images} images of {PHOTO_NAMES['stack']}, focus at {t['stack_focus']:g}"
    result = f"peak {peak:.3f}: error {abs(peak - t['stack_focus']):.3f} steps"
    rows = [["focus stack", case, STACK_DEFAULT_MEASURE, 1, result]]
    fm = results["focus-map"]
    depth = fm["depth_median"]
    rows.append(["focus map", f"the same {len(fm['files'])} images, per pixel",
                 f"{fm['measure']}, window {fm['window']}", 1,
                 f"median depth {depth:.3f}: error {abs(depth - t['stack_focus']):.3f} steps; median confidence "
                 f"{fm['confidence_median']:.2f}"])
    h = np.linspace(0.0, 25.0, 501)
    for name, method in (("focus-fit", "robust"), ("focus-fit_pso", "pso (paper)")):
        r = results[name]
        curve = np.polyval(np.asarray(r["coefficients"], dtype=float)[::-1], h)
        err = float(np.max(np.abs(curve - true_steps(h, PAPER_TRUTH))))
        spread = max(float(x.get("max_deviation_steps", 0.0)) for x in _runs_of(r))
        rows.append(["focus calibration", f"{cases.size.focus_points} points, {t['focus_outliers']} outliers",
                     method, len(_runs_of(r)), f"order {r['order']}: curve within {err:.2f} steps of the truth; "
                     f"runs within {spread:.2f} steps of the best"])
    return rows


def _colour_rows(cases: DemoCases, results: dict) -> list[list]:
    rows = []
    for name, method in (("colour", "trimmed"), ("colour_pso", "pso (paper)")):
        r = results[name]
        tot = [x["total_abs_error_255"] for x in _runs_of(r)]
        rows.append(["colour correction", f"Table 5, 24 patches, {COLOUR_OUTLIERS} may drop", method, len(tot),
                     f"total abs error {np.median(tot):.1f} (0-255; runs {min(tot):.1f}-{max(tot):.1f}; paper "
                     f"{PAPER_COLOUR_ERRORS['pso, one outlier']}), mean CIEDE2000 {r['delta_e00']['mean']:.2f}"])
    return rows


def _match_rows(cases: DemoCases, results: dict) -> list[list]:
    x, y = cases.truth["template"]
    rows = []
    for name, method in (("match", "sea (exact)"), ("match_pso", "pso (paper)")):
        runs = _runs_of(results[name])
        hit = sum((int(r["x"]), int(r["y"])) == (x, y) for r in runs)
        case = f"Table 4 on {PHOTO_NAMES['template']}: 105x180 at ({x}, {y})"
        rows.append(["template matching", case, method, len(runs), f"{hit}/{len(runs)} runs at the true position"])
    offs = [(o["x"], o["y"]) for o in results["stitch"]["offsets"]]
    err = max(abs(a - b) for o, t in zip(offs, cases.truth["tiles"]) for a, b in zip(o, t))
    rows.append(["stitching", f"3 overlapping tiles of {PHOTO_NAMES['tiles']}", "grey", 1,
                 f"tile offsets within {err} px of the truth"])
    return rows


def _points_rows(cases: DemoCases, results: dict) -> list[list]:
    theta, tx, ty = cases.truth["registration"]
    rows = []
    for name, method in (("register-points", "robust"), ("register-points_pso", "pso (paper)")):
        runs = _runs_of(results[name])
        dth = [abs(r["theta_deg"] - theta) for r in runs]
        dt = [float(np.hypot(r["tx"] - tx, r["ty"] - ty)) for r in runs]
        rows.append(["point registration", f"100 points, 25% dropout, rotation {theta:.2f} deg", method, len(runs),
                     f"rotation error {np.median(dth):.3f} deg, translation {np.median(dt):.2f} px (medians)"])
    return rows


def _distortion_rows(cases: DemoCases, results: dict) -> list[list]:
    g, rows = cases.size.grid, []
    for name, ruler, method in (("distortion", "measure", "lm"), ("distortion_pso", "measure_pso", "pso (paper)")):
        runs = _runs_of(results[name])
        worst = [r["max_px_error"] for r in runs]
        lengths = np.array([x["corrected_px"] for x in results[ruler]["lengths"]])
        raw = np.array([x["raw_px"] for x in results[ruler]["lengths"]])
        true = cases.truth["ruler_px"]
        rows.append(["lens distortion", f"{g}x{g} dot-grid image, 12-segment ruler", method, len(runs),
                     f"max residual {np.median(worst):.3f} px; ruler {np.max(np.abs(raw - true)):.1f} px off "
                     f"raw, {np.max(np.abs(lengths - true)):.3f} px corrected"])
    return rows


def _camera_rows(cases: DemoCases, results: dict) -> list[list]:
    r, truth = results["calibrate"], cases.truth["camera"]
    i = r["intrinsics"]
    return [["camera calibration", "4 rendered 6x9 chessboards", "pinhole (Zhang, LM)", 1,
             f"RMS {r['rms_px']:.3f} px; fx {i['fx']:.2f} (truth {truth[0]:.2f}), cx {i['cx']:.2f} "
             f"(truth {truth[2]:.2f}), cy {i['cy']:.2f} (truth {truth[3]:.2f})"]]


def summary_rows(cases: DemoCases, results: dict) -> list[list]:
    """One row per task and method: the case, the runs and the result against the truth
    (no timings: the same seed prints the same rows).

    Parameters
    ----------
    cases : DemoCases
    results : dict
        Every command's JSON output by step name (:attr:`CalibrationDemo.results`).

    Returns
    -------
    list of list
        ``task, case, method, runs, result`` per row.
    """
    return [*_focus_rows(cases, results), *_colour_rows(cases, results), *_match_rows(cases, results),
            *_points_rows(cases, results), *_distortion_rows(cases, results), *_camera_rows(cases, results)]
