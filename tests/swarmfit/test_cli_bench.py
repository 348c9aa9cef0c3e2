"""``swarmfit bench run``: repeated runs through the shared runner (executors, resume from the
output folder, refusal of other arguments unless --force, Ctrl-C, progress bar on a terminal)."""
import fcntl
import io
import os
import pty
import signal
import struct
import subprocess
import sys
import termios
import time

import pandas as pd
import pytest

from swarmfit.cli import main

ARGS = ["--methods", "pso", "random", "--problems", "rastrigin-4", "sphere-3", "--runs", "3", "--max-evals", "800"]


def _runs(folder) -> pd.DataFrame:
    return pd.read_csv(folder / "runs.csv").drop(columns=["time_s"])


def _units(folder):
    return {p.name: p.stat().st_mtime_ns for p in (folder / "units").glob("*.pkl")}


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "out"
    assert main(["bench", "run", "-o", str(out), *ARGS, "--quiet"]) == 0
    return out


def test_writes_runs_summary_and_one_unit_per_run(serial_run):
    runs = pd.read_csv(serial_run / "runs.csv")
    assert len(runs) == 12 and set(runs["method"]) == {"pso", "random"} and (runs["nfev"] == 800).all()
    assert sorted(_units(serial_run)) == sorted(f"{m}.{p}.run{r:04d}.pkl" for m in ("pso", "random")
                                               for p in ("rastrigin-4", "sphere-3") for r in range(3))
    summary = pd.read_csv(serial_run / "summary.csv")
    assert summary[["method", "problem"]].values.tolist() == [["pso", "rastrigin-4"], ["pso", "sphere-3"],
                                                              ["random", "rastrigin-4"], ["random", "sphere-3"]]


@pytest.mark.parametrize("executor", ["processes", "dask"])
def test_every_executor_gives_the_serial_table(tmp_path, serial_run, executor, dask_scheduler, capsys):
    extra = ["--scheduler", dask_scheduler] if executor == "dask" else ["--executor", "processes", "--workers", "2"]
    assert main(["bench", "run", "-o", str(tmp_path / "o"), *ARGS, *extra, "--quiet"]) == 0
    pd.testing.assert_frame_equal(_runs(tmp_path / "o"), _runs(serial_run))


def test_rerun_same_arguments_loads_everything_and_rewrites_the_same_files(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["bench", "run", "-o", str(out), *ARGS]) == 0
    first, units = (out / "runs.csv").read_bytes(), _units(out)
    capsys.readouterr()
    assert main(["bench", "run", "-o", str(out), *ARGS, "--executor", "processes"]) == 0
    assert capsys.readouterr().err == f"swarmfit bench run: resuming: 12 of 12 runs already saved in {out}\n"
    assert (out / "runs.csv").read_bytes() == first and _units(out) == units   # nothing recomputed


def test_other_arguments_refused_in_one_line_unless_force(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["bench", "run", "-o", str(out), *ARGS, "--quiet"]) == 0
    before = (out / "runs.csv").read_bytes()
    capsys.readouterr()
    assert main(["bench", "run", "-o", str(out), *ARGS, "--seed", "1"]) == 2
    err = capsys.readouterr().err
    assert err == (f"swarmfit: error: {out}: holds 12 saved unit(s) of another run (seed: 0 in the folder, 1 now); "
                   f"rerun with --force to discard them and start over, or choose another folder\n")
    assert (out / "runs.csv").read_bytes() == before
    assert main(["bench", "run", "-o", str(out), *ARGS, "--seed", "1", "--force", "--quiet"]) == 0
    assert (out / "runs.csv").read_bytes() != before


