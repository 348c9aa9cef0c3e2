"""The data-safety corpus, permissions (issue 24, items 6 and 7): files and folders are created with
the user's umask (0644/0755 under 022), atomic writes included, so colleagues on a shared machine read
a model.json as they read the fits.csv beside it; a replaced file keeps its mode."""
from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest
from _safety import calibration_table, run_main

from swarmfit.io import atomic_dir, write_files_atomic, write_json_atomic


@pytest.fixture(params=[0o022, 0o077, 0o002], ids=lambda m: f"umask{m:03o}")
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def _modes(root: Path) -> dict[str, int]:
    return {str(p.relative_to(root)): stat.S_IMODE(p.stat().st_mode) for p in root.rglob("*")}


def _expected(path: Path, mask: int) -> int:
    return (0o777 if path.is_dir() else 0o666) & ~mask


def _assert_umask_modes(root: Path, mask: int) -> None:
    wrong = {k: oct(v) for k, v in _modes(root).items() if v != _expected(root / k, mask)}
    assert not wrong, f"not {0o666 & ~mask:o}/{0o777 & ~mask:o}: {wrong}"


def test_atomic_files_and_folders_follow_the_umask(tmp_path, umask):
    write_json_atomic(tmp_path / "model.json", {"a": 1})
    with atomic_dir(tmp_path / "study") as tmp:
        (tmp / "fits.csv").write_text("x\n")
        write_json_atomic(tmp / "evaluation.json", {})
        (tmp / "figures").mkdir()
    write_files_atomic(tmp_path / "bench", {"runs.csv": lambda p: p.write_text("r\n")})
    _assert_umask_modes(tmp_path, umask)


def test_a_replaced_file_keeps_its_mode(tmp_path, umask):
    path = tmp_path / "shared.json"
    path.write_text("{}")
    path.chmod(0o664)
    write_json_atomic(path, {"b": 2})
    assert stat.S_IMODE(path.stat().st_mode) == 0o664


def test_commands_write_with_the_umask(tmp_path, umask, capsys):
    (tmp_path / "in").mkdir()
    cal = calibration_table(tmp_path / "in" / "cal.csv")
    out = tmp_path / "out"
    out.mkdir(mode=0o777 & ~umask)
    code, _, err = run_main("microcal", ["focus-fit", cal, "-o", out / "cal.json", "--save", out / "results"],
                            capsys)
    assert code == 0, err
    assert (out / "cal.json").is_file() and (out / "cal.lookup.csv").is_file()
    _assert_umask_modes(out, umask)
