"""``python -m puttstat.cli.evaluation``: the attribution model against plain baselines on fresh
synthetic strokes (:mod:`puttstat.synth.evaluation`), means and standard errors over seeds.

A script rather than a ``puttstat`` command (it measures the model, it analyses no data of yours)::

    python -m puttstat.cli.evaluation --variation 0.10 0.15 --seeds 0 1 2 3 4 -o OUT.json

With ``--populations N`` it is the harness that cannot flatter us (issue 22, item 3;
:func:`puttstat.synth.evaluation.run_populations`): N populations of players drawn inside Table 2's
ranges, each trained as ``puttstat study`` trains and scored on fresh strokes and unseen players::

    python -m puttstat.cli.evaluation --populations 20 --seed 0 -o OUT.json

With ``--oracles-only`` it draws the same populations but no strokes, and prints only how far their
unseen players can be told apart at all (:func:`puttstat.synth.evaluation.run_separability`: the
oracles of :mod:`puttstat.synth.oracle`; seconds a population)::

    python -m puttstat.cli.evaluation --populations 100 --seed 1 --players 3 5 --oracles-only

Errors follow every command line's convention (:func:`swarmfit.cli.run.run_cli`): a user's mistake
is one line ``puttstat evaluation: error: ...`` and exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Sequence

from swarmfit.atomic import check_writable
from swarmfit.cli.run import run_cli
from swarmfit.errors import UserInputError

__all__ = ["build_parser", "main"]

PROG = "python -m puttstat.cli.evaluation"


def build_parser() -> argparse.ArgumentParser:
    """The script's parser.

    Returns
    -------
    argparse.ArgumentParser
        Options ``--variation``, ``--seeds``, ``--workers``, ``--trials``, ``--test``, ``--unknown``, ``-o``;
        ``--populations``, ``--seed``, ``--players``, ``--oracles-only`` for the population harness.

    Examples
    --------
    >>> build_parser().parse_args(["--seeds", "3"]).seeds
    [3]
    """
    ap = argparse.ArgumentParser(prog=PROG,
                                 description="attribution model vs scikit-learn baselines on fresh synthetic strokes")
    ap.add_argument("--variation", type=float, nargs="+", default=[0.10, 0.15])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--trials", type=int, help="training trials per player (default 30; populations 20)")
    ap.add_argument("--test", type=int, help="fresh strokes per known player (default 20; populations 8)")
    ap.add_argument("--unknown", type=int,
                    help="strokes of the seventh player (default 10); populations: of each unseen player (8)")
    ap.add_argument("--populations", type=int, metavar="N",
                    help="the population harness: N populations drawn inside Table 2's ranges (at least 20 for "
                         "the documented numbers)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the populations (default 0)")
    ap.add_argument("--players", type=int, nargs=2, metavar=("MIN", "MAX"), default=[4, 7],
                    help="known players per population, drawn in MIN..MAX (default 4 7; two more are unseen)")
    ap.add_argument("--oracles-only", action="store_true",
                    help="with --populations: draw the same populations but no strokes and print only the "
                         "oracles' flagged rates (how far any rule could tell the unseen players apart)")
    ap.add_argument("-o", "--output", metavar="FILE", help="write the full result (JSON)")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m puttstat.cli.evaluation``: see the module docstring.

    Parameters
    ----------
    argv : sequence of str, optional
        The command line (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code: 0, 2 for a user's error, 1 for an internal one.
    """
    args = build_parser().parse_args(argv)
    return run_cli(lambda: _evaluate(args), "puttstat evaluation")


