"""The harness of the data-safety corpus (issue 24): situations in which a command could lose or silently damage
a user's data, for every program.

Each case builds its own files in a fresh folder (nothing committed), runs the real command line
and checks what the house promises: the exit code, exactly one line on stderr naming the file,
field, row or player and the cause (no traceback, no numpy warning), and that every file that
existed before the run is byte-identical afterwards (:func:`snapshot` before, :func:`assert_kept`
after). Where a command should succeed, it checks that the answer is right and the user's other
files are kept.

The corpus is one file per kind of situation in ``tests/safety/``: ``test_outputs.py`` (output
folders and files), ``test_images.py`` (depth kept), ``test_degenerate_puttstat.py`` and
``test_degenerate_microcal.py`` (degenerate data named, never answered), ``test_environment.py``
(a full disk, a refused permission, a vanished file), ``test_signals.py`` (SIGTERM, SIGHUP) and
``test_umask.py``.
"""
from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

from microcal.cli import main as microcal_main
from puttstat.cli import main as puttstat_main
from swarmfit.cli import main as swarmfit_main

MAINS = {"swarmfit": swarmfit_main, "puttstat": puttstat_main, "microcal": microcal_main}


# ---------------------------------------------------------------- the harness
def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry under ``root``: a file's bytes and mode, a link's target, a folder's mode.

    Parameters
    ----------
    root : Path

    Returns
    -------
    dict
        Relative path -> ("file", bytes, mode) | ("link", target) | ("dir", mode).
    """
    out: dict[str, tuple] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                out[rel] = ("dir", stat.S_IMODE(p.stat().st_mode))
            else:
                out[rel] = ("file", p.read_bytes(), stat.S_IMODE(p.stat().st_mode))
    return out


def assert_kept(before: dict[str, tuple], root: Path, *, exactly: bool = True) -> None:
    """Every entry of ``before`` is still there, unchanged; with ``exactly``, nothing new either
    (a refused command leaves nothing behind, not even a hidden temporary).

    Parameters
    ----------
    before : dict
        :func:`snapshot` taken before the run.
    root : Path
    exactly : bool
    """
    after = snapshot(root)
    changed = [k for k, v in before.items() if after.get(k) != v]
    assert not changed, f"changed or removed: {changed[:5]}"
    if exactly:
        new = sorted(set(after) - set(before))
        assert not new, f"left behind: {new[:5]}"


def run_main(prog: str, argv: list[str], capsys) -> tuple[int, str, str]:
    """Run ``PROG ARGV`` in-process; return (exit code, stdout, stderr).

    Parameters
    ----------
    prog : str
    argv : list of str
    capsys : pytest fixture

    Returns
    -------
    tuple
    """
    capsys.readouterr()
    try:
        code = MAINS[prog]([str(a) for a in argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return int(code or 0), out, err


def run_program(prog: str, argv: list[str], cwd: Path, **kw) -> subprocess.CompletedProcess:
    """Run ``python -m PROG ARGV`` as a subprocess (the real entry point, real signals).

    Parameters
    ----------
    prog : str
    argv : list of str
    cwd : Path
    **kw
        For :func:`subprocess.run`.

    Returns
    -------
    subprocess.CompletedProcess
    """
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    return subprocess.run([sys.executable, "-m", prog, *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, env=env, **kw)


def assert_one_line(err: str, prog: str, *words: str, kind: str = "error") -> str:
    """``err`` is exactly one line ``PROG: KIND: ...`` holding every one of ``words``.

    Parameters
    ----------
    err : str
        What the command printed on stderr.
    prog : str
    *words : str
        Each must occur in the line (the file, row, column, player, cause).
    kind : str
        ``"error"`` (the user's input), ``"internal error"`` must never be it.

    Returns
    -------
    str
        The line.
    """
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{err}"
    line = lines[0]
    assert re.match(rf"{prog}( [a-z-]+)*: {kind}: ", line), line
    assert "internal error" not in line and "Traceback" not in err, line
    for w in words:
        assert w in line, f"{w!r} not in {line!r}"
    return line


def calibration_table(path: Path) -> Path:
    """A small height-to-focus table (a quadratic with a little seeded noise), for ``focus-fit``.

    Parameters
    ----------
    path : Path

    Returns
    -------
    Path
    """
    import numpy as np

    h = np.linspace(0.1, 2.0, 40)
    y = 3 + 20 * h - 4 * h ** 2 + np.random.default_rng(4).normal(0, 0.3, h.size)
    path.write_text("height_mm,focus_steps\n" + "".join(f"{a:.4f},{b:.4f}\n" for a, b in zip(h, y)))
    return path
