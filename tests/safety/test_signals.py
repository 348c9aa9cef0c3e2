"""SIGTERM and SIGHUP behave as Ctrl-C (issue 24, item 5), through the real programs as subprocesses.

``timeout`` and ``kill PID`` signal the main process only; batch schedulers (``kill -TERM -PGID``)
and a closed terminal (SIGHUP) signal the whole process group: each subprocess starts in a new
session, so its group can be signalled without touching pytest. Each case stops long work part-way
(once a few units are saved) and checks: exit code 128 + the signal, exactly one line on stderr
saying how many units are saved and that the same command resumes (no traceback from the main
process, its worker processes, the pool's threads or Dask's nanny; no BrokenPipeError, no
resource_tracker warning), only complete units in the folder and no final output, the input files
byte-identical; then the same command completes with the output of an uninterrupted run.
The executors are spread over the programs rather than crossed with them, each with the signal
sent to the whole group (the harder case: the workers get it too): puttstat study on worker
processes (SIGTERM), swarmfit bench run on a Dask LocalCluster (SIGTERM), a microcal ``--runs``
command in the main process (SIGHUP); and SIGTERM to the main process only (``timeout``) outside
long work (the study's evaluation): one line, exit 143. The runner's own kill-and-resume tests
(tests/swarmfit/test_runner.py) send SIGTERM to the main process only on each executor.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from _interrupted_runs import STUDY_OUTPUTS, finished_units, same_study, untimed
from _safety import run_main, snapshot

from microcal.synth.points import registration_case
from puttstat.cli import main as puttstat_main
from puttstat.synth.study import write_synth_study
from swarmfit.csvio import write_columns

REPO = Path(__file__).resolve().parents[2]
RESUME = "run the same command again to resume"


# ------------------------------------------------------------------- helpers
def _start(prog: str, argv: list, cwd: Path) -> subprocess.Popen:
    """``python -m PROG ARGV`` in a new session (its own process group), output piped."""
    env = dict(os.environ, PYTHONPATH=str(REPO), OPENBLAS_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-m", prog, *map(str, argv)], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


def _wait_for_units(folder: Path, n: int, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + 180
    while len(finished_units(folder)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no unit saved"
        time.sleep(0.01)


def _stop(proc: subprocess.Popen, sig: int, to_group: bool) -> tuple[str, str]:
    (os.killpg if to_group else os.kill)(proc.pid, sig)
    try:
        return proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:           # a hang is a failure, not a stray process
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"still running 120 s after the signal:\n{err}")


def _assert_interrupted(proc, err: str, prog: str, sig: int, folder: Path, total: int) -> dict:
    """Exit 128 + sig, one line naming the saved units; only complete units left. Returns them."""
    saved = finished_units(folder)
    assert proc.returncode == 128 + sig, err
    assert err == f"{prog}: interrupted: {len(saved)} of {total} units saved in {folder}; {RESUME}\n"
    assert 1 <= len(saved) < total
    assert not [p.name for p in (folder / "units").iterdir() if p.name.startswith(".")]   # no half-written unit
    return saved


def _rerun(prog: str, argv: list, cwd: Path, saved: dict, folder: Path) -> subprocess.CompletedProcess:
    """The same command again: it completes, and the units saved before are not recomputed."""
    env = dict(os.environ, PYTHONPATH=str(REPO), OPENBLAS_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-m", prog, *map(str, argv)], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = finished_units(folder)
    assert {k: after[k] for k in saved} == saved
    return done


def _assert_resumed(err: str, prog: str, what: str) -> None:
    """The rerun's only line on stderr: ``PROG: [note: ]resuming: WHAT``."""
    assert err in (f"{prog}: resuming: {what}\n", f"{prog}: note: resuming: {what}\n"), err


# ------------------------------------------------------- puttstat study, processes
STUDY = ["--no-posterior", "--no-figures", "--seed", "5"]


@pytest.fixture(scope="module")
def study_data(tmp_path_factory) -> Path:
    """A tiny study: 2 players x 10 trials (20 trial fits of about 0.06 s each)."""
    root = tmp_path_factory.mktemp("signals-study")
    return write_synth_study(root / "study", n_trials=10, variation=0.10, seed=12, players=["P1", "P5"])


@pytest.fixture(scope="module")
def study_ref(study_data, tmp_path_factory) -> Path:
    """The study's uninterrupted model (in this process)."""
    ref = tmp_path_factory.mktemp("signals-ref") / "ref"
    assert puttstat_main(["study", str(study_data), "-o", str(ref), *STUDY, "--workers", "1", "--quiet"]) == 0
    return ref