def _evaluate(args: argparse.Namespace) -> int:
    from swarmfit.io import write_json_atomic

    from ..synth.evaluation import SUMMARY_KEYS, run
    from ..trials import FIT_EXECUTION

    if args.workers < 1:
        raise UserInputError(f"--workers: expected a positive integer, got {args.workers}")
    if args.oracles_only and args.populations is None:
        raise UserInputError("--oracles-only: needs --populations N")
    if args.populations is not None:
        return _separability(args) if args.oracles_only else _populations(args)
    res = run(args.variation, args.seeds, n_trials=_or(args.trials, 30), n_test=_or(args.test, 20),
              n_unknown=_or(args.unknown, 10), log=lambda m: print(m, file=sys.stderr, flush=True),
              execution=FIT_EXECUTION.replace(workers=args.workers))
    if args.output:
        write_json_atomic(args.output, res)
    for v, block in res["variations"].items():
        print(f"variation {v} ({len(args.seeds)} seeds): mean (se)")
        for name, m in block["summary"].items():
            cells = "  ".join(f"{k} {m[k]['mean']:.3f} ({m[k]['se'] if m[k]['se'] is None else round(m[k]['se'], 3)})"
                              for k in SUMMARY_KEYS if k in m)
            print(f"  {name:12s} {cells}")
    return 0


def _or(value: int | None, default: int) -> int:
    return default if value is None else value


def _check_sizes(args: argparse.Namespace) -> None:
    lo, hi = args.players
    if not 2 <= lo <= hi:
        raise UserInputError(f"--players: expected 2 <= MIN <= MAX, got {lo} {hi}")
    for flag, value in (("--populations", args.populations), ("--trials", args.trials), ("--test", args.test),
                        ("--unknown", args.unknown), ("--workers", args.workers)):
        if value is not None and value < 1:
            raise UserInputError(f"{flag}: expected a positive integer, got {value}")
    if args.trials is not None and args.trials < 4:
        raise UserInputError(f"--trials: expected at least 4 (the baselines' inner folds), got {args.trials}")


def _print_spread(label: str, d: dict, percent: bool) -> None:
    f = (lambda v: f"{100 * v:5.1f}%") if percent else (lambda v: f"{v:+.4f}")
    print(f"  {label:34s} min {f(d['min'])}  p10 {f(d['p10'])}  median {f(d['median'])}  p90 {f(d['p90'])}  "
          f"max {f(d['max'])}  mean {f(d['mean'])}")


