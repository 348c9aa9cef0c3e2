"""``microcal distortion``, ``microcal undistort`` and ``microcal measure`` (lens distortion).

``microcal distortion (GRID_IMAGE --grid ROWSxCOLS [--pitch-px P] | --points DETECTED.csv --reference
REFERENCE.csv --size WxH|IMAGE) [--method M] [--runs N] [--seed S] [--posterior] [--json | --report] [--save DIR]
-o MODEL.json``
    Fits the microscope paper's 15-parameter model (section 6; :mod:`microcal.distortion`,
    :mod:`microcal.distortion.undistort`).
    From an image the dots are detected and ordered (:mod:`microcal.distortion.dots`) and the reference
    is the ideal square grid fitted to them. JSON keys ``params`` (``h11``..``h33``,
    ``k1``..``k4``, ``ox``, ``oy``), ``loss``, ``max_px_error``, ``mean_px_error``,
    ``n_points``, ``method``, ``seed``, ``nfev``, ``fit_time_s`` (the fit), ``at_bounds`` (parameters
    that ended on a bound of Table 10's box, which PSO and CMA-ES search; the least-squares fits
    are unbounded), with an image also
    ``detect_time_s``; with ``--runs N`` a ``runs`` table (``run``, ``seed``, ``loss``,
    ``max_px_error``, ``mean_px_error``, ``nfev``, ``fit_time_s``: Tables 11, 12 and 14) and the
    best run as the model; with ``--posterior`` a ``posterior`` summary and posterior draws
    in the model file (for ``measure``'s intervals); ``--report`` prints the parameters and, with
    ``--posterior``, the posterior's report (:func:`swarmfit.fit_report.fit_report`) instead of the
    summary. ``--size`` (``WxH`` or an image to read it
    from) is required with ``--points``. A ``view`` column in ``--points`` or ``--reference``
    (the same in both when both have one) fits one lens, ``k1..k4, ox, oy``, shared by every view
    with one homography per view (:mod:`microcal.distortion.views`): ``params`` holds the lens,
    ``views`` one row per view (``view``, ``n_points``, ``rms_px``, ``max_px_error``, ``params``
    ``h11..h32``), and the model file the lens with the identity homography (distorted to
    undistorted pixels) and, under ``views``, each view's own 15 parameters (its homography into
    its reference frame: ``undistort`` and ``measure --view NAME``); ``--runs``, ``--posterior``
    and other methods are refused there. ``warnings`` (also one line each on stderr) names a
    non-physical fit: a radial correction that folds over (is not monotonic) inside the image.

``microcal undistort (IMAGE | --points P.csv) --model MODEL.json [--view NAME] -o OUT``
    ``--model`` (as ``measure``'s) is a model of ``microcal distortion`` or a camera file of
    ``microcal calibrate`` (a pinhole camera: the undistorted pixels with the same camera matrix,
    as OpenCV's ``undistortPoints`` with ``P = K`` and ``undistort``; ``--model paper``: the lens).
    A corrected image (resampled with scikit-image; a ``.png`` or ``.tif``/``.tiff`` at the
    input's depth, 8 or 16 bits; JSON keys ``width``, ``height``, ``output``, ``dtype``) or
    corrected points (CSV ``x, y``, and ``x_lo, x_hi, y_lo, y_hi``: 90 % intervals, when the
    model has a posterior).

``microcal measure RULER.csv --model MODEL.json [--view NAME] [--mm-per-px S] [--json] [--save DIR]``
    Ruler lengths (CSV ``x1, y1, x2, y2`` in the distorted image): JSON ``lengths`` per row
    ``raw_px``, ``corrected_px``, ``lo_px``/``hi_px`` (90 % interval, when the model has a
    posterior) and ``corrected_mm`` with a scale.

Every command takes ``--json`` and ``--save DIR``; ``distortion`` takes ``--seed`` (default 0)
and ``--runs N``; ``undistort`` and ``measure``, deterministic, refuse them (exit code 2).
Bad input is one line on stderr, exit code 2, nothing written.
"""
from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.cli.vocabulary import (
    SEED_DEFAULT,
    add_deprecated_alias,
    add_report_option,
    check_report,
    print_json,
    refuse_options,
    written_to,
)
from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files
from swarmfit.io import check_writable, write_json_atomic

