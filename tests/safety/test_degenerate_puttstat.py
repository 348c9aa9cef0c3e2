"""The data-safety corpus (issue 24), puttstat: degenerate data is named, never answered.

A repeated column, a value too large to compute with (in a file or an option), the same input
twice, copied trials, a player whose trials are one stroke: exit 2 and one line naming the file,
row, column or player, nothing written, the inputs byte-identical. A dangling link in a study is
listed in ``excluded`` with a note and the study goes on. Every case runs with numpy's warnings
(RuntimeWarning) turned into errors, so a warning printed on the way fails it.
"""
from __future__ import annotations

import json
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
from _safety import assert_kept, assert_one_line, run_main, snapshot

#: a small study: clean strokes, fitted fast without posteriors or figures, in this process
STUDY = ["--no-posterior", "--no-figures", "--workers", "1", "--seed", "1"]


@pytest.fixture(autouse=True)
def _numpy_warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        yield


def stroke(j: int, n: int = 150) -> str:
    """Trial ``j``: a clean stroke (backswing, downswing, follow-through), amplitude and tempo
    changing with ``j``."""
    return "frame,x_cm\n" + "".join(f"{i},{-(8 + 0.3 * j) * np.sin(np.pi * i / (100 + 2 * j)):.4f}\n"
                                    for i in range(n))


def with_row(text: str, row: int, line: str) -> str:
    """``text`` with data row ``row`` (1-based) replaced by ``line``."""
    lines = text.splitlines()
    lines[row] = line
    return "\n".join(lines) + "\n"


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def study_folder(root: Path, players=("ann", "bob"), n: int = 4) -> Path:
    data = root / "study"
    for p, player in enumerate(players):
        for k in range(n):
            write(data / player / f"trial_{k + 1:02d}.csv", stroke(7 * p + k))
    return data


def refused(prog_argv, root: Path, capsys, *words) -> str:
    """Run ``puttstat ARGV``: exit 2, one line holding ``words``, ``root`` exactly as before."""
    before = snapshot(root)
    code, out, err = run_main("puttstat", prog_argv, capsys)
    assert code == 2, err
    line = assert_one_line(err, "puttstat", *words)
    assert out == ""
    assert_kept(before, root)
    return line


# ---------------------------------------------------------------- a repeated column
@pytest.mark.parametrize("command", [["fit"], ["compare-models", "--criterion", "bic"],
                                     ["compare-optimisers", "--methods", "varpro", "--runs", "1"]])
def test_a_repeated_x_cm_column_is_named(tmp_path, capsys, command):
    text = "frame,x_cm,x_cm\n" + "".join(f"{ln},{ln.split(',')[1]}\n" for ln in stroke(0).splitlines()[1:])
    cloud = write(tmp_path / "stroke.csv", text)
    refused([*command, cloud], tmp_path, capsys, "stroke.csv", "column 'x_cm' appears twice (columns 2 and 3)")


def test_a_repeated_frame_column_is_named(tmp_path, capsys):
    cloud = write(tmp_path / "stroke.csv", "frame,x_cm,frame\n0,0,5\n1,-1,6\n")
    refused(["fit", cloud], tmp_path, capsys, "stroke.csv", "column 'frame' appears twice (columns 1 and 3)")


# ---------------------------------------------------------------- values too large to compute with
@pytest.mark.parametrize("row, line, words", [
    (6, "5,1e300", ["row 6", "x_cm", "1e+300"]),
    (6, "5,-1e200", ["row 6", "x_cm", "-1e+200"]),
    (150, "1e300,0.0", ["row 150", "frame", "1e+300"]),       # was an int64 overflow
    (150, "1000000000000,0.0", ["row 150", "frame", "1e+12"]),  # was a 29 TiB allocation
])
@pytest.mark.parametrize("command", [["fit"], ["compare-models", "--criterion", "bic"]])
def test_a_value_too_large_is_named_by_file_row_and_column(tmp_path, capsys, command, row, line, words):
    cloud = write(tmp_path / "stroke.csv", with_row(stroke(0), row, line))
    refused([*command, cloud], tmp_path, capsys, "stroke.csv", *words)


def test_a_source_frame_too_large_is_named(tmp_path, capsys):
    cloud = write(tmp_path / "stroke.csv", "frame,source_frame,x_cm\n0,1e300,0\n1,2,-1\n")
    refused(["fit", cloud], tmp_path, capsys, "stroke.csv", "row 1", "source_frame")


@pytest.mark.parametrize("option, value", [("--fps", "1e300"), ("--fps", "1e-300"), ("--fps", "0.5")])
@pytest.mark.parametrize("command", ["fit", "compare-models"])
def test_a_frame_rate_out_of_range_is_refused(tmp_path, capsys, command, option, value):
    cloud = write(tmp_path / "stroke.csv", stroke(0))
    refused([command, cloud, option, value], tmp_path, capsys, "--fps", "between 1 and 1e+06")


