"""Consistent command lines (issue 15): every command of ``swarmfit``, ``puttstat`` and
``microcal``, found by walking the registered parsers, is checked for what the house promises:

- ``--help`` ends with runnable examples (``Example:`` / ``Examples:`` and one command line
  each, of that very command), and every example parses with the real parser;
- ``--json`` on every command (each computes something or writes a file it summarises);
- ``--seed`` on every command with randomness (and on every command with ``--runs``);
- ``-o/--output`` on every command that writes an output file;
- ``-q/--quiet`` and ``-v/--verbose`` on every command (added once by the framework), and
  they work: quiet leaves stderr empty on success, verbose adds detail;
- exit codes 0 / 2 / 1, ``python -m PROG`` and ``--version``.

Then the examples themselves run, in a folder holding the inputs they name (made here from
the packages' synthetic generators): every microcal example, the quick swarmfit ones and the
cheap puttstat ones; the study chain (study, attribute, report) in a slow test. The examples
that take minutes (the full demos and benchmarks) are parsed, not run.

A new command must be added to :data:`COMMANDS` (the test says so): that is where its
randomness and outputs are declared.
"""
from __future__ import annotations

import contextlib
import io
import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from microcal.cli import CLI as MICROCAL
from puttstat.cli import CLI as PUTTSTAT
from swarmfit.cli import CLI as SWARMFIT
from swarmfit.cli.framework import leaf_parsers
from swarmfit.cli.vocabulary import JSON_SCHEMA_VERSION

sys.path.insert(0, str(Path(__file__).resolve().parent / "microcal"))
from _report_results import make_inputs  # noqa: E402  (the microcal tests' synthetic inputs)

CLIS = {"swarmfit": SWARMFIT, "puttstat": PUTTSTAT, "microcal": MICROCAL}

#: (program, command) -> (has randomness, writes an output file)
COMMANDS = {
    ("swarmfit", "methods"): (False, False),
    ("swarmfit", "demo"): (True, True),
    ("swarmfit", "bench rastrigin"): (True, True),
    ("swarmfit", "bench coco"): (True, True),
    ("swarmfit", "bench run"): (True, True),
    ("puttstat", "detect"): (False, True),
    ("puttstat", "fit"): (True, False),
    ("puttstat", "compare-optimisers"): (True, False),
    ("puttstat", "compare-models"): (True, False),
    ("puttstat", "study"): (True, True),
    ("puttstat", "attribute"): (True, False),
    ("puttstat", "report"): (False, True),
    ("puttstat", "demo"): (True, True),
    ("microcal", "focus-stack"): (False, False),
    ("microcal", "focus-map"): (False, True),
    ("microcal", "focus-fit"): (True, True),
    ("microcal", "height"): (False, False),
    ("microcal", "colour"): (True, True),
    ("microcal", "colour-apply"): (False, True),
    ("microcal", "match"): (True, False),
    ("microcal", "stitch"): (False, True),
    ("microcal", "register-points"): (True, False),
    ("microcal", "distortion"): (True, True),
    ("microcal", "undistort"): (False, True),
    ("microcal", "measure"): (False, False),
    ("microcal", "calibrate"): (True, True),
    ("microcal", "report"): (False, True),
    ("microcal", "demo"): (True, True),
}

#: examples that take minutes (full demos, paper-sized benchmarks, posteriors), a PDF or other data: parsed only
HEAVY = (
    "swarmfit demo -o demo-output/engine",
    "swarmfit bench rastrigin -o bench-output",
    "swarmfit bench coco --methods pso cma -o bench-output",
    "swarmfit bench run -o out --methods pso cma --problems sphere-5 ackley-5 --runs 50 --executor dask "
    "--scheduler tcp://HOST:8786",
    "puttstat demo -o demo-output/putting --trials 10",
    "puttstat demo --quick -o demo-quick --json",
    "puttstat study study -o model --seed 1",
    "puttstat study study -o model --unknown study/P7 --no-posterior",      # needs a folder of another player
    "puttstat compare-optimisers stroke.csv --runs 10 --json > model/compare_optimisers.json",
    "puttstat compare-models stroke.csv --seed 1 --json >> model/compare_models.json",
    "puttstat fit stroke.csv stroke2.csv --seed 1 --posterior --json",
    "puttstat report model -o putting.pdf --json",
    "microcal report results -o calibration.pdf --json",
    "microcal demo -o demo-output/calibration",
    "microcal demo --quick -o demo-quick-calibration --json",
)
#: examples of the study chain (need a study folder; the slow test runs them)
STUDY_CHAIN = ("puttstat study", "puttstat attribute", "puttstat report")