def test_bad_arguments_exit_2_and_leave_no_folder(tmp_path, capsys):
    for bad, message in ((["--methods", "nope"], "unknown method 'nope'"),
                         (["--problems", "rastrigin"], "expected NAME-DIM"),
                         (["--problems", "nosuch-3"], "unknown function 'nosuch'"),
                         (["--scheduler", "localhost:8786"], "expected an address like tcp://host:8786")):
        argv = ["bench", "run", "-o", str(tmp_path / "o"), *ARGS, *bad]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("swarmfit: error: ") and message in err and err.count("\n") == 1
        assert not (tmp_path / "o").exists()


SLOW = ["--methods", "pso", "--problems", "rastrigin-10", "--runs", "16", "--max-evals", "25000"]


def test_ctrl_c_part_way_then_rerun_ends_with_the_uninterrupted_table(tmp_path):
    ref = tmp_path / "ref"
    assert main(["bench", "run", "-o", str(ref), *SLOW, "--quiet"]) == 0
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "swarmfit", "bench", "run", "-o", str(out), *SLOW, "--executor", "processes",
           "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.monotonic()
    while len(list((out / "units").glob("*.pkl"))) < 3:
        assert proc.poll() is None and time.monotonic() - t0 < 120
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    saved = _units(out)
    assert proc.returncode == 130 and 3 <= len(saved) < 16 and not (out / "runs.csv").exists()
    assert err == (f"swarmfit: interrupted: {len(saved)} of 16 units saved in {out}; run the same command again "
                   f"to resume\n")
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stderr == f"swarmfit bench run: resuming: {len(saved)} of 16 runs already saved in {out}\n"
    assert {k: v for k, v in _units(out).items() if k in saved} == saved          # the saved ones untouched
    pd.testing.assert_frame_equal(_runs(out), _runs(ref))


def _stderr_on_a_terminal(argv):
    """Run the command with stderr on a pseudo-terminal; what it drew there."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))   # 24 x 100, like a terminal
    proc = subprocess.Popen([sys.executable, "-m", "swarmfit", *argv], stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    seen = io.BytesIO()
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:          # the terminal closed with the process
            break
        if not chunk:
            break
        seen.write(chunk)
    proc.wait(timeout=60)
    os.close(master)
    assert proc.returncode == 0
    return seen.getvalue().decode(errors="replace")


def test_progress_bar_on_a_terminal_only_and_never_with_quiet(tmp_path):
    bar = _stderr_on_a_terminal(["bench", "run", "-o", str(tmp_path / "a"), *ARGS])
    assert "runs:" in bar and "/12 [" in bar
    assert _stderr_on_a_terminal(["bench", "run", "-o", str(tmp_path / "b"), *ARGS, "--quiet"]) == ""
    piped = subprocess.run([sys.executable, "-m", "swarmfit", "bench", "run", "-o", str(tmp_path / "c"), *ARGS],
                           capture_output=True, text=True, timeout=60)
    assert piped.returncode == 0 and piped.stderr == ""


RASTRIGIN = ["--methods", "random", "pso", "--trials", "3", "--slow-trials", "1", "--iterations", "4", "--particles",
             "25", "--max-evals", "300", "--dim", "3", "--executor", "serial"]


def test_bench_rastrigin_resumes_from_its_saved_runs_and_refuses_other_settings(tmp_path, capsys):
    out = tmp_path / "b"
    assert main(["bench", "rastrigin", "-o", str(out), *RASTRIGIN, "--quiet"]) == 0
    first, units = (out / "rastrigin_runs.csv").read_bytes(), _units(out / "rastrigin.runs")
    assert len(units) == 6
    capsys.readouterr()
    assert main(["bench", "rastrigin", "-o", str(out), *RASTRIGIN]) == 0
    assert capsys.readouterr().err == f"swarmfit bench rastrigin: resuming: 6 runs already saved in {out}/rastrigin.runs\n"
    assert (out / "rastrigin_runs.csv").read_bytes() == first and _units(out / "rastrigin.runs") == units
    assert main(["bench", "rastrigin", "-o", str(out), *RASTRIGIN, "--seed", "4"]) == 2
    assert "(seed: 0 in the folder, 4 now)" in capsys.readouterr().err