from ..choices import DISTORTION_METHODS
from .runs import add_runs_options, run_options

if TYPE_CHECKING:  # annotations only
    import numpy as np


def _common(p: argparse.ArgumentParser, seeded: bool = True) -> None:
    if seeded:
        p.add_argument("--seed", type=int, default=SEED_DEFAULT, help="seed (default %(default)s)")
        add_runs_options(p, "repeated seeded runs (Tables 11, 12 and 14)")
    else:
        refuse_options(p, "--seed", "--runs", reason=f"nothing {p.prog.split()[-1]} does is random: it takes "
                                                     "no seed and gives one answer (drop the option)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--save", default=None, metavar="DIR", help="save the result for the calibration report")


def register(subparsers) -> None:
    """Add ``distortion``, ``undistort`` and ``measure`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser("distortion", help="fit the lens-distortion model to a dot grid",
                              description="Fit the microscope paper's 15-parameter model (radial k1..k4 "
                                          "about an optical centre, then a homography) to a dot-grid image "
                                          "or to detected and reference points.",
                              epilog=examples("microcal distortion grid.png --grid 19x19 -o model.json",
                                              "microcal distortion --points det.csv --reference ref.csv "
                                              "--size 1920x1080 -o model.json",
                                              "microcal distortion --points det.csv --reference ref.csv "
                                              "--size grid.png --runs 2 --seed 3 -o model.json --json --save results"))
    p.add_argument("image", nargs="?", metavar="GRID_IMAGE")
    p.add_argument("--grid", metavar="ROWSxCOLS", help="the target's grid (dots, circles or a chessboard's inner "
                   "corners), e.g. 19x19")
    p.add_argument("--target", default="auto", choices=("auto", "dots", "chessboard", "circles"),
                   help="what the image holds (default auto: the paper's dots, else a chessboard, else a circle grid)")
    p.add_argument("--pitch-px", type=float, default=None, metavar="P",
                   help="reference spacing in pixels (default fitted)")
    p.add_argument("--polarity", choices=("auto", "dark", "light"), default="auto")
    p.add_argument("--points", metavar="DETECTED.csv", help="detected points (columns x, y; optional view: "
                   "one lens shared by the views, one homography per view)")
    p.add_argument("--reference", metavar="REFERENCE.csv", help="reference points (columns x, y)")
    p.add_argument("--size", default=None, metavar="WxH|IMAGE",
                   help="the image's size, needed with --points: WxH, or an image file to read it from")
    p.add_argument("--method", default="lm", choices=DISTORTION_METHODS, help="fit (default lm)")
    p.add_argument("--max-iter", type=int, default=None, help="PSO cycles (default Table 9's 25000)")
    p.add_argument("--posterior", action="store_true", help="emcee posterior for intervals")
    p.add_argument("--max-time", type=float, default=None, metavar="SECONDS",
                   help="posterior: also stop the sampling after this many seconds (default: no time "
                        "limit, the step budget alone, so a seed gives the same draws on any machine)")
    add_deprecated_alias(p, "--posterior-time", "--max-time")
    p.add_argument("-o", "--output", required=True, metavar="MODEL.json")
    add_report_option(p, "the model's parameters (intervals: the posterior's)")
    _common(p)
    p.set_defaults(func=run_distortion)
    declare_paths(p, inputs=["image", "points", "reference"], files=["output"], folders=["save"],
                  stdio={"points": ".csv", "reference": ".csv", "output": ".json"})

    u = subparsers.add_parser("undistort", help="correct an image or points with a distortion model",
                              description="Correct an image (resampled) or points (CSV x, y; with 90% "
                                          "intervals when the model has posterior draws) with a model "
                                          "fitted by microcal distortion.",
                              epilog=examples("microcal undistort --points det.csv --model model.json -o corrected.csv",
                                              "microcal undistort grid.png --model model.json -o corrected.png --json"))
    u.add_argument("image", nargs="?", metavar="IMAGE")
    u.add_argument("--points", metavar="P.csv")
    u.add_argument("--model", required=True, metavar="MODEL.json",
                   help="a model of microcal distortion or a camera.json of microcal calibrate")
    u.add_argument("--view", default=None, metavar="NAME",
                   help="with a model fitted to views (a 'view' column): that view's own model, its homography "
                        "into its reference frame (default: the lens alone)")
    u.add_argument("-o", "--output", required=True, metavar="OUT")
    _common(u, seeded=False)
    u.set_defaults(func=run_undistort)
    declare_paths(u, inputs=["image", "points", "model"], files=["output"], folders=["save"])

    m = subparsers.add_parser("measure", help="ruler lengths before and after correction",
                              description="Lengths of ruler segments (CSV x1, y1, x2, y2 in the distorted "
                                          "image) before and after correction, in pixels and with a scale in mm.",
                              epilog=examples("microcal measure ruler.csv --model model.json",
                                              "microcal measure ruler.csv --model model.json --mm-per-px 0.002 --json"))
    m.add_argument("ruler", metavar="RULER.csv")
    m.add_argument("--model", required=True, metavar="MODEL.json",
                   help="a model of microcal distortion or a camera.json of microcal calibrate")
    m.add_argument("--view", default=None, metavar="NAME",
                   help="with a model fitted to views (a 'view' column): that view's own model, its homography "
                        "into its reference frame (default: the lens alone)")
    m.add_argument("--mm-per-px", type=float, default=None, metavar="S")
    _common(m, seeded=False)
    m.set_defaults(func=run_measure)
    declare_paths(m, inputs=["ruler", "model"], folders=["save"], stdio={"ruler": ".csv"})


def _parse_pair(text: str, option: str) -> tuple[int, int]:
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not match or min(int(match.group(1)), int(match.group(2))) < 1:
        raise UserInputError(f"{option}: expected AxB with positive integers (e.g. 19x19), got {text!r}")
    return int(match.group(1)), int(match.group(2))


def _check_common(args) -> None:
    seed, runs = getattr(args, "seed", None), getattr(args, "runs", None)
    if seed is not None and seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {seed}")
    if runs is not None and runs < 1:
        raise UserInputError(f"--runs: expected a positive integer, got {runs}")
    if args.save is not None and Path(args.save).exists() and not Path(args.save).is_dir():
        raise UserInputError(f"{args.save}: --save expects a folder, found a file")


def _image_grid(image: np.ndarray, rows: int, cols: int, args) -> tuple[np.ndarray, str]:
    """The target's points ``(rows, cols, 2)`` (or ``(cols, rows, 2)``, turned) and what the target is.

    ``--target auto`` tries the paper's dots, then a chessboard, then a circle grid
    (:mod:`microcal.calibration.targets`, issue 20).
    """
    import numpy as np

    from ..calibration.targets import detect_target
    from ..distortion.dots import detect_grid

    kinds = ("dots", "chessboard", "circles") if args.target == "auto" else (args.target,)
    dots_error = None
    if "dots" in kinds:
        try:
            return detect_grid(image, rows, cols, polarity=args.polarity, source=str(args.image)), "dots"
        except UserInputError as exc:
            if args.target == "dots":
                raise
            dots_error = str(exc)
    scale = 255.0 / image.max() if image.max() > 255 else 1.0
    grey = np.clip(np.round(image * scale), 0, 255).astype(np.uint8)
    for kind in kinds:
        det = None if kind == "dots" else detect_target(grey, kind, rows, cols)
        if det is not None:
            return det.image_points.reshape(det.rows, det.cols, 2), kind
    others = " or ".join(k for k in kinds if k != "dots")
    found = f"{dots_error}; no {others} of {rows}x{cols} (or {cols}x{rows}) either" if dots_error else \
        f"{args.image}: no {others} of {rows}x{cols} (or {cols}x{rows}) found"
    raise UserInputError(f"{found}: check --grid (a chessboard's grid counts inner corners) and --target")


def _points_size(text: str | None) -> tuple[int, int]:
    """The image size of ``--points``: ``--size WxH`` or the size of the image file ``--size`` names.

    The model's centre and normalising radius depend on it, so it is never assumed (issue 20:
    a silent 1920x1080 before).
    """
    if text is None:
        raise UserInputError("--points needs --size WxH (or --size IMAGE to read it from the image): the model's "
                             "centre and radius depend on the image size")
    if re.fullmatch(r"\s*\d+\s*[xX]\s*\d+\s*", text) or not Path(text).is_file():
        return _parse_pair(text, "--size")
    from ..images import read_raw

    shape = read_raw(text).shape
    return int(shape[1]), int(shape[0])


def _inputs(args) -> tuple[np.ndarray, np.ndarray, tuple[int, int], dict]:
    """Detected and reference points, the image size and extra output fields."""

    from swarmfit.csvio import read_columns

    from ..distortion.dots import fit_reference_grid, read_grey_image
    from ..distortion.undistort import check_in_frame, check_point_spread

    if (args.image is None) == (args.points is None):
        raise UserInputError("give either GRID_IMAGE with --grid or --points with --reference")
    if args.image is not None:
        if args.grid is None:
            raise UserInputError("GRID_IMAGE needs --grid ROWSxCOLS")
        rows, cols = _parse_pair(args.grid, "--grid")
        if rows * cols < 8:
            raise UserInputError(f"--grid: {rows}x{cols} has fewer than the 8 dots the model needs")
        image = read_grey_image(args.image)
        t0 = time.perf_counter()
        grid, target = _image_grid(image, rows, cols, args)
        ref = fit_reference_grid(grid, args.pitch_px)
        extra = {"detect_time_s": time.perf_counter() - t0, "grid": list(grid.shape[:2]), "target": target}
        return grid.reshape(-1, 2), ref.reshape(-1, 2), (image.shape[1], image.shape[0]), extra
    if args.reference is None:
        raise UserInputError("--points needs --reference REFERENCE.csv")
    size = _points_size(args.size)
    det = read_columns(args.points, ["x", "y"], what="points file", min_rows=3)
    ref = read_columns(args.reference, ["x", "y"], what="reference file", min_rows=3)
    check_distinct_files([args.points, args.reference], "the detected and the reference points")
    check_in_frame(det, size, args.points, ["x", "y"])
    check_in_frame(ref, size, args.reference, ["x", "y"])
    if len(det) != len(ref):
        raise UserInputError(f"{args.reference}: {len(ref)} reference points for {len(det)} detected "
                             f"points in {args.points}")
    if len(det) < 8:
        raise UserInputError(f"{args.points}: {len(det)} points; the 15-parameter model needs at least 8")
    views = _views(args.points, args.reference)
    if views is None:
        check_point_spread(det, args.points)
        check_point_spread(ref, args.reference)
        return det, ref, size, {}
    names, index = views
    for k, name in enumerate(names):
        for pts, path in ((det, args.points), (ref, args.reference)):
            try:
                check_point_spread(pts[index == k], f"{path}: view {name}")
            except UserInputError as exc:
                raise UserInputError(f"{exc}: every view is fitted with its own homography") from None
    return det, ref, size, {"_views": views}


def _view_column(path: str, what: str) -> list[str] | None:
    """The ``view`` column of a points file (any labels), or None without one."""
    from swarmfit.csvio import read_text_table

    frame = read_text_table(path, what)
    cols = [i for i, c in enumerate(frame.columns) if str(c).strip().lower() == "view"]
    if not cols:
        return None
    if len(cols) > 1:
        raise UserInputError(f"{path}: column 'view' given twice (columns {cols[0] + 1} and {cols[1] + 1})")
    labels = [str(v).strip() for v in frame.iloc[:, cols[0]].tolist()]
    empty = [i for i, v in enumerate(labels) if not v]
    if empty:
        raise UserInputError(f"{path}: row {empty[0] + 1}: empty 'view'")
    return labels


def _views(points: str, reference: str) -> tuple[list[str], np.ndarray] | None:
    """The views of ``--points``/``--reference`` (a ``view`` column in either, the same in both
    when both have one): names in order of appearance and each row's view; None without one."""
    from ..distortion.views import group_views

    a, b = _view_column(points, "points file"), _view_column(reference, "reference file")
    if a is None and b is None:
        return None
    if a is not None and b is not None and a != b:
        row = next(i for i, (u, v) in enumerate(zip(a, b)) if u != v)
        raise UserInputError(f"{reference}: row {row + 1}: view {b[row]!r} where {points} has {a[row]!r}")
    return group_views(a if a is not None else b)


