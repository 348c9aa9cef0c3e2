"""The data-safety corpus, output folders and files: no command deletes or overwrites a file it did
not write (issue 24, items 1 and 7).

An output folder is new, empty, or one this toolkit wrote (its manifest lists every entry); else it
is refused naming the folder and one foreign file, unless ``--force``, and even then only the
toolkit's files are replaced. An output equal to, inside or containing an input is refused before
any work.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from _safety import assert_kept, assert_one_line, calibration_table, run_main, snapshot

from swarmfit.cli.framework import leaf_parsers
from swarmfit.io import atomic_dir, write_files_atomic
from swarmfit.outputs import MANIFEST, check_apart, foreign_entries, owned_entries, write_manifest

POINTS = "x,y\n" + "".join(f"{np.cos(k):.4f},{np.sin(2 * k):.4f}\n" for k in range(12))


def _points(tmp: Path) -> tuple[Path, Path]:
    a, b = tmp / "a.csv", tmp / "b.csv"
    a.write_text(POINTS)
    pts = np.array([[float(v) for v in line.split(",")] for line in POINTS.splitlines()[1:]])
    c, s = np.cos(0.3), np.sin(0.3)
    moved = pts @ np.array([[c, s], [-s, c]]) + [0.5, -0.2]
    b.write_text("x,y\n" + "".join(f"{x:.6f},{y:.6f}\n" for x, y in moved))
    return a, b


def _study(tmp: Path) -> Path:
    """A study folder of two players (never fitted: every case here is refused before the fits)."""
    data = tmp / "proj" / "study"
    for player in ("ann", "bob"):
        (data / player).mkdir(parents=True)
        for k in range(3):
            (data / player / f"trial_{k}.csv").write_text("frame,x_cm\n" + "".join(f"{i},{np.sin(i / 9):.4f}\n"
                                                                                    for i in range(40)))
    return data


# ---------------------------------------------------------------- the three destroyed folders
def test_a_study_output_containing_its_input_is_refused_before_any_work(tmp_path, capsys):
    data = _study(tmp_path)
    before = snapshot(tmp_path)
    code, out, err = run_main("puttstat", ["study", data, "-o", tmp_path / "proj"], capsys)
    assert code == 2 and out == ""
    assert_one_line(err, "puttstat", "proj", "contains the input", "study")
    assert_kept(before, tmp_path)


@pytest.mark.parametrize("force", [False, True])
def test_a_study_output_inside_its_input_is_refused_even_with_force(tmp_path, capsys, force):
    data = _study(tmp_path)
    before = snapshot(tmp_path)
    argv = ["study", data, "-o", data / "ann" / "model"] + (["--force"] if force else [])
    code, _, err = run_main("puttstat", argv, capsys)
    assert code == 2
    assert_one_line(err, "puttstat", "inside the input folder")
    assert_kept(before, tmp_path)


def test_a_users_folder_is_refused_naming_one_of_its_files(tmp_path, capsys):
    data = _study(tmp_path)
    user = tmp_path / "userdir"
    user.mkdir()
    (user / "thesis.docx").write_bytes(b"PK\x03\x04 years of work")
    before = snapshot(tmp_path)
    code, _, err = run_main("puttstat", ["study", data, "-o", user], capsys)
    assert code == 2
    assert_one_line(err, "puttstat", "userdir", "thesis.docx", "--force")
    assert_kept(before, tmp_path)


def test_focus_fit_onto_its_own_table_is_refused(tmp_path, capsys):
    cal = calibration_table(tmp_path / "cal.csv")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["focus-fit", cal, "-o", cal], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "cal.csv", "the output is the input")
    assert_kept(before, tmp_path)


def test_an_output_reached_through_a_link_or_another_spelling_is_still_the_input(tmp_path, capsys, monkeypatch):
    cal = calibration_table(tmp_path / "cal.csv")
    (tmp_path / "link.json").symlink_to(cal)
    os.link(cal, tmp_path / "hard.json")
    monkeypatch.chdir(tmp_path)
    before = snapshot(tmp_path)
    for output in ("link.json", "hard.json", "./cal.csv", "../" + tmp_path.name + "/cal.csv"):
        code, _, err = run_main("microcal", ["focus-fit", "cal.csv", "-o", output], capsys)
        assert code == 2, output
        assert_one_line(err, "microcal", "the output is the input")
    assert_kept(before, tmp_path)


def test_a_derived_output_never_overwrites_the_input_or_a_stranger(tmp_path, capsys):
    # focus-fit -o X.json also writes X.lookup.csv: a name the user never typed
    table = calibration_table(tmp_path / "x.lookup.csv")
    (tmp_path / "mine.lookup.csv").write_text("my own notes\n")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["focus-fit", table, "-o", tmp_path / "x.json"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "x.lookup.csv", "the output is the input")
    code, _, err = run_main("microcal", ["focus-fit", table, "-o", tmp_path / "mine.json"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "mine.lookup.csv", "not a lookup table this toolkit wrote")
    assert_kept(before, tmp_path)


def test_a_file_name_ending_with_a_slash_is_refused_naming_it(tmp_path, capsys):
    cal = calibration_table(tmp_path / "cal.csv")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["focus-fit", cal, "-o", str(tmp_path / "isdir.json") + "/"], capsys)
    assert code == 2
    line = assert_one_line(err, "microcal", "isdir.json/", "ends with '/'")
    assert ".tmp" not in line
    assert_kept(before, tmp_path)


# ---------------------------------------------------------------- --save folders and --force
def test_a_save_folder_of_another_program_is_refused_then_kept_with_force(tmp_path, capsys):
    a, b = _points(tmp_path)
    save = tmp_path / "results"
    save.mkdir()
    (save / "notes.txt").write_text("lab book\n")
    (save / "register-points").mkdir()
    (save / "register-points" / "mine.txt").write_text("not the toolkit's\n")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["register-points", a, b, "--save", save], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "results", "notes.txt", "--force")
    assert_kept(before, tmp_path)
    # with --force the task folder, which the toolkit did not write either, is still never replaced
    code, _, err = run_main("microcal", ["register-points", a, b, "--save", save, "--force"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "register-points", "mine.txt")
    assert_kept(before, tmp_path)


def test_force_writes_beside_a_users_files_and_a_rerun_replaces_only_its_own(tmp_path, capsys):
    a, b = _points(tmp_path)
    save = tmp_path / "results"
    save.mkdir()
    (save / "notes.txt").write_text("lab book\n")
    before = snapshot(tmp_path)
    code, _, err = run_main("microcal", ["register-points", a, b, "--save", save, "--force", "--json"], capsys)
    assert code == 0, err
    assert_kept(before, tmp_path, exactly=False)
    assert owned_entries(save) == {"register-points"} and foreign_entries(save) == ["notes.txt"]
    code, _, _ = run_main("microcal", ["register-points", a, b, "--save", tmp_path / "fresh"], capsys)
    assert code == 0
    result = [json.loads((d / "register-points" / "result.json").read_text())["result"] for d in (save, tmp_path / "fresh")]
    for r in result:
        r.pop("fit_time_s")
    assert result[0] == result[1]                  # the same answer as in a new folder
    kept = snapshot(save)
    code, _, _ = run_main("microcal", ["register-points", a, b, "--save", save, "--force"], capsys)
    assert code == 0
    after = snapshot(save)
    assert after["notes.txt"] == kept["notes.txt"]
    assert set(after) == set(kept)


def test_a_folder_this_toolkit_wrote_is_rewritten_without_force(tmp_path, capsys):
    a, b = _points(tmp_path)
    save = tmp_path / "results"
    for _ in range(2):
        code, _, err = run_main("microcal", ["register-points", a, b, "--save", save], capsys)
        assert code == 0, err
    assert foreign_entries(save) == [] and foreign_entries(save / "register-points") == []


def test_a_bench_folder_keeps_a_users_file_with_force_and_refuses_to_replace_it(tmp_path, capsys):
    out = tmp_path / "bench"
    out.mkdir()
    (out / "runs.csv").write_text("my own table\n")
    before = snapshot(tmp_path)
    argv = ["bench", "run", "-o", out, "--methods", "random", "--problems", "sphere-2", "--runs", "2",
            "--max-evals", "50", "--quiet"]
    code, _, err = run_main("swarmfit", argv, capsys)
    assert code == 2
    assert_one_line(err, "swarmfit", "bench", "runs.csv", "--force")
    code, _, err = run_main("swarmfit", argv + ["--force"], capsys)
    assert code == 2                              # runs.csv is taken by the user's file
    assert_one_line(err, "swarmfit", "runs.csv", "not written by this toolkit")
    assert_kept(before, tmp_path, exactly=False)
    assert sorted(foreign_entries(out)) == ["runs.csv"]


# ---------------------------------------------------------------- the library's primitives
def test_atomic_dir_with_force_keeps_foreign_files_and_removes_only_its_old_entries(tmp_path):
    out = tmp_path / "model"
    with atomic_dir(out) as tmp:
        (tmp / "a.json").write_text("1")
        (tmp / "old.csv").write_text("old")
        (tmp / "figures").mkdir()
        (tmp / "figures" / "f.png").write_bytes(b"png")
    (out / "thesis.docx").write_bytes(b"mine")
    with pytest.raises(ValueError, match="thesis.docx"):
        with atomic_dir(out) as tmp:
            (tmp / "a.json").write_text("2")
    with atomic_dir(out, force=True) as tmp:
        (tmp / "a.json").write_text("2")
        (tmp / "figures").mkdir()
    assert sorted(os.listdir(out)) == ["a.json", "figures", MANIFEST, "thesis.docx"]
    assert (out / "a.json").read_text() == "2" and os.listdir(out / "figures") == []
    assert (out / "thesis.docx").read_bytes() == b"mine"
    assert owned_entries(out) == {"a.json", "figures"}
    assert not [p for p in os.listdir(tmp_path) if p != "model"]      # no temporaries beside it


def test_atomic_dir_refuses_a_new_entry_named_like_a_foreign_file_before_moving_anything(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    (out / "fits.csv").write_text("the user's fits\n")
    before = snapshot(tmp_path)
    with pytest.raises(ValueError, match="fits.csv: not written by this toolkit"):
        with atomic_dir(out, force=True) as tmp:
            (tmp / "fits.csv").write_text("ours")
            (tmp / "model.json").write_text("{}")
    assert_kept(before, tmp_path)


def test_a_manifest_that_is_not_ours_is_never_taken_for_one(tmp_path):
    out = tmp_path / "model"
    out.mkdir()
    (out / MANIFEST).write_text('{"entries": ["thesis.docx"]}')
    (out / "thesis.docx").write_text("mine")
    with pytest.raises(ValueError, match="not a manifest of this toolkit"):
        write_files_atomic(out, {"thesis.docx": lambda p: p.write_text("ours")})
    assert (out / "thesis.docx").read_text() == "mine"


def test_check_apart_covers_equal_inside_containing_and_links(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "t.csv").write_text("x")
    (tmp_path / "alias").symlink_to(tmp_path / "data")
    check_apart([tmp_path / "out"], [tmp_path / "data"])
    for out, words in ((tmp_path / "data", "is the input"), (tmp_path / "data" / "m", "inside the input"),
                       (tmp_path, "contains the input"), (tmp_path / "alias" / "t.csv", "inside the input"),
                       (tmp_path / "alias" / "new", "inside the input")):
        with pytest.raises(ValueError, match=words):
            check_apart([out], [tmp_path / "data"])


def test_write_manifest_lists_entries_sorted_without_itself(tmp_path):
    write_manifest(tmp_path, ["b", MANIFEST, "a"])
    assert json.loads((tmp_path / MANIFEST).read_text())["entries"] == ["a", "b"]


# ---------------------------------------------------------------- every command declares its paths
def _commands():
    import microcal.cli
    import puttstat.cli
    import swarmfit.cli

    for cli in (swarmfit.cli.CLI, puttstat.cli.CLI, microcal.cli.CLI):
        for name, parser in leaf_parsers(cli.build_parser()).items():
            yield cli.prog, name, parser


@pytest.mark.parametrize("prog, name, parser", list(_commands()), ids=lambda v: v if isinstance(v, str) else "")
def test_every_command_that_names_paths_declares_them(prog, name, parser):
    dests = {a.dest: a for a in parser._actions}
    roles = parser.get_default("path_roles")
    pathish = {d for d in dests if d in ("output", "save") or d.endswith(("_dir", "dir"))}
    if not pathish and roles is None:
        assert name == "methods", f"{prog} {name}: declares no paths"
        return
    declared = set(roles.inputs + roles.files + roles.folders + roles.either)
    assert declared <= set(dests), f"{prog} {name}: declares {declared - set(dests)}, not its arguments"
    assert pathish <= declared, f"{prog} {name}: {pathish - declared} not declared"
    if roles.folders or roles.either:
        assert "force" in dests, f"{prog} {name}: an output folder without --force"
