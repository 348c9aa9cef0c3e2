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


def test_a_pool_worker_started_blocked_ignores_ctrl_c_and_sighup_and_exits_on_sigterm():
    from swarmfit.signals import _exit_quietly

    ctx = mp.get_context("spawn")
    with worker_signals_blocked():
        pool = ctx.Pool(1, initializer=worker_initial_signals)
    with pool:
        got = pool.apply(_worker_signals)
    assert got == (signal.SIG_IGN, signal.SIG_IGN, _exit_quietly, [])


def test_a_sigterm_that_came_while_the_worker_started_blocked_ends_it_when_it_unblocks():
    """The pool terminates a worker still starting (signals blocked, its imports running):
    the SIGTERM waits pending, and setting the worker's signals must not discard it (setting
    SIG_IGN, even for a moment, would: the pool then waited for ever for a live worker). It
    ends the worker as a SystemExit (128 + 15) raised where the signals are unblocked."""
    pid = os.fork()
    if pid == 0:   # pragma: no cover - the child
        code = 0
        try:
            signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
            os.kill(os.getpid(), signal.SIGTERM)
            worker_initial_signals()
        except SystemExit as exc:
            code = exc.code
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 128 + signal.SIGTERM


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


_IDLE_WORKER_SCRIPT = '''
import sys, time
from pathlib import Path
from swarmfit.execution import Execution
from swarmfit.runner import Unit, run_units
from swarmfit.signals import stop_signals_as_interrupt

def unit(k, marker):
    if k == 0:
        Path(marker).write_text("done")     # then this worker waits for a task that never comes
        return k
    time.sleep(60)
    return k

if __name__ == "__main__":
    with stop_signals_as_interrupt():
        try:
            run_units(unit, [Unit("a", (0, sys.argv[1])), Unit("b", (1, sys.argv[1]))],
                      execution=Execution(executor="processes", workers=2, progress=False))
        except KeyboardInterrupt:
            sys.exit(143)
'''


def test_a_groups_sigterm_with_an_idle_worker_does_not_hang_the_pool(tmp_path):
    """An idle pool worker waits for its next task holding the task queue's lock; killed outright by
    a group's SIGTERM it never released it, and Pool.terminate (which takes it) waited for ever
    (the flaky 'still running 120 s after the signal' of the study's processes test). Now the
    worker exits by unwinding, and the command stops at once."""
    import subprocess
    import sys
    import time

    script, marker = tmp_path / "idle.py", tmp_path / "first_unit_done"
    script.write_text(_IDLE_WORKER_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.path.dirname(os.path.dirname(
        os.path.dirname(os.path.abspath(__file__))))]))
    proc = subprocess.Popen([sys.executable, str(script), str(marker)], env=env, cwd=tmp_path,
                            start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not marker.exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    time.sleep(0.5)                          # the first worker is back in the queue's get(), holding its lock
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the pool hung after the group's SIGTERM")
    assert proc.returncode == 143, err