def _fit_json(fit) -> dict:
    return {"params": fit.params_dict(), "loss": fit.loss, "max_px_error": fit.max_px_error,
            "mean_px_error": fit.mean_px_error, "n_points": fit.n_points, "method": fit.method,
            "seed": fit.seed, "nfev": fit.nfev, "fit_time_s": fit.time_s, "at_bounds": fit.at_bounds(),
            "warnings": fit.warnings()}


def _warn(warnings) -> None:
    """Each warning of a fit on stderr, one line each."""
    for w in warnings:
        print(f"microcal distortion: warning: {w}", file=sys.stderr)


def _runs_table(fits) -> list[dict]:
    return [{"run": k, "seed": f.seed, "loss": f.loss, "max_px_error": f.max_px_error,
             "mean_px_error": f.mean_px_error, "nfev": f.nfev, "fit_time_s": f.time_s}
            for k, f in enumerate(fits)]


def _posterior_summary(det, ref, size, fit, args, seed) -> tuple[dict, np.ndarray, Any]:
    import numpy as np

    from ..distortion.model import apply_model
    from ..distortion.posterior import distortion_posterior

    draws, post = distortion_posterior(det, ref, size, fit, seed=seed, max_time=args.max_time)
    corr = apply_model(draws, det, size)                                      # (n, m, 2)
    lo, hi = np.percentile(corr, [5, 95], axis=0)
    half = np.hypot(*((hi - lo) / 2).T)
    summary = {"n_draws": int(len(draws)), "converged": bool(post.converged), "tau_max": float(post.tau.max()),
               "sigma_px": float(np.median(post.sigma)),
               "point_halfwidth_90_px": {"median": float(np.median(half)), "max": float(half.max())},
               "message": post.message, **post.convergence_json(post.names)}
    return summary, draws, post


