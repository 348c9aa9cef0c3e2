"""The names the command line offers and the one check of a method name (microcal.choices)."""
import importlib

import pytest

from microcal import choices
from microcal.choices import check_choice, choose
from swarmfit.errors import UserInputError

#: each task's name -> function mapping and the names the command line offers for it
TASKS = [("microcal.colour", "COLOUR_METHODS"), ("microcal.focus.fit", "CALIBRATION_METHODS"),
         ("microcal.matching", "MATCH_METHODS"), ("microcal.points", "POINTS_METHODS"),
         ("microcal.distortion.fit", "DISTORTION_METHODS")]


@pytest.mark.parametrize("module, names", TASKS)
def test_each_tasks_mapping_offers_the_command_lines_names_in_order(module, names):
    methods = importlib.import_module(module).METHODS
    assert tuple(methods) == getattr(choices, names)
    assert all(callable(fn) for fn in methods.values())


@pytest.mark.parametrize("module, call", [
    ("microcal.colour", lambda m: m.fit_colour(*m.table5(), "newton")),
    ("microcal.points", lambda m: m.fit_points([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]],
                                                    method="newton")),
    ("microcal.distortion.fit", lambda m: m.fit_distortion([[0, 0]] * 8, [[0, 0]] * 8, (10, 10), method="newton")),
])
def test_an_unknown_method_is_one_message_naming_the_parameter(module, call):
    m = importlib.import_module(module)
    with pytest.raises(UserInputError) as exc:
        call(m)
    assert str(exc.value) == f"method: unknown 'newton'; expected one of {', '.join(m.METHODS)}"


def test_an_open_ended_name_passes_by_its_pattern_and_is_named_in_the_message():
    fn = choose({"a": len}, "nlopt:LN_SBPLX", also={"nlopt:<ALGORITHM>": abs})
    assert fn is abs
    with pytest.raises(UserInputError, match=r"^order: unknown 'x'; expected one of a, b or nlopt:<ALGORITHM>$"):
        check_choice("x", ("a", "b"), "order", also=["nlopt:<ALGORITHM>"])


def test_a_name_that_is_not_a_string_is_refused_not_crashed():
    with pytest.raises(UserInputError, match="unknown 3"):
        check_choice(3, ("a",), "method")
