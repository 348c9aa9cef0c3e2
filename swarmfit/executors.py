"""How the runs of a study are executed: serially, in worker processes or on a Dask
cluster, with the same table whatever the executor (each run seeded by its task), one
BLAS thread per worker. Used by :func:`swarmfit.study.repeat`.
"""
from __future__ import annotations

import contextlib
import math
import os
import pickle
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

from .api import minimize
from .errors import ObjectiveError, UserInputError
from .problem import Problem

__all__ = ["Payload", "blas_one_thread", "execute_serial", "execute_processes", "execute_dask", "is_dask_client"]


# ---------------------------------------------------------------------------- workers
@dataclass
class Payload:
    """Everything a worker needs; sent once per worker process."""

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
            self._built[i] = item.build()
        return self._built[i]

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_built"] = {}
        return state


def _run_one(payload: Payload, task: tuple[int, int, int]) -> tuple[dict, dict | None]:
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
    row = {"method": label, "problem": payload.problem_names[pi], "run": run, "seed": seed,
           "fun": float(result.fun), "nfev": int(result.nfev), "nit": int(result.nit),
           "time_s": float(result.time_s), "stop_reason": result.stop_reason,
           "message": message or result.message, "x": [float(v) for v in result.x]}
    trace = None
    if payload.keep_traces:
        trace = result.trace_arrays()
    return row, trace


def _run_chunk(payload: Payload, tasks: list[tuple[int, int, int]]) -> list[tuple[tuple, dict, dict | None]]:
    return [(task, *_run_one(payload, task)) for task in tasks]


_WORKER_PAYLOAD: Payload | None = None


_BLAS_LIMIT = None


def _init_worker(blob: bytes) -> None:
    global _WORKER_PAYLOAD, _BLAS_LIMIT
    _BLAS_LIMIT = blas_one_thread()  # one BLAS thread per worker process, for its lifetime
    _WORKER_PAYLOAD = pickle.loads(blob)


def _run_chunk_in_worker(tasks):
    assert _WORKER_PAYLOAD is not None
    return _run_chunk(_WORKER_PAYLOAD, tasks)


def _chunks(tasks: list, n_chunks: int) -> list[list]:
    """Split ``tasks`` into about ``n_chunks`` consecutive pieces (small pieces balance long runs)."""
    size = max(1, math.ceil(len(tasks) / max(1, n_chunks)))
    return [tasks[i:i + size] for i in range(0, len(tasks), size)]


def _check_picklable(payload: Payload) -> bytes:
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
    return pickle.dumps(payload)


def blas_one_thread():
    """A context limiting BLAS to one thread (a no-op without threadpoolctl).

    The runs are small dense problems (CMA-ES's d x d matrices); a multi-threaded BLAS
    makes them several times slower, and with one run per core it only oversubscribes.

    Returns
    -------
    object

    Examples
    --------
    >>> import numpy as np
    >>> with blas_one_thread():
    ...     float(np.ones((3, 3)).dot(np.ones(3))[0])
    3.0
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
        return contextlib.nullcontext()
    return threadpool_limits(1)


def execute_serial(payload, tasks, progress):
    """Run every task in this process (one BLAS thread).

    Parameters
    ----------
    payload : Payload
    tasks : list of (int, int, int)
        ``(method index, problem index, run)`` per run.
    progress : callable or None
        Called with ``(done, total)`` after each run.

    Returns
    -------
    list of (task, row, trace)
        One entry per task, in task order.
    """
    out = []
    with blas_one_thread():
        for k, task in enumerate(tasks):
            out.append((task, *_run_one(payload, task)))
            if progress is not None:
                progress(k + 1, len(tasks))
    return out


_BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def _single_threaded_blas():
    """Start workers with one BLAS thread each (unless the user set it): one run per core."""
    added = [v for v in _BLAS_THREAD_VARS if v not in os.environ]
    for v in added:
        os.environ[v] = "1"
    try:
        yield
    finally:
        for v in added:
            os.environ.pop(v, None)


def _gather(futures, completed, cancel, n_tasks: int, progress) -> list:
    """The runs of every chunk future, in the order the chunks complete.

    ``completed(futures)`` yields the futures as they finish (``as_completed`` of
    :mod:`concurrent.futures` or of Dask), each holding a list of ``(task, row, trace)``;
    ``progress(done, n_tasks)`` is called after each chunk. On a failed run (bad
    options...) or Ctrl-C, ``cancel(futures)`` drops the work not yet started and the
    exception propagates: nothing waits for the rest.
    """
    out = []
    try:
        for fut in completed(futures):
            out.extend(fut.result())
            if progress is not None:
                progress(len(out), n_tasks)
    except BaseException:
        cancel(futures)
        raise
    return out


def _cancel_each(futures) -> None:
    for fut in futures:
        fut.cancel()


def execute_processes(payload, tasks, n_workers, progress):
    """Run the tasks in ``n_workers`` worker processes (spawned; the payload sent once per
    worker, one BLAS thread each).

    Parameters
    ----------
    payload : Payload
    tasks : list of (int, int, int)
        ``(method index, problem index, run)`` per run.
    n_workers : int
    progress : callable or None
        Called with ``(done, total)`` after each run.

    Returns
    -------
    list of (task, row, trace)
        One entry per task, in completion order.
    """
    import multiprocessing as mp

    blob = _check_picklable(payload)
    n_workers = int(n_workers or os.cpu_count() or 1)
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
    with _single_threaded_blas(), ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx,
                                                      initializer=_init_worker, initargs=(blob,)) as pool:
        futures = [pool.submit(_run_chunk_in_worker, chunk) for chunk in _chunks(tasks, 16 * n_workers)]
        return _gather(futures, as_completed, _cancel_each, len(tasks), progress)


def execute_dask(payload, tasks, executor, n_workers, progress):
    """Run the tasks on a Dask ``distributed`` client (``executor``), in chunks.

    Parameters
    ----------
    payload : Payload
    tasks : list of (int, int, int)
        ``(method index, problem index, run)`` per run.
    executor : distributed.Client
    n_workers : int
        Number of chunks.
    progress : callable or None
        Called with ``(done, total)`` after each run.

    Returns
    -------
    list of (task, row, trace)
        One entry per task, in completion order.
    """
    try:
        from distributed import Client
        from distributed import as_completed as dask_completed
    except ImportError:  # pragma: no cover - dask[distributed] is a core dependency
        raise UserInputError("executor: Dask needs the 'distributed' package") from None
    own = None
    if isinstance(executor, str):
        try:
            if executor == "dask":
                own = Client(n_workers=int(n_workers or os.cpu_count() or 1), threads_per_worker=1)
            else:
                own = Client(executor, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise UserInputError(f"executor: cannot connect to the Dask scheduler {executor!r} ({exc})") from None
        client = own
    else:
        client = executor
    try:
        n = n_workers or max(1, len(client.nthreads()))
        remote = client.scatter(payload, broadcast=True, hash=False)
        futures = [client.submit(_run_chunk, remote, chunk, pure=False) for chunk in _chunks(tasks, 16 * n)]
        return _gather(futures, dask_completed, client.cancel, len(tasks), progress)
    finally:
        if own is not None:
            own.close()


def is_dask_client(obj: Any) -> bool:
    """Whether ``obj`` is a Dask ``distributed.Client`` (without importing Dask).

    Parameters
    ----------
    obj : object

    Returns
    -------
    bool
    """
    return type(obj).__name__ == "Client" and type(obj).__module__.startswith("distributed")
