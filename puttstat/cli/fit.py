"""``puttstat fit`` and ``puttstat compare-optimisers``.

``puttstat fit CLOUD.csv... [--method M] [--components K] [--seed S] [--fps F] [--start error|auto] [--posterior] [--json]``
    Fits every cloud (:func:`puttstat.fit.fit_stroke`; the checks of
    :func:`puttstat.fit.prepare_cloud`: unit, start at frame 0, direction). With ``--json``
    one JSON object per input per line: ``file, method, components, params ([{"a", "b",
    "c"}, ...]), mse, nfev, time_s, phases, mirrored, frame_shift`` and with ``--posterior`` also ``sigma, tau, converged,
    posterior`` (:func:`puttstat.posterior.posterior_json_fields`).

``puttstat compare-optimisers CLOUD.csv... [--methods LIST] [--runs N] [--target 0.75] [--max-time S] [--json]``
    The golf paper's Table 1 with repeated seeded runs (:func:`puttstat.optimisers.compare_optimisers`).

Input errors (missing file, bad rows, too few points) are one line on stderr, exit 2.
"""
from __future__ import annotations

import argparse
import json
import math


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fit", help="fit the sum-of-sinusoids stroke model to point clouds",
        description="Fit x(t) = sum_k a_k sin(b_k t + c_k) (golf paper, Sect. 6) to each cloud CSV "
                    "(columns frame, x_cm; rows with an empty x_cm are skipped) and report the "
                    "parameters, MSE and the Table 2 phases.")
    p.add_argument("clouds", nargs="+", metavar="CLOUD.csv")
    p.add_argument("--method", default="varpro", help="swarmfit method (default varpro)")
    p.add_argument("--components", type=int, default=3, metavar="K", help="sinusoids, 1..4 (default 3)")
    p.add_argument("--seed", type=int, default=None, help="seed (default: drawn and reported)")
    p.add_argument("--fps", type=float, default=None,
                   help="frame rate (default 210); the frequency bounds scale with it")
    add_start_option(p)
    p.add_argument("--posterior", action="store_true",
                   help="add posterior medians and 90%% intervals (emcee)")
    p.add_argument("--json", action="store_true", help="one JSON object per input per line")
    p.set_defaults(func=run_fit)

    q = subparsers.add_parser(
        "compare-optimisers", help="compare optimisers on stroke fits (the golf paper's Table 1)",
        description="Run each method several times with derived seeds on each cloud under the golf "
                    "paper's stop rule (MSE <= target or a time limit) and report Table 1 (iterations, "
                    "running time, MSE) and, over the repeated runs, the median and spread of the final "
                    "MSE, the success rate against the best optimum found by any method and the "
                    "evaluations and time to reach it.")
    q.add_argument("clouds", nargs="+", metavar="CLOUD.csv")
    q.add_argument("--methods", default=None,
                   help="comma-separated labels or method names (default: all; labels: "
                        "gradient, pattern, nelder-mead, pso, dpso, mlsl-lbfgs, crs2, cma, "
                        "lsq-multistart, varpro)")
    q.add_argument("--runs", type=int, default=3, help="runs per method and stroke (default 3)")
    q.add_argument("--target", default="0.75", help="stop at this MSE, or 'none' (default 0.75)")
    q.add_argument("--max-time", type=float, default=10.0, help="seconds per run (default 10)")
    q.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=run_compare)


def add_start_option(parser, default: str | None = "error", default_text: str = "error") -> None:
    """``--start error|auto`` (shared by fit, study and attribute)."""
    parser.add_argument("--start", choices=("error", "auto"), default=default,
                        help="a cloud whose first frame is not the address (frame 0): refuse it "
                             "(error; the message says where it starts) or shift it to frame 0 "
                             f"and say so (auto); default {default_text}")


def _check_seed(seed):
    from swarmfit.errors import UserInputError

    if seed is not None and seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {seed}")


