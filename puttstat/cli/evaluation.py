"""``python -m puttstat.cli.evaluation``: the attribution model against plain baselines on fresh
synthetic strokes (:mod:`puttstat.synth.evaluation`), means and standard errors over seeds.

A script rather than a ``puttstat`` command (it measures the model, it analyses no data of yours)::

    python -m puttstat.cli.evaluation --variation 0.10 0.15 --seeds 0 1 2 3 4 -o OUT.json

Errors follow every command line's convention (:func:`swarmfit.cli.run.run_cli`): a user's mistake
is one line ``puttstat evaluation: error: ...`` and exit code 2.
"""
from __future__ import annotations

import argparse
import sys
from typing import Sequence

from swarmfit.cli.run import run_cli

__all__ = ["build_parser", "main"]

PROG = "python -m puttstat.cli.evaluation"


def build_parser() -> argparse.ArgumentParser:
    """The script's parser.

    Returns
    -------
    argparse.ArgumentParser
        Options ``--variation``, ``--seeds``, ``--workers``, ``--trials``, ``--test``, ``--unknown``, ``-o``.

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
    ap.add_argument("--trials", type=int, default=30, help="training trials per player (default 30)")
    ap.add_argument("--test", type=int, default=20, help="fresh strokes per known player (default 20)")
    ap.add_argument("--unknown", type=int, default=10, help="strokes of the seventh player (default 10)")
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
    from swarmfit.errors import UserInputError
    from swarmfit.io import write_json_atomic

    from ..synth.evaluation import SUMMARY_KEYS, run
    from ..trials import FIT_EXECUTION

    if args.workers < 1:
        raise UserInputError(f"--workers: expected a positive integer, got {args.workers}")
    res = run(args.variation, args.seeds, n_trials=args.trials, n_test=args.test, n_unknown=args.unknown,
              log=lambda m: print(m, file=sys.stderr, flush=True),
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


if __name__ == "__main__":
    raise SystemExit(main())
