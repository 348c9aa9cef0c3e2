"""Seeded repeated runs of a microcal task through the shared runner: what every ``repeat_<task>``
(``repeat_focus``, ``repeat_colour``, ``repeat_match``, ``repeat_points``, ``repeat_distortion``) does
with its ``execution=`` (:class:`swarmfit.execution.Execution`: executor, workers, scheduler, progress)
and its ``checkpoint=`` (an open :class:`swarmfit.runner.Checkpoint` saving each finished run).

The old keywords ``executor=``, ``n_workers=`` and ``progress=`` of the repeat functions still work
for one release, with a DeprecationWarning naming the new spelling
(each ``repeat_<task>`` reads them with :func:`swarmfit.execution.execution_from_legacy`).

Examples
--------
>>> ex = Execution()
>>> repeat_options(ex)
{'execution': Execution(executor='serial', workers=None, scheduler=None, checkpoint=None, force=False, progress=False)}
>>> run_seeded(pow, [(2, 3), (3, 2)], ex)
[8, 9]
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

from swarmfit.execution import Execution

__all__ = ["repeat_options", "run_seeded"]


def repeat_options(execution: Execution) -> dict:
    """Keywords of :func:`swarmfit.repeat` for ``execution``.

    Parameters
    ----------
    execution : swarmfit.execution.Execution

    Returns
    -------
    dict
        ``{"execution": execution}``, its ``progress=None`` made False (no bar unless asked,
        as before).
    """
    return {"execution": execution if execution.progress is not None else execution.replace(progress=False)}


def run_seeded(fn: Callable, per_run: Sequence[tuple], execution: Execution, checkpoint: Any = None,
               desc: str = "runs") -> list:
    """``fn(*args)`` for every run's arguments (each carrying its seed) through
    :func:`swarmfit.runner.run_units`, in run order.

    Parameters
    ----------
    fn : callable
        Module-level (sent to worker processes).
    per_run : sequence of tuple
        One argument tuple per run.
    execution : swarmfit.execution.Execution
        Where the runs go.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Saves each finished run (key ``run0000``, ...); a rerun computes only the missing ones.
    desc : str
        The progress bar's label.

    Returns
    -------
    list
        ``fn``'s results in run order.
    """
    from swarmfit.runner import Unit, run_units  # the runner's machinery only when runs are repeated

    units = [Unit(key=f"run{k:04d}", args=tuple(a)) for k, a in enumerate(per_run)]
    return run_units(fn, units, execution=execution, checkpoint=checkpoint, desc=desc)
