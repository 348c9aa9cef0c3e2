"""``puttstat compare-models CLOUD.csv``: how many sinusoids does a stroke need?

Fits K = 1..``--max-components`` sinusoids, computes MSE, log-likelihood, AIC, AICc, BIC
and PSIS-LOO with stacking weights, and picks ``best`` (rule in
:mod:`puttstat.model_selection`). With ``--json`` one object on stdout::

    {"file": ..., "models": [{"components": 1, "mse": ..., "loglik": ..., "aic": ...,
     "aicc": ..., "bic": ..., "elpd_loo": ..., "weight": ..., ...}, ...],
     "best": 3, "criterion": "loo", "seed": ...}
"""
from __future__ import annotations

import argparse
import math

from swarmfit.cli.framework import declare_paths, examples, note
from swarmfit.cli.vocabulary import SEED_DEFAULT, print_json, shown_path
from swarmfit.errors import UserInputError

from .fit import add_start_option


def register(subparsers) -> None:
    """Add ``compare-models`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "compare-models", help="compare 1..4 sinusoids on one stroke (AIC, BIC, PSIS-LOO)",
        description="Fit K = 1..MAX sinusoids to one stroke cloud (CSV with frame and x_cm) and compare "
                    "them under one Gaussian likelihood: MSE, log-likelihood, AIC, AICc, BIC, PSIS-LOO "
                    "elpd with stacking weights; print the table and the chosen K.",
        epilog=examples("puttstat compare-models stroke.csv --criterion bic --seed 1",
                        "puttstat compare-models stroke.csv --seed 1 --json >> model/compare_models.json"))
    p.add_argument("cloud", metavar="CLOUD.csv", help="point cloud (columns frame, x_cm)")
    p.add_argument("--max-components", type=int, default=4, metavar="K",
                   help="largest number of sinusoids, 1..4 (default 4)")
    p.add_argument("--seed", type=int, default=SEED_DEFAULT,
                   help="seed of the fits and posteriors (default %(default)s)")
    p.add_argument("--method", default="varpro", help="fit method (default varpro)")
    p.add_argument("--criterion", default="loo", choices=("loo", "bic", "aicc"),
                   help="how the best K is chosen (default loo; bic/aicc skip the posteriors)")
    p.add_argument("--fps", type=float, default=None, help="frame rate of a cloud without a '# fps:' line "
                   "(default 210); the cloud's own must agree with it")
    p.add_argument("--max-time", type=float, default=None, metavar="SECONDS",
                   help="stop each posterior after this many seconds (default: none, a budget of 8000 "
                        "steps, so a seed gives the same numbers on every machine; with a limit they "
                        "depend on the machine's speed)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_start_option(p)
    p.set_defaults(func=run)
    declare_paths(p, inputs=["cloud"], stdio={"cloud": ".csv"})


def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def run(args: argparse.Namespace) -> int:
    """Run ``puttstat compare-models`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat compare-models``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..cloud import read_cloud
    from ..model import check_fps
    from ..model_selection import compare_stroke_models  # lazy: it imports pandas; --help stays fast

    if args.seed is not None and args.seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {args.seed}")
    if not 1 <= args.max_components <= 4:
        raise UserInputError(f"--max-components: expected 1..4, got {args.max_components}")
    if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
        raise UserInputError(f"--max-time: expected a positive number of seconds, got {args.max_time}")
    if args.fps is not None:
        check_fps(args.fps, "--fps")
    cloud = read_cloud(args.cloud, fps=args.fps)
    res = compare_stroke_models(cloud, args.max_components, seed=args.seed, method=args.method,
                                criterion=args.criterion, start=args.start,
                                posterior_options={"max_time": args.max_time})
    if cloud.fps_note:                         # after the fits: a refused cloud's error stays one line
        note(args, cloud.fps_note, prog="puttstat")
    out = res.to_json_dict()
    out["file"] = shown_path(args, args.cloud)
    if args.json:
        print_json(args, out, allow_nan=False)
        return 0
    print(f"{out['file']}: {len(cloud)} points, seed {out['seed']}")
    print(f"{'K':>2} {'MSE':>8} {'loglik':>9} {'AIC':>9} {'AICc':>9} {'BIC':>9} {'elpd_loo':>9} {'weight':>7}")
    for r in out["models"]:
        mark = "  <- best" if r["components"] == out["best"] else ""
        print(f"{r['components']:>2} {r['mse']:8.4f} {r['loglik']:9.2f} {r['aic']:9.2f} {_fmt(r['aicc'], '9.2f')} "
              f"{r['bic']:9.2f} {_fmt(r['elpd_loo'], '9.2f')} {_fmt(r['weight'], '7.3f')}{mark}")
    if out["skipped"]:
        print(f"skipped K = {', '.join(map(str, out['skipped']))}: too few points (3K + 2 needed)")
    print(f"best: K = {out['best']} (criterion {out['criterion']})")
    return 0
