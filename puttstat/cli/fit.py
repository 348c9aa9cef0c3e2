"""``puttstat fit`` and ``puttstat compare-optimisers``.

``puttstat fit CLOUD.csv... [--method M] [--components K] [--seed S] [--fps F] [--start error|auto]
[--posterior [--prior-support wide|paper] [--max-steps N] [--max-time S]] [--json | --report]``
    Fits every cloud (:func:`puttstat.fit.fit_stroke`; the checks of
    :func:`puttstat.fit.prepare_cloud`: unit, start at frame 0, direction). With ``--json``
    one JSON object per input per line: ``schema_version, file, method, components, params ([{"a",
    "b", "c"}, ...]), mse, nfev, fit_time_s`` (compute time), ``phases`` (with units:
    ``putt_duration_s``, ``impact_speed_m_s``, ...), ``mirrored, frame_shift, seed`` and with ``--posterior`` also
    ``sigma, tau, converged, posterior, prior_support, search_box, outside_search_box``
    (:func:`puttstat.posterior.posterior_json_fields`); ``--prior-support wide|paper``
    chooses the prior's support. The text output states the support and marks with ``*``
    every parameter whose interval leaves the fit's search box. The chain's budget is
    ``--max-steps`` ensemble steps (default 20000), so a seed gives the same intervals on
    every machine; ``--max-time`` adds a wall-clock limit only when asked for (results
    then depend on the machine's speed). ``--report`` prints a plain-text report per input
    instead (:meth:`puttstat.fit.StrokeFit.report`, lmfit's ``fit_report`` layout).

``puttstat compare-optimisers CLOUD.csv... [--methods LIST] [--runs N] [--target 0.75] [--max-time S]
[--max-evals N] [--no-fair] [-o DIR] [--executor E] [--scheduler ADDRESS] [--workers N] [--force] [--json]``
    The golf paper's Table 1 with repeated seeded runs under its stop rule, and the fair
    comparison (no target, equal budget and time limit) as a second table
    (:func:`puttstat.optimiser_comparison.compare_optimisers`); ``--json`` has both. ``-o DIR`` saves
    that JSON as ``DIR/compare_optimisers.json`` (a study's MODEL_DIR: ``puttstat report``
    reads it) and every run as it finishes (``DIR/compare_optimisers.runs/``: a rerun resumes,
    other strokes or settings are refused unless ``--force``); the runs go serially, to worker
    processes or to a Dask cluster (:mod:`swarmfit.runner`).

Input errors (missing file, bad rows, too few points) are one line on stderr, exit 2.
"""
from __future__ import annotations

import argparse
import math

from swarmfit.cli.execution_options import add_execution_options, execution_from_args
from swarmfit.cli.framework import declare_paths, examples, note
from swarmfit.cli.vocabulary import (
    SEED_DEFAULT,
    add_deprecated_alias,
    add_list_option,
    add_report_option,
    check_report,
    print_json,
    shown_path,
)
from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files
from swarmfit.optimisers import resolve


