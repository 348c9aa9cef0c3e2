"""swarmfit.study_payload: a study's payload, refused before any work when it cannot reach workers;
its old name swarmfit.executors still imports, with a DeprecationWarning naming the new one."""
import importlib
import sys

import pytest

from swarmfit.errors import UserInputError
from swarmfit.study_payload import Payload, check_picklable


def _payload(problem) -> Payload:
    return Payload(methods=[("pso", "pso")], options=[{}], problem_names=["local"], problems=[problem],
                   max_evals=[100], max_time=[None], target=[None], seeds=[[0]], keep_traces=False)


def test_a_problem_that_cannot_be_pickled_is_refused_naming_it():
    with pytest.raises(UserInputError, match="problems: 'local' cannot be sent to worker processes"):
        check_picklable(_payload(lambda X: X.sum(axis=1)))


def test_a_picklable_payload_passes():
    check_picklable(_payload("rastrigin-2"))


def test_the_old_module_name_warns_and_names_the_new_one(monkeypatch):
    monkeypatch.delitem(sys.modules, "swarmfit.executors", raising=False)
    with pytest.warns(DeprecationWarning, match="swarmfit.executors is deprecated.*swarmfit.study_payload"):
        old = importlib.import_module("swarmfit.executors")
    assert old.Payload is Payload and old.check_picklable is check_picklable