def _populations(args: argparse.Namespace) -> int:
    """The population harness: run, write, print the distributions and the goals' shares."""
    from swarmfit.io import write_json_atomic

    from ..synth.evaluation import run_populations
    from ..trials import FIT_EXECUTION

    _check_sizes(args)
    if args.output:
        check_writable(args.output)
    res = run_populations(args.populations, seed=args.seed, execution=FIT_EXECUTION.replace(workers=args.workers),
                          players=tuple(args.players),
                          n_trials=_or(args.trials, 20), n_test=_or(args.test, 8),
                          n_unseen_strokes=_or(args.unknown, 8),
                          log=lambda m: print(m, file=sys.stderr, flush=True))
    if args.output:
        write_json_atomic(args.output, res)
    s, cfg = res["summary"], res["settings"]
    print(f"{s['n_populations']} populations (seed {args.seed}; {args.players[0]}-{args.players[1]} known players "
          f"x {cfg['n_trials']} trials, {cfg['n_test']} fresh strokes each; {cfg['n_unseen']} unseen players x "
          f"{cfg['n_unseen_strokes']} strokes; variation {cfg['variation_range'][0]:g}-{cfg['variation_range'][1]:g})")
    _print_spread("ours - best baseline, log loss", s["log_loss_vs_best_baseline"], False)
    _print_spread("ours - CV-picked baseline", s["log_loss_vs_cv_best_baseline"], False)
    _print_spread("CV-picked - best baseline (luck)", s["best_baseline_optimism"], False)
    _print_spread("stack - best baseline", s["stack_vs_best_baseline"], False)
    _print_spread("unseen flagged, chosen rule", s["unseen_flagged_rate"], True)
    _print_spread("false flags (fresh known), chosen", s["false_flag_rate"], True)
    _print_spread("unseen flagged, Mahalanobis rule", s["mahalanobis_flagged_rate"], True)
    _print_spread("unseen flagged, density oracle", s["oracle_density_power"], True)
    _print_spread("unseen flagged, LR oracle", s["oracle_lr_power"], True)
    _print_spread("unseen flagged, population oracle", s["oracle_population_power"], True)
    g = s["goal_share"]
    print(f"goals met: log loss <= best baseline + {cfg['log_loss_tie']:g} in {100 * g['log_loss']:.0f}% of "
          f"populations; accuracy >= best baseline's - 1 se in {100 * g['accuracy']:.0f}%; >= "
          f"{100 * cfg['flagged_goal']:.0f}% of unseen strokes flagged at <= {100 * cfg['false_flag_rate']:g}% "
          f"false flags in {100 * g['unseen']:.0f}%")
    print(f"the log-loss goal against the baseline evaluation.json calls best (the best cross-validated one): on "
          f"fresh strokes in {100 * g['log_loss_vs_cv_pick']:.0f}% of populations; in the study's own "
          f"cross-validation (evaluation.json) in {100 * g['log_loss_in_cv']:.0f}%")
    b = s["chosen_is_baseline"]
    print(f"causes: a baseline chosen in {b['n']} populations"
          + (f" (ours - best baseline there: mean {b['log_loss_vs_best_baseline']['mean']:+.4f})" if b["n"] else "")
          + f"; the stack within {cfg['log_loss_tie']:g} of the best baseline in {100 * s['stack_goal_share']:.0f}%; "
          f"unseen flagged >= {100 * cfg['flagged_goal']:.0f}% in {100 * g['unseen_flagged']:.0f}%, false flags <= "
          f"{100 * cfg['false_flag_rate']:g}% in {100 * g['false_flags']:.0f}%; separable (>= "
          f"{100 * cfg['flagged_goal']:.0f}% at {100 * cfg['false_flag_rate']:g}%) by the density oracle in "
          f"{100 * g['separable_density']:.0f}%, by the LR oracle in {100 * g['separable_lr']:.0f}%, by the population "
          f"oracle in {100 * g['separable_population']:.0f}%")
    print("chosen models: " + ", ".join(f"{k} {v}" for k, v in sorted(s["chosen_models"].items())) +
          "; chosen rules: " + ", ".join(f"{k} {v}" for k, v in sorted(s["chosen_rules"].items())))
    return 0


def _separability(args: argparse.Namespace) -> int:
    """``--oracles-only``: the oracles' flagged rates on the populations, and where each reaches the goal."""
    from swarmfit.io import write_json_atomic

    from ..synth.evaluation import run_separability
    from ..trials import FIT_EXECUTION

    _check_sizes(args)
    if args.output:
        check_writable(args.output)
    res = run_separability(args.populations, seed=args.seed, players=tuple(args.players),
                           execution=FIT_EXECUTION.replace(workers=args.workers))
    if args.output:
        write_json_atomic(args.output, res)
    cfg = res["settings"]
    print(f"{cfg['n_populations']} populations (seed {args.seed}; {args.players[0]}-{args.players[1]} known players, "
          f"{cfg['n_unseen']} unseen; no strokes drawn): unseen players' strokes flagged at "
          f"{100 * cfg['false_flag_rate']:g}% false flags by rules that know the known players (density), the "
          f"unseen ones too (LR), or the population they are drawn from (population)")
    labels = {"density": "unseen flagged, density oracle", "lr": "unseen flagged, LR oracle",
              "population": "unseen flagged, population oracle"}
    for name, block in res["summary"].items():
        _print_spread(labels[name], block["power"], True)
    print("separable (>= " + f"{100 * cfg['flagged_goal']:.0f}% flagged): " + "; ".join(
        f"{name} oracle in {100 * block['separable_share']:.0f}% of populations"
        for name, block in res["summary"].items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
