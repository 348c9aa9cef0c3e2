"""``puttstat study DATA_DIR -o MODEL_DIR``: a player study (golf paper, Sect. 6.2).

Fits every trial (with posteriors), flags outliers (a calibrated robust rule by default, or
the paper's with ``--outlier-rule paper``; both counts are reported), computes the
signatures (Table 2), trains and cross-validates the attribution model against
scikit-learn baselines and writes ``MODEL_DIR`` atomically (see :mod:`puttstat.study`).
``MODEL_DIR`` keeps every trial fit as it finishes (``checkpoint.json``, ``units/``): the
same command after Ctrl-C or a crash fits only the missing trials; other data or fit
settings into the same folder are refused unless ``--force``. ``--executor`` and
``--scheduler`` run the fits in processes or on a Dask cluster (:mod:`swarmfit.runner`).
"""
from __future__ import annotations

import argparse

from swarmfit.cli.execution_options import add_execution_options, execution_from_args
from swarmfit.cli.framework import declare_paths, examples, is_quiet, note
from swarmfit.cli.vocabulary import print_json
from swarmfit.errors import UserInputError
from swarmfit.extras import require
from swarmfit.io import check_writable

from .fit import add_start_option


def register(subparsers) -> None:
    """Add ``study`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "study", help="fit a player study, signatures (Table 2) and the attribution model",
        description="Fit every trial of a study folder (one sub-folder per player, clouds or videos), "
                    "flag outliers (golf paper Sect. 6.2), compute signatures, train and evaluate the "
                    "attribution model; write MODEL_DIR (fits.csv, signatures.csv, evaluation.json, "
                    "model.json, figures/). Each trial fit is saved in MODEL_DIR as it finishes: the same "
                    "command after an interruption resumes.",
        epilog=examples("puttstat study study -o model --seed 1",
                        "puttstat study study -o model --seed 1 --no-posterior --no-figures --json",
                        "puttstat study study -o model --unknown study/P7 --no-posterior"))
    p.add_argument("data_dir", metavar="DATA_DIR", help="study folder: one sub-folder per player")
    p.add_argument("-o", "--output", metavar="MODEL_DIR", required=True,
                   help="output folder: new, empty, or one this toolkit wrote (replaced atomically; keeps the "
                        "trial fits to resume)")
    p.add_argument("--config", metavar="FILE", help="JSON config (detection settings, px_per_cm, fps) for videos")
    p.add_argument("--seed", type=int, default=0, help="study seed (per-trial seeds, CV folds; default 0)")
    p.add_argument("--workers", type=int, default=2,
                   help="worker processes for the trial fits (default 2; 1: in this process)")
    p.add_argument("--method", default="varpro", help="fit method (default varpro)")
    p.add_argument("--components", type=int, default=3, help="sinusoids per stroke (default 3)")
    p.add_argument("--features", choices=("phases", "both", "params"), default="phases",
                   help="attribution features: phase quantities (default), sinusoid parameters or both")
    p.add_argument("--outlier-rule", choices=("calibrated", "paper"), default="calibrated",
                   help="outliers for the signatures: robust Mahalanobis distance of the phase quantities "
                        "with a stated false-flag rate (default), or the paper's rule (outside >= 3 of 6 "
                        "1-sd ellipses, Sect. 6.2); both are reported")
    p.add_argument("--outlier-rate", type=float, default=0.025, metavar="RATE",
                   help="false-flag rate of the calibrated rule (share of clean trials flagged; default 0.025)")
    p.add_argument("--no-posterior", action="store_true",
                   help="Laplace uncertainty instead of a posterior per trial (faster)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--unknown", metavar="DIR",
                   help="strokes of players the study does not train on (files in DIR or its sub-folders; a "
                        "player folder of DATA_DIR is left out of the training): evaluation.json reports, for every "
                        "unknown-player rule, the share flagged and the false flags on held-out known strokes "
                        "(without it: leave-one-player-out on the study's players)")
    add_start_option(p)
    add_execution_options(p, default_executor="processes", workers=False)
    p.set_defaults(func=run)
    declare_paths(p, inputs=["data_dir", "unknown", "config"], folders=["output"])


def _summary(res) -> dict:
    ev = res.evaluation
    models = ev["models"]
    pick = ("accuracy", "log_loss", "brier", "ece")
    return {
        "output": str(res.out_dir),
        "players": ev["players"],
        "outlier_rule": ev["outlier_rule"],
        "excluded": len(res.excluded),
        "cv": ev["cv"],
        "signature": {k: models["signature"][k] for k in pick},
        "best_baseline": ev.get("best_baseline"),
        "baselines": {n: {k: m[k] for k in pick} for n, m in models.items() if n != "signature"},
        "unknown_threshold": res.model.unknown_threshold,
        "unknown_rate_known": ev["unknown_rate_known"],
        "chosen": ev.get("chosen"),
        "model_choice": {k: ev["model_choice"][k] for k in ("log_loss", "lowest", "runner_up", "margin")},
        "unknown_players": {k: ev["unknown_players"].get(k) for k in ("folder", "players", "n_unknown", "models",
                                                                      "chosen", "rate")},
        "study_time_s": res.timings.get("total_s"),
    }


def _print_unknown(u: dict) -> None:
    """The unknown-player rules: leave-one-player-out, or measured on the --unknown strokes."""
    if u["folder"] is None:
        head = "leave-one-player-out over the study's players"
    else:
        head = f"{u['n_unknown']} strokes of {', '.join(u['players'])} (never trained on)"
    print(f"unknown-player rules at {100 * u['rate']:g}% stated false flags, {head}: flagged / false flags "
          f"(attribute applies {u['chosen']})")
    for name, m in u["models"].items():
        label = f"{name} (chosen)" if name == u["chosen"] else name
        if m["flagged_rate"] is None:
            print(f"  {label:24s} {m['note']}")
        else:
            print(f"  {label:24s} {100 * m['flagged_rate']:5.1f}%  {100 * m['false_flag_rate']:5.1f}%")


def run(args: argparse.Namespace) -> int:
    """Run ``puttstat study`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat study``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    require(["sklearn"], 'puttstat study (its attribution models)')
    from ..study import run_study  # lazy: the library imports numpy; --help stays fast
    from ..trials import load_config

    if args.workers < 1:
        raise UserInputError(f"--workers: expected a positive integer, got {args.workers}")
    if not 0 < args.outlier_rate < 0.5:
        raise UserInputError(f"--outlier-rate: expected a share in (0, 0.5), got {args.outlier_rate}")
    check_writable(args.output)               # before the fits, not after them
    config = load_config(args.config)
    if args.start != "error":                 # stored in model.json: attribute does the same
        config = dict(config or {}, start=args.start)
    execution = execution_from_args(args)
    quiet = is_quiet(args)
    res = run_study(args.data_dir, args.output, config=config, seed=args.seed,
                    posterior=not args.no_posterior, method=args.method,
                    components=args.components, figures=not args.no_figures, features=args.features,
                    outlier_rule=args.outlier_rule, outlier_rate=args.outlier_rate,
                    log=None if quiet else (lambda message: note(args, message)), execution=execution,
                    unknown=args.unknown)
    s = _summary(res)
    if args.json:
        print_json(args, s)
        return 0
    print(f"study written to {s['output']} ({s['study_time_s']:.1f} s)")
    for p, v in s["players"].items():
        print(f"  {p}: {v['n_trials']} trials, outliers: {v['n_outliers_calibrated']} by the calibrated rule "
              f"({100 * s['outlier_rule']['calibrated_rate']:g}% false flags), {v['n_outliers_paper']} by the "
              f"paper's rule; signature from the {s['outlier_rule']['applied']} rule's inliers")
    if s["excluded"]:
        print(f"  excluded trials: {s['excluded']} (see evaluation.json)")
    print(f"cross-validation ({s['cv']['n_splits']}-fold): accuracy / log loss / Brier / ECE")
    rows = [("signature (ours)", s["signature"])] + list(s["baselines"].items())
    for name, m in rows:
        print(f"  {name:18s} {m['accuracy']:.3f}  {m['log_loss']:.3f}  {m['brier']:.3f}  {m['ece']:.3f}")
    print(f"unknown-player threshold: D2 > {s['unknown_threshold']:.2f} "
          f"(flags {100 * s['unknown_rate_known']:.1f}% of held-out known strokes)")
    c = s["model_choice"]
    margin = "" if c["runner_up"] is None else (
        f"; runner-up {c['runner_up']} by {c['margin']['log_loss_difference']:+.4f} "
        f"(se {c['margin']['standard_error']:.4f} over {c['margin']['n_folds']} folds)")
    kept = "" if c.get("lowest", s["chosen"]) == s["chosen"] else (
        f"; {c['lowest']} is lower by no more than {c.get('tolerance_se', 1.0):g} standard error(s) or 0.005, "
        f"so {s['chosen']} is kept")
    print(f"chosen model (attribute uses it): {s['chosen']}, log loss {c['log_loss']:.3f}{margin}{kept}")
    _print_unknown(s["unknown_players"])
    return 0
