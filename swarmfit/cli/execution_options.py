"""The execution options every command that runs units shares: ``--executor``, ``--scheduler``,
``--workers`` and ``--force``, read back as one :class:`swarmfit.execution.Execution`.

The library takes an :class:`~swarmfit.execution.Execution` (``execution=``); only this module
knows the flags. ``--quiet`` (the framework's) turns the progress bar off; otherwise the bar is
shown only when stderr is a terminal.

Examples
--------
>>> import argparse
>>> p = argparse.ArgumentParser()
>>> add_execution_options(p)
>>> ex = execution_from_args(p.parse_args(["--executor", "processes", "--workers", "2"]))
>>> ex.executor, ex.workers, ex.force
('processes', 2, False)
"""
from __future__ import annotations

import argparse
import sys

from ..errors import UserInputError
from ..execution import EXECUTORS, Execution
from .framework import is_quiet, positive_int

__all__ = ["add_execution_options", "execution_from_args"]


def add_execution_options(parser: argparse.ArgumentParser, *, default_executor: str = "serial",
                          workers: bool = True) -> None:
    """Add ``--executor {serial,processes,dask}``, ``--scheduler ADDRESS``, ``--workers N`` and ``--force``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A command's parser.
    default_executor : str
        The command's default executor.
    workers : bool
        Add ``--workers`` too (False for a command that defines its own).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_execution_options(p)
    >>> execution_from_args(p.parse_args(["--executor", "dask", "--workers", "2"])).executor
    'dask'
    """
    parser.add_argument("--executor", choices=EXECUTORS, default=default_executor,
                        help="where the units run: serial, worker processes, or Dask (a local cluster, "
                             "or the one at --scheduler); the results are the same (default %(default)s)")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="Dask scheduler address, e.g. tcp://host:8786 (implies --executor dask)")
    if workers:
        parser.add_argument("--workers", type=positive_int, default=None, metavar="N",
                            help="worker processes (default: the CPU count)")
    parser.add_argument("--force", action="store_true",
                        help="discard the saved units of an earlier run in the output folder and start over; "
                             "also write into a folder holding files this toolkit did not write (they are kept: "
                             "only its own files are ever replaced)")


def execution_from_args(args: argparse.Namespace) -> Execution:
    """The :class:`~swarmfit.execution.Execution` of the options of :func:`add_execution_options`.

    ``--scheduler`` implies the Dask executor; ``--force`` is ``force``; the progress bar is off
    with ``--quiet`` and otherwise shown only when stderr is a terminal. The checkpoint folder is
    the command's to set (``.replace(checkpoint=...)``).

    Parameters
    ----------
    args : argparse.Namespace

    Returns
    -------
    swarmfit.execution.Execution

    Raises
    ------
    UserInputError
        ``--scheduler`` not an address, ``--workers`` not a positive integer: one line naming the flag.

    Examples
    --------
    >>> ex = execution_from_args(argparse.Namespace(executor="serial", scheduler="tcp://h:8786", workers=None))
    >>> ex.executor, ex.scheduler, ex.workers
    ('dask', 'tcp://h:8786', None)
    """
    scheduler = getattr(args, "scheduler", None)
    executor = "dask" if scheduler else getattr(args, "executor", "serial")
    if isinstance(scheduler, str) and "://" not in scheduler:
        raise UserInputError(f"--scheduler: expected an address like tcp://host:8786, got {scheduler!r}")
    workers = getattr(args, "workers", None)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise UserInputError(f"--workers: expected a positive integer, got {workers!r}")
    progress = False if is_quiet(args) else sys.stderr.isatty()
    return Execution(executor=executor, scheduler=scheduler, workers=workers,
                     force=bool(getattr(args, "force", False)), progress=progress)

