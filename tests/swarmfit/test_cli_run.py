"""swarmfit.cli.run: the error convention of every command line (exit codes, one line on stderr)."""
import ast
import errno
from pathlib import Path

import pytest

import swarmfit.io
from swarmfit.cli.run import report_internal_error, run_cli
from swarmfit.errors import OutputFailure, UserInputError

ROOT = Path(__file__).resolve().parents[2]


def _raising(exc):
    def body():
        raise exc
    return body


def test_a_user_mistake_is_one_line_exit_2(capsys):
    assert run_cli(_raising(UserInputError("a.csv: row 3: x is not a number\nmore")), "tool") == 2
    assert capsys.readouterr().err == "tool: error: a.csv: row 3: x is not a number\n"


def test_a_missing_file_names_the_file_exit_2(capsys):
    assert run_cli(_raising(FileNotFoundError(errno.ENOENT, "No such file or directory", "in.csv")), "tool") == 2
    assert capsys.readouterr().err == "tool: error: in.csv: No such file or directory\n"


def test_the_environments_failure_names_the_output_exit_1(capsys):
    exc = OutputFailure(errno.ENOSPC, "cannot write output: No space left on device", "out/m.json")
    assert run_cli(_raising(exc), "tool") == 1
    assert capsys.readouterr().err == "tool: error: out/m.json: cannot write output: No space left on device\n"


def test_anything_else_is_an_internal_error_in_one_line_exit_1(capsys):
    assert run_cli(_raising(KeyError("x")), "tool") == 1
    assert capsys.readouterr().err == "tool: internal error: KeyError 'x'; rerun with --debug for the traceback\n"


def test_debug_prints_the_traceback_before_the_line(capsys):
    assert report_internal_error(RuntimeError("boom"), "tool", debug=True) == 1
    err = capsys.readouterr().err
    assert err.startswith("Traceback") or "RuntimeError: boom" in err
    assert err.endswith("tool: internal error: boom\n")


@pytest.mark.parametrize("code, expected", [(None, 0), (0, 0), (3, 3)])
def test_the_bodys_exit_code_is_returned(code, expected):
    assert run_cli(lambda: code, "tool") == expected


def test_swarmfit_io_holds_no_command_line_code():
    tree = ast.parse((ROOT / "swarmfit" / "io.py").read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert not any(m == "argparse" or "cli" in m.split(".") for m in imported), imported
    assert not hasattr(swarmfit.io, "run_cli") and not hasattr(swarmfit.io, "report_internal_error")


def test_a_parameter_named_by_the_library_is_printed_as_the_command_lines_flag(capsys):
    exc = UserInputError("min_rest_s must be a positive number of seconds, got 0\nmore", parameter="min_rest_s")
    assert run_cli(_raising(exc), "tool", flags={"min_rest_s": "--min-rest"}) == 2
    assert capsys.readouterr().err == "tool: error: --min-rest must be a positive number of seconds, got 0\n"
    assert run_cli(_raising(exc), "tool") == 2   # no mapping: the library's words
    assert capsys.readouterr().err == "tool: error: min_rest_s must be a positive number of seconds, got 0\n"
