"""No progress text on a non-terminal (issue 23 item 7): every benchmark and command that shows
progress on a terminal, run with stderr redirected to a file (small sizes), writes no ``\\r``
updates and at most one stderr line per finished step.

Each entry point runs as a subprocess whose stderr is a real file (not a pipe, not pytest's
capture), as in ``python benchmarks/bench_rastrigin.py 2> log``.
"""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"


def _cli(program: str) -> list[str]:
    return [sys.executable, "-c", f"import sys; from {program}.cli import main; sys.exit(main())"]


def _run(argv: list[str], tmp_path: Path) -> tuple[int, str]:
    """Run ``argv`` in ``tmp_path`` with stderr redirected to a file; (exit code, that file's text)."""
    log = tmp_path / "stderr.txt"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(BENCH)]), "OPENBLAS_NUM_THREADS": "1"}
    with open(log, "w") as err:
        proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=err, cwd=tmp_path, env=env, timeout=300)
    return proc.returncode, log.read_text()


def _check(text: str, max_lines: int) -> None:
    assert "\r" not in text, f"carriage-return updates on a non-terminal: {text[:200]!r}"
    lines = text.splitlines()
    assert len(lines) <= max_lines, f"{len(lines)} stderr lines (at most {max_lines}): {lines[:5]}"


def test_bench_rastrigin_writes_one_progress_line_into_a_log(tmp_path):
    """Before the fix it wrote ``1/4 runs\\r2/4 runs\\r...`` into the log."""
    argv = [sys.executable, str(BENCH / "bench_rastrigin.py"), "--quick", "--methods", "pso", "random",
            "--trials", "2", "--slow-trials", "1", "--anchor-trials", "1", "--executor", "serial",
            "-o", str(tmp_path / "out")]
    code, text = _run(argv, tmp_path)
    assert code == 0, text
    _check(text, max_lines=1)
    assert re.fullmatch(r"  (\d+)/\1 runs\n", text), text     # the one line: the study step finished


def test_swarmfit_bench_rastrigin_writes_no_bar_into_a_log(tmp_path):
    argv = _cli("swarmfit") + ["bench", "rastrigin", "-o", str(tmp_path / "out"), "--methods", "random", "pso",
                               "--trials", "2", "--slow-trials", "1", "--iterations", "4", "--particles", "25",
                               "--max-evals", "200", "--dim", "3", "--executor", "serial"]
    code, text = _run(argv, tmp_path)
    assert code == 0, text
    _check(text, max_lines=0)


@pytest.mark.parametrize("executor", ["serial", "processes"])
def test_microcal_runs_write_no_bar_into_a_log(tmp_path, executor):
    from microcal.synth.colour import colour_chart, patch_frame

    chart = colour_chart(seed=3, glare=1)
    patch_frame(chart.measured).to_csv(tmp_path / "measured.csv", index=False)
    patch_frame(chart.reference).to_csv(tmp_path / "reference.csv", index=False)
    argv = _cli("microcal") + ["colour", "measured.csv", "reference.csv", "--method", "pso", "--runs", "3",
                               "--seed", "2", "--executor", executor, "--workers", "2"]
    code, text = _run(argv, tmp_path)
    assert code == 0, text
    _check(text, max_lines=0)


def test_puttstat_study_writes_no_bar_into_a_log(tmp_path):
    from puttstat.synth.study import write_synth_study

    write_synth_study(tmp_path / "study", n_trials=4, variation=0.10, seed=11)
    argv = _cli("puttstat") + ["study", "study", "-o", "model", "--seed", "3", "--executor", "serial",
                               "--no-posterior", "--no-figures"]
    code, text = _run(argv, tmp_path)
    assert code == 0, text
    _check(text, max_lines=0)
