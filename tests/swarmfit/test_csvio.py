"""Numeric CSV columns with one-line errors (swarmfit.csvio)."""
import warnings

import numpy as np
import pytest

from swarmfit.csvio import LARGEST_MAGNITUDE, check_magnitude, read_columns, read_text_table, write_columns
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


@pytest.mark.parametrize("header, message", [
    ("x,y,x", "column 'x' appears twice (columns 1 and 3)"),
    ("X ,y, x", "column 'x' appears twice (columns 1 and 3)"),
    ("x,y,y,y", "column 'y' appears 3 times (columns 2, 3 and 4)"),
])
def test_a_repeated_column_is_named_with_its_positions(tmp_path, header, message):
    p = tmp_path / "dup.csv"
    p.write_text(header + "\n" + ",".join("1" * len(header.split(","))) + "\n")
    with pytest.raises(UserInputError) as exc:
        read_columns(p, ["x", "y"])
    assert str(exc.value) == f"{p}: {message}"


def test_a_repeated_column_that_is_not_used_is_left_alone(tmp_path):
    p = tmp_path / "notes.csv"
    p.write_text("x,y,note,note\n1,2,a,b\n")
    assert read_columns(p, ["x", "y"]).tolist() == [[1.0, 2.0]]


def test_read_text_table_keeps_the_header_as_written(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("x,y,x\n\n1,2,3\n")
    frame = read_text_table(p)
    assert list(frame.columns) == ["x", "y", "x"] and frame.values.tolist() == [["1", "2", "3"]]


def test_a_value_beyond_the_largest_magnitude_is_named_before_any_warning(tmp_path):
    p = tmp_path / "big.csv"
    p.write_text("x,y\n1,2\n3,-1e300\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UserInputError) as exc:
            read_columns(p, ["x", "y"])
    assert str(exc.value) == f"{p}: row 2: y is -1e+300 (beyond ±1e+150: too large to compute with)"
    p.write_text(f"x,y\n{LARGEST_MAGNITUDE},-{LARGEST_MAGNITUDE}\n")
    assert read_columns(p, ["x", "y"]).tolist() == [[LARGEST_MAGNITUDE, -LARGEST_MAGNITUDE]]


def test_check_magnitude_takes_a_tighter_limit_and_a_row_base():
    check_magnitude(np.array([[1e20, -1e20]]), "t.csv", ["a", "b"], largest=1e20)
    with pytest.raises(UserInputError, match=r"^t.csv: row 3: b is 2e\+20 \(beyond ±1e\+20"):
        check_magnitude(np.array([[1.0, 0.0], [0.0, 2e20]]), "t.csv", ["a", "b"], largest=1e20, first_row=2)
    assert LARGEST_MAGNITUDE ** 2 * 1e8 < np.finfo(float).max


def test_check_magnitude_says_why_a_field_is_bounded():
    with pytest.raises(UserInputError, match=r"^p.csv: row 1: x is 2e\+07 \(beyond ±1e\+07: not a pixel coordinate\)$"):
        check_magnitude([[2e7]], "p.csv", ["x"], largest=1e7, why="not a pixel coordinate")


def test_readers_take_file_objects_text_and_binary():
    """Issue 25 item 6: a path or an open file; messages name the stream."""
    import io

    from swarmfit.io import read_json

    assert read_columns(io.StringIO("x,y\n1,2\n3,4\n"), ["x", "y"]).tolist() == [[1.0, 2.0], [3.0, 4.0]]
    assert read_columns(io.BytesIO(b"y,x\n1,2\n"), ["x"]).tolist() == [[2.0]]
    assert list(read_text_table(io.StringIO("a,a\n1,2\n")).columns) == ["a", "a"]
    assert read_json(io.StringIO('{"k": 1}')) == {"k": 1}
    named = io.StringIO("x,y\n1,oops\n")
    named.name = "<stdin>"
    with pytest.raises(UserInputError, match="^<stdin>: row 1"):
        read_columns(named, ["x", "y"])
    with pytest.raises(UserInputError, match="<stream>: corrupted"):
        read_json(io.StringIO("{nope"))
