"""swarmfit.signals: SIGTERM and SIGHUP stop a command as Ctrl-C does (issue 24, item 5); the worker
processes leave all three to the main process."""
import contextlib
import io
import multiprocessing as mp
import os
import signal
import threading

import pytest

from swarmfit.cli.run import run_cli
from swarmfit.errors import Interrupted, Terminated
from swarmfit.runner import Checkpoint, Unit, run_units
from swarmfit.signals import (
    StopSignals,
    exit_code,
    signal_name,
    signals_deferred,
    stop_signals_as_interrupt,
    worker_initial_signals,
    worker_signals_blocked,
)


def _deliver(sig):
    """Send ``sig`` to this thread (the main one: delivered before raise_signal returns) and give
    the Python handler the bytecodes it runs between."""
    signal.raise_signal(sig)
    for _ in range(1000):
        pass


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_raises_terminated_once_and_the_handlers_are_restored(sig):
    before = signal.getsignal(sig)
    with stop_signals_as_interrupt() as stop:
        with pytest.raises(Terminated) as caught:
            _deliver(sig)
        _deliver(sig)                                   # a second one while stopping: noted, not raised
    assert caught.value.signum == sig and stop.received == sig
    assert signal.getsignal(sig) == before


def test_an_ignored_sighup_stays_ignored_and_a_users_handler_is_kept():
    seen = []
    old_hup = signal.signal(signal.SIGHUP, signal.SIG_IGN)            # nohup
    old_term = signal.signal(signal.SIGTERM, lambda s, f: seen.append(s))
    try:
        with stop_signals_as_interrupt():
            assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN
            _deliver(signal.SIGHUP)
            _deliver(signal.SIGTERM)
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGHUP, old_hup)
        signal.signal(signal.SIGTERM, old_term)


def test_nested_the_outer_context_stays_in_charge():
    with stop_signals_as_interrupt() as outer:
        with stop_signals_as_interrupt() as inner:
            assert inner is outer
        assert signal.getsignal(signal.SIGTERM) == outer.handle


def test_outside_the_main_thread_nothing_changes():
    got = {}

    def body():
        with stop_signals_as_interrupt() as stop:
            got["installed"], got["handler"] = stop.installed, signal.getsignal(signal.SIGTERM)

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert got == {"installed": False, "handler": signal.SIG_DFL}


def test_exit_codes_are_128_plus_the_signal():
    stop = StopSignals()
    assert exit_code(KeyboardInterrupt(), stop) == 130
    assert exit_code(Terminated(signal.SIGTERM)) == 143 and exit_code(Terminated(signal.SIGHUP)) == 129
    stop.received = signal.SIGTERM          # unit code turned Terminated into a plain KeyboardInterrupt
    assert exit_code(Interrupted("interrupted: 1 of 2 units saved in d"), stop) == 143
    assert signal_name(15) == "SIGTERM" and signal_name(99) == "signal 99"


def test_blocked_while_workers_start_then_delivered_not_lost():
    main = threading.main_thread().ident
    with stop_signals_as_interrupt():
        with pytest.raises(Terminated):
            with worker_signals_blocked():
                assert {signal.SIGINT, signal.SIGTERM, signal.SIGHUP} <= signal.pthread_sigmask(signal.SIG_BLOCK, [])
                signal.pthread_kill(main, signal.SIGTERM)       # at this thread: pending while blocked
                for _ in range(10 ** 5):
                    pass
                reached_the_end = True
        assert reached_the_end                                  # raised only once unblocked, on the way out
    assert signal.SIGTERM not in signal.pthread_sigmask(signal.SIG_BLOCK, [])


def _worker_signals(_=None):
    return (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGHUP), signal.getsignal(signal.SIGTERM),
            sorted(signal.pthread_sigmask(signal.SIG_BLOCK, [])))


def test_a_pool_worker_started_blocked_ignores_ctrl_c_and_sighup_and_dies_on_sigterm():
    ctx = mp.get_context("spawn")
    with worker_signals_blocked():
        pool = ctx.Pool(1, initializer=worker_initial_signals)
    with pool:
        got = pool.apply(_worker_signals)
    assert got == (signal.SIG_IGN, signal.SIG_IGN, signal.SIG_DFL, [])


