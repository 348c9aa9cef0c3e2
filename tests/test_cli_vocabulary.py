"""One command-line vocabulary (issue 25 item 5), checked on every command of ``swarmfit``,
``puttstat`` and ``microcal`` found by walking the registered parsers:

- ``--seed`` defaults to 0 wherever it is offered;
- every list option takes spaces and commas alike (the shared :class:`ListAction`);
- no banned synonym is visible (``--budget``, ``--posterior-time``, ``--cycles``): old names are
  hidden aliases that set the new option and warn once;
- ``-`` is accepted only where a command declares it (stdin or stdout), refused in one line elsewhere;
- options that would do nothing are refused (exit code 2), and completion scripts cover every command.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path

import pytest

from microcal.cli import CLI as MICROCAL
from puttstat.cli import CLI as PUTTSTAT
from swarmfit.cli import CLI as SWARMFIT
from swarmfit.cli.framework import guard_paths, leaf_parsers
from swarmfit.cli.vocabulary import STDIO, ListAction, deprecated_flags
from swarmfit.errors import UserInputError

sys.path.insert(0, str(Path(__file__).resolve().parent / "microcal"))
from _report_results import make_inputs  # noqa: E402  (the microcal tests' synthetic inputs)

CLIS = {"swarmfit": SWARMFIT, "puttstat": PUTTSTAT, "microcal": MICROCAL}
REGISTERED = [(prog, path, parser) for prog, cli in CLIS.items()
              for path, parser in leaf_parsers(cli.build_parser()).items()]
IDS = [f"{prog} {path}" for prog, path, _ in REGISTERED]

#: names of a concept that has another name: never visible (old spellings stay as hidden aliases)
BANNED = {"--budget": "--max-evals", "--posterior-time": "--max-time", "--cycles": "--max-iter",
          "--max-evaluations": "--max-evals", "--maxiter": "--max-iter", "--time-limit": "--max-time"}

#: items a list option accepts, for the options without a default to split
SAMPLE_ITEMS = {"--methods": ["pso", "random"], "--problems": ["sphere-5", "ackley-5"], "--fix": ["aspect", "k3"]}


def _visible(parser) -> list[argparse.Action]:
    return [a for a in parser._actions if a.option_strings and a.help != argparse.SUPPRESS]


def _hidden(parser) -> list[argparse.Action]:
    return [a for a in parser._actions if a.option_strings and a.help == argparse.SUPPRESS]


def _run(prog: str, argv: list[str], stdin: str = "") -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    old_stdin, sys.stdin = sys.stdin, io.StringIO(stdin)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = CLIS[prog].main(argv)
            except SystemExit as exc:
                code = exc.code
    finally:
        sys.stdin = old_stdin
    return code, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------- every command's parser
@pytest.mark.parametrize("prog, path, parser", REGISTERED, ids=IDS)
def test_seed_defaults_to_zero(prog, path, parser):
    seeds = [a for a in _visible(parser) if "--seed" in a.option_strings]
    for action in seeds:
        assert action.default == 0 and action.type is int, f"{prog} {path} --seed default {action.default!r}"


@pytest.mark.parametrize("prog, path, parser", REGISTERED, ids=IDS)
def test_list_options_take_spaces_and_commas(prog, path, parser):
    for action in _visible(parser):
        if action.nargs in ("+", "*") or isinstance(action, ListAction):
            flag = action.option_strings[-1]
            assert isinstance(action, ListAction), f"{prog} {path} {flag}: a list option not on ListAction"
            items = [str(v) for v in (action.default or SAMPLE_ITEMS[flag])][:3]
            spaced, commas, mixed = argparse.Namespace(), argparse.Namespace(), argparse.Namespace()
            action(parser, spaced, items, flag)
            action(parser, commas, [",".join(items)], flag)
            action(parser, mixed, [",".join(items[:1]), *items[1:]], flag)
            assert getattr(spaced, action.dest) == getattr(commas, action.dest) == getattr(mixed, action.dest)
            assert len(getattr(spaced, action.dest)) >= len(items), f"{prog} {path} {flag}"


@pytest.mark.parametrize("prog, path, parser", REGISTERED, ids=IDS)
def test_no_banned_synonym_is_visible_and_old_names_are_aliases(prog, path, parser):
    visible = {s for a in _visible(parser) for s in a.option_strings}
    assert not visible & set(BANNED), f"{prog} {path}: {sorted(visible & set(BANNED))}"
    strings = parser._option_string_actions
    for action in _hidden(parser):
        for old in action.option_strings:
            new = getattr(action, "new", None)
            if new is not None:                      # a deprecated alias: the new name is visible, same dest
                assert new in visible and strings[new].dest == action.dest, f"{prog} {path} {old}"


@pytest.mark.parametrize("prog, path, parser", REGISTERED, ids=IDS)
def test_dash_only_where_declared(prog, path, parser):
    roles = parser.get_default("path_roles")
    if roles is None:
        return
    stdio = dict(roles.stdio)
    assert set(stdio) <= set(roles.inputs) | set(roles.files)
    assert all(suffix.startswith(".") for suffix in stdio.values())
    for name in (*roles.inputs, *roles.files, *roles.folders, *roles.either):
        if name in stdio:
            continue
        args = argparse.Namespace(path_roles=roles, **{name: STDIO})
        with pytest.raises(UserInputError, match="'-'"):
            guard_paths(args)


# ---------------------------------------------------------------- behaviour
@pytest.mark.parametrize("argv", [
    ["colour-apply", "image.png", "--ccm", "ccm.json", "-o", "out.png", "--seed", "1"],
    ["height", "cal.json", "--focus-steps", "3", "--runs", "2"],
    ["undistort", "--points", "p.csv", "--model", "m.json", "-o", "c.csv", "--seed", "0"],
    ["focus-stack", "stack.tif", "--seed", "0"],
])
def test_options_that_would_do_nothing_are_refused(argv):
    code, out, err = _run("microcal", argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and "is random" in err, err


@pytest.fixture()
def inputs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    make_inputs(tmp_path)
    return tmp_path


def test_dash_output_is_stdout_and_writes_no_file(inputs):
    code, out, err = _run("microcal", ["focus-fit", "cal.csv", "-o", "-"])
    assert code == 0, err
    assert json.loads(out)["order"] == 4                   # stdout is the calibration file alone
    assert not (inputs / "-").exists() and not list(inputs.glob("*lookup*")), sorted(p.name for p in inputs.iterdir())
    assert "order 4" in err                              # the summary went to stderr
    code, out2, err = _run("microcal", ["focus-fit", "cal.csv", "-o", "cal.json"])
    saved, printed = json.loads((inputs / "cal.json").read_text()), json.loads(out)
    assert code == 0 and printed.pop("lookup") is None and saved.pop("lookup") == "cal.lookup.csv"
    assert saved == printed                              # the same calibration, without the lookup file


def test_dash_output_is_named_stdout_not_its_stand_in(inputs):
    code, out, err = _run("microcal", ["distortion", "--points", "det.csv", "--reference", "ref.csv",
                                       "--size", "1920x1080", "-o", "-"])
    assert code == 0, err
    assert isinstance(json.loads(out), dict) and "written to stdout" in err and "stdout." not in err
    assert not (inputs / "-").exists()


def test_dash_input_is_stdin(inputs):
    table = (inputs / "cal.csv").read_text()
    code, out, err = _run("microcal", ["focus-fit", "-", "-o", "from_stdin.json"], stdin=table)
    assert code == 0, err
    code, _, err = _run("microcal", ["focus-fit", "cal.csv", "-o", "from_file.json"])
    assert code == 0, err
    drop = {"output", "lookup", "table", "file", "time_s", "fit_time_s"}
    a, b = (json.loads((inputs / n).read_text()) for n in ("from_stdin.json", "from_file.json"))
    assert {k: v for k, v in a.items() if k not in drop} == {k: v for k, v in b.items() if k not in drop}


def test_dash_refused_where_not_declared_and_stdin_read_once(inputs):
    code, out, err = _run("microcal", ["colour-apply", "image.png", "--ccm", "ccm.json", "-o", "-"])
    assert code == 2 and out == "" and err.count("\n") == 1 and "--output: '-'" in err
    code, out, err = _run("microcal", ["register-points", "-", "-"], stdin="x,y\n1,2\n")
    assert code == 2 and "read once" in err
    assert not (inputs / "-").exists()


def test_failed_command_writes_nothing_on_stdout(inputs):
    (inputs / "bad.csv").write_text("height_mm,focus_steps\n1,nope\n")
    code, out, err = _run("microcal", ["focus-fit", "bad.csv", "-o", "-"])
    assert code == 2 and out == "" and err.count("\n") == 1


def test_deprecated_name_sets_the_new_option_and_warns_once(inputs):
    parser = leaf_parsers(MICROCAL.build_parser())["match"]
    args = parser.parse_args(["a.png", "b.png", "--cycles", "7", "--cycles", "8"])
    assert args.cycles == 8 and deprecated_flags(args) == [("--cycles", "--max-iter")]
    code, out, err = _run("microcal", ["match", "template.png", "image.png", "--cycles", "5", "--json"])
    assert code == 0, err
    assert err.count("--cycles is deprecated: use --max-iter") == 1 and json.loads(out)
    code, out, err = _run("microcal", ["match", "template.png", "image.png", "--cycles", "5", "--json", "-q"])
    assert code == 0 and err == ""


@pytest.mark.parametrize("shell", ["bash", "zsh"])
@pytest.mark.parametrize("prog", list(CLIS))
def test_completion_script_names_every_command(prog, shell):
    code, out, err = _run(prog, ["--print-completion", shell])
    assert code == 0 and err == ""
    commands = {path.split()[0] for p, path, _ in REGISTERED if p == prog}
    assert all(c in out for c in commands) and "--seed" in out and "--json" in out


def test_completion_refuses_other_shells():
    code, out, err = _run("swarmfit", ["--print-completion", "fish"])
    assert code == 2 and err.count("\n") == 1
