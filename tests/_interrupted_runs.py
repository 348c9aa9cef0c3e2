"""Helpers of the tests that interrupt a command part-way (a signal to a subprocess) and resume it:
the units it saved, the study it wrote, its results without their timings. Shared by
tests/safety/test_signals.py, tests/puttstat/test_cli_study.py and tests/microcal/test_cli_runs.py."""
from __future__ import annotations

from pathlib import Path

import numpy as np

#: what ``puttstat study`` writes besides ``trials.npz``, byte for byte the same after a resume
STUDY_OUTPUTS = ("fits.csv", "signatures.csv", "evaluation.json", "model.json")


def finished_units(folder: Path) -> dict[str, tuple]:
    """The complete unit files of a checkpoint folder (an atomic save's ``.NAME.XXXX.tmp.pkl`` is not
    one): name -> (inode, mtime), so a test sees whether a rerun rewrote one."""
    found = {}
    for p in (folder / "units").glob("*.pkl") if (folder / "units").is_dir() else ():
        try:
            if not p.name.startswith("."):
                found[p.name] = (p.stat().st_ino, p.stat().st_mtime_ns)
        except FileNotFoundError:          # renamed or removed while we looked
            pass
    return found


def same_study(out: Path, ref: Path) -> None:
    """Assert that the study saved in ``out`` is the one in ``ref``: every output byte for byte, the
    trial arrays equal."""
    for name in STUDY_OUTPUTS:
        got, want = (out / name).read_bytes(), (ref / name).read_bytes()
        assert got == want, f"{name}: first difference {_first_difference(got, want)}"
    with np.load(out / "trials.npz") as a, np.load(ref / "trials.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])


def untimed(obj):
    """A JSON result without its timings (keys ending ``time_s``: the one thing that differs between
    runs of the same work)."""
    if isinstance(obj, dict):
        return {k: untimed(v) for k, v in obj.items() if not k.endswith("time_s")}
    if isinstance(obj, list):
        return [untimed(v) for v in obj]
    return obj


def _first_difference(got: bytes, want: bytes) -> str:
    """Where two text files first differ: the line number and both lines (for a failing test's message)."""
    a, b = got.decode(errors="replace").splitlines(), want.decode(errors="replace").splitlines()
    for k, (x, y) in enumerate(zip(a, b), start=1):
        if x != y:
            return f"at line {k}: {x[:300]!r} (resumed) against {y[:300]!r} (uninterrupted)"
    return f"in length: {len(a)} lines against {len(b)}"
