"""Numeric CSV columns with one-line errors (swarmfit.csvio)."""
import numpy as np
import pytest

from swarmfit.csvio import read_columns, write_columns
from swarmfit.errors import InputFileNotFound, UserInputError


def test_round_trip_and_column_matching(tmp_path):
    p = write_columns(tmp_path / "a.csv", ["x", "y"], np.array([[1.5, 2.0], [3.0, -4.25]]))
    assert read_columns(p, ["x", "y"]).tolist() == [[1.5, 2.0], [3.0, -4.25]]
    (tmp_path / "b.csv").write_text(" X , Y ,note\n1, 2,a\n")
    assert read_columns(tmp_path / "b.csv", ["y", "x"]).tolist() == [[2.0, 1.0]]


@pytest.mark.parametrize("text, message", [
    ("x,z\n1,2\n", "missing column 'y'"),
    ("x,y\n1,2\n3,abc\n", "row 2: y 'abc' is not a number"),
    ("x,y\n1,nan\n", "row 1: y is 'nan' (not a finite number)"),
    ("", "unreadable"),
    ("x,y\n", "0 rows"),
])
def test_errors_name_the_file_and_the_problem(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(UserInputError) as exc:
        read_columns(p, ["x", "y"], what="points file")
    assert message in str(exc.value) and str(p) in str(exc.value) and "\n" not in str(exc.value)


def test_missing_file_and_non_finite_writes(tmp_path):
    with pytest.raises(InputFileNotFound):
        read_columns(tmp_path / "none.csv", ["x"])
    with pytest.raises(UserInputError, match="non-finite"):
        write_columns(tmp_path / "o.csv", ["x"], np.array([np.inf]))
    assert not (tmp_path / "o.csv").exists()
