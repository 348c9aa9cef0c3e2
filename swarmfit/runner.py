"""The shared runner for long work: many independent units, any executor, resumable.

A long job (a player study, an optimiser comparison, repeated runs of a benchmark, a
calibration repeated ``--runs N`` times) is a list of :class:`Unit`\\ s, each computed by
``fn(*unit.args)`` and carrying its own seed. :func:`run_units` computes them

- serially, in worker processes or on a Dask ``distributed`` cluster (a local one, or a
  scheduler address such as ``tcp://10.0.0.1:8786``), one BLAS thread per worker, with
  the results in the order of the units whatever the executor (so the same numbers);
- with a tqdm progress bar on stderr when stderr is a terminal (none when it is piped,
  or with ``progress=False``: the commands' ``--quiet``);
- into a :class:`Checkpoint` folder when given: each finished unit is saved at once,
  atomically; a rerun with the same signature loads the saved units and computes only
  the missing ones; a rerun with another signature is refused unless ``force``;
- on Ctrl-C, pending work is cancelled, the folder holds only complete units, and
  :class:`swarmfit.errors.Interrupted` says how many are saved and that the same command
  resumes (the command lines turn it into that line and exit code 130); the command lines
  treat SIGTERM and SIGHUP the same way (exit codes 143 and 129, :mod:`swarmfit.signals`),
  and worker processes leave all three to the main process, which stops them quietly.

Folder layout of a checkpoint: ``checkpoint.json`` (the signature) and ``units/KEY.pkl``
(one pickle per finished unit). A unit file exists only once it is complete: it is
written under a temporary name and renamed, so a kill at any moment (SIGINT, SIGKILL, a
power cut) leaves either the whole unit or nothing; stale temporaries are removed on the
next open. The pickles are loaded back: open only folders you (or your runs) wrote.

Examples
--------
>>> import tempfile
>>> from swarmfit.runner import Checkpoint, Execution, Unit, run_units
>>> folder = tempfile.mkdtemp()
>>> units = [Unit(f"u{i}", (i,)) for i in range(4)]
>>> ck = Checkpoint(folder, {"command": "square", "n": 4})
>>> run_units(abs, units, checkpoint=ck, execution=Execution(progress=False))
[0, 1, 2, 3]
>>> Checkpoint(folder, {"command": "square", "n": 4}).keys()
['u0', 'u1', 'u2', 'u3']
"""
from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import sys
import threading
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from .checkpoint import CHECKPOINT_FORMAT, MANIFEST, UNIT_KEY, UNITS_DIR, Checkpoint, first_difference  # noqa: F401 (re-exported)
from .errors import Interrupted, UserInputError
from .execution import (  # noqa: F401 (EXECUTORS and is_dask_client re-exported)
    EXECUTORS,
    Execution,
    as_execution,
    check_workers,
    execution_from_legacy,
    is_dask_client,
)
from .extras import import_optional
from .signals import STOP_SIGNALS, worker_initial_signals, worker_signals_blocked

__all__ = ["Unit", "Checkpoint", "run_units", "open_checkpoint", "EXECUTORS", "Execution", "blas_one_thread",
           "single_threaded_blas"]

#: a LocalCluster's scheduler without a dashboard and with its HTTP routes (health) on a free
#: port: the default 8787 is often taken by another cluster on a shared machine (a warning)
NO_DASHBOARD = {"dashboard": False, "dashboard_address": ":0"}
#: Dask config of our LocalCluster's workers (see :func:`dask_client`): no statistical profiler,
#: and glibc's own heap trimming. Dask's nanny starts every worker with
#: ``MALLOC_TRIM_THRESHOLD_=65536``: the heap is then given back to the system whenever 64 KiB
#: at its top are free, so a unit that allocates and frees many numpy temporaries (DPSO) faults
#: its pages in again and again (measured: 11x the page faults and 1.66x the CPU time of the
#: same run in this process; with the variable unset, 0.96-1.05x)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}
#: the former name of :data:`WORKER_CONFIG`
NO_WORKER_PROFILER = WORKER_CONFIG
#: the variable, and the value a nanny with Dask's default config leaves in its own process's
#: environment (``os.environ.update`` before it spawns a worker, never undone)
_HEAP_TRIM_VAR, _DASK_HEAP_TRIM = "MALLOC_TRIM_THRESHOLD_", "65536"
_MISSING = object()


