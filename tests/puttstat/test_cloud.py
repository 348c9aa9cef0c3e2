"""Tests of puttstat.cloud: CSV round trip and validation, scale (strokes: test_segmentation.py)."""
from __future__ import annotations

import numpy as np
import pytest

from puttstat.cloud import (
    Cloud,
    check_px_per_cm,
    px_per_cm_from_reference,
    read_cloud,
    write_cloud,
)
from swarmfit.errors import InputFileNotFound, UserInputError


def _write(tmp_path, text, name="c.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_round_trip_keeps_values_and_gaps(tmp_path):
    frame = np.arange(5)
    x_cm = np.array([0.0, -1.25, np.nan, 2.5, 3.0])
    p = write_cloud(tmp_path / "s.csv", frame, source_frame=frame + 10, x_px=x_cm * 2 + 100,
                    y_px=np.where(np.isnan(x_cm), np.nan, 50.0), x_cm=x_cm, fps=100)
    c = read_cloud(p)
    assert c.frame.tolist() == [0, 1, 3, 4]
    np.testing.assert_allclose(c.x_cm, [0.0, -1.25, 2.5, 3.0])
    assert c.source_frame.tolist() == [10, 11, 13, 14]
    assert c.fps == 100 and c.fps_source == "file" and c.name == "s"
    assert p.read_text().splitlines()[0] == "# fps: 100" and p.read_text().splitlines()[4] == "2,12,,,"


def test_write_cloud_accepts_cloud(tmp_path):
    c = Cloud(frame=[0, 2], x_cm=[0.0, 1.0])
    p = write_cloud(tmp_path / "c.csv", c)
    assert read_cloud(p).frame.tolist() == [0, 2]


def test_extra_columns_ignored_and_order_free(tmp_path):
    p = _write(tmp_path, "note,x_cm,frame\nhello,0.5,3\n,, 4\nbye,1.5,7\n")
    c = read_cloud(p)
    assert c.frame.tolist() == [3, 7] and c.x_cm.tolist() == [0.5, 1.5]
    assert c.source_frame is None


@pytest.mark.parametrize("body, words", [
    ("frame,x_cm\n0,1\n1,abc\n", ["row 2", "x_cm", "not a number"]),
    ("frame,x_cm\n0,1\n1,nan\n", ["row 2", "not finite"]),
    ("frame,x_cm\n0,1\n1,inf\n", ["row 2", "not finite"]),
    ("frame,x_cm\n0,1\n0,2\n", ["row 2", "duplicate"]),
    ("frame,x_cm\n0,1\n5,2\n3,1\n", ["row 3", "decreasing"]),
    ("frame,x_cm\n0.5,1\n", ["row 1", "not an integer"]),
    ("frame,x_cm\nx,1\n", ["row 1", "frame", "not a number"]),
    ("frame,x_cm\n,1\n", ["row 1", "frame is empty"]),
    ("frame,x_cm\n0,\n1,\n", ["all frames missing"]),
    ("frame,y\n0,1\n", ["missing column 'x_cm'"]),
    ("", ["empty file"]),
    # issue 24: a repeated column is named, never the first one used silently
    ("frame,x_cm,x_cm\n0,1,2\n", ["column 'x_cm' appears twice (columns 2 and 3)"]),
    ("frame,source_frame,x_cm,source_frame\n0,1,2,3\n", ["column 'source_frame' appears twice"]),
    # values too large to compute with: named by row and column before any numpy warning
    ("frame,x_cm\n0,1\n1,1e300\n", ["row 2", "x_cm", "1e+300"]),
    ("frame,x_cm\n0,1\n1,-1e200\n", ["row 2", "x_cm", "-1e+200"]),
    ("frame,x_cm\n0,1\n1e12,1\n", ["row 2", "frame", "1e+12"]),
    ("frame,source_frame,x_cm\n0,1e300,1\n", ["row 1", "source_frame", "1e+300"]),
])
def test_bad_csv_names_file_and_row(tmp_path, body, words):
    p = _write(tmp_path, body)
    with pytest.raises(UserInputError) as e:
        read_cloud(p)
    msg = str(e.value)
    assert str(p) in msg and "\n" not in msg
    for w in words:
        assert w in msg


def test_missing_file_and_binary(tmp_path):
    with pytest.raises(InputFileNotFound):
        read_cloud(tmp_path / "nope.csv")
    b = tmp_path / "b.csv"
    b.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(UserInputError):
        read_cloud(b)
    with pytest.raises(UserInputError):
        read_cloud(tmp_path)


def test_a_dangling_link_is_named_with_its_target(tmp_path):
    (tmp_path / "s.csv").symlink_to(tmp_path / "moved" / "s.csv")
    with pytest.raises(InputFileNotFound, match=f"s.csv: dangling link to {tmp_path / 'moved' / 's.csv'}"):
        read_cloud(tmp_path / "s.csv")


def test_write_is_atomic_on_bad_folder(tmp_path):
    with pytest.raises(UserInputError):
        write_cloud(tmp_path / "no" / "s.csv", np.arange(2), x_cm=np.zeros(2))
    assert not (tmp_path / "no").exists()


def test_scale_from_reference_and_validation():
    assert px_per_cm_from_reference(117, 585) == pytest.approx(2.0)
    for bad in ((0, 585), (100, -1), (float("nan"), 585), ("x", 585)):
        with pytest.raises(UserInputError):
            px_per_cm_from_reference(*bad)
    with pytest.raises(UserInputError):
        check_px_per_cm(0)


@pytest.mark.parametrize("value", [1e-300, 1e300, float("inf"), 0.001, 2e4])
def test_px_per_cm_outside_its_range_is_refused(value):
    with pytest.raises(UserInputError, match="^px_per_cm must be between 0.01 and 10000"):
        check_px_per_cm(value)


def test_scale_from_reference_outside_the_range_names_both_lengths():
    with pytest.raises(UserInputError, match=r"reference_px / reference_mm \(1e\+300 px per 1e-300 mm\)"):
        px_per_cm_from_reference(1e300, 1e-300)
    assert check_px_per_cm(0.01) == 0.01 and check_px_per_cm(10_000) == 10_000


def test_read_cloud_keeps_the_largest_frame_and_magnitude(tmp_path):
    from puttstat.cloud import MAX_FRAME

    c = read_cloud(_write(tmp_path, f"frame,x_cm\n0,1e150\n{MAX_FRAME},-1e150\n"))
    assert c.frame.tolist() == [0, MAX_FRAME] and c.x_cm.tolist() == [1e150, -1e150]


@pytest.mark.parametrize("fps", [0.5, 2e6, 1e300])
def test_read_cloud_refuses_a_frame_rate_outside_its_range(tmp_path, fps):
    with pytest.raises(UserInputError, match="fps must be between 1 and 1e"):
        read_cloud(_write(tmp_path, "frame,x_cm\n0,1\n"), fps=fps)


# ---- the frame rate travels with the data (issue 19, item 4)
@pytest.mark.parametrize("fps", [210.0, 120.0, 29.97002997002997])
def test_the_frame_rate_survives_a_round_trip(tmp_path, fps):
    p = write_cloud(tmp_path / "s.csv", Cloud(frame=[0, 1, 2], x_cm=[0.0, -1.0, 0.5], fps=fps))
    assert p.read_text().splitlines()[0].startswith("# fps: ")
    c = read_cloud(p)
    assert c.fps == fps and c.fps_source == "file" and c.fps_note == ""
    assert read_cloud(p, fps=fps).fps == fps                 # an explicit rate that agrees is fine
    assert read_cloud(write_cloud(tmp_path / "t.csv", c)).fps == fps


def test_pandas_reads_a_cloud_file_with_its_comment(tmp_path):
    import pandas as pd

    p = write_cloud(tmp_path / "s.csv", np.arange(3), x_cm=np.array([0.0, np.nan, 1.25]), fps=120)
    table = pd.read_csv(p, comment="#")
    assert list(table.columns) == ["frame", "source_frame", "x_px", "y_px", "x_cm"] and len(table) == 3
    assert table["x_cm"].iloc[2] == 1.25


def test_a_cloud_without_the_comment_is_read_at_the_default_and_says_so(tmp_path):
    p = _write(tmp_path, "frame,x_cm\n0,0\n1,-1\n")
    c = read_cloud(p)
    assert c.fps == 210.0 and c.fps_source == "default"
    assert c.fps_note == f"{p}: no '# fps:' line; assuming 210 fps (use --fps)"
    given = read_cloud(p, fps=120)
    assert given.fps == 120.0 and given.fps_source == "given" and given.fps_note == ""
    assert read_cloud(p, default_fps=100).fps == 100.0


def test_an_explicit_frame_rate_that_is_not_the_files_names_both(tmp_path):
    p = _write(tmp_path, "# fps: 120\nframe,x_cm\n0,0\n1,-1\n")
    with pytest.raises(UserInputError) as err:
        read_cloud(p, fps=210)
    msg = str(err.value)
    assert "\n" not in msg and str(p) in msg and "120 fps" in msg and "fps = 210" in msg


@pytest.mark.parametrize("value", ["abc", "0", "-5", "nan", "inf", "2e6", ""])
def test_a_bad_fps_comment_is_one_line_naming_the_file(tmp_path, value):
    p = _write(tmp_path, f"# fps: {value}\nframe,x_cm\n0,0\n1,-1\n")
    with pytest.raises(UserInputError) as err:
        read_cloud(p)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{p}: line 1: # fps") and "frames per second" in msg


def test_two_disagreeing_fps_comments_are_refused(tmp_path):
    p = _write(tmp_path, "# fps: 120\n# fps: 210\nframe,x_cm\n0,0\n")
    with pytest.raises(UserInputError, match="line 2: a second # fps: line"):
        read_cloud(p)


def test_rows_after_comments_are_named_by_their_line(tmp_path):
    p = _write(tmp_path, "# fps: 120\n# made by hand\nframe,x_cm\n0,0\n1,zz\n")
    with pytest.raises(UserInputError, match="row 2 \\(line 5\\)"):
        read_cloud(p)


def test_read_cloud_takes_a_file_object():
    """Issue 25 item 6: the same cloud from a path or an open file (text or binary)."""
    import io

    text = "# fps: 120\nframe,x_cm\n0,0.0\n1,\n2,-0.4\n"
    for stream in (io.StringIO(text), io.BytesIO(("\ufeff" + text).encode())):
        c = read_cloud(stream)
        assert c.frame.tolist() == [0, 2] and c.x_cm.tolist() == [0.0, -0.4] and c.fps == 120.0
    with pytest.raises(UserInputError, match="<stream>: row 1"):
        read_cloud(io.StringIO("frame,x_cm\n0,abc\n"))
