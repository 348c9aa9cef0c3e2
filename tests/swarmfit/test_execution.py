"""swarmfit.execution: the one execution-settings object, its checks, normaliser and legacy keywords."""
from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import pytest

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.execution import (
    FIELDS,
    Execution,
    as_execution,
    check_executor,
    check_workers,
    execution_for,
    execution_from_legacy,
    is_dask_client,
)


def test_the_defaults_are_serial_with_nothing_saved():
    ex = Execution()
    assert (ex.executor, ex.workers, ex.scheduler, ex.checkpoint, ex.force, ex.progress) == (
        "serial", None, None, None, False, None)
    assert FIELDS == ("executor", "workers", "scheduler", "checkpoint", "force", "progress")


def test_it_is_frozen_and_replace_validates_again():
    ex = Execution(executor="processes", workers=2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ex.workers = 3
    assert ex.replace(workers=3) == Execution(executor="processes", workers=3)
    assert ex.workers == 2
    with pytest.raises(UserInputError, match="workers: expected a positive integer, got -1"):
        ex.replace(workers=-1)
    with pytest.raises(UserInputError, match="Execution.replace: unknown field 'n_workers'"):
        ex.replace(n_workers=3)


def test_swarmfit_reexports_it():
    assert swarmfit.Execution is Execution
    assert "Execution" in swarmfit.__all__


@pytest.mark.parametrize("fields, message", [
    ({"executor": "threads"}, "executor: expected one of serial, processes, dask, got 'threads'"),
    ({"executor": None}, "executor: expected one of serial, processes, dask, got None"),
    ({"executor": "processes", "scheduler": "tcp://h:8786"}, "scheduler: a Dask scheduler needs executor 'dask'"),
    ({"executor": "dask", "scheduler": "localhost"}, "scheduler: expected an address like tcp://host:8786"),
    ({"workers": 0}, "workers: expected a positive integer, got 0"),
    ({"workers": True}, "workers: expected a positive integer, got True"),
    ({"workers": 2.0}, "workers: expected a positive integer, got 2.0"),
    ({"force": "yes"}, "force: expected True or False, got 'yes'"),
    ({"progress": "bar"}, "progress: expected None, True, False or a callable, got 'bar'"),
    ({"checkpoint": ""}, "checkpoint: expected a folder path or None"),
    ({"checkpoint": 3}, "checkpoint: expected a folder path or None, got 3"),
])
def test_bad_settings_are_one_line_naming_the_field(fields, message):
    with pytest.raises(UserInputError, match="^" + message.replace("(", r"\(").replace(")", r"\)")) as info:
        Execution(**fields)
    assert "\n" not in str(info.value)


def test_good_settings_are_kept():
    calls = []
    ex = Execution(executor="dask", workers=4, scheduler="tcp://10.0.0.1:8786", checkpoint="out/runs",
                   force=True, progress=lambda done, total: calls.append(done))
    assert ex.checkpoint == Path("out/runs")
    assert ex.workers == 4 and ex.force is True and callable(ex.progress)
    assert Execution(progress=False).progress is False


def test_check_helpers_return_what_they_checked():
    assert check_executor("serial") == "serial"
    assert check_workers(None) is None and check_workers(5) == 5


def test_as_execution_normalises_none_objects_and_mappings():
    ex = Execution(executor="processes")
    assert as_execution(None) == Execution()
    assert as_execution(ex) is ex
    assert as_execution({"executor": "processes", "workers": 2}) == Execution(executor="processes", workers=2)
    with pytest.raises(UserInputError, match="^execution: unknown field 'n_workers' \\(expected one of executor"):
        as_execution({"n_workers": 2})
    with pytest.raises(UserInputError, match="^execution: expected an Execution, a mapping of its fields or None, "
                                             "got str"):
        as_execution("processes")


def test_legacy_keywords_set_their_field_and_warn_with_the_new_spelling():
    with pytest.warns(DeprecationWarning, match=r"f: n_workers= is deprecated; pass execution=Execution\(workers="):
        ex = execution_from_legacy("f", None, n_workers=3, executor=None)
    assert ex == Execution(workers=3)
    with pytest.warns(DeprecationWarning, match="f: executor= is deprecated"):
        assert execution_from_legacy("f", executor="processes").executor == "processes"


def test_no_legacy_keyword_means_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert execution_from_legacy("f", {"workers": 2}, executor=None, workers=None) == Execution(workers=2)


def test_legacy_and_new_together_are_refused():
    with pytest.raises(UserInputError, match="f: pass either execution= or the deprecated workers=, not both"):
        execution_from_legacy("f", Execution(), workers=2)
    with pytest.raises(UserInputError, match="f: unknown keyword 'threads'"):
        execution_from_legacy("f", None, threads=2)


def test_legacy_keywords_change_the_functions_default():
    default = Execution(executor="processes", workers=2, progress=False)
    assert execution_from_legacy("f", None, default=default) is default
    with pytest.warns(DeprecationWarning):
        assert execution_from_legacy("f", default=default, workers=1) == default.replace(workers=1)
    assert execution_from_legacy("f", {"workers": 3}, default=default) == Execution(workers=3)


def test_a_legacy_executor_may_be_a_scheduler_address():
    with pytest.warns(DeprecationWarning, match="f: executor= is deprecated"):
        ex = execution_from_legacy("f", executor="tcp://h:8786")
    assert (ex.executor, ex.scheduler) == ("dask", "tcp://h:8786")
    assert not is_dask_client("tcp://h:8786")


def test_a_legacy_scheduler_alone_implies_dask():
    with pytest.warns(DeprecationWarning, match="f: scheduler= is deprecated"):
        ex = execution_from_legacy("f", scheduler="tcp://h:8786")
    assert (ex.executor, ex.scheduler) == ("dask", "tcp://h:8786")


def test_execution_for_one_executor_value():
    assert execution_for("processes", workers=2) == Execution(executor="processes", workers=2)
    assert execution_for("tcp://h:8786").scheduler == "tcp://h:8786"
    with pytest.raises(UserInputError, match="executor: expected one of serial, processes, dask, got 'threads'"):
        execution_for("threads")
    with pytest.raises(UserInputError, match="execution: unknown field 'n_workers'"):
        execution_for("serial", n_workers=2)