# ------------------------------------------------------------------------------- units
@dataclass(frozen=True)
class Unit:
    """One piece of work: ``fn(*args)`` computes it (``args`` picklable, with its own seed).

    Parameters
    ----------
    key : str
        Unique, filesystem-safe name (letters, digits and ``._+=@-``), e.g. ``"P1-trial03"``.
    args : tuple
        The arguments of the unit's function.

    Examples
    --------
    >>> Unit("pso-run007", ("pso", 7)).key
    'pso-run007'
    """

    key: str
    args: tuple = ()


def safe_key(text: str) -> str:
    """``text`` made filesystem-safe for a :class:`Unit` key (other characters become ``_``).

    Parameters
    ----------
    text : str

    Returns
    -------
    str

    Examples
    --------
    >>> safe_key("nlopt:GN_CRS2_LM on rastrigin-30")
    'nlopt_GN_CRS2_LM_on_rastrigin-30'
    """
    out = re.sub(r"[^A-Za-z0-9._+=@-]", "_", str(text))
    return out if out and out[0].isalnum() else f"u{out}"


def _check_units(units: Sequence[Unit]) -> None:
    seen: set[str] = set()
    for u in units:
        if not isinstance(u, Unit):
            raise TypeError(f"units: expected Unit objects, got {type(u).__name__}")
        if not isinstance(u.key, str) or not UNIT_KEY.fullmatch(u.key):
            raise ValueError(f"units: key {u.key!r} is not a filesystem-safe name (letters, digits, ._+=@-)")
        if u.key in seen:
            raise ValueError(f"units: key {u.key!r} is repeated")
        seen.add(u.key)


# ------------------------------------------------------------------------------- BLAS
def blas_one_thread():
    """A context limiting BLAS to one thread (a no-op without threadpoolctl).

    The units are small dense problems (CMA-ES's d x d matrices, 9-parameter fits); a
    multi-threaded BLAS makes them several times slower, and with one unit per core it only
    oversubscribes. It also keeps the floating-point path (hence the seeded numbers) the same
    on every executor.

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
        from threadpoolctl import threadpool_limits  # lazy: it inspects the loaded libraries
    except ImportError:  # pragma: no cover - threadpoolctl ships with scikit-learn
        return contextlib.nullcontext()
    return threadpool_limits(1)


_BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def without_leaked_heap_trimming():
    """Start workers without the ``MALLOC_TRIM_THRESHOLD_=65536`` an earlier Dask nanny left behind.

    A nanny sets its pre-spawn variables in its own process's environment and never removes them,
    and the next nanny gives the environment's value precedence over its config: once any cluster
    with Dask's default config has started in this process (a test's, a user's), :data:`WORKER_CONFIG`
    alone no longer keeps the variable from our workers. While our cluster starts, the variable is
    removed if it holds Dask's value; a value the user chose is kept.

    Yields
    ------
    None

    Examples
    --------
    >>> import os
    >>> os.environ["MALLOC_TRIM_THRESHOLD_"] = "65536"
    >>> with without_leaked_heap_trimming():
    ...     "MALLOC_TRIM_THRESHOLD_" in os.environ
    False
    >>> os.environ.pop("MALLOC_TRIM_THRESHOLD_")
    '65536'
    """
    leaked = os.environ.get(_HEAP_TRIM_VAR) == _DASK_HEAP_TRIM
    if leaked:
        del os.environ[_HEAP_TRIM_VAR]
    try:
        yield
    finally:
        if leaked:
            os.environ[_HEAP_TRIM_VAR] = _DASK_HEAP_TRIM


@contextlib.contextmanager
def single_threaded_blas():
    """Start worker processes with one BLAS thread each (unless the user set it): one unit per core.

    Yields
    ------
    None
        While inside, ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS``
        are 1 where the user had not set them.

    Examples
    --------
    >>> with single_threaded_blas():
    ...     os.environ.get("OPENBLAS_NUM_THREADS") is not None
    True
    """
    added = [v for v in _BLAS_THREAD_VARS if v not in os.environ]
    for v in added:
        os.environ[v] = "1"
    try:
        yield
    finally:
        for v in added:
            os.environ.pop(v, None)


# ---------------------------------------------------------------------------- workers
_WORKER_BLAS = None


def _init_process_worker() -> None:
    """Pool initializer: Ctrl-C and SIGHUP are the parent's to handle (it terminates the pool
    with SIGTERM, which kills the worker silently), and one BLAS thread for the worker's lifetime."""
    global _WORKER_BLAS
    worker_initial_signals()
    _WORKER_BLAS = blas_one_thread()


