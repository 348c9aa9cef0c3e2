"""microcal ``--runs N`` on the shared runner (microcal/cli/runs.py; issue 15, long work and scale-out):
the same results on every executor (serial, processes, a Dask cluster), an interrupted run
resumed to the same results, a rerun with other arguments refused unless ``--force``."""
from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _interrupted_runs import untimed
from _report_results import make_inputs

from microcal.cli import main
from microcal.cli.runs import RunOptions, checkpoint_dir
from microcal.results import load_results
from swarmfit.io import JSON_SCHEMA_VERSION
from swarmfit.rng import spawn_seeds
from swarmfit.runner import Checkpoint


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("mcruns")
    make_inputs(d)
    return d


def _commands(d: Path) -> dict[str, list[str]]:
    f = lambda name: str(d / name)  # noqa: E731
    return {
        "colour": ["colour", f("measured.csv"), f("reference.csv"), "--outliers", "1", "--method", "pso",
                   "--runs", "3", "--seed", "2"],
        "register-points": ["register-points", f("a.csv"), f("b.csv"), "--method", "pso", "--max-iter", "60",
                            "--runs", "3", "--seed", "4"],
        "focus-fit": ["focus-fit", f("cal.csv"), "--order", "3", "--method", "nlopt:LN_BOBYQA", "--runs", "3",
                      "--step", "0.1", "-o", f("cal.json")],
        "match": ["match", f("template.png"), f("image.png"), "--method", "pso", "--runs", "3", "--max-iter", "300",
                  "--seed", "1"],
        "distortion": ["distortion", "--points", f("det.csv"), "--reference", f("ref.csv"), "--size", "1920x1080", "--runs", "3",
                       "--seed", "3", "-o", f("model.json")],
    }


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _json(argv: list[str]) -> dict:
    code, out, err = _run([*argv, "--json"])
    assert code == 0, err
    return json.loads(out)


@pytest.mark.parametrize("task", ["colour", "register-points", "focus-fit", "match", "distortion"])
def test_serial_and_dask_cluster_give_the_same_runs(inputs, dask_scheduler, task):
    argv = _commands(inputs)[task]
    serial = _json(argv)
    dask = _json([*argv, "--scheduler", dask_scheduler])
    assert len(serial["runs"]) == 3 and len({json.dumps(untimed(r)) for r in serial["runs"]}) > 1 \
        or task == "focus-fit"                             # different seeds, different runs
    assert untimed(dask) == untimed(serial)


@pytest.mark.parametrize("task", ["colour", "match"])
def test_worker_processes_give_the_same_runs(inputs, task):
    argv = _commands(inputs)[task]
    assert untimed(_json([*argv, "--executor", "processes", "--workers", "2"])) == untimed(_json(argv))


def test_run_seeds_are_those_of_swarmfit_repeat(inputs):
    out = _json(_commands(inputs)["register-points"])
    assert [r["seed"] for r in out["runs"]] == spawn_seeds(spawn_seeds(4, 1)[0], 3)   # as swarmfit.repeat


def test_saved_runs_resume_and_other_arguments_are_refused(inputs, tmp_path):
    argv = [*_commands(inputs)["colour"], "--save", str(tmp_path / "res")]
    first = _json(argv)
    folder = checkpoint_dir(tmp_path / "res", "colour")
    assert len(list((folder / "units").glob("*.pkl"))) == 3
    assert list(load_results(tmp_path / "res")) == ["colour"]          # the report skips the checkpoint
    code, out, err = _run([*argv, "--json"])                           # everything saved: nothing recomputed
    assert code == 0 and "resuming: 3 of 3 runs" in err and json.loads(out) == first
    before = sorted((p.name, p.stat().st_mtime_ns) for p in folder.rglob("*"))
    other = [a if a != "2" else "5" for a in argv]                     # --seed 5
    code, out, err = _run(other)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert str(folder) in err and "seed" in err and "--force" in err
    assert sorted((p.name, p.stat().st_mtime_ns) for p in folder.rglob("*")) == before
    forced = _json([*other, "--force"])
    assert untimed(forced) == untimed(_json(other[:-2]))            # seed 5 without --save
    assert forced["ccm"] != first["ccm"]


def test_changed_input_file_is_another_run(inputs, tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for name in ("a.csv", "b.csv"):
        (d / name).write_bytes((inputs / name).read_bytes())
    argv = [*_commands(d)["register-points"], "--save", str(tmp_path / "res")]
    _json(argv)
    (d / "b.csv").write_text((d / "b.csv").read_text() + "1.0,2.0\n")
    code, _, err = _run(argv)
    assert code == 2 and "inputs" in err and "--force" in err


def test_quiet_run_prints_nothing_on_stderr(inputs, tmp_path):
    argv = [*_commands(inputs)["match"], "--save", str(tmp_path / "res"), "--quiet"]
    assert _run(argv)[0] == 0
    code, out, err = _run([*argv, "--json"])
    assert code == 0 and err == "" and len(json.loads(out)["runs"]) == 3


def test_a_swarm_worse_than_the_exact_search_is_said_once_for_all_runs(inputs):
    code, out, err = _run([*_commands(inputs)["match"], "--json"])
    notes = [line for line in err.splitlines() if "worse than the exact search" in line]
    assert code == 0 and len(json.loads(out)["runs"]) == 3
    assert len(notes) == 1 and notes[0].startswith("microcal match: note: ")   # these inputs fool the swarm


def test_a_failed_command_leaves_no_checkpoint_behind(tmp_path):
    folder = tmp_path / "res" / "colour.runs"
    (tmp_path / "res").mkdir()
    runner = RunOptions(checkpoint=Checkpoint(folder, {"seed": 1}), made=[tmp_path / "res", folder])
    with pytest.raises(ValueError), runner:
        raise ValueError("the user's input was wrong")
    assert not (tmp_path / "res").exists()


def _unit_files(folder: Path) -> list[Path]:
    return sorted((folder / "units").glob("*.pkl")) if (folder / "units").is_dir() else []


@pytest.mark.slow
def test_interrupted_run_resumes_to_the_same_results(inputs, tmp_path):
    """Ctrl-C part-way through 12 registrations in a subprocess, then the same command: exit 130 with
    one line saying how to resume, only the missing runs computed, results equal to an uninterrupted run."""
    runs = "12"
    base = ["register-points", str(inputs / "a.csv"), str(inputs / "b.csv"), "--method", "pso",
            "--max-iter", "400", "--runs", runs, "--seed", "9", "--json"]
    save = tmp_path / "res"
    folder = checkpoint_dir(save, "register-points")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "microcal", *base, "--save", str(save)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while len(_unit_files(folder)) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert out == "" and err.count("\n") == 1 and "interrupted" in err and "resume" in err
    saved = len(_unit_files(folder))
    assert 2 <= saved < int(runs)
    assert not (save / "register-points").exists()                   # no result written for half a run
    code, resumed_out, resumed_err = _run([*base, "--save", str(save)])
    assert code == 0 and f"resuming: {saved} of {runs} runs" in resumed_err
    resumed = json.loads(resumed_out)
    uninterrupted = json.loads(_run(base)[1])
    assert untimed(resumed) == untimed(uninterrupted)
    # the saved result is the command's object; stdout puts the schema_version in front of it
    assert uninterrupted["schema_version"] == JSON_SCHEMA_VERSION
    assert untimed(load_results(save)["register-points"].result) == \
        untimed({k: v for k, v in uninterrupted.items() if k != "schema_version"})
