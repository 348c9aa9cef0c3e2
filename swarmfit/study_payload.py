"""The runs of a study as units of :func:`swarmfit.runner.run_units`: the payload (methods,
problems, limits, seeds) and the function that computes one run, ``run_task(payload,
task)``. Executing them (serially, in worker processes or on a Dask cluster, one BLAS thread
per worker, checkpointed) is the runner's job; used by :func:`swarmfit.study.repeat`.
"""
from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from typing import Any

from .api import minimize
from .errors import ObjectiveError, UserInputError
from .problem import Problem
from .runner import blas_one_thread, is_dask_client

__all__ = ["Payload", "run_task", "check_picklable", "blas_one_thread", "is_dask_client"]

#: problems built from a spec in this process, by the spec's pickle: built once per worker
#: process however many chunks of runs arrive there
_BUILT_SPECS: dict[bytes, Problem] = {}


# ---------------------------------------------------------------------------- workers
@dataclass
class Payload:
    """Everything a run needs (sent with each chunk of runs; a spec is built once per process).

    Attributes
    ----------
    methods : list of (str, str)
        ``(label, method name)`` per method.
    options : list of dict or None
        Each method's options.
    problem_names : list of str
        Problem labels in the study's tables.
    problems : list of Problem or ProblemSpec
        The problems, or specs built where they run.
    max_evals, max_time, target : list
        Stop rules per problem (None: none).
    seeds : list of list of int
        Run seeds per method and problem.
    keep_traces : bool
        Keep each run's best-so-far trace.
    """

    methods: list[tuple[str, str]]
    options: list[dict | None]
    problem_names: list[str]
    problems: list[Any]             # a Problem, or a ProblemSpec built on first use
    max_evals: list[Any]
    max_time: list[Any]
    target: list[Any]
    seeds: list[list[int]]
    keep_traces: bool
    _built: dict = field(default_factory=dict, repr=False)

    def problem(self, i: int) -> Problem:
        """The problem ``i``, built (once per process) when it is a ProblemSpec.

        Parameters
        ----------
        i : int

        Returns
        -------
        Problem
        """
        item = self.problems[i]
        if isinstance(item, Problem):
            return item
        if i not in self._built:
            key = pickle.dumps(item)
            if key not in _BUILT_SPECS:
                _BUILT_SPECS[key] = item.build()
            self._built[i] = _BUILT_SPECS[key]
        return self._built[i]

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_built"] = {}
        return state


def run_task(payload: Payload, task: tuple[int, int, int]) -> tuple[dict, dict | None]:
    """One run of a study: ``task = (method index, problem index, run)``.

    Parameters
    ----------
    payload : Payload
    task : tuple of int

    Returns
    -------
    (dict, dict or None)
        The table row and (with ``keep_traces``) the best-so-far trace arrays.
    """
    mi, pi, run = task
    label, method = payload.methods[mi]
    seed = payload.seeds[pi][run]
    message = ""
    try:
        result = minimize(payload.problem(pi), method=method, seed=seed,
                          max_evals=payload.max_evals[pi], max_time=payload.max_time[pi],
                          target=payload.target[pi], options=payload.options[mi])
    except ObjectiveError as exc:  # keep the study going; the run records the failure
        result, message = exc.result, str(exc)
        if result is None:
            raise
    if result.stop_reason == "interrupted":
        # minimize() turns Ctrl-C into a result cut short; a study's run must not be saved (or
        # counted) as finished from it: the runner cancels, keeps the finished runs, and resumes
        raise KeyboardInterrupt
    row = {"method": label, "problem": payload.problem_names[pi], "run": run, "seed": seed,
           "fun": float(result.fun), "nfev": int(result.nfev), "nit": int(result.nit),
           "time_s": float(result.time_s), "stop_reason": result.stop_reason,
           "message": message or result.message, "x": [float(v) for v in result.x]}
    trace = None
    if payload.keep_traces:
        trace = result.trace_arrays()
    return row, trace



def check_picklable(payload: Payload) -> None:
    """Refuse, before any work, a payload that cannot be sent to worker processes.

    Parameters
    ----------
    payload : Payload

    Raises
    ------
    UserInputError
        Naming the problem or the method whose options cannot be pickled.
    """
    for name, item in zip(payload.problem_names, payload.problems):
        try:
            pickle.dumps(item)
        except Exception as exc:  # PicklingError, AttributeError (local object), TypeError
            raise UserInputError(
                f"problems: {name!r} cannot be sent to worker processes ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''}); build its objective from module-level "
                f"functions, or pass a (name, factory, kwargs) spec with a module-level factory, "
                f"or use executor='serial'") from None
    for (label, _), opts in zip(payload.methods, payload.options):
        try:
            pickle.dumps(opts)
        except Exception as exc:
            raise UserInputError(f"options[{label!r}]: cannot be sent to worker processes ({exc})") from None