@pytest.mark.parametrize("scale, words", [
    (["--px-per-cm", "1e-300"], ["px-per-cm", "between 0.01 and 10000"]),   # wrote x_cm of 1e303
    (["--px-per-cm", "1e300"], ["px-per-cm", "between 0.01 and 10000"]),    # wrote zeros
    (["--reference-px", "1e300", "--reference-mm", "1e-300"], ["--reference-px / --reference-mm"]),
    (["--px-per-cm", "2", "--fps", "1e300"], ["--fps"]),                   # was an internal error
    (["--px-per-cm", "2", "--min-rest", "1e300"], ["min-rest", "600"]),    # was an internal error
])
def test_detect_options_out_of_range_are_refused(tmp_path, capsys, scale, words):
    import imageio.v3 as iio

    frames = tmp_path / "frames"
    frames.mkdir()
    for k in range(3):
        iio.imwrite(frames / f"f{k}.png", np.zeros((16, 16, 3), np.uint8))
    argv = ["detect", frames, "--roi", "0,0,16,16", "--rgb-min", "150,0,0", "--rgb-max", "255,90,90", *scale,
            "-o", tmp_path / "out.csv"]
    refused(argv, tmp_path, capsys, *words)


@pytest.mark.parametrize("field, value", [("fps", 1e300), ("px_per_cm", 1e-300)])
def test_a_study_config_out_of_range_is_refused(tmp_path, capsys, field, value):
    data = study_folder(tmp_path)
    config = write(tmp_path / "config.json", json.dumps({field: value}))
    refused(["study", data, "--config", config, "-o", tmp_path / "model", *STUDY], tmp_path, capsys,
            "config.json", field)


# ---------------------------------------------------------------- the same input twice
def _twice(tmp_path: Path, how: str) -> list:
    a = write(tmp_path / "a.csv", stroke(0))
    if how == "same":
        return [a, a]
    if how == "dot":
        return ["a.csv", "./a.csv"]
    if how == "link":
        (tmp_path / "l.csv").symlink_to(a)
        return [a, tmp_path / "l.csv"]
    write(tmp_path / "copy.csv", stroke(0))
    return [a, tmp_path / "copy.csv"]


@pytest.mark.parametrize("how", ["same", "dot", "link", "copy"])
def test_compare_optimisers_refuses_one_stroke_twice(tmp_path, capsys, monkeypatch, how):
    monkeypatch.chdir(tmp_path)
    paths = _twice(tmp_path, how)
    refused(["compare-optimisers", *paths, "--methods", "varpro", "--runs", "1", "-o", tmp_path / "cmp"],
            tmp_path, capsys, str(paths[1]), "given twice" if how != "copy" else "byte-identical")


@pytest.mark.parametrize("how", ["same", "dot", "link"])
@pytest.mark.parametrize("command", [["fit"], ["attribute", "--model", "no-model"]])
def test_fit_and_attribute_refuse_the_same_file_twice(tmp_path, capsys, monkeypatch, command, how):
    monkeypatch.chdir(tmp_path)
    paths = _twice(tmp_path, how)
    refused([*command, *paths], tmp_path, capsys, str(paths[1]), "given twice")


def test_a_study_with_a_copied_trial_is_refused_naming_both(tmp_path, capsys):
    data = study_folder(tmp_path, n=5)
    (data / "bob" / "trial_05.csv").write_text((data / "ann" / "trial_02.csv").read_text())
    refused(["study", data, "-o", tmp_path / "model", *STUDY], tmp_path, capsys,
            "bob/trial_05.csv", "ann/trial_02.csv", "byte-identical")


def test_a_study_with_a_link_to_another_trial_is_refused(tmp_path, capsys):
    data = study_folder(tmp_path, n=5)
    os.symlink("trial_01.csv", data / "ann" / "trial_06.csv")
    refused(["study", data, "-o", tmp_path / "model", *STUDY], tmp_path, capsys,
            "ann/trial_06.csv", "the same file as", "ann/trial_01.csv")


# ---------------------------------------------------------------- a player of copies
def test_a_player_whose_trials_are_one_stroke_is_refused_naming_it(tmp_path, capsys):
    """The same stroke exported four times (other bytes, the same numbers): was "internal error:
    All the 15 fits failed" (the QDA baseline)."""
    data = study_folder(tmp_path, players=("ann", "bob", "cid"))
    for k, f in enumerate(sorted((data / "bob").iterdir())):
        f.write_text(stroke(5) + "\n" * k)
    refused(["study", data, "-o", tmp_path / "model", *STUDY], tmp_path, capsys,
            "study/bob", "only 1 distinct stroke", "trial_01 and trial_02")


