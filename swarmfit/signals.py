"""Termination signals (SIGTERM, SIGHUP) handled as Ctrl-C by every command line and its workers.

``timeout``, ``kill PID`` and batch schedulers stop a job with SIGTERM (often to its whole
process group); closing its terminal sends SIGHUP. Python's default for both is to die at
once: no line, no cleanup, and the worker processes left behind print BrokenPipeError
tracebacks. The command lines (:func:`swarmfit.cli.run.run_cli`) instead run inside
:func:`stop_signals_as_interrupt`: the first such signal raises :class:`Terminated` (a
:class:`KeyboardInterrupt`) in the main thread, so long work stops exactly as on Ctrl-C
(pending units cancelled, the checkpoint holding only complete units, one line saying how
many are saved), and the exit code is the shell's 128 + the signal's number (:func:`exit_code`:
143 for SIGTERM, 129 for SIGHUP, 130 for Ctrl-C).

Worker processes leave these signals to the main process: they are started inside
:func:`worker_signals_blocked` (Dask's workers, multiprocessing's forkserver and resource
tracker inherit the blocked signals), and a pool worker sets :func:`worker_initial_signals`
(the pool stops it with SIGTERM: it dies at once, silently). A signal sent to the whole
process group then reaches only the main process in effect, which stops its workers itself.

Examples
--------
>>> with stop_signals_as_interrupt() as stop:
...     try:
...         signal.raise_signal(signal.SIGTERM)
...         for _ in range(1000):   # the handler runs between two bytecodes
...             pass
...     except KeyboardInterrupt as exc:
...         print(type(exc).__name__, exc.signum == signal.SIGTERM, exit_code(exc, stop))
Terminated True 143
"""
from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

from .errors import Terminated

__all__ = ["STOP_SIGNALS", "StopSignals", "stop_signals_as_interrupt", "exit_code", "signal_name",
           "worker_signals_blocked", "worker_initial_signals", "WORKER_SIGNALS", "signals_deferred"]

#: the signals that stop a command as Ctrl-C does (SIGINT is Python's KeyboardInterrupt already)
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
#: the signals a command's worker processes leave to it
WORKER_SIGNALS = (signal.SIGINT, *STOP_SIGNALS)


class StopSignals:
    """What :func:`stop_signals_as_interrupt` saw: ``received`` is the first stop signal's
    number (None before any).

    Parameters
    ----------
    installed : bool
        Whether the handlers are installed (only in the main thread).
    """

    def __init__(self, installed: bool = False):
        self.installed = installed
        self.received: int | None = None

    def handle(self, signum: int, frame) -> None:
        """The handler: the first signal raises :class:`Terminated`, later ones are noted only
        (the command is already stopping; a second raise would cut its cleanup short).

        Parameters
        ----------
        signum : int
            The signal's number.
        frame : frame or None
            The interrupted frame (unused).
        """
        if self.received is not None:
            return
        self.received = signum
        raise Terminated(signum)


@contextlib.contextmanager
def stop_signals_as_interrupt() -> Iterator[StopSignals]:
    """SIGTERM and SIGHUP raise :class:`Terminated` (a KeyboardInterrupt) in the main thread while inside.

    Only signals left at their default (death) are taken over: an ignored SIGHUP (``nohup``)
    stays ignored, a handler someone installed is kept. Nested, the outer one stays in charge
    (and is yielded). Outside the main thread nothing changes. The previous handlers are
    restored on exit.

    Yields
    ------
    StopSignals
        ``received`` says which signal, if any, arrived.

    Examples
    --------
    >>> with stop_signals_as_interrupt() as stop:
    ...     stop.received is None
    True
    """
    if threading.current_thread() is not threading.main_thread():
        yield StopSignals()
        return
    old = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    outer = [h.__self__ for h in old.values() if isinstance(getattr(h, "__self__", None), StopSignals)]
    if outer:   # nested (the framework's parser, then run_cli): the outer one handles them
        yield outer[0]
        return
    stop = StopSignals(installed=True)
    taken = [sig for sig, handler in old.items() if handler == signal.SIG_DFL]
    for sig in taken:
        signal.signal(sig, stop.handle)
    try:
        yield stop
    finally:
        for sig in taken:
            signal.signal(sig, old[sig])


