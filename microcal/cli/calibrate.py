"""``microcal calibrate IMAGE... --target T --grid ROWSxCOLS [--square MM] -o camera.json [--json]``.

Camera calibration from photos of a planar target (:mod:`microcal.calibration`): the target is
found in every image (the grid's other orientation too), a view where it is not found is named
on stderr in one line and left out, and the rest (at least 3) are calibrated: a pinhole camera
with Brown-Conrady distortion (``--rational`` adds k4-k6; ``--fix`` holds the aspect ratio, the
principal point, the tangential terms or k3) fitted by Levenberg-Marquardt with the analytic
Jacobian from Zhang's closed-form start. ``--trim-views K`` refits without the K views of
largest RMS and names them. ``camera.json`` (and the same object with ``--json``): ``rms_px``,
``camera_matrix``, ``dist_coeffs`` (OpenCV's order), ``image_size``, ``intrinsics``,
``standard_errors``, ``leave_one_view_out_rms_px``, ``views`` (per input ``file``, ``used``,
``rms_px``, ``lovo_rms_px``, pose) and more (:mod:`microcal.calibration.camera`).
``--export-opencv FILE.yml`` writes OpenCV's FileStorage YAML. ``--model paper`` fits the
microscope paper's 15-parameter model instead, as ``microcal distortion`` fits it: one lens
(k1..k4, ox, oy) shared by the views, a homography per view, errors in image pixels
(:mod:`microcal.calibration.paper`; ``params`` and per-view ``homography`` in place of the camera
matrix and poses; the pinhole-only options are refused). ``--posterior`` adds emcee
intervals (90 %) for every intrinsic, seeded from the fit (``posterior``:
:mod:`microcal.calibration.posterior`). ``--report`` prints the plain-text report of the
intrinsics (:func:`swarmfit.fit_report.fit_report`: values, standard errors, 90 % intervals,
correlations; the posterior's too with ``--posterior``) instead of the summary line. ``--runs N`` repeats the fit
from seeded starts (the best run is the camera; ``runs`` lists every run). Bad input (an image
that cannot be read, images of different sizes, a target found in fewer than three images) is
one line on stderr, exit code 2, nothing written.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from swarmfit.cli.framework import declare_paths, examples, note
from swarmfit.cli.vocabulary import (
    SEED_DEFAULT,
    add_deprecated_alias,
    add_list_option,
    add_report_option,
    check_report,
    one_of,
    print_json,
    written_to,
)
from swarmfit.errors import UserInputError

from ..choices import CAMERA_FIX, CAMERA_TARGETS
from .runs import add_runs_options, run_options

#: views a calibration needs at least
MIN_VIEWS = 3


def register(subparsers) -> None:
    """Add ``calibrate`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser("calibrate", help="camera calibration from photos of a chessboard or circle grid",
                              description="Find a planar target (chessboard, circle grid, the paper's dots) in "
                                          "every image and fit a pinhole camera with Brown-Conrady distortion "
                                          "(Zhang's start, Levenberg-Marquardt): intrinsics with standard errors, "
                                          "per-view errors, leave-one-view-out errors.",
                              epilog=examples("microcal calibrate view1.png view2.png view3.png view4.png "
                                              "--target chessboard --grid 6x9 --square 25 -o camera.json",
                                              "microcal calibrate view1.png view2.png view3.png view4.png --grid 6x9 "
                                              "--fix tangential --trim-views 1 -o camera.json "
                                              "--export-opencv camera.yml --json --save results",
                                              "microcal calibrate view1.png view2.png view3.png view4.png --grid 6x9 "
                                              "--model paper -o paper.json"))
    p.add_argument("images", nargs="+", metavar="IMAGE")
    p.add_argument("--target", default="chessboard", choices=CAMERA_TARGETS, help="default chessboard")
    p.add_argument("--grid", required=True, metavar="ROWSxCOLS",
                   help="inner corners (chessboard) or circles/dots per column x per row, e.g. 6x9")
    p.add_argument("--square", type=float, default=1.0, metavar="MM",
                   help="the target's pitch (square side or circle spacing; the unit of the poses), default 1")
    p.add_argument("--model", default="pinhole", choices=("pinhole", "paper"),
                   help="pinhole (default: fx, fy, cx, cy, Brown-Conrady, a pose per view) or paper (the microscope "
                        "paper's 15-parameter model as microcal distortion fits it: one lens, a homography per view)")
    p.add_argument("--rational", action="store_true", help="fit the rational terms k4, k5, k6 too")
    add_list_option(p, "--fix", item=one_of(CAMERA_FIX), default=[], metavar="WHAT",
                   help=f"hold at the start: {', '.join(CAMERA_FIX)}")
    p.add_argument("--trim-views", type=int, default=0, metavar="K", help="refit without the K worst views")
    p.add_argument("--export-opencv", default=None, metavar="FILE.yml", help="also write OpenCV's FileStorage YAML")
    p.add_argument("--posterior", action="store_true", help="emcee intervals for every intrinsic, seeded from the fit")
    p.add_argument("--max-time", type=float, default=None, metavar="SECONDS",
                   help="posterior: also stop the sampling after this many seconds (default: no time "
                        "limit, the step budget alone, so a seed gives the same draws on any machine)")
    add_deprecated_alias(p, "--posterior-time", "--max-time")
    p.add_argument("-o", "--output", required=True, metavar="camera.json")
    p.add_argument("--seed", type=int, default=SEED_DEFAULT,
                   help="seed of the --runs starts and the posterior (default %(default)s)")
    add_runs_options(p, "repeated fits from seeded starts near Zhang's")
    p.add_argument("--json", action="store_true", help="print the camera.json object")
    add_report_option(p, "the intrinsics")
    p.add_argument("--save", default=None, metavar="DIR", help="save the result for the calibration report")
    p.set_defaults(func=run_calibrate)
    declare_paths(p, inputs=["images"], stdio={"output": ".json"}, files=["output", "export_opencv"], folders=["save"])


def _parse_grid(text: str) -> tuple[int, int]:
    import re

    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not match or min(int(match.group(1)), int(match.group(2))) < 2:
        raise UserInputError(f"--grid: expected ROWSxCOLS with integers >= 2 (e.g. 6x9), got {text!r}")
    return int(match.group(1)), int(match.group(2))


def _check_args(args) -> tuple[int, int]:
    import math

    from swarmfit.atomic import check_writable

    check_report(args)
    rows, cols = _parse_grid(args.grid)
    if rows * cols < 6:
        raise UserInputError(f"--grid: {rows}x{cols} has fewer than the 6 points a view needs")
    if not (math.isfinite(args.square) and args.square > 0):
        raise UserInputError(f"--square: expected a positive number, got {args.square}")
    if args.seed is not None and args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
        raise UserInputError(f"--max-time: expected a positive number of seconds, got {args.max_time}")
    if args.trim_views < 0:
        raise UserInputError(f"--trim-views: expected a non-negative integer, got {args.trim_views}")
    if args.export_opencv is not None and Path(args.export_opencv).suffix.lower() not in (".yml", ".yaml"):
        raise UserInputError(f"--export-opencv: {args.export_opencv}: expected a .yml or .yaml file name")
    if args.model == "paper":
        for flag, given in (("--rational", args.rational), ("--fix", bool(args.fix)), ("--runs", args.runs is not None),
                            ("--posterior", args.posterior), ("--export-opencv", args.export_opencv is not None),
                            ("--report", args.report)):
            if given:
                raise UserInputError(f"{flag}: not available with --model paper (the paper's model has no pinhole "
                                     "intrinsics); use --model pinhole")
    if len(set(map(str, args.images))) != len(args.images):
        raise UserInputError("IMAGE: an image is given twice")
    check_writable(args.output, folder=False)
    if args.export_opencv is not None:
        check_writable(args.export_opencv, folder=False)
    return rows, cols


def _usable(records, target: str, rows: int, cols: int, args) -> list:
    """The views where the target was found, the others named on stderr; fewer than 3: one error line."""
    used = [r for r in records if r.used]
    if not used:
        raise UserInputError(f"no {target} of {rows}x{cols} (or {cols}x{rows}) found in any of the {len(records)} "
                             f"images: check --target and --grid (a chessboard's grid counts inner corners: "
                             f"a board of 7x10 squares has 6x9)")
    if len(used) < MIN_VIEWS:
        raise UserInputError(f"the {target} was found in {len(used)} of {len(records)} images "
                             f"({', '.join(r.file for r in used)}); a calibration needs at least {MIN_VIEWS} views")
    for r in records:
        if not r.used:
            note(args, f"{r.file}: {r.reason}; view left out")
    return used


def _fit(used, size, args, seed, repeat: bool = True):
    """The fit (or, with ``repeat``, the best of ``--runs``) and the runs table."""
    from ..calibration.fit import fit_camera, repeat_camera

    objects = [r.detection.object_points for r in used]
    images = [r.detection.image_points for r in used]
    kw = {"rational": args.rational, "fix": tuple(args.fix)}
    if args.runs is None or not repeat:
        return fit_camera(objects, images, size, **kw), None
    settings = {"target": args.target, "grid": args.grid, "square": args.square, "runs": args.runs,
                "trim_views": args.trim_views, **kw, "files": [r.file for r in used]}
    with run_options(args, "calibrate", inputs={f"image{k}": r.file for k, r in enumerate(used)},
                     settings=settings, seed=seed) as runner:
        fits = repeat_camera(objects, images, size, runs=args.runs, seed=seed, **kw,
                             execution={"executor": "dask" if runner.scheduler else runner.executor,
                                        "scheduler": runner.scheduler, "workers": runner.workers,
                                        "progress": runner.progress}, checkpoint=runner.checkpoint)
    table = [{"run": k, "seed": f.seed, "rms_px": f.rms_px, "fx": f.intrinsics[0], "fy": f.intrinsics[1],
              "cx": f.intrinsics[2], "cy": f.intrinsics[3], "n_iter": f.n_iter, "fit_time_s": f.time_s}
             for k, f in enumerate(fits)]
    return min(fits, key=lambda f: f.rms_px), table


def _residual_table(used, residuals):
    """Every used point's detection and residual (model minus detection, pixels), with its view's file:
    the report's residual vectors."""
    import numpy as np
    import pandas as pd

    det = np.concatenate([r.detection.image_points for r in used])
    res = np.concatenate(residuals)
    files = [r.file for r, q in zip(used, residuals) for _ in range(len(q))]
    return pd.DataFrame({"file": files, "x": det[:, 0], "y": det[:, 1], "dx": res[:, 0], "dy": res[:, 1]})


def _trim(records, fit, k: int, args) -> list:
    """Mark the ``k`` views of largest RMS as trimmed; the views still used."""
    used = [r for r in records if r.used]
    if len(used) - k < MIN_VIEWS:
        raise UserInputError(f"--trim-views: {k} of {len(used)} views would leave fewer than {MIN_VIEWS}")
    worst = sorted(range(len(used)), key=lambda i: -fit.view_rms_px[i])[:k]
    for i in sorted(worst):
        used[i].reason = f"trimmed (--trim-views {k}): RMS {fit.view_rms_px[i]:.3f} px"
        note(args, f"{used[i].file}: {used[i].reason}")
    return [r for r in records if r.used]


def run_calibrate(args: argparse.Namespace) -> int:
    """Run ``microcal calibrate`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal calibrate``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from swarmfit.atomic import write_json_atomic
    from swarmfit.io import json_document

    from ..calibration.camera import camera_json, write_opencv_yaml
    from ..calibration.fit import leave_one_view_out
    from ..calibration.targets import find_targets
    from ..results import jsonable, save_task

    rows, cols = _check_args(args)
    seed = 0 if args.seed is None else args.seed
    t0 = time.perf_counter()
    records, size = find_targets(args.images, args.target, rows, cols, square=args.square)
    detect_s = time.perf_counter() - t0
    used = _usable(records, args.target, rows, cols, args)
    if args.model == "paper":
        return _run_paper(args, records, used, size, (rows, cols), detect_s)
    fit, runs = _fit(used, size, args, seed, repeat=not args.trim_views)
    if args.trim_views:
        used = _trim(records, fit, args.trim_views, args)
        fit, runs = _fit(used, size, args, seed)
    lovo = leave_one_view_out(fit, [r.detection.object_points for r in used], [r.detection.image_points for r in used])
    extra = {"target": {"type": args.target, "grid": [rows, cols], "square": args.square},
             "detect_time_s": detect_s, "seed": seed if args.runs is not None or args.posterior else None,
             "trimmed": [r.file for r in records if r.detection is not None and not r.used]}
    if runs is not None:
        extra["runs"] = runs
    post = None
    if args.posterior:
        from ..calibration.posterior import camera_posterior

        post = camera_posterior(fit, [r.detection.object_points for r in used],
                                [r.detection.image_points for r in used], seed=seed, max_time=args.max_time)
        extra["posterior"] = post.as_json()
        if not post.converged:
            note(args, f"posterior: {post.message}")
    out = jsonable(camera_json(fit, records, lovo=lovo, extra=extra))
    out = json_document(out)                              # the file is what --json prints
    write_json_atomic(args.output, out)
    if args.export_opencv is not None:
        write_opencv_yaml(args.export_opencv, out)
    if args.save is not None:
        save_task(args.save, "calibrate", result=out, inputs={"images": [str(p) for p in args.images]},
                  settings={"target": args.target, "grid": [rows, cols], "square": args.square,
                            "rational": args.rational, "fix": list(args.fix), "trim_views": args.trim_views,
                            "runs": args.runs}, seed=out["seed"], command=args.command_line,
                  tables={"residuals": _residual_table(used, fit.residuals)})
    if args.report:
        from swarmfit.fit_report import fit_report

        print(fit_report(fit.estimate()) + ("" if post is None else "\n" + fit_report(post.posterior)))
    elif args.json:
        print_json(args, out, allow_nan=False)
    else:
        i = out["intrinsics"]
        print(f"{out['n_views_used']} of {len(records)} views, RMS {out['rms_px']:.4f} px "
              f"(leave-one-view-out {out['leave_one_view_out_rms_px'] or float('nan'):.4f} px): fx {i['fx']:.2f}, "
              f"fy {i['fy']:.2f}, cx {i['cx']:.2f}, cy {i['cy']:.2f}, k1 {i['k1']:.4f}; "
              f"written to {written_to(args, args.output)}")
    return 0


