"""Saved results for the report tests (tests/microcal/_report_results.py), made once per session."""
import contextlib
import io
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report_results import make_results  # noqa: E402


@pytest.fixture(scope="session")
def saved_results(tmp_path_factory) -> Path:
    """A results folder with every task, written by the real commands on synthetic inputs."""
    with contextlib.redirect_stdout(io.StringIO()):
        return make_results(tmp_path_factory.mktemp("mcreport"))


@pytest.fixture(scope="session")
def partial_results(saved_results, tmp_path_factory) -> Path:
    """Only the colour and point-registration results."""
    d = tmp_path_factory.mktemp("mcpartial") / "res"
    d.mkdir()
    for task in ("colour", "register-points"):
        shutil.copytree(saved_results / task, d / task)
    return d
