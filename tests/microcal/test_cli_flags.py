"""Library errors shown with the command line's flags (microcal.cli.flags)."""
import pytest

from microcal.cli.flags import flag_errors, flag_message
from swarmfit.errors import InputFileNotFound, ObjectiveError, UserInputError


def test_only_the_named_parameters_become_flags():
    assert flag_message("max_iter: expected a positive integer", ("max_iter",)) == \
        "--max-iter: expected a positive integer"
    assert flag_message("method: unknown 'x'", ("order",)) == "method: unknown 'x'"
    assert flag_message("patches.csv: row 3: method is empty", ("method",)) == "patches.csv: row 3: method is empty"


def test_the_exception_keeps_its_class_and_its_other_arguments():
    @flag_errors("method")
    def run(args):
        raise ObjectiveError("method: the objective returned NaN", result="best so far")

    with pytest.raises(ObjectiveError) as exc:
        run(None)
    assert str(exc.value) == "--method: the objective returned NaN" and exc.value.result == "best so far"


def test_other_errors_pass_untouched():
    @flag_errors("method")
    def run(args):
        raise InputFileNotFound("method: no such file")

    with pytest.raises(InputFileNotFound, match="^method: no such file$"):
        run(None)
    assert flag_errors("x")(lambda args: 7)(None) == 7
    with pytest.raises(UserInputError, match="^--x: bad$"):
        flag_errors("x")(lambda args: (_ for _ in ()).throw(UserInputError("x: bad")))(None)
