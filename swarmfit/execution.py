"""Execution settings: where and how a function that runs units runs them, in one object.

Every function that runs units through :func:`swarmfit.runner.run_units` (``swarmfit.repeat``, the
benchmarks, a player study, the optimiser comparison, a calibration repeated ``runs`` times) takes
one ``execution=`` argument, an :class:`Execution`, instead of repeating ``executor``, ``workers``,
``scheduler``, ``checkpoint``, ``force`` and ``progress`` (with one spelling each: ``workers``, never
``n_workers``). The settings change where the units run, never their results: the same seed gives the
same numbers on every executor.

:func:`as_execution` normalises what a caller passes (None, an :class:`Execution` or a mapping of
its fields); :func:`execution_from_legacy` accepts, for one release, the keywords the functions took
before (``executor=``, ``workers=``, ``n_workers=``, ``scheduler=``, ``progress=``, ...) with a
:class:`DeprecationWarning` naming the new spelling.

This module imports nothing heavy (no numpy, no Dask): the command lines build an
:class:`Execution` while parsing.

Examples
--------
>>> from swarmfit.execution import Execution, as_execution
>>> ex = Execution(executor="processes", workers=2)
>>> ex.workers, ex.replace(workers=4).workers
(2, 4)
>>> as_execution({"executor": "serial", "progress": False}) == Execution(progress=False)
True
"""
from __future__ import annotations

import dataclasses
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from .errors import UserInputError

__all__ = ["Execution", "as_execution", "execution_for", "execution_from_legacy", "is_dask_client", "EXECUTORS",
           "FIELDS"]

#: the executors of :func:`swarmfit.runner.run_units`
EXECUTORS = ("serial", "processes", "dask")
#: the old keyword -> the field of :class:`Execution` that replaces it
LEGACY_NAMES = {"executor": "executor", "workers": "workers", "n_workers": "workers", "scheduler": "scheduler",
                "progress": "progress", "force": "force"}


@dataclass(frozen=True)
class Execution:
    """Where and how units run: executor, worker count, Dask scheduler, checkpoint folder, force, progress.

    Parameters
    ----------
    executor : {"serial", "processes", "dask"}
        Where the units run. ``"dask"`` without a ``scheduler`` starts a LocalCluster of
        ``workers`` single-threaded worker processes and closes it at the end.
    workers : int, optional
        Worker processes (default: the CPU count; on a remote Dask cluster its thread count).
    scheduler : str or distributed.Client, optional
        A Dask scheduler address (``"tcp://host:8786"``) or Client; needs ``executor="dask"``.
    checkpoint : str or os.PathLike, optional
        A folder where each finished unit is saved at once (a rerun loads the saved ones); the
        function that runs the units supplies the signature (what changes the results).
    force : bool
        Discard the saved units of another run in ``checkpoint`` (and write into a folder holding
        files this toolkit did not write) instead of refusing.
    progress : bool, callable or None
        None: a tqdm bar on stderr only when stderr is a terminal; True/False: always/never; a
        callable is called as ``progress(done, total)`` after each unit (no bar).

    Raises
    ------
    UserInputError
        An unknown executor, a scheduler without ``executor="dask"``, a scheduler string that is
        not an address, ``workers`` not a positive integer, ``force`` not a bool, ``progress``
        neither None, a bool nor a callable: one line naming the field.

    Examples
    --------
    >>> Execution(executor="dask", scheduler="tcp://10.0.0.1:8786").scheduler
    'tcp://10.0.0.1:8786'
    >>> Execution(workers=0)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: workers: expected a positive integer, got 0
    """

    executor: str = "serial"
    workers: int | None = None
    scheduler: Any = None
    checkpoint: Path | None = None
    force: bool = False
    progress: bool | Callable[[int, int], None] | None = None

    def __post_init__(self) -> None:
        check_executor(self.executor, self.scheduler)
        check_workers(self.workers)
        if self.checkpoint is not None:
            if not isinstance(self.checkpoint, (str, os.PathLike)) or not str(self.checkpoint):
                raise UserInputError(f"checkpoint: expected a folder path or None, got {self.checkpoint!r}")
            object.__setattr__(self, "checkpoint", Path(self.checkpoint))
        if not isinstance(self.force, bool):
            raise UserInputError(f"force: expected True or False, got {self.force!r}", parameter="force")
        if self.progress is not None and not isinstance(self.progress, bool) and not callable(self.progress):
            raise UserInputError(f"progress: expected None, True, False or a callable, got {self.progress!r}")

    def replace(self, **changes: Any) -> "Execution":
        """A copy with ``changes`` (validated again; an unknown field is one line naming it).

        Parameters
        ----------
        **changes
            New values of fields of :class:`Execution`.

        Returns
        -------
        Execution

        Examples
        --------
        >>> Execution().replace(executor="processes", workers=3)
        Execution(executor='processes', workers=3, scheduler=None, checkpoint=None, force=False, progress=None)
        """
        _check_fields(changes, "Execution.replace")
        return dataclasses.replace(self, **changes)


