"""``microcal focus-stack``, ``microcal focus-fit`` and ``microcal height``.

``microcal focus-stack STACK [--measure M] [--roi X0,Y0,X1,Y1] [--interpolation I] [--json] [--save DIR]``
    Scores a focus stack (a folder of images in name order, or a multi-page TIFF) and
    finds the sub-step peak. JSON keys ``measure, files, scores, peak_index, peak``.

``microcal focus-fit CAL.csv [--order 3|4|5|auto] [--method M] [--runs N] [--seed S] [--posterior]
[--step MM] [--json] -o CAL.json``
    Fits the height-to-focus polynomial and writes ``CAL.json`` and the lookup
    ``CAL.lookup.csv`` (``height_mm, focus_steps, lo, hi, pred_lo, pred_hi``).

``microcal height CAL.json --focus-steps N [--json]``
    The height of an object from its focus position, with its 90 % interval.

Every command takes ``--seed`` and ``--runs`` (accepted for uniformity where nothing is
random), ``--json`` and ``--save DIR`` (:mod:`microcal.results`).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.errors import UserInputError
from swarmfit.io import atomic_path, check_writable, read_json
from swarmfit.outputs import check_apart

from ..choices import FOCUS_MEASURES
from .flags import flag_errors
from .runs import add_runs_options, run_options

if TYPE_CHECKING:  # annotations only
    import numpy as np
    import pandas as pd

__all__ = ["register", "run_focus_stack", "run_focus_fit", "run_height"]

#: how a lookup table this toolkit wrote begins (microcal.focus.lookup.lookup_table's first columns)
LOOKUP_HEADER = "height_mm,focus_steps"


def _common(p, runs: str = "uniform") -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    if runs == "runner":
        add_runs_options(p, "repeat the fit with N derived seeds and report every run")
    else:
        p.add_argument("--runs", type=int, default=None, metavar="N",
                       help="accepted for uniformity (nothing is random here)")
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
                              epilog=examples("microcal focus-stack stack.tif --measure laplacian",
                                              "microcal focus-stack stack.tif --roi 8,8,40,40 --json --save results"))
    p.add_argument("stack", metavar="STACK")
    p.add_argument("--measure", default="laplacian", choices=FOCUS_MEASURES,
                   help="focus measure (default laplacian: variance of the Laplacian)")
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
    _common(q, runs="runner")
    q.set_defaults(func=run_focus_fit)
    declare_paths(q, inputs=["table"], files=["output"], folders=["save"])

    r = subparsers.add_parser("height", help="height from a focus position via a calibration",
                              description="Invert the calibration: the height (mm) at a focus position, "
                                          "with the 90% interval from the prediction band.",
                              epilog=examples("microcal height cal.json --focus-steps 100",
                                              "microcal height cal.json --focus-steps 100 --json"))
    r.add_argument("calibration", metavar="CAL.json")
    r.add_argument("--focus-steps", type=float, required=True, metavar="N")
    _common(r)
    r.set_defaults(func=run_height)
    declare_paths(r, inputs=["calibration"], folders=["save"])


def _check_runs(runs) -> None:
    if runs is not None and runs < 1:
        raise UserInputError(f"--runs: expected a positive number of runs, got {runs}")


def _save(args, task, result, inputs, settings, tables=None, artefacts=None) -> None:
    from ..results import save_task

    if args.save:
        save_task(args.save, task, result=result, inputs=inputs, settings=settings, seed=args.seed,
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

    _check_runs(args.runs)
    roi = focus_mod.parse_roi(args.roi)
    if args.save:
        check_writable(Path(args.save))
    stack = focus_mod.focus_stack(args.stack, args.measure, roi, args.interpolation)
    out = stack.to_json()
    _save(args, "focus-stack", out, {"stack": args.stack},
          {"measure": args.measure, "roi": list(roi) if roi else None, "interpolation": args.interpolation})
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{args.stack}: {len(stack.files)} images, {args.measure}: peak at index "
              f"{stack.peak_index} ({stack.files[stack.peak_index]}), sub-step {stack.peak:.3f}")
    return 0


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


@flag_errors("method")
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

    _check_runs(args.runs)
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
    bands = grid = post_info = None
    if args.posterior:
        from ..focus.posterior import focus_posterior, posterior_bands  # emcee and pandas, only for --posterior

        post = focus_posterior(table, fit, seed=args.seed, likelihood=args.likelihood)
        lookup = focuslookup.lookup_table(fit, args.step)
        grid = lookup["height_mm"].to_numpy()
        bands = posterior_bands(post, fit, grid, seed=args.seed)
        post_info = {"likelihood": args.likelihood, "converged": bool(post.converged),
                     "n_draws": int(post.samples.shape[0] * post.samples.shape[1]),
                     "tau_max": float(np.max(post.tau))}
    lookup = focuslookup.lookup_table(fit, args.step, bands=bands, grid=grid)
    out = fit.to_json()
    out["lookup"] = str(lookup_path)
    out["band_source"] = "posterior" if args.posterior else "analytic"
    if post_info:
        out["posterior"] = post_info
    if runs is not None:
        out["runs"] = runs
    with atomic_path(lookup_path) as tmp_lookup, atomic_path(output) as tmp_out:   # both files or neither
        lookup.to_csv(tmp_lookup, index=False, float_format="%.6f")
        tmp_out.write_text(json.dumps(out, indent=2, allow_nan=False) + "\n")
    settings = {"order": args.order, "method": args.method, "loss": args.loss, "step": args.step,
                "posterior": bool(args.posterior), "likelihood": args.likelihood, "runs": args.runs}
    _save(args, "focus-fit", out, {"table": args.table}, settings,
          tables={"lookup": lookup, "points": _points_table(table, fit),
                  **({"runs": pd.DataFrame(runs)} if runs else {})})
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{args.table}: order {fit.order} {fit.method}, rms {fit.rms_residual:.3f} steps, max "
              f"{fit.max_residual:.3f}, outliers (rows) {fit.outliers or 'none'}; wrote {output} and {lookup_path}")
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

    _check_runs(args.runs)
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
        print(json.dumps(out))
    else:
        print(f"{args.focus_steps:g} steps -> {out['height_mm']:.4f} mm (90% {out['lo']:.4f}..{out['hi']:.4f})")
    return 0