def _registered() -> list[tuple[str, str, object]]:
    return [(prog, path, parser) for prog, cli in CLIS.items()
            for path, parser in leaf_parsers(cli.build_parser()).items()]


REGISTERED = _registered()
IDS = [f"{prog} {path}" for prog, path, _ in REGISTERED]


def _options(parser) -> set[str]:
    """The options ``--help`` shows (not the hidden deprecated aliases and refused flags)."""
    import argparse

    return {s for a in parser._actions if a.help != argparse.SUPPRESS for s in a.option_strings}


def _examples(parser) -> list[str]:
    """The command lines of the ``Example(s):`` block that ends the help."""
    lines = (parser.epilog or "").splitlines()
    heads = [i for i, ln in enumerate(lines) if ln.strip() in ("Example:", "Examples:")]
    if not heads:
        return []
    out = []
    for ln in lines[heads[-1] + 1:]:
        if not ln.startswith("  "):
            break
        out.append(ln.strip())
    return out


def _all_examples() -> list[tuple[str, str, str]]:
    return [(prog, path, ex) for prog, path, parser in REGISTERED for ex in _examples(parser)]


# ---------------------------------------------------------------- the properties, per command
def test_every_command_is_declared():
    found = {(prog, path) for prog, path, _ in REGISTERED}
    assert found - set(COMMANDS) == set(), "declare the new commands' randomness and outputs in COMMANDS"
    assert set(COMMANDS) - found == set(), "COMMANDS names commands that are not registered"
    assert set(HEAVY) <= {ex for _, _, ex in _all_examples()}, "HEAVY names an example no help shows"


@pytest.mark.parametrize("prog, path, parser", REGISTERED, ids=IDS)
def test_help_ends_with_examples_of_the_command(prog, path, parser):
    text = parser.format_help()
    examples = _examples(parser)
    assert examples, f"{prog} {path} --help has no Example: block"
    assert text.rstrip().splitlines()[-1].strip() in (examples[-1], *(parser.epilog or "").splitlines()[-1:])
    for ex in examples:
        assert ex in text                                 # the epilog is shown verbatim, not re-wrapped
        assert ex.startswith(f"{prog} {path} ") or ex == f"{prog} {path}", ex


@pytest.mark.parametrize("prog, path, parser", REGISTERED, ids=IDS)
def test_options_json_seed_output_quiet_verbose(prog, path, parser):
    random, writes = COMMANDS[(prog, path)]
    opts = _options(parser)
    assert "--json" in opts, f"{prog} {path}: no --json"
    assert {"-q", "--quiet", "-v", "--verbose"} <= opts
    if random or "--runs" in opts:
        assert "--seed" in opts, f"{prog} {path}: random but no --seed"
    # repeated runs go to the shared runner (microcal demo: not itself a repeated run, it runs the commands,
    # each with these options, into folders of its own)
    if prog == "microcal" and random and "--runs" in opts and path != "demo":
        assert {"--executor", "--scheduler", "--workers", "--force", "--save"} <= opts, f"{prog} {path}"
    if writes:
        assert {"-o", "--output"} <= opts, f"{prog} {path}: writes a file but has no -o/--output"
    elif "-o" in opts:
        assert "--output" in opts


@pytest.mark.parametrize("prog, path, example", _all_examples(), ids=lambda v: v if isinstance(v, str) else "")
def test_every_example_parses(prog, path, example):
    argv = _argv(example)[0]
    args = CLIS[prog].build_parser().parse_args(argv)      # a usage error would exit 2 here
    assert " ".join([args.command, *([args.experiment] if path.startswith("bench ") else [])]) == path


def test_quiet_and_verbose_reach_every_command():
    for prog, path, parser in REGISTERED:
        dests = {a.dest for a in parser._actions}
        assert {"quiet", "verbose"} <= dests, f"{prog} {path}"


