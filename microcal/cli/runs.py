"""Repeated seeded runs of the microcal commands on the shared runner (issue 15: long work, scale-out).

Every ``--runs N`` of ``focus-fit``, ``colour``, ``match``, ``register-points`` and ``distortion``
sends its seeded searches to :mod:`swarmfit.runner` through the library's ``repeat_<task>``
(:func:`swarmfit.repeat`, or :func:`swarmfit.runner.run_units` for ``match``), with the
settings of :meth:`RunOptions.keywords`: ``--executor serial|processes|dask``,
``--scheduler ADDRESS`` (a Dask cluster; a LocalCluster when ``--executor dask`` has no address),
``--workers N``, a progress bar on a terminal (none with ``--quiet`` or when stderr is piped).
With ``--save DIR`` every finished run is checkpointed at once in ``DIR/<task>.runs/``: an
interrupted command rerun with the same arguments computes only the missing runs and ends with
the same results as an uninterrupted run; a rerun with other arguments (inputs, seed, options,
number of runs) into the same folder is refused unless ``--force``. The calibration report
skips these folders (they hold no ``result.json``). The results are the same on every
executor and with or without the checkpoint: run ``k`` always has the seed
:func:`swarmfit.repeat` gives it.

Deterministic methods (the closed forms and robust fits) compute each run in-process.

Examples
--------
>>> p = argparse.ArgumentParser()
>>> add_runs_options(p)
>>> a = p.parse_args(["--runs", "3", "--executor", "processes", "--workers", "2"])
>>> a.runs, a.executor, a.workers, a.force
(3, 'processes', 2, False)
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from swarmfit.cli.execution_options import add_execution_options, execution_from_args
from swarmfit.cli.framework import detail, is_quiet, note, positive_int
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution
from swarmfit.io import read_json
from swarmfit.outputs import record_entries
from swarmfit.runner import Checkpoint

__all__ = ["RunOptions", "add_runs_options", "run_options", "input_digest", "checkpoint_dir", "saved_seed"]


def add_runs_options(parser: argparse.ArgumentParser, help_text: str = "repeat the fit with N derived seeds") -> None:
    """``--runs N`` and the runner's ``--executor``, ``--scheduler``, ``--workers`` and ``--force``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A command's parser.
    help_text : str
        What ``--runs`` does for this command.
    """
    parser.add_argument("--runs", type=positive_int, default=None, metavar="N",
                        help=f"{help_text}, sent to --executor; with --save DIR each finished run is kept in "
                             f"DIR/<task>.runs at once, and the same command resumes an interrupted run")
    add_execution_options(parser)


def input_digest(path: str | os.PathLike) -> dict:
    """Name, size and SHA-256 of an input file: what a checkpoint's signature records of it.

    Parameters
    ----------
    path : path

    Returns
    -------
    dict
        ``{"file", "size", "sha256"}``.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "a.csv"; _ = p.write_text("x,y\\n1,2\\n")
    >>> input_digest(p)["size"]
    8
    """
    import hashlib  # lazy: only hashing an input needs it; command start-up stays fast

    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return {"file": os.fspath(path), "size": os.path.getsize(path), "sha256": digest.hexdigest()}


def checkpoint_dir(save_dir: str | os.PathLike, name: str) -> Path:
    """``DIR/<name>.runs``: the checkpoint of the runs of the task saved as ``DIR/<name>``.

    Parameters
    ----------
    save_dir : path
        The ``--save`` folder.
    name : str
        The saved task's folder name.

    Returns
    -------
    Path

    Examples
    --------
    >>> checkpoint_dir("results", "colour").as_posix()
    'results/colour.runs'
    """
    return Path(save_dir) / f"{name}.runs"


def saved_seed(save_dir: str | os.PathLike | None, name: str) -> int | None:
    """The seed recorded by the checkpoint ``DIR/<name>.runs`` (None when there is none).

    A command whose seed is drawn when ``--seed`` is not given resumes with this seed.

    Parameters
    ----------
    save_dir : path or None
        The ``--save`` folder.
    name : str
        The saved task's folder name.

    Returns
    -------
    int or None
    """
    if not save_dir:
        return None
    try:
        seed = read_json(checkpoint_dir(save_dir, name) / "checkpoint.json", "checkpoint")["signature"]["seed"]
    except (FileNotFoundError, UserInputError, KeyError, TypeError):
        return None
    return seed if isinstance(seed, int) else None


@dataclass
class RunOptions:
    """Where and how a command's repeated runs go.

    Attributes
    ----------
    executor : str
        ``"serial"``, ``"processes"`` or ``"dask"``.
    scheduler : str or None
        A Dask scheduler address.
    workers : int or None
        Worker processes.
    progress : bool
        A progress bar on stderr.
    checkpoint : swarmfit.runner.Checkpoint or None
        Where each finished run is saved (``--save``).

    Used as a context manager (``with run_options(...) as runner:``), a checkpoint folder made
    for this command is removed again when the command fails before saving any run: a
    user's mistake leaves nothing behind. Saved runs (Ctrl-C part-way) are kept.
    """

    executor: str = "serial"
    scheduler: str | None = None
    workers: int | None = None
    progress: bool = False
    checkpoint: Checkpoint | None = None
    made: list = field(default_factory=list, repr=False)

    def __enter__(self) -> "RunOptions":
        return self

    def __exit__(self, kind, exc, tb) -> bool:
        if kind is not None and self.checkpoint is not None and not self.checkpoint.keys():
            for folder in reversed(self.made):
                shutil.rmtree(folder, ignore_errors=True)
        return False

    def execution(self) -> Execution:
        """The settings as the library's ``execution=`` (:class:`swarmfit.execution.Execution`).

        Returns
        -------
        swarmfit.execution.Execution
        """
        return Execution(executor=self.executor, scheduler=self.scheduler, workers=self.workers,
                         progress=self.progress)

    def keywords(self) -> dict:
        """Keywords of the library's ``repeat_<task>`` functions.

        Returns
        -------
        dict
            ``execution`` (:meth:`execution`) and ``checkpoint``.
        """
        return {"execution": self.execution(), "checkpoint": self.checkpoint}


def run_options(args: argparse.Namespace, task: str, *, inputs: Mapping[str, Any], settings: Mapping[str, Any],
                seed: int | None, checkpoint: bool = True, name: str | None = None) -> RunOptions:
    """The :class:`RunOptions` of a command's arguments; with ``--save DIR`` (and ``checkpoint``) the
    checkpoint ``DIR/<name>.runs`` is opened (refused when it holds other arguments, unless ``--force``).

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments (``--executor``, ``--scheduler``, ``--workers``, ``--force``,
        ``--save``, ``--quiet``).
    task : str
        The task (the saved folder's default name).
    inputs : mapping
        Input files by role (their contents go into the signature: a changed file is another run).
    settings : mapping
        Every option that changes the results, the number of runs included.
    seed : int or None
        The study seed.
    checkpoint : bool
        Open the checkpoint (False for runs computed in-process by a deterministic method).
    name : str, optional
        The saved folder's name (default ``task``).

    Returns
    -------
    RunOptions
    """
    ex = execution_from_args(args)
    out = RunOptions(executor=ex.executor, scheduler=ex.scheduler, workers=ex.workers,
                     progress=not is_quiet(args) and sys.stderr.isatty())
    if checkpoint and getattr(args, "save", None):
        signature = {"task": task, "seed": seed, "settings": _plain(settings),
                     "inputs": {role: input_digest(p) for role, p in inputs.items() if p is not None}}
        folder = checkpoint_dir(args.save, name or task)
        out.made = [p for p in (Path(args.save), folder) if not p.exists()]
        Path(args.save).mkdir(exist_ok=True)
        record_entries(args.save, [folder.name])
        out.checkpoint = Checkpoint(folder, signature, force=bool(getattr(args, "force", False)))
        if out.checkpoint.resumed:
            note(args, f"resuming: {out.checkpoint.resumed} of {settings.get('runs')} runs already saved in {folder}")
    where = out.scheduler or out.executor
    detail(args, f"{settings.get('runs')} runs on {where}" + (f" ({out.workers} workers)" if out.workers else "")
           + (f", each saved in {out.checkpoint.folder} when it finishes" if out.checkpoint else
              ", not saved (no --save)" if checkpoint else ", computed in-process (a deterministic method)"))
    return out


def _plain(obj: Any) -> Any:
    """JSON values (tuples as lists), so that a signature compares equal after its round trip."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        return obj.item()
    return obj
