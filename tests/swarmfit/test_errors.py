"""swarmfit.errors: a library error names its parameter; a command line names the flag instead."""
import pickle

import pytest

from swarmfit.errors import ObjectiveError, UserInputError

FLAGS = {"scheduler": "--scheduler", "min_rest_s": "--min-rest"}


@pytest.mark.parametrize("message, parameter, shown", [
    ("scheduler: expected an address like tcp://host:8786, got 'h'", "scheduler",
     "--scheduler: expected an address like tcp://host:8786, got 'h'"),
    ("min_rest_s must be a positive number of seconds, got 0", "min_rest_s",
     "--min-rest must be a positive number of seconds, got 0"),
    ("scheduler", "scheduler", "--scheduler"),
])
def test_the_leading_parameter_becomes_the_flag(message, parameter, shown):
    e = UserInputError(message, parameter=parameter)
    assert str(e) == message and e.parameter == parameter
    assert e.for_command_line(FLAGS) == shown


@pytest.mark.parametrize("message, parameter", [
    ("scheduler: expected an address", None),                 # no parameter said: printed as it is
    ("workers: expected a positive integer", "workers"),      # a parameter the command line has no flag for
    ("schedulers: not the parameter", "scheduler"),           # starts with the name but is another word
    ("data.csv: scheduler: no", "scheduler"),                 # the parameter is not first
])
def test_anything_else_is_printed_as_the_library_said_it(message, parameter):
    assert UserInputError(message, parameter=parameter).for_command_line(FLAGS) == message


def test_the_parameter_survives_pickling_from_a_worker():
    e = pickle.loads(pickle.dumps(UserInputError("scheduler: bad", parameter="scheduler")))
    assert type(e) is UserInputError and str(e) == "scheduler: bad" and e.parameter == "scheduler"


def test_subclasses_have_no_parameter_unless_given():
    assert ObjectiveError("objective returned NaN").parameter is None
    assert UserInputError("x.csv: row 2").parameter is None
