"""``microcal register-points A.csv B.csv [--method M] [--seed S] [--runs N] [--json] [--save DIR]``.

Rigid 2-D registration without correspondences (:mod:`microcal.points`; the microscope
paper's section 4.4). CSV columns ``x, y``. JSON keys ``theta_deg``, ``tx``, ``ty`` (B is
approximately R(theta) A + t), ``rms`` (over the inliers), ``inliers`` (count), ``fit_time_s``,
``method``, ``nfev``, ``seed``; with ``--runs N`` a ``runs`` list (per seeded run ``run``,
``seed``, ``theta_deg``, ``tx``, ``ty``, ``rms``, ``inliers``, ``fit_time_s``) and the run with the
most inliers (then the lowest rms) as the result (the PSO methods run through
``swarmfit.repeat``; the deterministic ones repeat the same answer). Fewer than 3 points is an error (exit 2).
"""
from __future__ import annotations

import argparse

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.cli.vocabulary import SEED_DEFAULT, print_json
from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files

from ..choices import POINTS_METHODS
from .runs import add_runs_options, run_options


def register(subparsers) -> None:
    """Add ``register-points`` to the ``microcal`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser("register-points", help="rigid registration of two 2-D point clouds",
                              description="Find theta, tx, ty with B ~ R(theta) A + t without known "
                                          "correspondences, robust to dropped, noisy and extra points.",
                              epilog=examples("microcal register-points a.csv b.csv",
                                              "microcal register-points a.csv b.csv --method pso --max-iter 60 "
                                              "--runs 3 --seed 4 --json --save results"))
    p.add_argument("a", metavar="A.csv")
    p.add_argument("b", metavar="B.csv")
    p.add_argument("--method", default="robust", choices=POINTS_METHODS, help="default robust (deterministic)")
    p.add_argument("--max-angle", type=float, default=None, metavar="DEG",
                   help="rotation range searched (default 180 robust, 20 PSO)")
    p.add_argument("--max-iter", type=int, default=None, help="PSO iterations (default the paper's 1000)")
    p.add_argument("--seed", type=int, default=SEED_DEFAULT, help="seed of the PSO methods (default %(default)s)")
    add_runs_options(p, "repeated seeded runs (the PSO methods; robust and icp give one answer)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--save", default=None, metavar="DIR", help="save the result for the calibration report")
    p.set_defaults(func=run_register)
    declare_paths(p, inputs=["a", "b"], folders=["save"], stdio={"a": ".csv", "b": ".csv"})


def run_register(args: argparse.Namespace) -> int:
    """Run ``microcal register-points`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal register-points``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from swarmfit.csvio import read_columns

    from ..points import (  # lazy: numpy, pandas and scipy only when a command runs; --help stays fast
        check_cloud,
        fit_points,
        repeat_points,
    )
    from ..results import jsonable, save_task

    if args.seed is not None and args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    if args.runs is not None and args.runs < 1:
        raise UserInputError(f"--runs: expected a positive integer, got {args.runs}")
    if args.max_iter is not None and args.max_iter < 2:
        raise UserInputError(f"--max-iter: expected an integer >= 2, got {args.max_iter}")
    if args.max_angle is not None and not 0 < args.max_angle <= 180:
        raise UserInputError(f"--max-angle: expected degrees in (0, 180], got {args.max_angle}")
    check_distinct_files([args.a, args.b], "clouds A and B")
    a = check_cloud(read_columns(args.a, ["x", "y"], what="point cloud", min_rows=3), args.a)
    b = check_cloud(read_columns(args.b, ["x", "y"], what="point cloud", min_rows=3), args.b)
    seed = 0 if args.seed is None else args.seed
    kw = dict(method=args.method, max_angle_deg=args.max_angle, max_iter=args.max_iter)
    try:
        if args.runs is None:
            fits = [fit_points(a, b, seed=seed, **kw)]
        else:
            with run_options(args, "register-points", inputs={"a": args.a, "b": args.b}, seed=seed,
                             settings={"method": args.method, "max_angle_deg": args.max_angle,
                                       "max_iter": args.max_iter, "runs": args.runs},
                             checkpoint=args.method in ("pso", "pso-trimmed")) as runner:
                fits = repeat_points(a, b, runs=args.runs, seed=seed, **kw, **runner.keywords())
    except UserInputError as exc:
        if str(exc).startswith("cloud"):       # the library's "cloud A/B ...": name the files
            raise UserInputError(f"{args.a} (A), {args.b} (B): {exc}") from None
        raise
    if args.runs is None:
        best = fits[0]
        out = best.as_json()
    else:
        best = max(fits, key=lambda r: (r.inliers, -r.rms))
        out = best.as_json()
        out["runs"] = [{"run": k, "seed": r.seed, "theta_deg": r.theta_deg, "tx": r.tx, "ty": r.ty,
                        "rms": r.rms, "inliers": r.inliers, "fit_time_s": r.time_s} for k, r in enumerate(fits)]
    out = jsonable(out)
    if args.save is not None:
        import pandas as pd

        save_task(args.save, "register-points", result=out, inputs={"a": args.a, "b": args.b},
                  settings={"method": args.method, "max_angle_deg": args.max_angle, "runs": args.runs},
                  seed=seed, tables={"runs": pd.DataFrame(out["runs"])} if "runs" in out else None,
                  command=args.command_line)
    if args.json:
        print_json(args, out, allow_nan=False)
    else:
        print(f"theta {out['theta_deg']:.4f} deg, t ({out['tx']:.3f}, {out['ty']:.3f}) px, rms "
              f"{out['rms']:.3f} px over {out['inliers']} inliers ({out['fit_time_s'] * 1000:.1f} ms, {args.method})")
    return 0
