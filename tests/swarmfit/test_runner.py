"""swarmfit.runner: the same results on every executor, checkpoints (resume, refusal, --force),
Ctrl-C and SIGKILL part-way through in a subprocess, progress only when asked or on a terminal."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from swarmfit.benchmarks import rastrigin
from swarmfit.cli.run import run_cli
from swarmfit.errors import Interrupted, UserInputError
from swarmfit.execution import Execution
from swarmfit.outputs import write_manifest
from swarmfit.rng import spawn_seeds
from swarmfit.runner import (
    CHECKPOINT_FORMAT,
    Checkpoint,
    Unit,
    first_difference,
    open_checkpoint,
    run_units,
)
from swarmfit.study_payload import Payload, run_task

QUIET = Execution(progress=False)


# ----------------------------------------------------------------------- executors
def _pso_units(n=12, seed=3):
    """Real units: seeded PSO runs on Rastrigin-4 (each unit carries its own seed)."""
    payload = Payload(methods=[("pso", "pso")], options=[{"particles": 12}], problem_names=["rastrigin-4"],
                      problems=[rastrigin(4)], max_evals=[1500], max_time=[None], target=[None],
                      seeds=[spawn_seeds(seed, n)], keep_traces=False)
    return [Unit(f"pso.run{r:03d}", (payload, (0, 0, r))) for r in range(n)]


def _comparable(results):
    return [{k: v for k, v in row.items() if k != "time_s"} for row, _ in results]


@pytest.fixture(scope="module")
def serial_results():
    return _comparable(run_units(run_task, _pso_units(), execution=QUIET))


def test_serial_results_in_unit_order_with_their_seeds(serial_results):
    assert [r["run"] for r in serial_results] == list(range(12))
    assert [r["seed"] for r in serial_results] == spawn_seeds(3, 12)
    assert len({r["fun"] for r in serial_results}) > 6          # twelve different searches
    assert all(r["nfev"] == 1500 for r in serial_results)


def test_processes_give_the_serial_results(serial_results):
    got = run_units(run_task, _pso_units(), execution=Execution(executor="processes", workers=2, progress=False),
                    chunk_size=2)
    assert _comparable(got) == serial_results


def test_dask_cluster_gives_the_serial_results(serial_results, dask_scheduler):
    got = run_units(run_task, _pso_units(), execution=Execution(executor="dask", scheduler=dask_scheduler,
                                                                           progress=False))
    assert _comparable(got) == serial_results


def test_dask_local_cluster_started_and_closed_gives_the_serial_results(serial_results):
    got = run_units(run_task, _pso_units()[:4], execution=Execution(executor="dask", workers=2, progress=False))
    assert _comparable(got) == serial_results[:4]


def _malloc_trim_threshold():
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_our_local_cluster_leaves_glibcs_heap_trimming_alone():
    """Dask's nanny starts workers with MALLOC_TRIM_THRESHOLD_=65536 (its default config): a
    unit that allocates many numpy temporaries then faults its pages in again and again
    (DPSO: 1.66x the CPU time of a serial run). Our LocalCluster unsets it."""
    got = run_units(_malloc_trim_threshold, [Unit("a")], execution=Execution(executor="dask", workers=1,
                                                                              progress=False))
    assert got == [None]


def test_heap_trimming_an_earlier_cluster_left_in_our_environment_does_not_reach_our_workers(monkeypatch):
    """A nanny with Dask's default config writes MALLOC_TRIM_THRESHOLD_=65536 into its own process's
    environment (CI: the dask_scheduler fixture's cluster ran first); our next cluster still unsets it,
    and a value the user set is theirs."""
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    got = run_units(_malloc_trim_threshold, [Unit("a")], execution=Execution(executor="dask", workers=1,
                                                                              progress=False))
    assert got == [None] and os.environ["MALLOC_TRIM_THRESHOLD_"] == "65536"
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "131072")
    got = run_units(_malloc_trim_threshold, [Unit("a")], execution=Execution(executor="dask", workers=1,
                                                                              progress=False))
    assert got == ["131072"]


def test_units_see_one_blas_thread_on_every_executor(dask_scheduler):
    """Whatever the parent has (here two), every unit runs with one BLAS thread: the same
    floating-point path, hence the same seeded numbers, on every executor."""
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas(info):
        return max((i["num_threads"] for i in info if i["user_api"] == "blas"), default=1)

    with threadpool_limits(2):
        if blas(threadpool_info()) < 2:
            pytest.skip("this BLAS runs one thread anyway")
        for executor, scheduler in (("serial", None), ("processes", None), ("dask", dask_scheduler)):
            got = run_units(threadpool_info, [Unit("a"), Unit("b")], execution=Execution(executor=executor, scheduler=scheduler, workers=2, progress=False))
            assert [blas(info) for info in got] == [1, 1], executor
        assert blas(threadpool_info()) == 2          # the parent's own setting is restored


def test_a_failing_unit_propagates_from_workers():
    with pytest.raises(ZeroDivisionError):
        run_units(divmod, [Unit("a", (1, 1)), Unit("b", (1, 0))],
                  execution=Execution(executor="processes", workers=2, progress=False))


def test_bad_executor_scheduler_and_units_are_refused():
    with pytest.raises(UserInputError, match="executor: expected one of serial, processes, dask"):
        run_units(abs, [Unit("a", (1,))], execution={"executor": "threads"})
    with pytest.raises(UserInputError, match="scheduler: a Dask scheduler needs executor 'dask'"):
        run_units(abs, [Unit("a", (1,))], execution={"executor": "processes", "scheduler": "tcp://h:8786"})
    with pytest.raises(UserInputError, match="expected an address like tcp://host:8786"):
        run_units(abs, [Unit("a", (1,))], execution={"executor": "dask", "scheduler": "localhost"})
    with pytest.raises(ValueError, match="repeated"):
        run_units(abs, [Unit("a", (1,)), Unit("a", (2,))])
    with pytest.raises(ValueError, match="filesystem-safe"):
        run_units(abs, [Unit("../x", (1,))])


# ---------------------------------------------------------------------- checkpoints
def test_checkpoint_resumes_only_the_missing_units(tmp_path):
    calls = []

    def square(i):
        calls.append(i)
        return {"i": i, "sq": i * i}

    units = [Unit(f"u{i}", (i,)) for i in range(6)]
    sig = {"command": "square", "n": 6, "nested": {"seeds": (1, 2)}}
    first = run_units(square, units[:4], checkpoint=Checkpoint(tmp_path / "ck", sig), execution=QUIET)
    saved = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "ck" / "units").iterdir()}
    ck = Checkpoint(tmp_path / "ck", sig)                     # tuples compare as their JSON lists
    assert ck.resumed == 4 and ck.keys() == ["u0", "u1", "u2", "u3"]
    calls.clear()
    again = run_units(square, units, checkpoint=ck, execution=QUIET)
    assert calls == [4, 5]                                    # only the missing ones computed
    assert again[:4] == first and again == [{"i": i, "sq": i * i} for i in range(6)]
    for name, mtime in saved.items():                         # saved units were not rewritten
        assert (tmp_path / "ck" / "units" / name).stat().st_mtime_ns == mtime
    manifest = json.loads((tmp_path / "ck" / "checkpoint.json").read_text())
    assert manifest == {"format": CHECKPOINT_FORMAT, "signature": json.loads(json.dumps(sig))}


def test_other_signature_refused_naming_folder_and_field_unless_force(tmp_path):
    folder = tmp_path / "out"
    ck = Checkpoint(folder, {"seed": 1, "options": {"max_evals": 100}})
    ck.save("u0", 1)
    with pytest.raises(UserInputError) as err:
        Checkpoint(folder, {"seed": 1, "options": {"max_evals": 200}})
    text = str(err.value)
    assert text.startswith(f"{folder}: holds 1 saved unit(s) of another run (options.max_evals: 100 in the "
                           f"folder, 200 now)") and "--force" in text and "\n" not in text
    assert Checkpoint(folder, {"seed": 1, "options": {"max_evals": 100}}).keys() == ["u0"]  # untouched
    forced = Checkpoint(folder, {"seed": 2}, force=True)
    assert forced.keys() == [] and Checkpoint(folder, {"seed": 2}).resumed == 0


def test_a_new_checkpoint_is_written_at_its_first_save(tmp_path):
    """Work that fails before any unit is saved leaves nothing behind (missing parents made then)."""
    ck = Checkpoint(tmp_path / "a" / "b", {"n": 1})
    with pytest.raises(ZeroDivisionError):
        run_units(divmod, [Unit("x", (1, 0))], checkpoint=ck, execution=QUIET)
    assert not (tmp_path / "a").exists()
    assert run_units(divmod, [Unit("x", (7, 2))], checkpoint=ck, execution=QUIET) == [(3, 1)]
    assert sorted(os.listdir(tmp_path / "a" / "b")) == ["checkpoint.json", "swarmfit-manifest.json", "units"]
    assert Checkpoint(tmp_path / "a" / "b", {"n": 1}).keys() == ["x"]


def test_first_difference_names_added_removed_and_changed_fields():
    assert first_difference({"a": 1}, {"a": 1, "b": 2}) == "b: absent in the folder, 2 now"
    assert first_difference({"a": 1, "b": 2}, {"a": 1}) == "b: 2 in the folder, absent now"
    assert first_difference({"x": [1, 2]}, {"x": [1, 3]}) == "x: [1, 2] in the folder, [1, 3] now"
    assert first_difference({"k": {"inputs": {"f.csv": 10}}}, {"k": {"inputs": {"f.csv": 11}}}).startswith(
        "k.inputs.f.csv: 10")


def test_checkpoint_bad_places_and_manifests(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(UserInputError, match="it is a file, expected a folder"):
        Checkpoint(tmp_path / "file", {})
    with pytest.raises(UserInputError, match="is not a writable folder"):
        Checkpoint(tmp_path / "file" / "under" / "it", {})
    Checkpoint(tmp_path / "no" / "such", {})          # made at the first save, not now
    assert not (tmp_path / "no").exists()
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "checkpoint.json").write_text('{"format": "something else"}')
    with pytest.raises(UserInputError, match="not a folder this toolkit wrote: it holds 'checkpoint.json'"):
        Checkpoint(tmp_path / "other", {})            # another program's checkpoint.json: never replaced
    with pytest.raises(UserInputError, match="checkpoint.json: not written by this toolkit, so it is not replaced"):
        Checkpoint(tmp_path / "other", {}, force=True)
    write_manifest(tmp_path / "other", ["checkpoint.json"])
    with pytest.raises(UserInputError, match="not a checkpoint manifest"):
        Checkpoint(tmp_path / "other", {})
    (tmp_path / "other" / "checkpoint.json").write_text("{broken")
    with pytest.raises(UserInputError, match="corrupted checkpoint manifest"):
        Checkpoint(tmp_path / "other", {})
    with pytest.raises(TypeError, match="not JSON-able"):
        Checkpoint(tmp_path / "new", {"f": object()})


def test_stale_temporaries_removed_and_damaged_unit_recomputed(tmp_path):
    ck = Checkpoint(tmp_path, {"n": 2})
    ck.save("u0", "zero")
    ck.save("u1", "one")
    (tmp_path / "units" / ".u2.pkl.abc.tmp.pkl").write_bytes(b"half a pickle")   # a kill during a save
    (tmp_path / "units" / "u1.pkl").write_bytes(b"not a pickle")                 # damaged by hand
    ck = Checkpoint(tmp_path, {"n": 2})
    assert sorted(os.listdir(tmp_path / "units")) == ["u0.pkl", "u1.pkl"]
    with pytest.raises(UserInputError, match="damaged saved unit"):
        ck.load("u1")
    assert run_units(str.upper, [Unit("u0", ("x",)), Unit("u1", ("one",))], checkpoint=ck,
                     execution=QUIET) == ["zero", "ONE"]


# --------------------------------------------------------------------- interruption
def test_keyboard_interrupt_keeps_finished_units_and_says_how_to_resume(tmp_path):
    def flaky(i):
        if i == 3:
            raise KeyboardInterrupt
        return i

    ck = Checkpoint(tmp_path, {"n": 5})
    with pytest.raises(Interrupted) as err:
        run_units(flaky, [Unit(f"u{i}", (i,)) for i in range(5)], checkpoint=ck, execution=QUIET)
    assert (err.value.saved, err.value.total) == (3, 5)
    assert str(err.value) == f"interrupted: 3 of 5 units saved in {tmp_path}; run the same command again to resume"
    assert ck.keys() == ["u0", "u1", "u2"]
    with pytest.raises(Interrupted, match=r"interrupted after 0 of 1 units \(nothing saved\)"):
        run_units(flaky, [Unit("u3", (3,))], execution=QUIET)


def test_a_ctrl_c_just_after_a_save_counts_that_unit_as_saved(tmp_path):
    """The message counts what the checkpoint holds: a signal may land between a unit's save and
    the runner's own record of it (seen as '3 of 16' with 4 saved under SIGINT)."""
    class InterruptedAfterTheSecondSave(Checkpoint):
        def save(self, key, value):
            super().save(key, value)
            if key == "u1":
                raise KeyboardInterrupt

    ck = InterruptedAfterTheSecondSave(tmp_path, {"n": 4})
    with pytest.raises(Interrupted, match="2 of 4 units saved") as err:
        run_units(abs, [Unit(f"u{i}", (i,)) for i in range(4)], checkpoint=ck, execution=QUIET)
    assert err.value.saved == 2 and ck.keys() == ["u0", "u1"]


def test_ctrl_c_caught_inside_a_unit_still_stops_and_that_unit_is_not_saved(tmp_path):
    """swarmfit.minimize returns its best-so-far on Ctrl-C (stop_reason "interrupted"); under
    the runner that cut-short result must not be saved as a finished unit."""
    def swallowing(i):
        if i == 2:
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1)
            except KeyboardInterrupt:
                return "cut short"
        return i

    ck = Checkpoint(tmp_path, {"n": 4})
    with pytest.raises(Interrupted, match="2 of 4 units saved"):
        run_units(swallowing, [Unit(f"u{i}", (i,)) for i in range(4)], checkpoint=ck, execution=QUIET)
    assert ck.keys() == ["u0", "u1"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler      # restored


def test_run_cli_prints_the_interruption_in_one_line_exit_130(capsys):
    def body():
        raise Interrupted("interrupted: 2 of 9 units saved in out; run the same command again to resume")

    assert run_cli(body, "tool") == 130
    assert capsys.readouterr().err == ("tool: interrupted: 2 of 9 units saved in out; run the same command "
                                       "again to resume\n")


SCRIPT = textwrap.dedent('''
    import os, sys, time
    from swarmfit.cli.run import run_cli
    from swarmfit.runner import Checkpoint, Execution, Unit, run_units

    LOG = os.environ["RUNNER_TEST_LOG"]

    def work(i):
        time.sleep(0.25)
        with open(LOG, "a") as fh:          # one short line per computed unit (O_APPEND)
            fh.write(f"{i}\\n")
        return {"i": i, "value": (i * 7919) % 101}

    def body():
        ck = Checkpoint(sys.argv[2], {"command": "runner-test", "n": 16})
        out = run_units(work, [Unit(f"u{i:02d}", (i,)) for i in range(16)], checkpoint=ck,
                        execution=Execution(executor=sys.argv[1], workers=2, progress=False))
        print(out)

    if __name__ == "__main__":
        sys.exit(run_cli(body, "runner-test"))
''')


def _saved(folder):
    units = folder / "units"
    return sorted(p.stem for p in units.glob("*.pkl") if not p.name.startswith(".")) if units.is_dir() else []


def _start(script, executor, folder, log):
    env = dict(os.environ, RUNNER_TEST_LOG=str(log))
    return subprocess.Popen([sys.executable, str(script), executor, str(folder)], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


def _wait_for_units(folder, n, proc, timeout=60):
    t0 = time.monotonic()
    while len(_saved(folder)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "no progress"
        time.sleep(0.02)


@pytest.mark.parametrize("executor, how", [("serial", "SIGINT"), ("processes", "SIGINT"),
                                           pytest.param("dask", "SIGINT", marks=pytest.mark.slow),
                                           ("processes", "SIGKILL"), ("processes", "SIGTERM"),
                                           pytest.param("dask", "SIGTERM", marks=pytest.mark.slow)])
def test_killed_part_way_then_rerun_resumes_without_recomputing(tmp_path, executor, how):
    script = tmp_path / "job.py"
    script.write_text(SCRIPT)
    folder, log = tmp_path / "out", tmp_path / "computed.log"
    expected = str([{"i": i, "value": (i * 7919) % 101} for i in range(16)])
    proc = _start(script, executor, folder, log)
    _wait_for_units(folder, 3, proc)
    if how == "SIGINT":
        os.killpg(proc.pid, signal.SIGINT)          # Ctrl-C reaches the whole process group
    elif how == "SIGTERM":
        proc.terminate()                            # timeout, kill PID: the main process only
    else:
        proc.kill()
    out, err = proc.communicate(timeout=60)
    saved = _saved(folder)
    assert 3 <= len(saved) < 16 and not [p for p in (folder / "units").iterdir() if p.name.startswith(".")]
    if how in ("SIGINT", "SIGTERM"):
        assert proc.returncode == 128 + getattr(signal, how) and out == ""
        assert err == (f"runner-test: interrupted: {len(saved)} of 16 units saved in {folder}; run the same "
                       f"command again to resume\n")
    else:
        assert proc.returncode == -signal.SIGKILL
    log.write_text("")
    rerun = _start(script, executor, folder, log)
    out, err = rerun.communicate(timeout=120)
    assert rerun.returncode == 0, err
    assert out.strip() == expected                # what an uninterrupted run prints
    recomputed = sorted(int(v) for v in log.read_text().split())
    assert recomputed == sorted(set(range(16)) - {int(k[1:]) for k in saved})   # each missing unit once


# -------------------------------------------------------------------------- progress
def test_progress_bar_only_when_asked_or_on_a_terminal(capsys):
    units = [Unit(f"u{i}", (i,)) for i in range(5)]
    run_units(abs, units)                                     # stderr is not a terminal here
    assert capsys.readouterr().err == ""
    run_units(abs, units, execution=QUIET)
    assert capsys.readouterr().err == ""
    run_units(abs, units, execution=Execution(progress=True), desc="squares")
    err = capsys.readouterr().err
    assert err.startswith("\rsquares:") and "| 0/5 [" in err          # a tqdm bar, cleared at the end
    seen = []
    run_units(abs, units, execution=Execution(progress=lambda done, total: seen.append((done, total))))
    assert seen == [(i, 5) for i in range(1, 6)] and capsys.readouterr().err == ""


def test_a_stop_while_the_local_cluster_starts_closes_it(monkeypatch):
    """Ctrl-C or SIGTERM between the LocalCluster's start and its Client: the cluster is closed, not leaked."""
    import distributed

    from swarmfit.runner import dask_client

    closed = []

    class FakeCluster:
        def __init__(self, **kwargs):
            pass

        def close(self):
            closed.append(True)

    def stopped(cluster):
        raise KeyboardInterrupt

    monkeypatch.setattr(distributed, "LocalCluster", FakeCluster)
    monkeypatch.setattr(distributed, "Client", stopped)
    with pytest.raises(KeyboardInterrupt), dask_client(None, 1):
        pass
    assert closed == [True]


# ------------------------------------------------------------------- execution settings
def test_execution_checkpoint_with_a_signature_saves_the_units(tmp_path):
    units = [Unit(f"u{i}", (i,)) for i in range(3)]
    ex = Execution(checkpoint=tmp_path / "ck", progress=False)
    assert run_units(abs, units, execution=ex, signature={"n": 3}) == [0, 1, 2]
    assert Checkpoint(tmp_path / "ck", {"n": 3}).keys() == ["u0", "u1", "u2"]
    with pytest.raises(UserInputError, match="holds 3 saved unit"):
        run_units(abs, units, execution=ex, signature={"n": 4})
    assert run_units(abs, units[:1], execution=ex.replace(force=True), signature={"n": 4}) == [0]
    assert Checkpoint(tmp_path / "ck", {"n": 4}).keys() == ["u0"]


def test_execution_checkpoint_needs_a_signature_and_not_a_second_checkpoint(tmp_path):
    ex = Execution(checkpoint=tmp_path / "ck", progress=False)
    with pytest.raises(UserInputError, match="a checkpoint folder needs the signature"):
        run_units(abs, [Unit("a", (1,))], execution=ex)
    with pytest.raises(UserInputError, match="either checkpoint= or execution.checkpoint"):
        run_units(abs, [Unit("a", (1,))], execution=ex, checkpoint=Checkpoint(tmp_path / "other", {}))
    assert not (tmp_path / "ck").exists()


def test_open_checkpoint_is_none_without_a_folder(tmp_path):
    assert open_checkpoint(None, {"n": 1}) is None
    assert open_checkpoint(Execution(), None) is None
    ck = open_checkpoint({"checkpoint": tmp_path / "ck"}, {"n": 1})
    assert isinstance(ck, Checkpoint) and ck.keys() == [] and ck.folder == tmp_path / "ck"


@pytest.mark.parametrize("old, new", [({"executor": "serial"}, "executor"), ({"workers": 1}, "workers"),
                                      ({"n_workers": 1}, "workers"), ({"progress": False}, "progress")])
def test_the_old_keywords_still_work_and_warn_with_the_new_spelling(old, new):
    with pytest.warns(DeprecationWarning, match=rf"run_units: {next(iter(old))}= is deprecated; "
                                                rf"pass execution=Execution\({new}="):
        assert run_units(pow, [Unit("a", (2, 3))], **old) == [8]


def test_old_keywords_beside_execution_are_refused():
    with pytest.raises(UserInputError, match="run_units: pass either execution= or the deprecated workers="):
        run_units(abs, [Unit("a", (1,))], execution=QUIET, workers=2)
