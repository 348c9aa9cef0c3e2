"""Every docstring example of swarmfit, puttstat, microcal and reports runs and gives what it shows."""
import doctest
import importlib
import importlib.util
import pkgutil
from pathlib import Path

import pytest

import microcal
import puttstat
import reports
import swarmfit


def _modules_with_examples():
    for package in (swarmfit, puttstat, microcal, reports):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            spec = importlib.util.find_spec(info.name)
            if spec and spec.origin and ">>>" in Path(spec.origin).read_text(encoding="utf-8"):
                yield info.name


@pytest.mark.parametrize("name", sorted(_modules_with_examples()))
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