def test_a_sigterm_that_came_while_the_worker_started_blocked_kills_it_when_it_unblocks():
    """The pool terminates a worker still starting (signals blocked, its imports running):
    the SIGTERM waits pending, and setting the worker's signals must not discard it (setting
    SIG_IGN, even for a moment, would: the pool then waited for ever for a live worker)."""
    pid = os.fork()
    if pid == 0:   # pragma: no cover - the child
        try:
            signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
            os.kill(os.getpid(), signal.SIGTERM)
            worker_initial_signals()
        finally:
            os._exit(0)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGTERM


def test_run_cli_stopped_by_sigterm_outside_long_work_is_one_line_exit_143():
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = run_cli(lambda: _deliver(signal.SIGTERM), "tool")
    assert (code, err.getvalue()) == (143, "tool: terminated by SIGTERM\n")


def _stop_at_third(i):
    if i == 2:
        _deliver(signal.SIGHUP)
    return i * i


def test_run_cli_stopped_by_sighup_in_long_work_says_what_is_saved_exit_129(tmp_path):
    ck_dir = tmp_path / "ck"

    def body():
        run_units(_stop_at_third, [Unit(f"u{i}", (i,)) for i in range(5)], checkpoint=Checkpoint(ck_dir, {"n": 5}),
                  execution={"progress": False})

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = run_cli(body, "tool")
    assert code == 129
    assert err.getvalue() == f"tool: interrupted: 2 of 5 units saved in {ck_dir}; run the same command again to resume\n"
    assert Checkpoint(ck_dir, {"n": 5}).keys() == ["u0", "u1"]


def test_deferred_signals_act_once_the_block_is_done_in_order():
    done = []
    with stop_signals_as_interrupt():
        with pytest.raises(KeyboardInterrupt) as caught:
            with signals_deferred():
                _deliver(signal.SIGINT)
                _deliver(signal.SIGTERM)
                done.append("whole")
    assert done == ["whole"] and type(caught.value) is KeyboardInterrupt       # Ctrl-C came first
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_unit_being_saved_when_the_signal_comes_is_saved_whole_and_no_temporary_is_left(tmp_path, monkeypatch):
    import tempfile

    real = tempfile.mkstemp

    def signalled_inside(*args, **kwargs):      # the signal between the file's creation and mkstemp's return
        out = real(*args, **kwargs)
        _deliver(signal.SIGTERM)
        return out

    ck = Checkpoint(tmp_path / "ck", {"n": 1})
    monkeypatch.setattr(tempfile, "mkstemp", signalled_inside)
    with stop_signals_as_interrupt():
        with pytest.raises(Terminated):
            ck.save("u0", {"value": 1})
    assert sorted(str(p.relative_to(tmp_path / "ck")) for p in (tmp_path / "ck").rglob("*")) == \
        ["checkpoint.json", "swarmfit-manifest.json", "units", "units/u0.pkl"]
    assert ck.load("u0") == {"value": 1}


def _signal_after(real, sig):
    def wrapped(*args, **kwargs):
        out = real(*args, **kwargs)
        _deliver(sig)
        return out
    return wrapped


def test_a_signal_inside_an_atomic_writes_mkstemp_leaves_nothing_behind(tmp_path, monkeypatch):
    import tempfile

    from swarmfit.io import write_text_atomic

    monkeypatch.setattr(tempfile, "mkstemp", _signal_after(tempfile.mkstemp, signal.SIGTERM))
    with stop_signals_as_interrupt(), pytest.raises(Terminated):
        write_text_atomic(tmp_path / "out.txt", "x")
    assert list(tmp_path.iterdir()) == []


def test_a_signal_during_an_atomic_folders_swap_acts_after_it(tmp_path, monkeypatch):
    from swarmfit.io import atomic_dir

    target = tmp_path / "model"
    with atomic_dir(target) as tmp:                  # the old version, written by this toolkit
        (tmp / "old.json").write_text("old")
    monkeypatch.setattr(os, "replace", _signal_after(os.replace, signal.SIGTERM))   # between the renames
    with stop_signals_as_interrupt(), pytest.raises(Terminated):
        with atomic_dir(target) as tmp:
            (tmp / "new.json").write_text("new")
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]
    assert sorted(os.listdir(target)) == ["new.json", "swarmfit-manifest.json"]