def _run_chunk(fn: Callable, chunk: list[tuple[int, tuple]]) -> list[tuple[int, Any]]:
    """Compute a chunk of units where it lands (a worker process or a Dask worker)."""
    with blas_one_thread():
        return [(i, fn(*args)) for i, args in chunk]


def _run_chunk_packed(packed: tuple[Callable, list]) -> list[tuple[int, Any]]:
    return _run_chunk(*packed)


def _chunks(items: list, n_workers: int, chunk_size: int | None) -> list[list]:
    """Consecutive pieces of ``items``: ``chunk_size`` each, or about 64 per worker (so
    that very short units do not pay the scheduling overhead one by one, and long ones are
    still saved and balanced one or two at a time)."""
    size = chunk_size or max(1, math.ceil(len(items) / (64 * max(1, n_workers))))
    return [items[i:i + size] for i in range(0, len(items), size)]


def _default_workers(workers: int | None) -> int:
    if check_workers(workers) is None:
        return max(1, os.cpu_count() or 1)
    return workers


# -------------------------------------------------------------------------- executors
def _execute_serial(fn, items, on_result, workers, scheduler, chunk_size) -> None:
    with blas_one_thread():
        for i, args in items:
            on_result(i, fn(*args))


def _execute_processes(fn, items, on_result, workers, scheduler, chunk_size) -> None:
    import multiprocessing as mp

    n = _default_workers(workers)
    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    with single_threaded_blas(), worker_signals_blocked():   # the forkserver too: it outlives a group's SIGTERM
        pool = ctx.Pool(min(n, len(items)), initializer=_init_process_worker)
    try:
        packed = [(fn, chunk) for chunk in _chunks(items, n, chunk_size)]
        for done in pool.imap_unordered(_run_chunk_packed, packed):
            for i, value in done:
                on_result(i, value)
        pool.close()
    except BaseException:
        pool.terminate()  # Ctrl-C, SIGTERM or a failed unit: drop the rest at once, wait for nothing
        raise
    finally:
        pool.join()


@contextlib.contextmanager
def dask_client(scheduler: Any = None, workers: int | None = None):
    """A Dask ``distributed.Client``: ``scheduler`` itself when it is a Client, one connected
    to the address ``scheduler``, or (None) a LocalCluster of ``workers`` single-threaded
    worker processes, closed on exit.

    Parameters
    ----------
    scheduler : str, distributed.Client or None
        ``"tcp://host:8786"``, a Client (left open), or None for a LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster (default: the CPU count).

    Yields
    ------
    distributed.Client
    """
    import logging  # lazy: only the Dask executor needs it; command start-up stays fast

    # lazy: Dask takes a second to import
    distributed = import_optional("distributed", "executor: the Dask executor", parameter="executor")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster
    if is_dask_client(scheduler):
        yield scheduler
        return
    cluster = None
    try:
        if scheduler is None:
            import dask  # lazy, as distributed

            # no statistical profiler in our workers: sampling every thread's stack every
            # 10 ms takes the GIL from the units (measured: 2 workers ran each unit about
            # twice as slowly as the serial executor with it on, about as fast without);
            # no forced heap trimming either (WORKER_CONFIG)
            with single_threaded_blas(), without_leaked_heap_trimming(), worker_signals_blocked(), \
                    dask.config.set(WORKER_CONFIG):
                cluster = LocalCluster(n_workers=_default_workers(workers), threads_per_worker=1, processes=True,
                                       dashboard_address=None, scheduler_kwargs=NO_DASHBOARD,
                                       # a unit's error reaches us as its exception; what the
                                       # workers log on shutdown (lost heartbeats) is noise
                                       silence_logs=logging.CRITICAL)
            client = Client(cluster)
        else:
            client = Client(str(scheduler), timeout="10s")
    except (OSError, TimeoutError) as exc:
        if cluster is not None:
            cluster.close()
        raise UserInputError(f"scheduler: cannot connect to the Dask scheduler {scheduler!r} ({exc})",
                             parameter="scheduler") from None
    except BaseException:   # Ctrl-C or SIGTERM while the cluster starts: close what started
        if cluster is not None:
            _quiet_close(None, cluster)
        raise
    try:
        yield client
    finally:
        _quiet_close(client, cluster)


