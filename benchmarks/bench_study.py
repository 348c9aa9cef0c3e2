"""Player-study benchmark: a 180-trial study with posteriors, and one attribution query.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_study.py            # full: 6 players x 30 trials
    python benchmarks/bench_study.py --quick    # smoke run: 6 x 5 trials

Every number is measured in this run:

(a) **Study**: wall time of :func:`puttstat.study.run_study` on a synthetic study of
    6 x 30 strokes (10 % trial-to-trial variation; every trial fitted with its posterior,
    2 worker processes; outliers, signatures, training, cross-validated evaluation with
    the scikit-learn baselines, figures). Goal: <= 300 s on this 2-core machine. The
    anchor is the serial sum of the per-trial fit times reported by the workers (so the
    ratio shows what the process pool buys).
(b) **Attribution query**: wall time of ``puttstat attribute CLOUD --model MODEL_DIR
    --json`` as a subprocess, start-up included, best of ``--repeats``. Goal: <= 1 s.
    Anchor: ``python -c "import numpy"`` in the same run (the floor for any numpy tool).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GOAL_STUDY_S = 300.0
GOAL_QUERY_S = 1.0


def _wall(cmd: list[str], repeats: int) -> tuple[float, subprocess.CompletedProcess]:
    best, last = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        last = subprocess.run(cmd, capture_output=True, text=True)
        best = min(best, time.perf_counter() - t0)
    return best, last


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 x 5 trials")
    ap.add_argument("--trials", type=int, default=None, help="trials per player (default 30)")
    ap.add_argument("--repeats", type=int, default=5, help="query repetitions (best is kept)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    n_trials = args.trials or (5 if args.quick else 30)

    from puttstat.study import run_study
    from puttstat.synth.study import synth_test_strokes, write_synth_study
    from puttstat.trials import FIT_EXECUTION
    from swarmfit.rng import child_seed

    missed = 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        data = tmp / "study"
        write_synth_study(data, n_trials=n_trials, variation=0.10, seed=args.seed)
        t0 = time.perf_counter()
        res = run_study(data, tmp / "model", seed=args.seed, posterior=True,
                        execution=FIT_EXECUTION.replace(workers=2))
        wall = time.perf_counter() - t0
        serial = sum(r.time_s for r in res.fits)
        n = len(res.fits)
        print(f"(a) study: {n} trials (6 x {n_trials}), posteriors, 2 workers")
        print(f"    wall {wall:.1f} s  (fits {res.timings['fit_s']:.1f} s, train + evaluate "
              f"{res.timings['train_evaluate_s']:.1f} s); serial fit time (anchor) {serial:.1f} s; "
              f"ratio wall / anchor {wall / max(serial, 1e-9):.2f}")
        print(f"    per trial: {1000 * serial / max(n, 1):.0f} ms fit + posterior")
        ok_a = wall <= GOAL_STUDY_S * n / 180 if n_trials != 30 else wall <= GOAL_STUDY_S
        print(f"    goal <= {GOAL_STUDY_S:.0f} s for 180 trials: {'met' if ok_a else 'MISSED'}")
        missed += not ok_a

        query = synth_test_strokes(tmp / "query", players=["P1"], n_per_player=1,
                                   seed=child_seed(args.seed, "query stroke"))
        cloud = query[0][0]
        exe = Path(sys.executable).with_name("puttstat")
        cmd = [str(exe)] if exe.exists() else [sys.executable, "-c", "import sys; from puttstat.cli import main; "
                                                                     "sys.exit(main())"]
        t_query, proc = _wall(cmd + ["attribute", str(cloud), "--model", str(tmp / "model"), "--json"],
                              args.repeats)
        if proc.returncode != 0:
            print(f"(b) attribution query FAILED: {proc.stderr.strip()}")
            return 1
        rec = json.loads(proc.stdout.splitlines()[0])
        t_numpy, _ = _wall([sys.executable, "-c", "import numpy"], args.repeats)
        print(f"(b) attribution query (subprocess, start-up included), best of {args.repeats}: "
              f"{t_query:.3f} s; anchor `python -c 'import numpy'` {t_numpy:.3f} s; "
              f"ratio {t_query / t_numpy:.1f}")
        print(f"    answer: {rec['player']} p = {rec['probabilities'][rec['player']]:.2f}, unknown {rec['unknown']}")
        ok_b = t_query <= GOAL_QUERY_S
        print(f"    goal <= {GOAL_QUERY_S:.1f} s: {'met' if ok_b else 'MISSED'}")
        missed += not ok_b
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