# ---------------------------------------------------------------- framework behaviour
def _run(prog: str, argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = CLIS[prog].main(argv)
        except SystemExit as exc:                      # the parser's usage errors (and --help)
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def test_quiet_silences_notes_verbose_adds_detail(tmp_path):
    base = ["demo", "-o", str(tmp_path / "d"), "--runs", "2", "--max-evals", "300", "--dim", "3",
            "--executor", "serial", "--json"]
    code, out, err = _run("swarmfit", [*base, "--quiet"])
    assert code == 0 and err == "" and json.loads(out)["summary"]      # stdout is the JSON alone
    code, out, err = _run("swarmfit", [*base, "-v"])
    assert code == 0 and "swarmfit demo: note:" in err and "swarmfit demo: exit code 0 after" in err
    assert json.loads(out)["output"]


_NOISY = """
import logging, sys, warnings
import swarmfit.cli.methods as methods
from swarmfit.cli import main

def noisy(args):
    warnings.warn("a warning the user need not see")
    logging.getLogger("swarmfit.test").warning("a log record")
    if "--broken" in sys.argv:
        raise RuntimeError("something inside broke")
    return 0

methods._run = noisy
sys.exit(main(["methods", *(a for a in sys.argv[1:] if a != "--broken")]))
"""


@pytest.mark.parametrize("flags, code, stderr_has, stderr_lines", [
    ([], 0, ["a warning the user need not see", "a log record"], None),
    (["--quiet"], 0, [], 0),
    (["--quiet", "--broken"], 1, ["swarmfit: internal error: something inside broke"], 1),
])
def test_quiet_drops_warnings_and_log_records_but_not_errors(tmp_path, flags, code, stderr_has, stderr_lines):
    res = subprocess.run([sys.executable, "-c", _NOISY, *flags], capture_output=True, text=True, cwd=tmp_path,
                         timeout=120)
    assert res.returncode == code, res.stderr
    assert all(s in res.stderr for s in stderr_has)
    if stderr_lines is not None:
        assert res.stderr.count("\n") == stderr_lines, res.stderr


@pytest.mark.parametrize("prog", list(CLIS))
def test_usage_errors_exit_2_in_one_line(prog):
    code, out, err = _run(prog, ["no-such-command"])
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith(f"{prog}: error:")


@pytest.mark.parametrize("prog", list(CLIS))
def test_python_m_and_version(prog, tmp_path):
    res = subprocess.run([sys.executable, "-m", prog, "--version"], capture_output=True, text=True,
                         cwd=tmp_path, timeout=120)
    assert res.returncode == 0 and res.stdout.split()[0] == prog and res.stdout.split()[1][0].isdigit()


# ---------------------------------------------------------------- the examples run
def _argv(example: str) -> tuple[list[str], tuple[str, str] | None]:
    """The arguments after the program name, and a shell redirection (``>`` / ``>>``, file)."""
    words = shlex.split(example)
    for op in (">>", ">"):
        if op in words:
            k = words.index(op)
            return words[1:k], (op, words[k + 1])
    return words[1:], None


def _run_example(example: str) -> str:
    prog = example.split()[0]
    argv, redirect = _argv(example)
    code, out, err = _run(prog, argv)
    assert code == 0, f"{example}\nexit {code}: {err}"
    if redirect is not None:
        with open(redirect[1], "a" if redirect[0] == ">>" else "w") as fh:
            fh.write(out)
    if "--json" in argv and redirect is None:
        _assert_json(out, example)
    return out


def _assert_json(out: str, example: str) -> None:
    """One JSON object, or one per line (fit, attribute, compare-models over several inputs), each
    with ``schema_version`` and, for a command that takes ``--seed``, the ``seed`` (issue 25 item 6)."""
    try:
        objs = [json.loads(out)]
    except json.JSONDecodeError:
        objs = [json.loads(ln) for ln in out.strip().splitlines()]
        assert len(objs) > 1, example
    assert all(isinstance(o, dict) for o in objs), example
    assert all(o.get("schema_version") == JSON_SCHEMA_VERSION for o in objs), f"{example}: no schema_version"
    parser = max(((f"{prog} {path}", p) for prog, path, p in REGISTERED if example.startswith(f"{prog} {path}")),
                 key=lambda item: len(item[0]))[1]
    if "--seed" in _options(parser):
        assert all("seed" in o for o in objs), f"{example}: no seed"   # None: the command says it used none


def _cheap(prefix: str, chain: bool = False) -> list[str]:
    """The examples starting with ``prefix`` that are neither heavy nor (unless ``chain``) of the study chain."""
    return [ex for prog, _, ex in _all_examples() if ex.startswith(prefix)
            and ex not in HEAVY and (chain or not ex.startswith(STUDY_CHAIN))]


def _write_clouds(folder: Path) -> None:
    from puttstat.cloud import write_cloud
    from puttstat.synth.players import player_params, synth_stroke

    for i, (name, player) in enumerate((("stroke.csv", "P2"), ("stroke2.csv", "P6"))):
        cloud, _ = synth_stroke(player_params(player), np.random.default_rng(i))
        write_cloud(folder / name, cloud)


def _write_video(folder: Path) -> None:
    from puttstat.synth.video import Scene, default_trajectory, render_video

    tr = default_trajectory(2, seed=3)
    render_video(folder / "putt.mp4", tr.x_px, y_px=48.0, scene=Scene(width=480, height=100, n_specks=0),
                 hidden=np.zeros(tr.x_px.size, bool), seed=3, preset="ultrafast", truth=False)


def _write_grid_image(folder: Path) -> None:
    import imageio.v3 as iio

    from microcal.synth.distortion import render_grid_image, synthetic_grid

    iio.imwrite(folder / "grid.png", render_grid_image(synthetic_grid(19, 19, 50.0, seed=31), seed=31))


def _write_chessboards(folder: Path) -> None:
    """view1.png .. view4.png: a chessboard (6x9 inner corners) seen by the synthetic camera."""
    import imageio.v3 as iio

    from microcal.synth.camera import render_chessboard, synthetic_views

    for k, view in enumerate(synthetic_views(n_views=4, seed=5, noise_px=0.0), start=1):
        iio.imwrite(folder / f"view{k}.png", render_chessboard(view, supersample=1, seed=k))


def _write_grid_tiles(folder: Path) -> None:
    """t00.png .. t12.png: a 2x3 grid of tiles cut from a photograph at 15 % overlap (stitch's example)."""
    from microcal.images import write_image
    from microcal.synth.matching import grid_case

    tiles, _ = grid_case("camera", rows=2, cols=3, overlap=0.15, seed=7)
    for k, tile in enumerate(tiles):
        write_image(folder / f"t{k // 3}{k % 3}.png", tile)


@pytest.fixture()
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_microcal_examples_run(in_tmp):
    make_inputs(in_tmp)
    _write_grid_image(in_tmp)
    _write_chessboards(in_tmp)
    _write_grid_tiles(in_tmp)
    ran = [ex for ex in _cheap("microcal ") if not ex.startswith("microcal report")]
    order = ("focus", "height", "colour ", "colour-apply", "match", "stitch", "register", "distortion",
             "undistort", "measure", "calibrate")
    ran.sort(key=lambda ex: next(i for i, w in enumerate(order) if ex.startswith(f"microcal {w}")))
    for ex in ran:
        _run_example(ex)
    for ex in _cheap("microcal report"):                  # the results the examples saved
        _run_example(ex)
    assert (in_tmp / "calibration.html").stat().st_size > 1000 and (in_tmp / "corrected.png").exists()
    assert len(ran) >= 20


def test_swarmfit_examples_run(in_tmp):
    ran = _cheap("swarmfit ")
    for ex in ran:
        _run_example(ex)
    assert {"swarmfit methods", "swarmfit methods --json"} <= set(ran) and len(ran) >= 5


def test_puttstat_examples_run(in_tmp):
    _write_clouds(in_tmp)
    _write_video(in_tmp)
    ran = _cheap("puttstat ")
    for ex in ran:
        _run_example(ex)
    assert (in_tmp / "preview.png").exists() and len(list((in_tmp / "strokes").glob("stroke_*.csv"))) == 2
    assert any(ex.startswith("puttstat compare-optimisers") for ex in ran)
    assert any(ex.startswith("puttstat compare-models") for ex in ran)


@pytest.mark.slow
def test_puttstat_study_chain_examples_run(in_tmp):
    """The cheap study example on a small synthetic study, then attribute and the HTML report."""
    from puttstat.synth.study import write_synth_study

    write_synth_study(in_tmp / "study", n_trials=4, seed=2, players=["P1", "P2"])
    _write_clouds(in_tmp)
    ran = [ex for prefix in STUDY_CHAIN for ex in _cheap(prefix, chain=True)]
    for ex in ran:
        _run_example(ex)
    assert (in_tmp / "putting.html").exists() and len(ran) >= 4