#: the fields of :class:`Execution`, in order
FIELDS = tuple(f.name for f in dataclasses.fields(Execution))


def _check_fields(values: Mapping[str, Any], where: str) -> None:
    unknown = [k for k in values if k not in FIELDS]
    if unknown:
        raise UserInputError(f"{where}: unknown field {unknown[0]!r} (expected one of {', '.join(FIELDS)})")


def check_executor(executor: Any, scheduler: Any = None) -> str:
    """``executor`` checked against :data:`EXECUTORS`, and ``scheduler`` against it.

    Parameters
    ----------
    executor : str
    scheduler : str, distributed.Client or None

    Returns
    -------
    str
        ``executor``.

    Raises
    ------
    UserInputError
        One line naming ``executor`` or ``scheduler``.

    Examples
    --------
    >>> check_executor("dask", "tcp://h:8786")
    'dask'
    """
    if not isinstance(executor, str) or executor not in EXECUTORS:
        raise UserInputError(f"executor: expected one of {', '.join(EXECUTORS)}, got {executor!r}",
                             parameter="executor")
    if scheduler is not None and executor != "dask":
        raise UserInputError(f"scheduler: a Dask scheduler needs executor 'dask' (got {executor!r})",
                             parameter="scheduler")
    if isinstance(scheduler, str) and "://" not in scheduler:
        raise UserInputError(f"scheduler: expected an address like tcp://host:8786, got {scheduler!r}",
                             parameter="scheduler")
    return executor


