"""Repeated runs' settings (microcal.repeats): one Execution, the old keywords deprecated for one release."""
import pytest

from microcal.points import repeat_points
from microcal.repeats import repeat_options, run_seeded
from microcal.synth.points import registration_case
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, execution_from_legacy


def test_the_execution_goes_to_swarmfit_repeat_as_it_is_without_a_bar_unless_asked():
    ex = Execution(executor="dask", scheduler="tcp://h:8786", workers=2)
    assert repeat_options(ex) == {"execution": ex.replace(progress=False)}
    assert repeat_options(ex.replace(progress=True)) == {"execution": ex.replace(progress=True)}


def test_the_old_keywords_warn_and_give_the_same_runs():
    case = registration_case(seed=3)
    new = repeat_points(case.a, case.b, method="pso", runs=2, seed=5, max_iter=30,
                        execution=Execution(executor="serial"))
    with pytest.warns(DeprecationWarning, match="n_workers= is deprecated"):
        old = repeat_points(case.a, case.b, method="pso", runs=2, seed=5, max_iter=30, n_workers=1)
    assert [r.theta_deg for r in old] == [r.theta_deg for r in new]


def test_both_spellings_at_once_are_refused():
    with pytest.raises(UserInputError, match="not both"):
        execution_from_legacy("f", Execution(), n_workers=2)


def test_runs_come_back_in_order_on_worker_processes():
    assert run_seeded(pow, [(2, k) for k in range(5)], Execution(executor="processes", workers=2)) == \
        [1, 2, 4, 8, 16]