@pytest.mark.slow
def test_study_on_worker_processes_sigterm_to_the_group_resumes_to_the_same_model(study_data, study_ref, tmp_path):
    data = study_data
    kept = snapshot(data)
    out = tmp_path / "model"
    argv = ["study", data, "-o", out, *STUDY, "--executor", "processes", "--workers", "2"]
    proc = _start("puttstat", argv, tmp_path)
    _wait_for_units(out, 3, proc)
    _, err = _stop(proc, signal.SIGTERM, to_group=True)          # a batch scheduler
    saved = _assert_interrupted(proc, err, "puttstat", signal.SIGTERM, out, 20)
    assert not (out / "fits.csv").exists()
    assert snapshot(data) == kept
    done = _rerun("puttstat", argv, tmp_path, saved, out)
    _assert_resumed(done.stderr, "puttstat study", f"{len(saved)} of 20 trial fits already saved in {out}")
    same_study(out, study_ref)
    assert snapshot(data) == kept


def test_sigterm_outside_long_work_is_one_line_exit_143_and_writes_nothing(study_data, tmp_path):
    """Once every trial is fitted the study evaluates its model (seconds): a SIGTERM there is
    'terminated by SIGTERM', not a traceback, and no model file is written."""
    data = study_data
    kept = snapshot(data)
    out = tmp_path / "model"
    proc = _start("puttstat", ["study", data, "-o", out, *STUDY, "--workers", "1"], tmp_path)
    _wait_for_units(out, 20, proc)
    time.sleep(0.3)                  # out of the runner (microseconds after the last unit), into the evaluation
    _, err = _stop(proc, signal.SIGTERM, to_group=False)
    assert (proc.returncode, err) == (143, "puttstat: terminated by SIGTERM\n")
    assert not [n for n in STUDY_OUTPUTS if (out / n).exists()] and len(finished_units(out)) == 20
    assert snapshot(data) == kept


# ------------------------------------------------------ swarmfit bench run, Dask
BENCH = ["--methods", "pso", "--problems", "rastrigin-10", "--runs", "12", "--max-evals", "25000"]


def _runs_table(folder: Path) -> pd.DataFrame:
    return pd.read_csv(folder / "runs.csv").drop(columns=["time_s"])


@pytest.mark.slow
def test_bench_on_a_dask_cluster_sigterm_to_the_group_resumes_to_the_same_table(tmp_path, capsys):
    """The group holds the LocalCluster's worker processes too: they leave the signal to the main
    process, which cancels the pending runs and closes the cluster (no nanny or worker traceback)."""
    ref = tmp_path / "ref"
    assert run_main("swarmfit", ["bench", "run", "-o", ref, *BENCH, "--quiet"], capsys)[0] == 0
    out = tmp_path / "o"
    argv = ["bench", "run", "-o", out, *BENCH, "--executor", "dask", "--workers", "2"]
    proc = _start("swarmfit", argv, tmp_path)
    _wait_for_units(out, 3, proc)
    _, err = _stop(proc, signal.SIGTERM, to_group=True)         # a batch scheduler
    saved = _assert_interrupted(proc, err, "swarmfit", signal.SIGTERM, out, 12)
    assert not (out / "runs.csv").exists()
    done = _rerun("swarmfit", argv, tmp_path, saved, out)
    _assert_resumed(done.stderr, "swarmfit bench run", f"{len(saved)} of 12 runs already saved in {out}")
    pd.testing.assert_frame_equal(_runs_table(out), _runs_table(ref))


# ------------------------------------------- microcal register-points --runs, serial
@pytest.mark.slow
def test_microcal_runs_in_the_main_process_sighup_to_the_group_resume_to_the_same_result(tmp_path, capsys):
    data = tmp_path / "in"
    data.mkdir()
    clouds = registration_case(n=40, n_extra=10, seed=11)
    write_columns(data / "a.csv", ["x", "y"], clouds.a)
    write_columns(data / "b.csv", ["x", "y"], clouds.b)
    kept = snapshot(data)
    base = ["register-points", data / "a.csv", data / "b.csv", "--method", "pso", "--max-iter", "80", "--runs",
            "6", "--seed", "9", "--json"]
    code, uninterrupted, err = run_main("microcal", base, capsys)
    assert code == 0, err
    save = tmp_path / "res"
    folder = save / "register-points.runs"
    argv = [*base, "--save", save]
    proc = _start("microcal", argv, tmp_path)
    _wait_for_units(folder, 2, proc)
    out, err = _stop(proc, signal.SIGHUP, to_group=True)          # the terminal closed
    saved = _assert_interrupted(proc, err, "microcal", signal.SIGHUP, folder, 6)
    assert out == "" and not (save / "register-points").exists()   # no result for half a run
    assert snapshot(data) == kept
    done = _rerun("microcal", argv, tmp_path, saved, folder)
    _assert_resumed(done.stderr, "microcal register-points", f"{len(saved)} of 6 runs already saved in {folder}")
    assert untimed(json.loads(done.stdout)) == untimed(json.loads(uninterrupted))
    assert snapshot(data) == kept
