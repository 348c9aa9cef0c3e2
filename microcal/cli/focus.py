"""``microcal focus-stack``, ``microcal focus-fit`` and ``microcal height``.

``microcal focus-stack STACK [--measure M] [--roi X0,Y0,X1,Y1] [--interpolation I] [--json] [--save DIR]``
    Scores a focus stack (a folder of images in name order, or a multi-page TIFF) and
    finds the sub-step peak. JSON keys ``measure, files, scores, peak_index, peak``.

``microcal focus-map STACK -o DIR [--measure M] [--window W] [--calibration CAL.json] [--json]``
    A per-pixel height map (sub-step stack index; mm through a focus-fit calibration), the
    all-in-focus image and a confidence map, in one streamed pass: ``DIR/depth.tiff``,
    ``DIR/all_in_focus.png``, ``DIR/confidence.tiff`` (float32), ``DIR/height_mm.tiff`` with
    ``--calibration``, ``DIR/focus_map.json``. JSON keys ``depth_map, all_in_focus, confidence,
    map_time_s`` (the map's compute time, reading the frames included) and the summary.

``microcal focus-fit CAL.csv [--order 3|4|5|auto] [--method M] [--runs N] [--seed S] [--posterior]
[--step MM] [--json | --report] -o CAL.json``
    Fits the height-to-focus polynomial and writes ``CAL.json`` and the lookup
    ``CAL.lookup.csv`` (``height_mm, focus_steps, lo, hi, pred_lo, pred_hi``). ``--report``
    prints :func:`swarmfit.fit_report.fit_report`'s text of the coefficients (and of the
    posterior with ``--posterior``) instead of the summary.

``microcal height CAL.json --focus-steps N [--json]``
    The height of an object from its focus position, with its 90 % interval.

Every command takes ``--json`` and ``--save DIR`` (:mod:`microcal.results`); ``focus-fit`` takes
``--seed`` (default 0) and ``--runs``; the others, deterministic, refuse them (exit code 2).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.cli.vocabulary import (
    SEED_DEFAULT,
    add_report_option,
    check_report,
    print_json,
    refuse_options,
    shown_path,
)
from swarmfit.errors import UserInputError
from swarmfit.io import atomic_path, check_writable, json_document, read_json
from swarmfit.outputs import check_apart

from ..choices import FOCUS_MEASURES, STACK_DEFAULT_MEASURE
from .runs import add_runs_options, run_options

if TYPE_CHECKING:  # annotations only
    import numpy as np
    import pandas as pd

__all__ = ["register", "run_focus_stack", "run_focus_map", "run_focus_fit", "run_height"]

#: how a lookup table this toolkit wrote begins (microcal.focus.lookup.lookup_table's first columns)
LOOKUP_HEADER = "height_mm,focus_steps"


def _common(p, runs: str = "deterministic") -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    if runs == "runner":
        p.add_argument("--seed", type=int, default=SEED_DEFAULT, help="seed (default %(default)s)")
        add_runs_options(p, "repeat the fit with N derived seeds and report every run")
    else:
        refuse_options(p, "--seed", "--runs", reason=f"nothing {p.prog.split()[-1]} does is random: it takes "
                                                     "no seed and gives one answer (drop the option)")
    p.add_argument("--save", default=None, metavar="DIR", help="save inputs, settings and results here")


def register(subparsers) -> None:
    """Add ``focus-stack``, ``focus-fit`` and ``height`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser("focus-stack", help="focus measure over a stack and its sub-step peak",
                              description="Score every image of a focus stack (a folder of images in "
                                          "name order or a multi-page TIFF) and find the peak with "
                                          "sub-step interpolation (microscope paper, section 3).",
                              epilog=examples("microcal focus-stack stack.tif",
                                              "microcal focus-stack stack.tif --measure laplacian",
                                              "microcal focus-stack stack.tif --roi 8,8,40,40 --json --save results"))
    p.add_argument("stack", metavar="STACK")
    p.add_argument("--measure", default=STACK_DEFAULT_MEASURE, choices=FOCUS_MEASURES,
                   help="focus measure (default tenengrad: the most accurate on real texture, "
                        "benchmarks/bench_focus_map.py; laplacian is the paper's camera)")
    p.add_argument("--roi", default=None, metavar="X0,Y0,X1,Y1", help="region in pixels (end exclusive)")
    p.add_argument("--interpolation", default="gaussian", choices=("gaussian", "parabolic", "none"),
                   help="sub-step peak through the top three scores (default gaussian)")
    _common(p)
    p.set_defaults(func=run_focus_stack)
    declare_paths(p, inputs=["stack"], folders=["save"])

    q = subparsers.add_parser("focus-fit", help="fit the height-to-focus calibration polynomial",
                              description="Fit focus_steps(height_mm) by a polynomial (microscope paper, "
                                          "section 3, Tables 1-3); outliers are flagged by row, never used "
                                          "by the default robust fit. Writes CAL.json and CAL.lookup.csv.",
                              epilog=examples("microcal focus-fit cal.csv --order auto -o cal.json",
                                              "microcal focus-fit cal.csv --order 3 --method nlopt:LN_BOBYQA --runs 3 "
                                              "--seed 1 --step 0.1 -o cal.json --save results --json"))
    q.add_argument("table", metavar="CAL.csv")
    q.add_argument("--order", default="4", help="3, 4, 5 or auto (default 4, the paper's choice)")
    q.add_argument("--method", default="robust",
                   help="robust (default), huber, lts, lstsq, pso (paper settings), cma, nlopt:<ALG>")
    q.add_argument("--loss", default="soft_l1", choices=("soft_l1", "huber", "cauchy", "linear"),
                   help="objective of pso/cma/nlopt (linear: the paper's MSE; default soft_l1)")
    q.add_argument("--posterior", action="store_true", help="bands from an emcee posterior")
    q.add_argument("--likelihood", default="gaussian", choices=("gaussian", "student-t"),
                   help="posterior likelihood (student-t for outliers)")
    q.add_argument("--step", type=float, default=0.01, metavar="MM", help="lookup step in mm (default 0.01)")
    q.add_argument("-o", "--output", required=True, metavar="CAL.json")
    add_report_option(q, "the calibration fit (its polynomial coefficients)")
    _common(q, runs="runner")
    q.set_defaults(func=run_focus_fit)
    declare_paths(q, inputs=["table"], files=["output"], folders=["save"], stdio={"table": ".csv", "output": ".json"})

    _register_focus_map(subparsers)

    r = subparsers.add_parser("height", help="height from a focus position via a calibration",
                              description="Invert the calibration: the height (mm) at a focus position, "
                                          "with the 90% interval from the prediction band.",
                              epilog=examples("microcal height cal.json --focus-steps 100",
                                              "microcal height cal.json --focus-steps 100 --json"))
    r.add_argument("calibration", metavar="CAL.json")
    r.add_argument("--focus-steps", type=float, required=True, metavar="N")
    _common(r)
    r.set_defaults(func=run_height)
    declare_paths(r, inputs=["calibration"], folders=["save"], stdio={"calibration": ".json"})


def _register_focus_map(subparsers) -> None:
    m = subparsers.add_parser("focus-map", help="per-pixel height map and all-in-focus image of a focus stack",
                              description="Score every pixel of every frame of a focus stack (a folder of "
                                          "images in name order or a multi-page TIFF, streamed: one frame in "
                                          "memory at a time) and write its height map (sub-step stack index, "
                                          "and mm with --calibration), the all-in-focus image and a confidence "
                                          "map to DIR (shape from focus, Nayar & Nakagawa 1994).",
                              epilog=examples("microcal focus-map stack.tif -o depth",
                                              "microcal focus-map stack.tif -o depth_mm --measure sml --window 15 "
                                              "--calibration cal.json --first-steps 20 --steps-per-frame 10 --json"))
    m.add_argument("stack", metavar="STACK")
    m.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder (new, empty or ours)")
    m.add_argument("--measure", default=None, choices=FOCUS_MEASURES,
                   help="per-pixel focus measure (default tenengrad: the most accurate on real texture)")
    m.add_argument("--window", type=int, default=9, metavar="W",
                   help="odd side of the neighbourhood each pixel's measure averages (default 9)")
    m.add_argument("--calibration", default=None, metavar="CAL.json",
                   help="a focus-fit calibration: also write height_mm.tiff (NaN outside the calibrated range)")
    m.add_argument("--first-steps", type=float, default=0.0, metavar="N",
                   help="focus position (motor steps) of the first frame, for --calibration (default 0)")
    m.add_argument("--steps-per-frame", type=float, default=1.0, metavar="N",
                   help="focus steps between frames, for --calibration (default 1)")
    m.add_argument("--force", action="store_true", help="write into a folder holding files of yours (kept)")
    _common(m)
    m.set_defaults(func=run_focus_map)
    declare_paths(m, inputs=["stack", "calibration"], folders=["output", "save"])


def _check_runs(runs) -> None:
    if runs is not None and runs < 1:
        raise UserInputError(f"--runs: expected a positive number of runs, got {runs}")


def _save(args, task, result, inputs, settings, tables=None, artefacts=None) -> None:
    from ..results import save_task

    if args.save:
        save_task(args.save, task, result=result, inputs=inputs, settings=settings, seed=getattr(args, "seed", None),
                  tables=tables, artefacts=artefacts, command=args.command_line)


# ------------------------------------------------------------------ focus-stack
def run_focus_stack(args) -> int:
    """Run ``microcal focus-stack`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal focus-stack``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..focus import stack as focus_mod  # lazy: numpy, pandas and scipy only when a command runs; --help stays fast

    _check_runs(getattr(args, "runs", None))
    roi = focus_mod.parse_roi(args.roi)
    if args.save:
        check_writable(Path(args.save))
    stack = focus_mod.focus_stack(args.stack, args.measure, roi, args.interpolation)
    out = json_document(stack.to_json())                 # saved as printed
    _save(args, "focus-stack", out, {"stack": args.stack},
          {"measure": args.measure, "roi": list(roi) if roi else None, "interpolation": args.interpolation})
    if args.json:
        print_json(args, out)
    else:
        print(f"{args.stack}: {len(stack.files)} images, {args.measure}: peak at index "
              f"{stack.peak_index} ({stack.files[stack.peak_index]}), sub-step {stack.peak:.3f}")
    return 0