def signal_name(signum: int) -> str:
    """``"SIGTERM"`` for 15, etc.

    Parameters
    ----------
    signum : int

    Returns
    -------
    str

    Examples
    --------
    >>> signal_name(signal.SIGHUP)
    'SIGHUP'
    """
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_code(exc: BaseException, stop: StopSignals | None = None) -> int:
    """The shell's exit code of a command stopped by ``exc``: 128 + the signal's number.

    The signal is the one ``exc`` carries (:class:`Terminated`), else the stop signal ``stop``
    saw (unit code may turn the first exception into a plain KeyboardInterrupt), else SIGINT.

    Parameters
    ----------
    exc : BaseException
        The KeyboardInterrupt that stopped the command.
    stop : StopSignals, optional
        What :func:`stop_signals_as_interrupt` saw.

    Returns
    -------
    int
        143 for SIGTERM, 129 for SIGHUP, 130 for Ctrl-C.

    Examples
    --------
    >>> exit_code(KeyboardInterrupt()), exit_code(Terminated(signal.SIGTERM))
    (130, 143)
    """
    signum = getattr(exc, "signum", None) or (stop.received if stop is not None else None) or signal.SIGINT
    return 128 + int(signum)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP held back while inside, then acted on (in order) on the way out.

    For a short critical section that must not be cut half-way, such as saving a finished unit:
    a KeyboardInterrupt raised between creating a temporary file and the code that removes it
    on failure (inside :func:`tempfile.mkstemp`, say) would leave the temporary behind. Only
    signals with a Python handler are held (an ignored one stays ignored, a default one keeps
    its default); outside the main thread nothing changes.

    Yields
    ------
    None

    Examples
    --------
    >>> with stop_signals_as_interrupt() as stop:
    ...     try:
    ...         with signals_deferred():
    ...             signal.raise_signal(signal.SIGTERM)
    ...             saved = "the whole unit"
    ...     except KeyboardInterrupt as exc:
    ...         print(saved, "then", exc)
    the whole unit then terminated by SIGTERM
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {sig: signal.getsignal(sig) for sig in WORKER_SIGNALS}
    held = [sig for sig, handler in old.items() if callable(handler)]
    caught: list[int] = []
    for sig in held:
        signal.signal(sig, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for sig in held:
            signal.signal(sig, old[sig])
        for signum in dict.fromkeys(caught):       # each signal once, in the order they came
            old[signum](signum, None)


@contextlib.contextmanager
def worker_signals_blocked() -> Iterator[None]:
    """Ctrl-C, SIGTERM and SIGHUP blocked while worker processes start, so that they start with them blocked.

    A signal sent to the whole process group (Ctrl-C at a terminal, a batch scheduler's
    ``kill -TERM -PGID``, a closed terminal's SIGHUP) then does not kill, half-way, the helper
    processes started here (multiprocessing's forkserver and resource tracker, a Dask
    LocalCluster's workers, which Dask stops through its own channel): only this process acts
    on it and stops its workers itself. Blocked, not ignored: a signal arriving meanwhile is not
    lost (it is handled at once if another thread of this process takes it, else as soon as
    the workers have started). The block is this thread's (and the threads it starts meanwhile,
    which start the workers: a pool's, a LocalCluster's event loop). Pool workers unblock them
    (:func:`worker_initial_signals`). Outside the main thread (or where threads cannot block
    signals) nothing changes.

    Yields
    ------
    None

    Examples
    --------
    >>> with worker_signals_blocked():
    ...     signal.SIGTERM in signal.pthread_sigmask(signal.SIG_BLOCK, [])
    True
    """
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, WORKER_SIGNALS)
    try:
        _start_resource_tracker()
        signal.pthread_sigmask(signal.SIG_BLOCK, WORKER_SIGNALS)   # its start unblocks SIGINT and SIGTERM here
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _start_resource_tracker() -> None:
    """multiprocessing's resource tracker, started now if it is not running (with SIGHUP blocked: it
    ignores only SIGINT and SIGTERM itself), rather than by the first worker: its start unblocks
    SIGINT and SIGTERM in the thread that starts it, which would then start the workers."""
    from multiprocessing import resource_tracker  # lazy: only where workers start

    with contextlib.suppress(OSError, AttributeError):   # no tracker on this platform: nothing to start
        resource_tracker.ensure_running()


def _exit_quietly(signum, frame) -> None:
    """A pool worker's SIGTERM: leave as an exit, unwinding, so that the locks it holds are released."""
    raise SystemExit(128 + signum)


def worker_initial_signals() -> None:
    """A pool worker's signals: Ctrl-C and SIGHUP ignored (the parent's to handle), SIGTERM an exit.

    The pool stops its workers with SIGTERM, and a batch scheduler's ``kill -TERM -PGID`` reaches
    them too. Either way the worker exits silently (no traceback, no BrokenPipeError from a result
    it can no longer send) by raising :class:`SystemExit` from a handler, not by the default
    disposition: an idle worker waits for its next task holding the task queue's lock, and one
    killed outright never releases it, so ``Pool.terminate`` (which takes that lock) waited for
    ever after a group's SIGTERM. Unwinding releases it. A worker may start with the signals blocked
    (:func:`worker_signals_blocked`); they are unblocked here, once the dispositions are set, and a
    SIGTERM sent meanwhile takes effect now (a pending Ctrl-C or SIGHUP, the group's, is dropped).

    Examples
    --------
    >>> import multiprocessing as mp
    >>> with mp.get_context("spawn").Pool(1, initializer=worker_initial_signals) as pool:
    ...     pool.apply(abs, (-2,))
    2
    """
    for sig in WORKER_SIGNALS:
        # never SIG_IGN for SIGTERM, even for a moment: ignoring a pending signal discards it
        # (POSIX), and a pool that terminated this worker while it started would wait for ever
        signal.signal(sig, _exit_quietly if sig == signal.SIGTERM else signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, WORKER_SIGNALS)
