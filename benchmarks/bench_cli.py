"""Start-up benchmark: the wall time of ``--help`` and ``--version`` of the three commands.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_cli.py            # full: median of 7 runs each
    python benchmarks/bench_cli.py --quick    # smoke run (3 runs each, goal not enforced)

Every number is measured in this run: each command is a fresh subprocess of this Python
(``python -m swarmfit --help`` and so on, the code of this checkout first on ``PYTHONPATH``),
and ``python -c pass`` is timed the same way, interleaved with them, so that the ratio says how
much the command costs above a bare interpreter on this machine at this moment; ``cpu_s`` is
the median processor time of the subprocess (user + system), which other work on a shared
machine disturbs less than the wall time. Scripts that call a command per file pay this time
per call.

Goal (issue 19): every median at most 0.3 s (exit 1 if one is missed) with the bytecode
compiled once and reused, as for any installed package (here in a temporary
``PYTHONPYCACHEPREFIX``, so nothing is written into the checkout). Where the environment sets
``PYTHONDONTWRITEBYTECODE=1`` every start compiles every module again; a second table shows
those times. The commands import
what a command needs only when it runs (``tests/swarmfit/test_startup.py`` checks that these
six import no numpy, pandas, scipy or matplotlib).
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOAL_S = 0.3
TOOLS = ("swarmfit", "puttstat", "microcal")
BASELINE = ("python -c pass", ["-c", "pass"])


def commands() -> list[tuple[str, list[str]]]:
    """The timed command lines: (label, arguments after the interpreter), baseline first."""
    timed = [(f"{tool} {flag}", ["-m", tool, flag]) for tool in TOOLS for flag in ("--help", "--version")]
    return [BASELINE, *timed]


def environment(pycache: str | None) -> dict[str, str]:
    """This checkout first on ``PYTHONPATH``, one BLAS thread (as every benchmark); with
    ``pycache`` (a folder) the bytecode is written there and reused, as an installed package's
    is, else the environment's own setting stands (``PYTHONDONTWRITEBYTECODE=1`` compiles every
    module at every start)."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    if pycache is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = pycache  # never into the checkout
    return env


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(args: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds one subprocess takes, start to exit; a failing command stops the
    benchmark."""
    t0, c0 = time.perf_counter(), _children_cpu()
    done = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True)
    seconds, cpu = time.perf_counter() - t0, _children_cpu() - c0
    if done.returncode != 0 or (args != BASELINE[1] and not done.stdout.strip()):
        raise RuntimeError(f"{' '.join(args)}: exit code {done.returncode}: {done.stderr.strip()[-300:]}")
    return seconds, cpu


def measure(runs: int, env: dict[str, str]) -> dict[str, list[tuple[float, float]]]:
    """Every command ``runs`` times, in rounds (one run of each per round, after a warm-up round
    that reads the files from disk and writes the bytecode), by label."""
    times: dict[str, list[tuple[float, float]]] = {label: [] for label, _ in commands()}
    for round_ in range(runs + 1):
        for label, args in commands():
            seconds = run_once(args, env)
            if round_:
                times[label].append(seconds)
    return times


def table(times: dict[str, list[tuple[float, float]]]) -> tuple[list[str], list[str]]:
    """The printed lines and the labels whose median wall time misses the goal."""
    base = statistics.median(wall for wall, _ in times[BASELINE[0]])
    lines = [f"{'command':<20}{'median_s':>10}{'min_s':>8}{'max_s':>8}{'x pass':>8}{'cpu_s':>8}  goal <= {GOAL_S} s"]
    missed = []
    for label, runs in times.items():
        walls = [wall for wall, _ in runs]
        median, cpu = statistics.median(walls), statistics.median(c for _, c in runs)
        ok = label == BASELINE[0] or median <= GOAL_S
        if not ok:
            missed.append(label)
        verdict = "" if label == BASELINE[0] else ("ok" if ok else "MISSED")
        lines.append(f"{label:<20}{median:>10.3f}{min(walls):>8.3f}{max(walls):>8.3f}{median / base:>8.2f}"
                     f"{cpu:>8.3f}  {verdict}")
    return lines, missed


def bytecode_setting() -> str:
    """What this environment does with bytecode, for the second table's title."""
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        return "as this environment sets it (PYTHONDONTWRITEBYTECODE=1: every module compiled at every start)"
    return "as this environment sets it (bytecode written beside the sources)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 3 runs each, goal not enforced")
    ap.add_argument("--runs", type=int, default=None, help="runs of each command (default 7)")
    args = ap.parse_args(argv)
    runs = args.runs or (3 if args.quick else 7)
    print(f"bench_cli: {runs} runs of each command, each a fresh subprocess of {sys.executable}")
    with tempfile.TemporaryDirectory(prefix="bench-cli-pycache-") as pycache:
        lines, missed = table(measure(runs, environment(pycache)))
    print("bytecode compiled once and reused (an installed package; the goal applies here):")
    print("\n".join(lines))
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print(f"bytecode {bytecode_setting()}:")
        print("\n".join(table(measure(runs, environment(None)))[0]))
    if missed and not args.quick:
        print(f"bench_cli: goal missed (median above {GOAL_S} s): {', '.join(missed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
