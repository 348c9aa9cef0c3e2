"""The data-safety corpus, the environment's failures (issue 24, items 4 and 7): a full disk, a
read-only file system, a refused permission, a vanished folder. Each is one line naming the output
the user asked for (never our temporary name) and the cause, exit code 1 (2 where it is found before
any work), and nothing half-written.

A full disk and a read-only file system are real: a small tmpfs mounted by the test (root on Linux,
as here and in CI; elsewhere those two tests are skipped, saying why). The refused permission and the
vanished folder are injected at the system call, since root is never refused a permission.
"""
from __future__ import annotations

import errno
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from _safety import assert_kept, assert_one_line, calibration_table, run_main, snapshot

import swarmfit.cli.run
import swarmfit.io


def _points(tmp: Path) -> tuple[Path, Path]:
    pts = np.column_stack([np.cos(np.arange(12.0)), np.sin(2 * np.arange(12.0))])
    a, b = tmp / "a.csv", tmp / "b.csv"
    a.write_text("x,y\n" + "".join(f"{x:.6f},{y:.6f}\n" for x, y in pts))
    b.write_text("x,y\n" + "".join(f"{x + 0.5:.6f},{y - 0.2:.6f}\n" for x, y in pts))
    return a, b


@pytest.fixture
def small_disk(tmp_path):
    """A 512 KiB tmpfs at ``tmp_path / "disk"``, unmounted afterwards."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k,mode=0755", "tmpfs", str(disk)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def _fill(disk: Path, leave: int = 0) -> None:
    """Fill ``disk`` up to ``leave`` bytes."""
    fd = os.open(disk / "filler.bin", os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while True:
            os.write(fd, b"\0" * 4096)
    except OSError as exc:
        assert exc.errno == errno.ENOSPC
    finally:
        os.close(fd)
    if leave:
        os.truncate(disk / "filler.bin", os.path.getsize(disk / "filler.bin") - leave)


def test_a_full_disk_names_the_output_and_the_cause_and_leaves_nothing(tmp_path, small_disk, capsys):
    cal = calibration_table(tmp_path / "cal.csv")
    _fill(small_disk, leave=8192)         # room for a little, not for the 150 kB lookup table
    before, inputs = snapshot(small_disk), snapshot(tmp_path / "cal.csv")
    code, out, err = run_main("microcal", ["focus-fit", cal, "-o", small_disk / "cal.json"], capsys)
    assert code == 1 and out == ""
    line = assert_one_line(err, "microcal", "No space left on device", "cannot write output")
    assert str(small_disk / "cal.lookup.csv") in line or str(small_disk / "cal.json") in line
    assert ".tmp" not in line
    assert_kept(before, small_disk)       # neither file, no temporary
    assert snapshot(tmp_path / "cal.csv") == inputs


def test_a_full_disk_under_a_save_folder_names_it_and_leaves_no_half_folder(tmp_path, small_disk, capsys):
    a, b = _points(tmp_path)
    save = small_disk / "results"
    assert run_main("microcal", ["register-points", a, b, "--save", save], capsys)[0] == 0
    _fill(small_disk)
    before = snapshot(small_disk)
    code, _, err = run_main("microcal", ["register-points", a, b, "--save", save], capsys)
    assert code == 1
    line = assert_one_line(err, "microcal", "No space left on device", str(save / "register-points"))
    assert ".tmp" not in line
    assert_kept(before, small_disk)       # the earlier result is whole, nothing beside it
    code, _, err = run_main("microcal", ["register-points", a, b, "--save", small_disk / "new"], capsys)
    assert code == 1
    assert_one_line(err, "microcal", "No space left on device", str(small_disk / "new"))
    assert_kept(before, small_disk)       # not even the new folder is left behind


def test_a_read_only_file_system_is_refused_before_any_work(tmp_path, small_disk, capsys):
    cal = calibration_table(tmp_path / "cal.csv")
    subprocess.run(["mount", "-o", "remount,ro", str(small_disk)], check=True)
    code, _, err = run_main("microcal", ["focus-fit", cal, "-o", small_disk / "cal.json"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", str(small_disk / "cal.json"), "not writable")
    assert os.listdir(small_disk) == []


def _refuse_rename(monkeypatch, err: int, strerror: str):
    """``os.replace`` in swarmfit.io refuses with ``err`` (as a file system would)."""
    real = os.replace

    def refused(src, dst, *a, **k):
        if Path(src).name.startswith("."):          # our temporaries only
            raise OSError(err, strerror, str(src))
        return real(src, dst, *a, **k)

    monkeypatch.setattr(swarmfit.io.os, "replace", refused)


@pytest.mark.parametrize("err, cause", [(errno.EACCES, "Permission denied"), (errno.EROFS, "Read-only file system"),
                                        (errno.EDQUOT, "Disk quota exceeded"), (errno.EIO, "Input/output error")])
def test_a_refused_rename_names_the_output_not_the_temporary(tmp_path, monkeypatch, capsys, err, cause):
    cal = calibration_table(tmp_path / "cal.csv")
    before = snapshot(tmp_path)
    _refuse_rename(monkeypatch, err, cause)
    code, _, line = run_main("microcal", ["focus-fit", cal, "-o", tmp_path / "cal.json"], capsys)
    assert code in (1, 2)
    line = assert_one_line(line, "microcal", cause, "cannot write output")
    assert str(tmp_path / "cal.json") in line or str(tmp_path / "cal.lookup.csv") in line
    assert ".tmp" not in line
    assert_kept(before, tmp_path)


def test_an_output_folder_that_vanishes_while_writing_is_one_line(tmp_path, monkeypatch, capsys):
    a, b = _points(tmp_path)
    real = swarmfit.io._swap_in

    def vanish(tmp, path):
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", str(path.parent))

    monkeypatch.setattr(swarmfit.io, "_swap_in", vanish)
    code, _, err = run_main("microcal", ["register-points", a, b, "--save", tmp_path / "res"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "No such file or directory", str(tmp_path / "res"))
    monkeypatch.setattr(swarmfit.io, "_swap_in", real)
    assert not (tmp_path / "res").exists()          # the folder made for it goes again, temporaries too


def test_a_vanished_input_is_one_line_naming_it(tmp_path, capsys):
    cal = tmp_path / "gone.csv"
    code, _, err = run_main("microcal", ["focus-fit", cal, "-o", tmp_path / "cal.json"], capsys)
    assert code == 2
    assert_one_line(err, "microcal", "gone.csv")


def test_an_os_error_naming_a_path_is_one_line_exit_1_not_an_internal_error(capsys):
    def body():
        raise OSError(errno.EIO, "Input/output error", "/data/stroke.csv")

    assert swarmfit.cli.run.run_cli(body, "puttstat") == 1
    assert_one_line(capsys.readouterr().err, "puttstat", "/data/stroke.csv: Input/output error")


def test_a_stop_signal_that_a_library_turned_into_another_error_is_still_a_stop(capsys):
    # a KeyboardInterrupt raised inside a C extension's initialisation comes out as
    # "ImportError: initialization failed": after a SIGTERM that is the SIGTERM, not an internal error
    import signal

    def body():
        try:
            signal.raise_signal(signal.SIGTERM)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    assert swarmfit.cli.run.run_cli(body, "puttstat") == 143
    assert capsys.readouterr().err == "puttstat: terminated by SIGTERM\n"
