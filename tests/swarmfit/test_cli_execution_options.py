"""swarmfit.cli.execution_options: the shared --executor/--scheduler/--workers/--force options read back as
one Execution; the library (swarmfit.runner) knows no flags."""
import argparse
import ast
from pathlib import Path

import pytest

import swarmfit.runner
from swarmfit.cli.execution_options import add_execution_options, execution_from_args
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution


def _parser(**kw):
    p = argparse.ArgumentParser()
    add_execution_options(p, **kw)
    return p


def test_the_defaults_and_force():
    p = _parser(default_executor="processes")
    ex = execution_from_args(p.parse_args([]))
    assert isinstance(ex, Execution)
    assert (ex.executor, ex.scheduler, ex.workers, ex.force, ex.checkpoint) == ("processes", None, None, False, None)
    assert execution_from_args(p.parse_args(["--force"])).force is True
    assert execution_from_args(p.parse_args(["--workers", "3"])).workers == 3


def test_a_scheduler_implies_dask():
    ex = execution_from_args(_parser().parse_args(["--scheduler", "tcp://10.0.0.1:8786"]))
    assert (ex.executor, ex.scheduler) == ("dask", "tcp://10.0.0.1:8786")


def test_bad_values_name_the_flag():
    p = _parser()
    with pytest.raises(UserInputError, match="^--scheduler: expected an address like tcp://host:8786"):
        execution_from_args(p.parse_args(["--scheduler", "10.0.0.1"]))
    with pytest.raises(UserInputError, match="^--workers: expected a positive integer, got 0"):
        execution_from_args(argparse.Namespace(executor="serial", workers=0))
    with pytest.raises(SystemExit):
        p.parse_args(["--executor", "threads"])
    with pytest.raises(SystemExit):
        p.parse_args(["--workers", "0"])


def test_without_workers_the_command_defines_its_own():
    p = _parser(workers=False)
    p.add_argument("--workers", type=int, default=2)
    assert execution_from_args(p.parse_args([])).workers == 2


def test_quiet_turns_the_bar_off_and_otherwise_it_follows_the_terminal(monkeypatch):
    assert execution_from_args(argparse.Namespace(executor="serial", quiet=True)).progress is False
    monkeypatch.setattr("sys.stderr.isatty", lambda: True)
    assert execution_from_args(argparse.Namespace(executor="serial")).progress is True


def test_the_runner_imports_neither_argparse_nor_the_command_line():
    tree = ast.parse(Path(swarmfit.runner.__file__).read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "argparse" not in imported and not any(m.startswith("cli") for m in imported)
    assert not hasattr(swarmfit.runner, "add_execution_options")