def _paper_fit(used, size):
    from ..calibration.paper import fit_paper

    return fit_paper([r.detection.object_points for r in used], [r.detection.image_points for r in used],
                     size, labels=[r.file for r in used])


def _run_paper(args, records, used, size, grid: tuple[int, int], detect_s: float) -> int:
    """``--model paper``: the paper's model, one lens shared by the views (:mod:`microcal.calibration.paper`)."""
    from swarmfit.atomic import write_json_atomic
    from swarmfit.io import json_document

    from ..calibration.paper import paper_json, paper_leave_one_view_out
    from ..results import jsonable, save_task

    rows, cols = grid
    fit = _paper_fit(used, size)
    if args.trim_views:
        used = _trim(records, fit, args.trim_views, args)
        fit = _paper_fit(used, size)
    lovo = paper_leave_one_view_out(fit, [r.detection.image_points for r in used])
    extra = {"target": {"type": args.target, "grid": [rows, cols], "square": args.square}, "detect_time_s": detect_s,
             "seed": None, "trimmed": [r.file for r in records if r.detection is not None and not r.used]}
    out = jsonable(paper_json(fit, records, lovo=lovo, extra=extra))
    out = json_document(out)                              # the file is what --json prints
    write_json_atomic(args.output, out)
    for w in out["warnings"]:
        print(f"microcal calibrate: warning: {w}", file=sys.stderr)
    if args.save is not None:
        save_task(args.save, "calibrate", result=out, inputs={"images": [str(p) for p in args.images]},
                  settings={"model": "paper", "target": args.target, "grid": [rows, cols], "square": args.square,
                            "trim_views": args.trim_views}, seed=None, command=args.command_line,
                  tables={"residuals": _residual_table(used, fit.residuals)})
    if args.json:
        print_json(args, out, allow_nan=False)
    else:
        p = out["params"]
        print(f"{out['n_views_used']} of {len(records)} views, paper model, RMS {out['rms_px']:.4f} px "
              f"(leave-one-view-out {out['leave_one_view_out_rms_px'] or float('nan'):.4f} px): k1 {p['k1']:.4g}, "
              f"ox {p['ox']:.2f}, oy {p['oy']:.2f}; written to {written_to(args, args.output)}")
    return 0