def register(subparsers) -> None:
    """Add ``fit`` and ``compare-optimisers`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "fit", help="fit the sum-of-sinusoids stroke model to point clouds",
        description="Fit x(t) = sum_k a_k sin(b_k t + c_k) (golf paper, Sect. 6) to each cloud CSV "
                    "(columns frame, x_cm; rows with an empty x_cm are skipped) and report the "
                    "parameters, MSE and the Table 2 phases.",
        epilog=examples("puttstat fit stroke.csv --seed 1",
                        "puttstat fit stroke.csv stroke2.csv --seed 1 --posterior --json"))
    p.add_argument("clouds", nargs="+", metavar="CLOUD.csv")
    p.add_argument("--method", default="varpro", help="swarmfit method (default varpro)")
    p.add_argument("--components", type=int, default=3, metavar="K", help="sinusoids, 1..4 (default 3)")
    p.add_argument("--seed", type=int, default=SEED_DEFAULT, help="seed (default %(default)s)")
    p.add_argument("--fps", type=float, default=None,
                   help="frame rate of clouds without a '# fps:' line (default 210); a cloud's own must "
                        "agree with it; the frequency bounds scale with it")
    add_start_option(p)
    p.add_argument("--posterior", action="store_true",
                   help="add posterior medians and 90%% intervals (emcee)")
    p.add_argument("--prior-support", choices=("wide", "paper"), default=None,
                   help="support of the posterior's prior: wide (the paper's bounds are only "
                        "the fit's search box) or paper (truncated to them); default "
                        "wide; the output states it")
    p.add_argument("--max-steps", type=int, default=20000, metavar="N",
                   help="posterior: at most N ensemble steps (default 20000); with a seed the "
                        "intervals are the same on every machine")
    p.add_argument("--max-time", type=float, default=None, metavar="SECONDS",
                   help="posterior: also stop the chain after this many seconds (default: no "
                        "time limit; with one, seeded results depend on the machine's speed)")
    p.add_argument("--json", action="store_true", help="one JSON object per input per line")
    add_report_option(p, "each input's fit")
    p.set_defaults(func=run_fit)
    declare_paths(p, inputs=["clouds"], stdio={"clouds": ".csv"})

    q = subparsers.add_parser(
        "compare-optimisers", help="compare optimisers on stroke fits (the golf paper's Table 1)",
        description="Run each method several times with derived seeds on each cloud, twice: under the "
                    "golf paper's stop rule (MSE <= target or a time limit: Table 1's iterations, "
                    "running time and MSE, the share of runs reaching the target and the evaluations "
                    "and time to it), and in a fair comparison (no target, the same evaluation budget "
                    "and time limit for every method: median and spread of the final MSE, success "
                    "against the best optimum any run found, evaluations and time to it).",
        epilog=examples("puttstat compare-optimisers stroke.csv --methods pso,varpro --runs 3 --max-time 2 "
                        "--max-evals 2000 --seed 1",
                        "puttstat compare-optimisers stroke.csv --runs 10 --json > model/compare_optimisers.json",
                        "puttstat compare-optimisers stroke.csv --methods pso varpro --runs 2 --max-evals 2000 -o cmp"))
    q.add_argument("clouds", nargs="+", metavar="CLOUD.csv")
    q.add_argument("-o", "--output", dest="save", metavar="DIR", default=None,
                   help="folder for the result (DIR/compare_optimisers.json, as --json prints; a study's "
                        "MODEL_DIR for puttstat report) and every run as it finishes "
                        "(DIR/compare_optimisers.runs/): the same command after an interruption resumes")
    add_list_option(q, "--methods", default=None, metavar="METHOD",
                    help="labels or method names, spaces or commas between them (default: all; labels: "
                        "gradient, pattern, nelder-mead, pso, dpso, mlsl-lbfgs, crs2, cma, "
                        "lsq-multistart, varpro)")
    q.add_argument("--runs", type=int, default=3, help="runs per method and stroke (default 3)")
    q.add_argument("--target", default="0.75", help="stop at this MSE, or 'none' (default 0.75)")
    q.add_argument("--max-time", type=float, default=10.0, help="seconds per run, both tables (default 10)")
    q.add_argument("--max-evals", type=int, default=20_000,
                   help="evaluations per run in the fair comparison, every method (default 20000)")
    add_deprecated_alias(q, "--budget", "--max-evals")
    add_deprecated_alias(q, "--save", "--output")
    q.add_argument("--no-fair", action="store_true", help="only the paper's stop rule")
    add_start_option(q)
    q.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    add_execution_options(q)
    q.set_defaults(func=run_compare)
    declare_paths(q, inputs=["clouds"], folders=["save"])


def add_start_option(parser, default: str | None = "error", default_text: str = "error") -> None:
    """``--start error|auto`` (shared by fit, study and attribute).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    default : {"error", "auto"} or None
        The option's default (None: the command decides, e.g. from the study's settings).
    default_text : str
        How the help text names the default.
    """
    parser.add_argument("--start", choices=("error", "auto"), default=default,
                        help="a cloud whose first frame is not the address (frame 0): refuse it "
                             "(error; the message says where it starts) or shift it to frame 0 "
                             f"and say so (auto); default {default_text}")


def _check_seed(seed):
    if seed is not None and seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {seed}")


def run_fit(args: argparse.Namespace) -> int:
    """Run ``puttstat fit`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat fit``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..cloud import read_cloud  # lazy: the library imports numpy; --help stays fast
    from ..fit import fit_stroke
    from ..model import check_components, check_fps

    _check_seed(args.seed)
    check_components(args.components)
    resolve(args.method)
    if args.fps is not None:
        check_fps(args.fps, "--fps")
    if args.max_steps < 1:
        raise UserInputError(f"--max-steps: expected a positive number of steps, got {args.max_steps}")
    if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
        raise UserInputError(f"--max-time: expected a positive number of seconds, got {args.max_time}")
    check_report(args)
    if args.posterior:
        # lazy: puttstat.posterior imports pandas (through swarmfit.posterior); --help stays fast
        from ..posterior import stroke_posterior as post
    else:
        post = None
    check_distinct_files(args.clouds, "clouds")
    clouds = [read_cloud(path, fps=args.fps) for path in args.clouds]
    for path, cloud in zip(args.clouds, clouds):
        fit = fit_stroke(cloud, method=args.method, components=args.components, seed=args.seed,
                         start=args.start)
        if cloud.fps_note:                     # after the fit: a refused cloud's error stays one line
            note(args, cloud.fps_note, prog="puttstat")
        fit.file = shown_path(args, path)
        out, sampled = fit.to_json_dict(), None
        if post is not None:
            sampled = post(fit, seed=args.seed, prior_bounds=args.prior_support, max_steps=args.max_steps,
                           max_time=args.max_time)
            out.update(sampled.to_json_dict())
        if args.report:
            print(f"{fit.file}:\n" + fit.report(None if sampled is None else sampled.posterior), flush=True)
            continue
        if args.json:
            print_json(args, out, allow_nan=False)
            continue
        print(f"{fit.file}: {len(cloud)} points, method {fit.method}, seed {fit.seed}, "
              f"MSE {fit.mse:.4f}, {fit.nfev} evaluations, {fit.time_s * 1000:.1f} ms")
        for line in fit.notes():
            print(f"  note: {line}")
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
    support = out["prior_support"]
    print(f"  posterior: sigma {out['sigma']:.4f} cm, tau {out['tau']:.1f} steps, "
          f"{'converged' if out['converged'] else 'NOT converged (chain shorter than 50 tau)'}")
    print(f"  prior support: {support['name']} ({support['description']})")
    outside = set(out["outside_search_box"])
    for name, q in out["posterior"].items():
        mark = "  * outside the fit's search box " + _box_text(out["search_box"][name]) if name in outside else ""
        print(f"    {name:<22} {q['median']:12.6g}  [{q['lo']:.6g}, {q['hi']:.6g}]{mark}")
    if outside:
        print(f"  * {len(outside)} interval(s) leave the fit's search box (the paper's bounds): "
              f"{', '.join(sorted(outside))}")


def _box_text(box) -> str:
    return f"[{box[0]:.6g}, {box[1]:.6g}]"


def _compare_target(text: str):
    if str(text).lower() == "none":
        return None
    try:
        target = float(text)
    except ValueError:
        raise UserInputError(f"--target: expected a number or 'none', got {text!r}") from None
    if not math.isfinite(target):
        raise UserInputError(f"--target: expected a finite number, got {text!r}")
    return target


def _check_compare_arguments(args) -> None:
    _check_seed(args.seed)
    if args.runs < 1:
        raise UserInputError(f"--runs: expected a positive integer, got {args.runs}")
    if not (math.isfinite(args.max_time) and args.max_time > 0):
        raise UserInputError(f"--max-time: expected a positive number of seconds, got {args.max_time}")
    if args.max_evals < 1:
        raise UserInputError(f"--max-evals: expected a positive number of evaluations, got {args.max_evals}")


def run_compare(args: argparse.Namespace) -> int:
    """Run ``puttstat compare-optimisers`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat compare-optimisers``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..inputs import check_no_duplicate_trials  # lazy: it imports numpy; --help stays fast
    from ..optimiser_comparison import compare_optimisers  # lazy: it imports pandas; --help stays fast

    _check_compare_arguments(args)
    check_no_duplicate_trials(args.clouds, "stroke")  # a stroke counted twice weighs twice in the tables
    target = _compare_target(args.target)
    execution = execution_from_args(args)
    res = compare_optimisers(args.clouds, methods=args.methods, runs=args.runs, target=target,
                             max_time=args.max_time, max_evals=args.max_evals, fair=not args.no_fair,
                             seed=args.seed, start=args.start, execution=execution, save=args.save)
    if args.json:
        print_json(args, res.to_json_dict(), allow_nan=False)
        return 0
    frames = [f for f in (res.table1, res.fair_summary) if f is not None]
    width = max(6, *(len(str(s)) for f in frames for s in f["stroke"]))
    if res.table1 is not None:
        _print_paper_tables(res, args, width)
    if res.fair_summary is not None:
        if res.table1 is not None:
            print()
        _print_fair_table(res, args, width)
    print()
    print("iterations are each method's own unit:")
    for m, what in res.iterations.items():
        print(f"  {m:<16} {what}")
    if args.save is not None:
        from ..optimiser_comparison import RESULT_FILE  # lazy: it imports pandas; --help stays fast

        print(f"wrote {args.save}/{RESULT_FILE}")
    return 0


