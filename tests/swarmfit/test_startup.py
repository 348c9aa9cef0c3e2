"""Start-up (issue 19, item 7): ``--help`` and ``--version`` of the three commands import no
numpy, pandas, scipy or matplotlib, since registering a command's options needs none of them.

Each check runs in a fresh interpreter and looks at ``sys.modules`` after the parser ran: a
deterministic proxy for the start-up time, which ``benchmarks/bench_cli.py`` measures (timed
checks belong in benchmarks, never in tests). The numbers that the help texts state without
importing the heavy module that holds them are compared with that module here.
"""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: what a command's options must not need
HEAVY = ("numpy", "pandas", "scipy", "matplotlib", "emcee", "sklearn", "dask", "av", "arviz", "tifffile")

_PROBE = """
import contextlib, io, json, sys
from {tool}.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        code = main({argv!r})
    except SystemExit as exc:
        code = exc.code
print(json.dumps({{"code": code, "heavy": [m for m in {heavy!r} if m in sys.modules]}}))
"""


def _imported_after(tool: str, argv: list[str]) -> dict:
    """Run ``tool argv`` in a fresh interpreter; its exit code and the heavy modules it imported."""
    code = _PROBE.format(tool=tool, argv=argv, heavy=HEAVY)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("tool", ["swarmfit", "puttstat", "microcal"])
@pytest.mark.parametrize("flag", ["--help", "--version"])
def test_help_and_version_import_no_heavy_library(tool, flag):
    out = _imported_after(tool, [flag])
    assert out["code"] == 0
    assert out["heavy"] == [], f"{tool} {flag} imported {out['heavy']}"


@pytest.mark.parametrize("tool, command", [("puttstat", "fit"), ("puttstat", "detect"), ("microcal", "focus-fit"),
                                           ("microcal", "distortion"), ("swarmfit", "bench")])
def test_a_command_help_imports_no_heavy_library(tool, command):
    out = _imported_after(tool, [command, "--help"])
    assert out["code"] == 0
    assert out["heavy"] == [], f"{tool} {command} --help imported {out['heavy']}"


def test_import_swarmfit_is_light_and_its_api_is_there():
    code = ("import sys, swarmfit; light = 'numpy' not in sys.modules; from swarmfit import minimize, repeat; "
            "print(light, callable(minimize), callable(repeat), 'numpy' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["True", "True", "True", "True"], done.stderr


def test_swarmfit_lazy_attributes():
    import swarmfit
    from swarmfit.api import minimize

    assert swarmfit.minimize is minimize
    assert set(swarmfit.__all__) <= set(dir(swarmfit))
    with pytest.raises(AttributeError, match="no_such_name"):
        swarmfit.no_such_name  # noqa: B018


def _help_of(cli, command: str) -> str:
    """The help of ``command`` (a path such as ``bench run``), its whitespace folded."""
    from swarmfit.cli.framework import leaf_parsers

    parser = leaf_parsers(cli.build_parser(command.split()[0]))[command]
    return " ".join(parser.format_help().split())


def test_demo_help_numbers_are_the_demo_sizes():
    from microcal.cli import CLI as MICROCAL
    from microcal.cli.demo_run import FULL as MICROCAL_FULL
    from microcal.cli.demo_run import QUICK as MICROCAL_QUICK
    from puttstat.cli import CLI as PUTTSTAT
    from puttstat.cli.demo_run import FULL, QUICK

    assert f"(default {FULL.trials}, {QUICK.trials} with --quick;" in _help_of(PUTTSTAT, "demo")
    assert f"(default {MICROCAL_FULL.runs}, {MICROCAL_QUICK.runs} with --quick)" in _help_of(MICROCAL, "demo")


def test_bench_help_names_every_benchmark_function():
    from swarmfit.benchmarks import FUNCTIONS
    from swarmfit.cli import CLI

    assert f"({', '.join(FUNCTIONS)})" in _help_of(CLI, "bench run")