def _points_table(det: np.ndarray, ref: np.ndarray, size, fit):
    """Detected, reference and corrected points: the residual vectors of the fit, pixels."""
    import numpy as np
    import pandas as pd

    from ..distortion.model import apply_model

    corr = apply_model(fit.params, det, size)
    return pd.DataFrame({"x": det[:, 0], "y": det[:, 1], "ref_x": ref[:, 0], "ref_y": ref[:, 1],
                         "corrected_x": corr[:, 0], "corrected_y": corr[:, 1],
                         "residual_px": np.hypot(*(corr - ref).T)})


def run_distortion(args: argparse.Namespace) -> int:
    """Run ``microcal distortion`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal distortion``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..distortion.fit import fit_distortion, repeat_distortion  # lazy: the library imports numpy; --help stays fast
    from ..distortion.undistort import model_json
    from ..results import jsonable, save_task

    _check_common(args)
    check_report(args)
    if args.max_iter is not None and args.max_iter < 2:
        raise UserInputError(f"--max-iter: expected an integer >= 2, got {args.max_iter}")
    check_writable(args.output)
    det, ref, size, extra = _inputs(args)
    if "_views" in extra:
        return _run_views(args, det, ref, size, extra.pop("_views"))
    seed = 0 if args.seed is None else args.seed
    runs = None
    if args.runs is not None:
        inputs = {"image": args.image, "points": args.points, "reference": args.reference}
        settings = {"method": args.method, "max_iter": args.max_iter, "runs": args.runs, "grid": args.grid,
                    "pitch_px": args.pitch_px, "polarity": args.polarity, "size": list(size)}
        with run_options(args, "distortion", inputs=inputs, settings=settings, seed=seed) as runner:
            fits, _ = repeat_distortion(det, ref, size, method=args.method, runs=args.runs, seed=seed,
                                  max_iter=args.max_iter, **runner.keywords())
        runs = _runs_table(fits)
        fit = min(fits, key=lambda f: f.loss)
    else:
        fit = fit_distortion(det, ref, size, method=args.method, seed=seed, max_iter=args.max_iter)
    out = {**_fit_json(fit), **extra}
    if runs is not None:
        out["runs"] = runs
    draws = post = None
    if args.posterior:
        out["posterior"], draws, post = _posterior_summary(det, ref, size, fit, args, seed)
    out = jsonable(out)
    write_json_atomic(args.output, jsonable(model_json(fit, draws)))
    if args.save is not None:
        import pandas as pd

        inputs = {"image": args.image} if args.image else {"points": args.points, "reference": args.reference}
        save_task(args.save, "distortion", result=out, inputs=inputs, seed=seed,
                  settings={"method": args.method, "runs": args.runs, "grid": args.grid,
                            "pitch_px": args.pitch_px, "posterior": args.posterior},
                  tables={"points": _points_table(det, ref, size, fit),
                          **({"runs": pd.DataFrame(runs)} if runs else {})},
                  artefacts={"model.json": args.output}, command=args.command_line)
    _warn(out["warnings"])
    if args.report:
        from swarmfit.fit_report import fit_report

        print(fit_report(fit.estimate()) + ("" if post is None else "\n" + fit_report(post)))
    else:
        _print_fit(out, args)
    return 0


def _run_views(args, det: np.ndarray, ref: np.ndarray, size, views) -> int:
    """``microcal distortion --points`` with a ``view`` column: one lens, one homography per view."""
    import numpy as np

    from ..distortion.fit import DistortionFit
    from ..distortion.undistort import model_json
    from ..distortion.views import fit_shared_lens
    from ..results import jsonable, save_task

    for flag, given in (("--runs", args.runs is not None), ("--posterior", args.posterior),
                        ("--method", args.method != "lm"), ("--report", args.report)):
        if given:
            raise UserInputError(f"{flag}: not available with a 'view' column (one Levenberg-Marquardt fit of "
                                 "the lens shared by the views); drop the column to fit one view")
    names, index = views
    fit = fit_shared_lens([det[index == k] for k in range(len(names))], [ref[index == k] for k in range(len(names))],
                          size, labels=names)
    rows = [{"view": name, "n_points": int(np.sum(index == k)), "rms_px": fit.view_rms_px[k],
             "max_px_error": fit.view_max_px[k], "params": dict(zip(_H_NAMES, fit.homographies[k]))}
            for k, name in enumerate(names)]
    lens = DistortionFit(fit.view_params(None), fit.size, fit.rho, "lm", fit.loss, fit.max_px_error,
                         fit.mean_px_error, fit.n_points, fit.nfev, fit.time_s)
    out = jsonable({"params": fit.lens_dict(), "views": rows, "n_views": fit.n_views, "loss": fit.loss,
                    "max_px_error": fit.max_px_error, "mean_px_error": fit.mean_px_error, "n_points": fit.n_points,
                    "method": "lm", "seed": None, "nfev": fit.nfev, "fit_time_s": fit.time_s, "at_bounds": [],
                    "warnings": lens.warnings()})
    from ..distortion.model import PARAM_NAMES

    views_models = [{**r, "params": dict(zip(PARAM_NAMES, map(float, fit.view_params(k))))} for k, r in enumerate(rows)]
    model = model_json(lens, extra={"views": views_models, "homography": "identity: the lens alone (distorted to "
                                    "undistorted pixels); each view's own model (its homography, into its reference "
                                    "frame) is in 'views' (undistort and measure --view NAME)"})
    write_json_atomic(args.output, jsonable(model))
    _warn(lens.warnings())
    if args.save is not None:
        save_task(args.save, "distortion", result=out, inputs={"points": args.points, "reference": args.reference},
                  seed=None, settings={"method": "lm", "views": names},
                  tables={"points": _views_points_table(det, ref, size, fit, index)},
                  artefacts={"model.json": args.output}, command=args.command_line)
    if args.json:
        print_json(args, out, allow_nan=False)
        return 0
    print(f"{fit.n_points} points in {fit.n_views} views, one lens: loss {fit.loss:.4f}, max error "
          f"{fit.max_px_error:.3f} px, mean {fit.mean_px_error:.3f} px ({fit.time_s:.3f} s)")
    print("  " + "  ".join(f"{k} {v:.6g}" for k, v in fit.lens_dict().items()))
    for r in rows:
        print(f"  view {r['view']}: {r['n_points']} points, rms {r['rms_px']:.3f} px, max {r['max_px_error']:.3f} px")
    print("model (the lens, identity homography; each view's own model under 'views') written to "
          f"{written_to(args, args.output)}")
    return 0


_H_NAMES = ["h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32"]


def _views_points_table(det, ref, size, fit, index):
    """The residual vectors of a shared-lens fit, one row per point with its view."""
    import numpy as np
    import pandas as pd

    from ..distortion.model import apply_model

    corr = np.empty_like(det)
    for k in range(fit.n_views):
        corr[index == k] = apply_model(fit.view_params(k), det[index == k], size)
    return pd.DataFrame({"view": [fit.labels[k] for k in index], "x": det[:, 0], "y": det[:, 1],
                         "ref_x": ref[:, 0], "ref_y": ref[:, 1], "corrected_x": corr[:, 0],
                         "corrected_y": corr[:, 1], "residual_px": np.hypot(*(corr - ref).T)})


def _print_fit(out: dict, args) -> None:
    if args.json:
        print_json(args, out, allow_nan=False)
        return
    print(f"{out['n_points']} points, method {out['method']}: loss {out['loss']:.4f}, max error "
          f"{out['max_px_error']:.3f} px, mean {out['mean_px_error']:.3f} px ({out['fit_time_s']:.3f} s)")
    print("  " + "  ".join(f"{k} {v:.6g}" for k, v in out["params"].items()))
    if out["at_bounds"]:
        print(f"  on a bound of Table 10's box (poorly determined by these points): {', '.join(out['at_bounds'])}")
    for r in out.get("runs", []):
        print(f"  run {r['run']:>2}  loss {r['loss']:10.4f}  max {r['max_px_error']:.3f}  "
              f"mean {r['mean_px_error']:.3f}  {r['fit_time_s']:.2f} s")
    if "posterior" in out:
        p = out["posterior"]
        print(f"  posterior: {p['n_draws']} draws, sigma {p['sigma_px']:.4f} px, 90% point half-width "
              f"median {p['point_halfwidth_90_px']['median']:.4f} px; {p['message']}")
    print(f"model written to {written_to(args, args.output)}")


def run_undistort(args: argparse.Namespace) -> int:
    """Run ``microcal undistort`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal undistort``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    import numpy as np  # lazy: numpy, scipy and pandas only when a command runs; --help stays fast

    from swarmfit.csvio import read_columns, write_columns

    from ..distortion.undistort import check_in_frame, load_model

    _check_common(args)
    if (args.image is None) == (args.points is None):
        raise UserInputError("give either IMAGE or --points P.csv")
    check_writable(args.output)
    model = load_model(args.model, view=args.view)
    if args.points is not None:
        pts = read_columns(args.points, ["x", "y"], what="points file")
        check_in_frame(pts, model.size, args.points, ["x", "y"])
        corrected = model.correct(pts)
        if model.draws is None:
            write_columns(args.output, ["x", "y"], corrected)
        else:                                      # 90 % intervals from the posterior draws
            lo, hi = model.correct_interval(pts)
            write_columns(args.output, ["x", "y", "x_lo", "x_hi", "y_lo", "y_hi"],
                          np.column_stack([corrected, lo[:, 0], hi[:, 0], lo[:, 1], hi[:, 1]]))
        out = {"n_points": len(pts), "output": str(args.output), "intervals": model.draws is not None}
    else:
        out = _undistort_image_file(args.image, model, args.output)
    if args.json:
        print_json(args, out)
    else:
        print(f"corrected {'points' if args.points else 'image'} written to {written_to(args, args.output)}")
    return 0


def _undistort_image_file(image_path: str, model, output: str) -> dict:
    """Correct the image file ``image_path`` into ``output`` at the input's depth (8 or 16 bits)."""
    from ..distortion.undistort import undistort_image
    from ..images import check_output_format, read_raw, write_raw

    image = read_raw(image_path)
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (2, 3, 4))):
        raise UserInputError(f"{image_path}: expected a grey or colour image, got an array of shape {image.shape}")
    check_output_format(output, image.dtype)                   # before the resampling
    try:
        fixed = undistort_image(image, model)
    except UserInputError as exc:
        raise UserInputError(f"{image_path}: {exc}") from None
    write_raw(output, fixed)
    return {"width": int(image.shape[1]), "height": int(image.shape[0]), "output": str(output),
            "dtype": str(fixed.dtype)}


def run_measure(args: argparse.Namespace) -> int:
    """Run ``microcal measure`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal measure``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    import numpy as np  # lazy: numpy, scipy and pandas only when a command runs; --help stays fast

    from swarmfit.csvio import read_columns

    from ..distortion.undistort import check_in_frame, load_model, ruler_lengths
    from ..results import jsonable, save_task

    _check_common(args)
    if args.mm_per_px is not None and not (np.isfinite(args.mm_per_px) and args.mm_per_px > 0):
        raise UserInputError(f"--mm-per-px: expected a positive number, got {args.mm_per_px}")
    seg = read_columns(args.ruler, ["x1", "y1", "x2", "y2"], what="ruler file")
    model = load_model(args.model, view=args.view)
    check_in_frame(seg, model.size, args.ruler, ["x1", "y1", "x2", "y2"])
    L = ruler_lengths(model, seg)
    rows = []
    for k in range(len(seg)):
        row = {key: float(val[k]) for key, val in L.items()}
        if args.mm_per_px is not None:
            row["corrected_mm"] = row["corrected_px"] * args.mm_per_px
            if "lo_px" in row:
                row["lo_mm"], row["hi_mm"] = row["lo_px"] * args.mm_per_px, row["hi_px"] * args.mm_per_px
        rows.append(row)
    out = jsonable({"lengths": rows, "n": len(rows), "has_intervals": model.draws is not None})
    if args.save is not None:
        import pandas as pd

        save_task(args.save, "measure", result=out, inputs={"ruler": args.ruler, "model": args.model},
                  settings={"mm_per_px": args.mm_per_px}, tables={"lengths": pd.DataFrame(rows)},
                  command=args.command_line)
    if args.json:
        print_json(args, out, allow_nan=False)
        return 0
    for k, r in enumerate(rows):
        line = f"{k:>3}  raw {r['raw_px']:9.3f} px  corrected {r['corrected_px']:9.3f} px"
        if "lo_px" in r:
            line += f"  90% [{r['lo_px']:.3f}, {r['hi_px']:.3f}]"
        if "corrected_mm" in r:
            line += f"  {r['corrected_mm']:.4f} mm"
        print(line)
    return 0
