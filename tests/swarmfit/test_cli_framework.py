"""The command-line framework shared by swarmfit, puttstat and microcal: the last-resort
handler (one line, exit 1; ``--debug`` for the traceback), ``--version``, ``python -m``."""
import dataclasses
import importlib
import importlib.metadata
import subprocess
import sys
import types

import pytest

import microcal.cli
import microcal.cli.colour
import puttstat.cli
import puttstat.cli.fit
import swarmfit.cli
import swarmfit.cli.methods
from swarmfit.cli.framework import CommandLine, Parser, positive_int
from swarmfit.errors import UserInputError

HINT = "; rerun with --debug for the traceback"


def _boom(args):
    raise RuntimeError("injected failure\nsecond line of the message")


def _user_mistake(args):
    raise UserInputError("strokes.csv: row 3: x_cm is not a number")


def _inject(tool, monkeypatch, func):
    """Make one real command of ``tool`` call ``func``; returns the arguments that run it."""
    if tool == "swarmfit":
        monkeypatch.setattr(swarmfit.cli.methods, "_run", func)
        return ["methods"]
    if tool == "puttstat":
        monkeypatch.setattr(puttstat.cli.fit, "run_fit", func)
        return ["fit", "stroke.csv"]
    monkeypatch.setattr(microcal.cli.colour, "run_colour", func)
    return ["colour", "measured.csv", "reference.csv"]


MAINS = {"swarmfit": swarmfit.cli, "puttstat": puttstat.cli, "microcal": microcal.cli}


@pytest.mark.parametrize("tool", sorted(MAINS))
def test_internal_error_is_one_line_and_exit_1(tool, monkeypatch, capsys):
    argv = _inject(tool, monkeypatch, _boom)
    code = MAINS[tool].main(argv)
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    assert err == f"{tool}: internal error: injected failure{HINT}\n"


@pytest.mark.parametrize("tool", sorted(MAINS))
@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_shows_the_traceback(tool, where, monkeypatch, capsys):
    argv = _inject(tool, monkeypatch, _boom)
    argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    code = MAINS[tool].main(argv)
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("Traceback (most recent call last):")
    assert "RuntimeError: injected failure" in err and "_boom" in err
    assert err.splitlines()[-1] == f"{tool}: internal error: injected failure"


@pytest.mark.parametrize("tool", sorted(MAINS))
def test_user_errors_keep_exit_2(tool, monkeypatch, capsys):
    argv = _inject(tool, monkeypatch, _user_mistake)
    code = MAINS[tool].main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err == f"{tool}: error: strokes.csv: row 3: x_cm is not a number\n"
    assert MAINS[tool].main(["--debug", *argv]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.splitlines()[-1].startswith(f"{tool}: error: strokes.csv")


@pytest.mark.parametrize("tool", sorted(MAINS))
def test_version_is_the_installed_distribution_version(tool, capsys):
    with pytest.raises(SystemExit) as exc:
        MAINS[tool].main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"{tool} {importlib.metadata.version('swarmfit-toolkit')}\n"


def test_a_broken_command_module_is_an_internal_error_too(monkeypatch, capsys):
    module = types.ModuleType("swarmfit.cli.broken")

    def register(sub):
        raise KeyError("help")

    module.register = register
    monkeypatch.setitem(sys.modules, module.__name__, module)
    cli = dataclasses.replace(swarmfit.cli.CLI, modules=("methods", "broken"))
    assert cli.main(["methods"]) == 0  # the lazy path does not touch the broken module
    capsys.readouterr()
    assert cli.main(["--help"]) == 1
    assert capsys.readouterr().err == f"swarmfit: internal error: KeyError 'help'{HINT}\n"


def test_lazy_path_imports_only_the_named_module(monkeypatch):
    imported = []
    real = importlib.import_module

    def spy(name, *args):
        if name.startswith(("puttstat.cli.", "microcal.cli.")):  # our command modules only
            imported.append(name)
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", spy)
    cli = dataclasses.replace(puttstat.cli.CLI)
    assert cli.build_parser("fit").parse_args(["fit", "a.csv"]).func is puttstat.cli.fit.run_fit
    assert imported == ["puttstat.cli.fit"]
    imported.clear()
    # compare-models is registered by the module "models": the full parser is built
    args = cli._parser_for(["compare-models", "a.csv"]).parse_args(["compare-models", "a.csv"])
    assert args.command == "compare-models" and len(imported) == len(cli.modules)
    imported.clear()
    # a command whose first word names its module: colour-apply lives in microcal.cli.colour
    args = microcal.cli.CLI._parser_for(["colour-apply", "x"])
    assert imported == ["microcal.cli.colour"]


def test_parser_usage_errors_are_one_line_exit_2(capsys):
    p = Parser(prog="tool")
    p.add_argument("--n", type=positive_int)
    with pytest.raises(SystemExit) as exc:
        p.parse_args(["--n", "0"])
    assert exc.value.code == 2
    assert capsys.readouterr().err == "tool: error: argument --n: expected a positive integer, got '0'\n"


def test_missing_command_modules_are_skipped():
    cli = CommandLine("swarmfit", "x", "swarmfit.cli", ("methods", "not_written_yet"), "0")
    assert cli.build_parser().parse_args(["methods"]).command == "methods"


@pytest.mark.parametrize("tool", sorted(MAINS))
def test_python_dash_m_runs_the_tool(tool, tmp_path):
    r = subprocess.run([sys.executable, "-m", tool, "--version"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == f"{tool} {importlib.metadata.version('swarmfit-toolkit')}\n"
    r = subprocess.run([sys.executable, "-m", tool, "--help"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith(f"usage: {tool} ")
    r = subprocess.run([sys.executable, "-m", tool, "no-such-command"], capture_output=True, text=True,
                       cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no-such-command" in r.stderr


def test_python_dash_m_swarmfit_runs_a_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "swarmfit", "methods"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0 and "pso" in r.stdout.split() and "nlopt:<ALGORITHM>" in r.stdout.split()


def test_a_closed_pipe_is_not_an_internal_error(tmp_path):
    """``swarmfit methods | head -1``: the reader goes away before the output is written."""
    proc = subprocess.Popen([sys.executable, "-m", "swarmfit", "methods"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    proc.stdout.close()
    err = proc.stderr.read()
    proc.stderr.close()
    assert proc.wait() == 1 and err == ""