def _quiet_close(client, cluster) -> None:
    """Close the client (and our cluster) without Dask's shutdown chatter on stderr."""
    import logging

    quiet = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:
        lg.setLevel(logging.CRITICAL)
    try:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    finally:
        for lg, level in zip(quiet, levels):
            lg.setLevel(level)


def _execute_dask(fn, items, on_result, workers, scheduler, chunk_size) -> None:
    as_completed = import_optional("distributed", "executor: the Dask executor", parameter="executor").as_completed

    with dask_client(scheduler, workers) as client:
        n = workers or max(1, sum(client.nthreads().values()))
        futures = [client.submit(_run_chunk, fn, chunk, pure=False) for chunk in _chunks(items, n, chunk_size)]
        try:
            for fut in as_completed(futures):
                for i, value in fut.result():
                    on_result(i, value)
        except BaseException:
            client.cancel(futures)
            raise


_EXECUTE = {"serial": _execute_serial, "processes": _execute_processes, "dask": _execute_dask}


# ---------------------------------------------------------------------------- progress
class _Progress:
    """A tqdm bar on stderr (when enabled) and/or a ``callback(done, total)``."""

    def __init__(self, progress, total: int, initial: int, desc: str):
        self.callback = progress if callable(progress) else None
        show = sys.stderr.isatty() if progress is None else (progress is True)
        self.done, self.total = initial, total
        self.bar = None
        if show and total:
            from tqdm import tqdm  # lazy: only on a terminal

            self.bar = tqdm(total=total, initial=initial, desc=desc or None, unit="unit", file=sys.stderr,
                            dynamic_ncols=True, leave=False)

    def update(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        if self.callback is not None:
            self.callback(self.done, self.total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# -------------------------------------------------------------------------- run_units
def run_units(fn: Callable[..., Any], units: Iterable[Unit], *, execution: Execution | Mapping | None = None,
              desc: str = "", chunk_size: int | None = None, checkpoint: Checkpoint | None = None,
              signature: dict | None = None, executor: str | None = None, scheduler: Any = None,
              workers: int | None = None, n_workers: int | None = None,
              progress: bool | Callable[[int, int], None] | None = None) -> list:
    """``fn(*unit.args)`` for every unit; the results in the order of ``units`` whatever the executor.

    Parameters
    ----------
    fn : callable
        Computes one unit; module-level (picklable) for the processes and Dask executors.
    units : iterable of Unit
        Unique keys; each unit's args carry its own seed.
    execution : swarmfit.execution.Execution, mapping or None
        Where and how the units run (executor, workers, scheduler, progress; default serial,
        a bar only on a terminal), and the checkpoint folder with ``force``: with
        ``execution.checkpoint`` and a ``signature``, the units are saved there (see
        :func:`open_checkpoint`).
    desc : str
        The bar's label.
    chunk_size : int, optional
        Units sent to a worker at a time (default: about 64 chunks per worker).
    checkpoint : Checkpoint, optional
        An open checkpoint instead (a caller that places it itself, e.g. below its output
        folder): saved units are loaded instead of computed; each new result is saved as it
        arrives.
    signature : dict, optional
        What changes the results (JSON-able), for the checkpoint at ``execution.checkpoint``.
    executor, scheduler, workers, n_workers, progress
        Deprecated (one release): the fields of ``execution`` (``n_workers`` is ``workers``).

    Returns
    -------
    list
        One result per unit, in order.

    Raises
    ------
    swarmfit.errors.Interrupted
        On Ctrl-C (KeyboardInterrupt; SIGTERM or SIGHUP under a command line): pending work
        cancelled, the checkpoint holds only complete units; the message says how many are
        saved and that the same command resumes.
    UserInputError
        Bad execution settings; ``execution.checkpoint`` without a ``signature``, or with a
        ``checkpoint`` too.

    Examples
    --------
    >>> run_units(pow, [Unit("a", (2, 3)), Unit("b", (3, 2))], execution=Execution(progress=False))
    [8, 9]
    """
    execution = execution_from_legacy("run_units", execution, executor=executor, scheduler=scheduler,
                                      workers=workers, n_workers=n_workers, progress=progress)
    if checkpoint is not None and execution.checkpoint is not None:
        raise UserInputError("run_units: pass either checkpoint= or execution.checkpoint, not both")
    if checkpoint is None:
        checkpoint = open_checkpoint(execution, signature)
    units = list(units)
    _check_units(units)
    results: list[Any] = [_MISSING] * len(units)
    if checkpoint is not None:
        for i, u in enumerate(units):
            if checkpoint.done(u.key):
                results[i] = _load_or_missing(checkpoint, u.key)
    pending = [(i, u.args) for i, u in enumerate(units) if results[i] is _MISSING]
    bar = _Progress(execution.progress, len(units), len(units) - len(pending), desc)
    try:
        with _ctrl_c_watch() as ctrl_c:
            def on_result(i: int, value: Any) -> None:
                if ctrl_c["seen"]:   # the unit's own code caught Ctrl-C: its result may be cut short
                    raise KeyboardInterrupt
                if checkpoint is not None:
                    checkpoint.save(units[i].key, value)
                results[i] = value
                bar.update()

            if pending:
                _EXECUTE[execution.executor](fn, pending, on_result, execution.workers, execution.scheduler,
                                             chunk_size)
    except KeyboardInterrupt:
        raise _interrupted(results, units, checkpoint) from None
    finally:
        bar.close()
    return results


def open_checkpoint(execution: Execution | Mapping | None, signature: dict | None, *,
                    root: str | os.PathLike | None = None) -> Checkpoint | None:
    """The :class:`Checkpoint` at ``execution.checkpoint`` for ``signature`` (``force`` from ``execution``),
    or None when ``execution`` names no checkpoint folder.

    Parameters
    ----------
    execution : swarmfit.execution.Execution, mapping or None
    signature : dict or None
        Everything that changes the results, JSON-able; needed when there is a folder.
    root : str or os.PathLike, optional
        The command's output folder when the checkpoint sits below it (see :class:`Checkpoint`).

    Returns
    -------
    Checkpoint or None

    Raises
    ------
    UserInputError
        A checkpoint folder without a signature, or one holding another run's units (not ``force``).

    Examples
    --------
    >>> import tempfile
    >>> ck = open_checkpoint(Execution(checkpoint=tempfile.mkdtemp()), {"runs": 3})
    >>> ck.keys(), open_checkpoint(None, {"runs": 3})
    ([], None)
    """
    execution = as_execution(execution)
    if execution.checkpoint is None:
        return None
    if signature is None:
        raise UserInputError("checkpoint: a checkpoint folder needs the signature of the run (signature=)")
    return Checkpoint(execution.checkpoint, signature, force=execution.force, root=root)


@contextlib.contextmanager
def _ctrl_c_watch():
    """Note every Ctrl-C (SIGINT), SIGTERM or SIGHUP while the units run, then act as before
    (KeyboardInterrupt; :class:`swarmfit.errors.Terminated` under a command line).

    Some unit code catches KeyboardInterrupt to return its best-so-far (an interactive
    :func:`swarmfit.minimize` does): such a result must not be saved as a finished unit, and
    the run must stop. Outside the main thread, or for a signal that is ignored or left at its
    default, nothing changes.
    """
    seen = {"seen": False}
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return
    old = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, *STOP_SIGNALS)}
    watched = [sig for sig, handler in old.items() if callable(handler)]   # not SIG_IGN, SIG_DFL

    def note(signum, frame):
        seen["seen"] = True
        old[signum](signum, frame)

    for sig in watched:
        signal.signal(sig, note)
    try:
        yield seen
    finally:
        for sig in watched:
            signal.signal(sig, old[sig])


def _load_or_missing(checkpoint: Checkpoint, key: str) -> Any:
    try:
        return checkpoint.load(key)
    except UserInputError:  # a damaged unit file (not written by our atomic save): recompute it
        return _MISSING


def _interrupted(results: list, units: Sequence[Unit], checkpoint: Checkpoint | None) -> Interrupted:
    """What a Ctrl-C leaves: the units saved in the checkpoint, counted there (a signal may land
    between a unit's save and its result's bookkeeping), or the finished ones when nothing is saved."""
    if checkpoint is None:
        done = sum(r is not _MISSING for r in results)
        return Interrupted(f"interrupted after {done} of {len(results)} units (nothing saved)",
                           saved=0, total=len(results))
    done = sum(checkpoint.done(u.key) for u in units)
    return Interrupted(f"interrupted: {done} of {len(results)} units saved in {checkpoint.folder}; "
                       f"run the same command again to resume", saved=done, total=len(results))
