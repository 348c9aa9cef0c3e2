"""The same file given twice (swarmfit.inputs)."""
import os

import pytest

from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files, same_file


def test_links_and_dotted_paths_are_the_same_file_a_copy_is_not(tmp_path):
    a = tmp_path / "a.csv"
    a.write_text("x\n1\n")
    (tmp_path / "copy.csv").write_text("x\n1\n")
    (tmp_path / "link.csv").symlink_to("a.csv")
    os.link(a, tmp_path / "hard.csv")
    for other in ("link.csv", "hard.csv", "./a.csv", "sub/../a.csv"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        assert same_file(a, tmp_path / other), other
    assert not same_file(a, tmp_path / "copy.csv")
    assert not same_file(a, tmp_path / "missing.csv")
    check_distinct_files([a, tmp_path / "copy.csv", tmp_path / "missing.csv", tmp_path / "missing.csv"])


def test_the_first_repeat_is_named_with_the_earlier_name(tmp_path):
    for name in ("a.png", "b.png"):
        (tmp_path / name).write_bytes(b"")
    (tmp_path / "c.png").symlink_to("b.png")
    paths = [tmp_path / "a.png", tmp_path / "b.png", tmp_path / "c.png", tmp_path / "a.png"]
    with pytest.raises(UserInputError) as exc:
        check_distinct_files(paths, "tiles")
    assert str(exc.value) == f"{tmp_path / 'c.png'}: given twice as tiles (the same file as {tmp_path / 'b.png'})"