# ------------------------------------------------------------------ focus-map
def _calibration_curve(cal_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The focus-fit calibration's lookup as (focus steps increasing, heights in mm)."""
    cal = read_json(cal_path, "calibration")
    if not isinstance(cal, dict):
        raise UserInputError(f"{cal_path}: not a focus-fit calibration")
    lookup = _read_lookup(cal_path, cal)
    grid, curve = lookup["height_mm"].to_numpy(float), lookup["focus_steps"].to_numpy(float)
    return (curve[::-1], grid[::-1]) if curve[-1] < curve[0] else (curve, grid)


def _heights(curve, depth: np.ndarray, first: float, per_frame: float) -> tuple[np.ndarray, int]:
    """Heights (mm) of a depth map (stack index) through the calibration's lookup; NaN outside it."""
    import numpy as np

    steps = first + per_frame * depth.astype(float)
    heights = np.interp(steps, curve[0], curve[1], left=np.nan, right=np.nan).astype(np.float32)
    return heights, int(np.count_nonzero(np.isnan(heights)))


def _check_focus_map_options(args) -> None:
    import math

    if args.window < 1 or args.window % 2 == 0:
        raise UserInputError(f"--window: expected an odd positive number of pixels, got {args.window}")
    for flag, value in (("--first-steps", args.first_steps), ("--steps-per-frame", args.steps_per_frame)):
        if not math.isfinite(value):
            raise UserInputError(f"{flag}: expected a finite number, got {value}")
    if args.steps_per_frame == 0:
        raise UserInputError("--steps-per-frame: expected a non-zero number of steps")


def _all_in_focus_bits(image: np.ndarray, dtype) -> tuple[np.ndarray, int]:
    import numpy as np

    if np.issubdtype(dtype, np.integer):
        top = float(np.iinfo(dtype).max)
        return image / top, 16 if top > 255 else 8
    return image, 8


def _write_focus_map(tmp: Path, fm, dtype, heights) -> None:
    from ..images import write_image

    _write_float_tiff(tmp / "depth.tiff", fm.depth)
    _write_float_tiff(tmp / "confidence.tiff", fm.confidence)
    image, bits = _all_in_focus_bits(fm.all_in_focus, dtype)
    write_image(tmp / "all_in_focus.png", image, bits=bits)
    if heights is not None:
        _write_float_tiff(tmp / "height_mm.tiff", heights)


def _write_float_tiff(path: Path, array: np.ndarray) -> None:
    import numpy as np

    from ..images import write_raw

    write_raw(path, np.asarray(array, dtype=np.float32))


def run_focus_map(args) -> int:
    """Run ``microcal focus-map`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal focus-map``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    import itertools
    import time

    import numpy as np

    from swarmfit.io import atomic_dir

    from ..focus import map as focus_map_mod  # lazy: numpy and scipy only when a command runs

    _check_runs(getattr(args, "runs", None))
    _check_focus_map_options(args)
    out_dir = Path(args.output)
    check_writable(out_dir, folder=True)
    if args.save:
        check_writable(Path(args.save), folder=True)
    measure = args.measure or focus_map_mod.MAP_DEFAULT_MEASURE
    curve = _calibration_curve(Path(args.calibration)) if args.calibration else None
    names, frames = focus_map_mod.iter_stack(args.stack)
    first = next(frames)
    dtype = np.asarray(first).dtype
    start = time.perf_counter()
    fm = focus_map_mod.focus_map(itertools.chain([first], frames), measure, args.window, names=names,
                                 where=str(args.stack))
    heights = outside = None
    if curve is not None:
        heights, outside = _heights(curve, fm.depth, args.first_steps, args.steps_per_frame)
    time_s = time.perf_counter() - start
    with atomic_dir(out_dir, force=args.force) as tmp:
        _write_focus_map(tmp, fm, dtype, heights)
        out = json_document(_focus_map_json(out_dir, fm, heights, outside, time_s))   # the file is the --json
        (tmp / "focus_map.json").write_text(json.dumps(out, indent=2, allow_nan=False) + "\n")
    _save(args, "focus-map", out, {"stack": args.stack},
          {"measure": measure, "window": args.window, "calibration": args.calibration},
          artefacts={name: out_dir / name for name in ("depth.tiff", "all_in_focus.png", "confidence.tiff")})
    if args.json:
        print_json(args, out)
    else:
        print(f"{args.stack}: {len(fm.files)} images, {measure} window {args.window}: depth "
              f"{out['depth_range'][0]:.3f}..{out['depth_range'][1]:.3f} (stack index), median confidence "
              f"{out['confidence_median']:.3f}; wrote {out_dir} in {time_s:.3f} s")
    return 0


def _focus_map_json(out_dir: Path, fm, heights, outside, time_s: float) -> dict:
    import numpy as np

    out = {"depth_map": str(out_dir / "depth.tiff"), "all_in_focus": str(out_dir / "all_in_focus.png"),
           "confidence": str(out_dir / "confidence.tiff"), "measure": fm.measure, "window": fm.window,
           "files": [str(f) for f in fm.files],
           "depth_range": [float(fm.depth.min()), float(fm.depth.max())], "depth_median": float(np.median(fm.depth)),
           "confidence_median": float(np.median(fm.confidence)), "map_time_s": round(float(time_s), 6)}
    if heights is not None:
        finite = heights[np.isfinite(heights)]
        out["height_map"] = str(out_dir / "height_mm.tiff")
        out["height_range_mm"] = [float(finite.min()), float(finite.max())] if finite.size else None
        out["outside_calibration"] = int(outside)
    return out


# ------------------------------------------------------------------ focus-fit
def _lookup_path(output: Path) -> Path:
    name = output.name[:-5] if output.name.lower().endswith(".json") else output.name
    return output.with_name(f"{name}.lookup.csv")


def _check_replaceable_lookup(path: Path) -> None:
    """The lookup table's name is derived from ``-o``, not typed by the user: an existing file
    there is replaced only if it is a lookup table this toolkit wrote (its header says so)."""
    if not path.exists():
        return
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip()
    except (OSError, UnicodeDecodeError):
        header = ""
    if not header.startswith(LOOKUP_HEADER):
        raise UserInputError(f"{path}: exists and is not a lookup table this toolkit wrote (the lookup of "
                             f"-o {path.name.replace('.lookup.csv', '.json')} goes there); move it away or "
                             f"choose another output name")


def _points_table(table: pd.DataFrame, fit) -> pd.DataFrame:
    """The calibration points with the fitted curve, residuals and outlier flags (1-based rows)."""
    import numpy as np
    import pandas as pd

    h = table["height_mm"].to_numpy(float)
    y = table["focus_steps"].to_numpy(float)
    fitted = fit.predict(h)
    flagged = set(int(r) for r in fit.outliers)
    return pd.DataFrame({"row": np.arange(1, h.size + 1), "height_mm": h, "focus_steps": y, "fitted": fitted,
                         "residual": y - fitted, "outlier": [r in flagged for r in range(1, h.size + 1)]})


def run_focus_fit(args) -> int:
    """Run ``microcal focus-fit`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal focus-fit``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    import numpy as np  # lazy: numpy, pandas and scipy only when a command runs; --help stays fast
    import pandas as pd

    from ..focus import fit as focuscal
    from ..focus import lookup as focuslookup

    _check_runs(getattr(args, "runs", None))
    check_report(args)
    output = Path(args.output)
    lookup_path = _lookup_path(output)
    check_writable(output, folder=False)
    check_writable(lookup_path, folder=False)
    check_apart([lookup_path], [args.table])
    _check_replaceable_lookup(lookup_path)
    if args.save:
        check_writable(args.save, folder=True)   # before CAL.json is written, not after
    where = str(args.table)
    table = focuscal.read_calibration(args.table)
    order = args.order if args.order == "auto" else focuscal._check_order(args.order)
    if args.runs:
        with run_options(args, "focus-fit", inputs={"table": args.table}, seed=args.seed,
                         settings={"order": args.order, "method": args.method, "loss": args.loss, "runs": args.runs},
                         checkpoint=args.method not in focuscal.DETERMINISTIC) as runner:
            fit, runs = focuscal.repeat_focus(table, order, args.method, args.runs, seed=args.seed,
                                              loss=args.loss, where=where, **runner.keywords())
    else:
        fit = focuscal.fit_focus(table, order, args.method, seed=args.seed, loss=args.loss, where=where)
        runs = None
    bands = grid = post_info = post = None
    if args.posterior:
        from ..focus.posterior import focus_posterior, posterior_bands  # emcee and pandas, only for --posterior

        post = focus_posterior(table, fit, seed=args.seed, likelihood=args.likelihood)
        lookup = focuslookup.lookup_table(fit, args.step)
        grid = lookup["height_mm"].to_numpy()
        bands = posterior_bands(post, fit, grid, seed=args.seed)
        post_info = {"likelihood": args.likelihood, "converged": bool(post.converged),
                     "n_draws": int(post.samples.shape[0] * post.samples.shape[1]),
                     "tau_max": float(np.max(post.tau)), **post.convergence_json()}
    lookup = focuslookup.lookup_table(fit, args.step, bands=bands, grid=grid)
    out = fit.to_json()
    to_stdout = shown_path(args, output) == "-"          # -o -: the calibration alone, no lookup file
    out["lookup"] = None if to_stdout else str(lookup_path)
    out["band_source"] = "posterior" if args.posterior else "analytic"
    if post_info:
        out["posterior"] = post_info
    if runs is not None:
        out["runs"] = runs
    out = json_document(out, args.seed)                  # the file is what --json prints
    with atomic_path(lookup_path) as tmp_lookup, atomic_path(output) as tmp_out:   # both files or neither
        if not to_stdout:
            lookup.to_csv(tmp_lookup, index=False, float_format="%.6f")
        tmp_out.write_text(json.dumps(out, indent=2, allow_nan=False) + "\n")
    settings = {"order": args.order, "method": args.method, "loss": args.loss, "step": args.step,
                "posterior": bool(args.posterior), "likelihood": args.likelihood, "runs": args.runs}
    _save(args, "focus-fit", out, {"table": args.table}, settings,
          tables={"lookup": lookup, "points": _points_table(table, fit),
                  **({"runs": pd.DataFrame(runs)} if runs else {})})
    if args.report:
        from swarmfit.fit_report import fit_report

        print(fit_report(fit.estimate()) + ("" if post is None else "\n" + fit_report(post)))
    elif args.json:
        print_json(args, out)
    else:
        print(f"{args.table}: order {fit.order} {fit.method}, rms {fit.rms_residual:.3f} steps, max "
              f"{fit.max_residual:.3f}, outliers (rows) {fit.outliers or 'none'}; "
              + ("wrote the calibration on stdout" if to_stdout else f"wrote {output} and {lookup_path}"))
        for row in fit.order_selection:
            mark = " <- chosen" if row["order"] == fit.order else ""
            print(f"  order {row['order']}: CV RMSE {row['cv_rmse']:.4f} steps, AIC {row['aic']:.1f}, "
                  f"BIC {row['bic']:.1f}{mark}")
    return 0


# ------------------------------------------------------------------ height
def _read_lookup(cal_path: Path, cal: dict) -> pd.DataFrame:
    import pandas as pd

    from swarmfit.csvio import numeric_columns, read_text_table

    from ..focus import fit as focuscal

    name = cal.get("lookup")
    if not isinstance(name, str):
        raise UserInputError(f"{cal_path}: not a focus-fit calibration (no 'lookup')")
    candidates = [cal_path.with_name(Path(name).name), Path(name)]
    path = next((c for c in candidates if c.is_file()), None)
    if path is None:
        raise UserInputError(f"{cal_path}: its lookup table {name} is missing")
    need = ["height_mm", "focus_steps", "pred_lo", "pred_hi"]
    values = numeric_columns(read_text_table(path, "lookup table"), need, str(path), "lookup table",
                             largest=focuscal.LARGEST_VALUE)
    if len(values) < 2:
        raise UserInputError(f"{path}: not a lookup table (needs {', '.join(need)} and two rows)")
    _check_lookup_monotone(values[:, 0], values[:, 1], path)
    return pd.DataFrame(dict(zip(need, values.T)))


def _check_lookup_monotone(heights: np.ndarray, steps: np.ndarray, path: Path) -> None:
    """A lookup's heights never fall and its focus positions move one way (ties allowed: the file's
    six decimals can round two neighbours alike): else it was edited and cannot be inverted."""
    import numpy as np

    rows = np.flatnonzero(np.diff(heights) < 0)
    if rows.size:
        raise UserInputError(f"{path}: row {rows[0] + 2}: height_mm {heights[rows[0] + 1]:g} is below the row "
                             f"before ({heights[rows[0]]:g}); the lookup cannot be inverted")
    moves = np.sign(np.diff(steps))
    turns = np.flatnonzero(moves == -moves[np.flatnonzero(moves)[0]]) if moves.any() else np.array([0])
    if turns.size:
        at = int(turns[0]) + 2
        raise UserInputError(f"{path}: row {at}: focus_steps {steps[at - 1]:g} is not monotone in height_mm; "
                             f"the lookup cannot be inverted")


def run_height(args) -> int:
    """Run ``microcal height`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal height``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..focus import (
        lookup as focuslookup,  # lazy: numpy, pandas and scipy only when a command runs; --help stays fast
    )
    from ..results import save_task

    _check_runs(getattr(args, "runs", None))
    cal_path = Path(args.calibration)
    cal = read_json(cal_path, "calibration")
    if not isinstance(cal, dict):
        raise UserInputError(f"{cal_path}: not a focus-fit calibration")
    lookup = _read_lookup(cal_path, cal)
    out = focuslookup.height_from_steps(lookup, args.focus_steps, str(cal_path))
    if args.save:
        save_task(args.save, "measure", result={**out, "focus_steps": args.focus_steps},
                  inputs={"calibration": args.calibration}, settings={"focus_steps": args.focus_steps},
                  name="height", command=args.command_line)
    if args.json:
        print_json(args, out)
    else:
        print(f"{args.focus_steps:g} steps -> {out['height_mm']:.4f} mm (90% {out['lo']:.4f}..{out['hi']:.4f})")
    return 0