def _dash(value: float, fmt: str) -> str:
    return "-" if math.isnan(value) else format(value, fmt)


def _print_paper_tables(res, args, width: int) -> None:
    print(f"Paper's stop rule (golf paper Sect. 6.1): stop at MSE <= {res.target:g} or after "
          f"{args.max_time:g} s; {args.runs} runs each. Table 1 columns from the median run; "
          f"then the share of runs reaching the target and the median evaluations and seconds "
          f"to reach it (over the runs that do)")
    print(f"{'stroke':<{width}} {'method':<16} {'iter':>7} {'time_s':>8} {'MSE':>9} "
          f"{'reached':>8} {'evals->target':>14} {'s->target':>10}")
    for r, s in zip(res.table1.itertuples(), res.summary.itertuples()):
        print(f"{r.stroke:<{width}} {r.method:<16} {r.iterations:>7} {r.running_time_s:8.2f} {r.mse:9.4f} "
              f"{s.target_rate:8.2f} {_dash(s.median_nfev_to_target, '.0f'):>14} "
              f"{_dash(s.median_time_to_target, '.3f'):>10}")


def _print_fair_table(res, args, width: int) -> None:
    from ..optimiser_comparison import DEFAULT_TOL  # lazy: it imports pandas; --help stays fast

    print(f"Fair comparison: no target, every method {res.fair_max_evals} evaluations and "
          f"{args.max_time:g} s at most; {args.runs} runs each; success = final MSE within "
          f"{DEFAULT_TOL:.1%} of the best optimum any run found")
    print(f"{'stroke':<{width}} {'method':<16} {'median':>9} {'IQR':>8} {'iter':>7} {'success':>8} "
          f"{'evals->best':>12} {'s->best':>8}")
    for r in res.fair_summary.itertuples():
        print(f"{r.stroke:<{width}} {r.method:<16} {r.median_mse:9.4f} {r.iqr:8.4f} "
              f"{r.median_iterations:7.0f} {r.success_rate:8.2f} "
              f"{_dash(r.median_nfev_to_best, '.0f'):>12} {_dash(r.median_time_to_best, '.3f'):>8}")