# ---------------------------------------------------------------- excluded, named: the study goes on
def test_dangling_links_and_a_repeated_column_are_listed_in_excluded_with_a_note(tmp_path, capsys):
    """A trial's link and a player folder's link whose targets are gone (were skipped without a
    word), and a trial with a repeated column: each excluded with its reason, a note each."""
    data = study_folder(tmp_path, n=5)
    (data / "ann" / "trial_06.csv").symlink_to(tmp_path / "moved" / "trial_06.csv")
    (data / "dan").symlink_to(tmp_path / "external-disk" / "dan")
    bad = data / "bob" / "trial_03.csv"
    bad.write_text("frame,x_cm,x_cm\n" + "".join(f"{ln},0\n" for ln in bad.read_text().splitlines()[1:]))
    before = snapshot(data)
    code, out, err = run_main("puttstat", ["study", data, "-o", tmp_path / "model", *STUDY], capsys)
    assert code == 0, err
    reasons = [f"dangling link to {tmp_path / 'moved' / 'trial_06.csv'}",
               f"{bad}: column 'x_cm' appears twice (columns 2 and 3)",
               f"player folder: dangling link to {tmp_path / 'external-disk' / 'dan'}"]
    files = [data / "ann" / "trial_06.csv", bad, data / "dan"]
    assert err.splitlines() == [f"puttstat study: note: excluded {f}: {r}" for f, r in zip(files, reasons)]
    evaluation = json.loads((tmp_path / "model" / "evaluation.json").read_text())
    assert evaluation["excluded"] == [{"player": p, "trial": t, "file": str(f), "reason": r} for p, t, f, r in
                                      zip(("ann", "bob", "dan"), ("trial_06", "trial_03", ""), files, reasons)]
    assert sorted(evaluation["players"]) == ["ann", "bob"] and "excluded trials: 3" in out
    assert_kept(before, data)


def test_quiet_keeps_the_dangling_link_note_and_names_it_in_the_error(tmp_path, capsys):
    """bob left with 3 trials by a dangling link: --quiet prints only the error, which names the link."""
    data = study_folder(tmp_path, n=4)
    (data / "bob" / "trial_04.csv").unlink()
    (data / "bob" / "trial_04.csv").symlink_to(tmp_path / "moved.csv")
    refused(["study", data, "-o", tmp_path / "model", *STUDY, "-q"], tmp_path, capsys,
            "study/bob", "only 3 usable trial(s)", f"dangling link to {tmp_path / 'moved.csv'}")


def tiny_model(folder: Path, edit) -> Path:
    """A real attribution model (two players, the phase features) saved in ``folder``, ``edit``ed."""
    from puttstat.attribution.features import feature_set
    from puttstat.attribution.training import fit_attribution

    names = feature_set("phases", 3)
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(m, 1.0, size=(6, len(names))) for m in (0.0, 3.0)])
    model = fit_attribution(X, np.repeat(["ann", "bob"], 6), feature_names=names, seed=0)
    model.info["fit"] = {"method": "varpro", "components": 3, "fps": 210.0}
    obj = model.to_json()
    edit(obj)
    write(folder / "model.json", json.dumps(obj))
    return folder


def _fps(obj):
    obj["info"]["fit"]["fps"] = 1e300


def _mean(obj):
    obj["means"][0][0] = 1e200


@pytest.mark.parametrize("edit, words", [
    (_fps, ["model: fit: fps", "1e+300"]),           # named the stroke, not the model
    (_mean, ["model.json: means", "1e+200"]),       # overflowed with a numpy warning
])
def test_attribute_refuses_a_model_too_large_to_compute_with(tmp_path, capsys, edit, words):
    model = tiny_model(tmp_path / "model", edit)
    cloud = write(tmp_path / "stroke.csv", stroke(0))
    refused(["attribute", cloud, "--model", model], tmp_path, capsys, *words)


@pytest.mark.parametrize("unknown", ["study", "."])
def test_an_unknown_folder_holding_the_study_is_refused(tmp_path, capsys, monkeypatch, unknown):
    """Its strokes would be the known players' own (was 'given twice' naming a trial)."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    study_folder(work)
    # the output outside "." (inside it, the output check refuses first, naming the output)
    refused(["study", "study", "--unknown", unknown, "-o", "../model", *STUDY], tmp_path, capsys,
            f"unknown {unknown}", "study folder")


@pytest.mark.parametrize("command", [["fit"], ["compare-models", "--criterion", "bic"]])
def test_a_dangling_link_given_as_a_cloud_is_named_with_its_target(tmp_path, capsys, command):
    (tmp_path / "stroke.csv").symlink_to(tmp_path / "moved" / "stroke.csv")
    refused([*command, tmp_path / "stroke.csv"], tmp_path, capsys, "stroke.csv: dangling link to",
            str(tmp_path / "moved" / "stroke.csv"))
