"""The steps of a demo: commands run in-process with their output kept in log files, one
progress line per step, and plain text tables for the summary.

Used by ``puttstat demo`` and ``microcal demo`` (``make demo``), which must print a short
account of what they did, not the JSON of every command: each command's standard output goes
to ``FOLDER/logs/NAME.txt`` and its command line to ``FOLDER/commands.txt`` (so any step can
be rerun by hand), and the terminal gets one line per step with its wall time.

Examples
--------
>>> import tempfile
>>> log = StepLog(tempfile.mkdtemp(), "tool", total=1, stream=None)
>>> log.run(lambda argv: print("out", *argv) or 0, ["echo", "hi"], "echo", label="say hi")
'out echo hi\\n'
>>> print(text_table([["a", 1.5], ["bb", 10]], ["name", "value"]))
name  value
----  -----
a       1.5
bb       10
"""
from __future__ import annotations

import contextlib
import io
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Callable, Iterator, Sequence, TextIO

from ..errors import Interrupted
from ..io import write_text_atomic
from ..outputs import record_entries
from ..signals import WORKER_SIGNALS

__all__ = ["StepFailed", "StepLog", "text_table"]


#: the exit codes of a command stopped by Ctrl-C, SIGTERM or SIGHUP (128 + the signal)
INTERRUPTED_CODES = frozenset(128 + int(s) for s in WORKER_SIGNALS)


class StepFailed(RuntimeError):
    """A command of a demo ended with a non-zero exit code (its one-line error is on stderr)."""


class StepLog:
    """Numbered progress lines and in-process commands with logged output.

    Parameters
    ----------
    folder : path
        Where ``logs/`` and ``commands.txt`` go (created).
    prog : str
        The program whose ``main`` the commands call (for the logged command lines).
    total : int, optional
        Number of steps, for ``[i/total]``.
    stream : text stream or None
        Where progress lines go (default ``sys.stdout``; None: nowhere).
    """

    def __init__(self, folder: str | os.PathLike, prog: str, total: int | None = None,
                 stream: TextIO | None = sys.stdout):
        self.folder = Path(folder)
        self.prog = prog
        self.total = total
        self.stream = stream
        self.count = 0
        self.commands: list[str] = []
        self.times: dict[str, float] = {}

    def say(self, text: str) -> None:
        """Print one line (nothing with ``stream=None``).

        Parameters
        ----------
        text : str
        """
        if self.stream is not None:
            print(text, file=self.stream, flush=True)

    @contextlib.contextmanager
    def step(self, label: str) -> Iterator[None]:
        """Time the block and print ``[i/n] label ... seconds`` when it ends.

        Parameters
        ----------
        label : str
            What the step does (also the key of :attr:`times`).

        Yields
        ------
        None
        """
        t0 = time.perf_counter()
        yield
        self.done(label, time.perf_counter() - t0)

    def done(self, label: str, seconds: float) -> None:
        """Count a step timed elsewhere (e.g. in a thread beside another step) and print its line,
        as :meth:`step` does when its block ends.

        Parameters
        ----------
        label : str
        seconds : float

        Examples
        --------
        >>> import tempfile
        >>> log = StepLog(tempfile.mkdtemp(), "demo", total=2, stream=None)
        >>> log.done("a step", 1.25)
        >>> log.count, log.times
        (1, {'a step': 1.25})
        """
        self.count += 1
        self.times[label] = seconds
        where = f"[{self.count}/{self.total}]" if self.total else f"[{self.count}]"
        self.say(f"  {where:>7} {label:<68} {seconds:6.1f} s")

    def run(self, main: Callable[[list[str]], int], argv: Sequence[str], name: str,
            label: str | None = None) -> str:
        """Run ``main(argv)`` with its standard output kept in ``logs/NAME.txt``; returns that
        output. The command line is appended to ``commands.txt``; with ``label`` the call is a
        step of its own (timed, one progress line).

        Parameters
        ----------
        main : callable
            The program's ``main(argv) -> exit code``.
        argv : sequence
            Its arguments (made strings).
        name : str
            The log file's name (``logs/NAME.txt``).
        label : str, optional
            Make the call a step with this label.

        Returns
        -------
        str
            What the command printed.

        Raises
        ------
        StepFailed
            A non-zero exit code.
        swarmfit.errors.Interrupted
            The command was stopped by Ctrl-C, SIGTERM or SIGHUP (its line, above, says what it
            saved): the demo stops as that command did, with its exit code.
        """
        argv = [str(a) for a in argv]
        line = f"{self.prog} {shlex.join(argv)}"
        self.commands.append(line)
        logs = self.folder / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        record_entries(self.folder, ["commands.txt", "logs"])
        write_text_atomic(self.folder / "commands.txt", "\n".join(self.commands) + "\n")
        buf = io.StringIO()
        with self.step(label) if label else contextlib.nullcontext(), contextlib.redirect_stdout(buf):
            code = main(argv)
        log = write_text_atomic(logs / f"{name}.txt", buf.getvalue())
        if code in INTERRUPTED_CODES:
            raise Interrupted(f"interrupted during demo step '{line}' (what it saved is above)")
        if code != 0:
            raise StepFailed(f"demo step '{line}' failed with exit code {code} (its error is above, "
                             f"its output in {log})")
        return buf.getvalue()


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def text_table(rows: Sequence[Sequence], headers: Sequence[str], indent: str = "") -> str:
    """Rows as aligned plain text under a header and a rule (numbers right-aligned).

    Parameters
    ----------
    rows : sequence of sequences
        Cells: strings, ints, floats (4 significant digits) or anything printable; a column
        whose cells are all numbers (or strings of numbers) is right-aligned.
    headers : sequence of str
    indent : str
        Put before every line.

    Returns
    -------
    str
    """
    cells = [[_cell(v) for v in r] for r in rows]
    numeric = [bool(cells) and all(_is_number(r[j]) for r in cells) for j in range(len(headers))]
    width = [max([len(h)] + [len(r[j]) for r in cells]) for j, h in enumerate(headers)]

    def fmt(row):
        parts = [c.rjust(w) if num else c.ljust(w) for c, w, num in zip(row, width, numeric)]
        return (indent + "  ".join(parts)).rstrip()

    return "\n".join([fmt(headers), fmt(["-" * w for w in width]), *(fmt(r) for r in cells)])