def check_workers(workers: Any) -> int | None:
    """``workers`` checked: None or a positive integer (not a bool).

    Parameters
    ----------
    workers : int or None

    Returns
    -------
    int or None

    Examples
    --------
    >>> check_workers(2), check_workers(None)
    (2, None)
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise UserInputError(f"workers: expected a positive integer, got {workers!r}", parameter="workers")
    return workers


def is_dask_client(obj: Any) -> bool:
    """Whether ``obj`` is a Dask ``distributed.Client`` (without importing Dask).

    Parameters
    ----------
    obj : object

    Returns
    -------
    bool

    Examples
    --------
    >>> is_dask_client("tcp://localhost:8786")
    False
    """
    return type(obj).__name__ == "Client" and type(obj).__module__.startswith("distributed")


def _legacy_executor(value: Any) -> dict[str, Any]:
    """The fields of an old ``executor=`` value: ``swarmfit.repeat`` also took a Dask Client or a
    scheduler address there (now ``executor="dask"`` with that ``scheduler``)."""
    if is_dask_client(value) or (isinstance(value, str) and value not in EXECUTORS and "://" in value):
        return {"executor": "dask", "scheduler": value}
    return {"executor": value}


def execution_for(executor: Any, **fields: Any) -> Execution:
    """The :class:`Execution` of an executor given as one value: ``"serial"``, ``"processes"``,
    ``"dask"``, a Dask scheduler address or a Dask Client (the last two mean ``"dask"`` there).

    Parameters
    ----------
    executor : str or distributed.Client
    **fields
        Other fields of :class:`Execution` (``workers``, ``progress``, ...).

    Returns
    -------
    Execution

    Examples
    --------
    >>> ex = execution_for("tcp://h:8786", workers=2)
    >>> ex.executor, ex.scheduler, ex.workers
    ('dask', 'tcp://h:8786', 2)
    """
    _check_fields(fields, "execution")
    return Execution(**_legacy_executor(executor), **fields)


def as_execution(value: Execution | Mapping[str, Any] | None, where: str = "execution") -> Execution:
    """``value`` as an :class:`Execution`: None is the default (serial), a mapping gives its fields.

    Parameters
    ----------
    value : Execution, mapping or None
        What a caller passed as ``execution=``.
    where : str
        The parameter's name in the messages.

    Returns
    -------
    Execution

    Raises
    ------
    UserInputError
        A mapping with an unknown field, or a value of another type: one line naming it.

    Examples
    --------
    >>> as_execution(None)
    Execution(executor='serial', workers=None, scheduler=None, checkpoint=None, force=False, progress=None)
    >>> as_execution({"n_workers": 2})
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: execution: unknown field 'n_workers' (expected one of executor, workers, \
scheduler, checkpoint, force, progress)
    """
    if value is None:
        return Execution()
    if isinstance(value, Execution):
        return value
    if isinstance(value, Mapping):
        _check_fields(value, where)
        return Execution(**value)
    raise UserInputError(f"{where}: expected an Execution, a mapping of its fields or None, "
                         f"got {type(value).__name__}")


def execution_from_legacy(where: str, execution: Execution | Mapping[str, Any] | None = None, *,
                          default: Execution | None = None, **legacy: Any) -> Execution:
    """The :class:`Execution` of a call that may still use the old keywords (deprecated for one release).

    Each old keyword given (not None) sets its field and warns once with a
    :class:`DeprecationWarning` naming the new spelling; giving both ``execution=`` and an old
    keyword is refused, so that nothing is silently ignored.

    Parameters
    ----------
    where : str
        The function's name, for the messages (``"swarmfit.repeat"``).
    execution : Execution, mapping or None
        The new argument.
    default : Execution, optional
        The function's settings when ``execution`` is None (default: ``Execution()``); the old
        keywords change its fields.
    **legacy
        The old keywords as passed (None for not given): ``executor``, ``workers``,
        ``n_workers``, ``scheduler``, ``progress``, ``force``.

    Returns
    -------
    Execution

    Raises
    ------
    UserInputError
        Both ``execution`` and an old keyword, or an unknown keyword.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as seen:
    ...     warnings.simplefilter("always")
    ...     ex = execution_from_legacy("f", None, n_workers=2, executor="processes")
    >>> ex.workers, ex.executor
    (2, 'processes')
    >>> str(seen[0].message)
    'f: n_workers= is deprecated; pass execution=Execution(workers=...) (swarmfit.execution)'
    """
    given = {k: v for k, v in legacy.items() if v is not None}
    if not given:
        return as_execution(execution) if execution is not None else (default or Execution())
    unknown = [k for k in given if k not in LEGACY_NAMES]
    if unknown:
        raise UserInputError(f"{where}: unknown keyword {unknown[0]!r}")
    if execution is not None:
        raise UserInputError(f"{where}: pass either execution= or the deprecated "
                             f"{', '.join(k + '=' for k in given)}, not both")
    fields: dict[str, Any] = {}
    for old, value in given.items():
        new = LEGACY_NAMES[old]
        warnings.warn(f"{where}: {old}= is deprecated; pass execution=Execution({new}=...) (swarmfit.execution)",
                      DeprecationWarning, stacklevel=3)
        fields.update(_legacy_executor(value) if old == "executor" else {new: value})
    if "scheduler" in given and "executor" not in given:   # the old functions' scheduler implied Dask
        fields["executor"] = "dask"
    return (default or Execution()).replace(**fields)