def run_fit(args: argparse.Namespace) -> int:
    from swarmfit.errors import UserInputError

    from ..cloud import DEFAULT_FPS, read_cloud
    from ..fit import fit_stroke
    from ..model import _check_components
    from swarmfit.optimizers import resolve

    _check_seed(args.seed)
    _check_components(args.components)
    resolve(args.method)
    if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
        raise UserInputError(f"--fps: expected a positive number, got {args.fps}")
    if args.posterior:
        from ..posterior import posterior_json_fields as post
    else:
        post = None
    clouds = [read_cloud(path, fps=DEFAULT_FPS if args.fps is None else args.fps) for path in args.clouds]
    for path, cloud in zip(args.clouds, clouds):
        fit = fit_stroke(cloud, method=args.method, components=args.components, seed=args.seed,
                         start=args.start)
        fit.file = str(path)
        out = fit.to_json_dict()
        if post is not None:
            out.update(post(fit, seed=args.seed if args.seed is not None else fit.seed))
        if args.json:
            print(json.dumps(out, allow_nan=False), flush=True)
            continue
        print(f"{path}: {len(cloud)} points, method {fit.method}, seed {fit.seed}, "
              f"MSE {fit.mse:.4f}, {fit.nfev} evaluations, {fit.time_s * 1000:.1f} ms")
        for note in fit.notes():
            print(f"  note: {note}")
        for i, pr in enumerate(out["params"], start=1):
            print(f"  a{i} = {pr['a']:9.4f}  b{i} = {pr['b']:.6f}  c{i} = {pr['c']:+.4f}")
        ph = out["phases"]
        print("  " + ", ".join(f"{k} {v:.2f}" for k, v in ph.items()))
        if post is not None:
            _print_posterior(out)
    return 0


def _print_posterior(out: dict) -> None:
    """The posterior summary of ``fit --posterior`` in text: sigma, tau, convergence and
    the median [90 % interval] of every parameter and phase."""
    print(f"  posterior: sigma {out['sigma']:.4f} cm, tau {out['tau']:.1f} steps, "
          f"{'converged' if out['converged'] else 'NOT converged (chain shorter than 50 tau)'}")
    for name, q in out["posterior"].items():
        print(f"    {name:<22} {q['median']:12.6g}  [{q['lo']:.6g}, {q['hi']:.6g}]")


def run_compare(args: argparse.Namespace) -> int:
    from swarmfit.errors import UserInputError

    from ..cloud import read_cloud
    from ..optimisers import compare_optimisers

    _check_seed(args.seed)
    if args.runs < 1:
        raise UserInputError(f"--runs: expected a positive integer, got {args.runs}")
    if str(args.target).lower() == "none":
        target = None
    else:
        try:
            target = float(args.target)
        except ValueError:
            raise UserInputError(f"--target: expected a number or 'none', got {args.target!r}") from None
        if not math.isfinite(target):
            raise UserInputError(f"--target: expected a finite number, got {args.target!r}")
    if not (math.isfinite(args.max_time) and args.max_time > 0):
        raise UserInputError(f"--max-time: expected a positive number of seconds, got {args.max_time}")
    clouds = [read_cloud(p) for p in args.clouds]
    for c, p in zip(clouds, args.clouds):
        c.name = str(p)
        c.path = p
    res = compare_optimisers(clouds, methods=args.methods, runs=args.runs, target=target,
                             max_time=args.max_time, seed=args.seed)
    if args.json:
        print(json.dumps(res.to_json_dict(), allow_nan=False))
        return 0
    print(f"Table 1 (median run of {args.runs}; target {target}, max time {args.max_time} s)")
    print(f"{'stroke':<28} {'method':<16} {'iter':>7} {'time_s':>8} {'MSE':>9}")
    for r in res.table1.itertuples():
        print(f"{str(r.stroke)[-28:]:<28} {r.method:<16} {r.iterations:>7} {r.running_time_s:8.2f} {r.mse:9.4f}")
    print()
    print(f"{'stroke':<28} {'method':<16} {'median':>9} {'IQR':>8} {'success':>8} {'evals->best':>12} {'s->best':>8}")
    for r in res.summary.itertuples():
        ev = "-" if math.isnan(r.median_nfev_to_best) else f"{r.median_nfev_to_best:.0f}"
        tt = "-" if math.isnan(r.median_time_to_best) else f"{r.median_time_to_best:.3f}"
        print(f"{str(r.stroke)[-28:]:<28} {r.method:<16} {r.median_mse:9.4f} {r.iqr:8.4f} "
              f"{r.success_rate:8.2f} {ev:>12} {tt:>8}")
    return 0
