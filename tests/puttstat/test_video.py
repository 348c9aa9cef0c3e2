"""Tests of puttstat.video: streaming frames from video files and image folders."""
from __future__ import annotations

import types

import imageio.v3 as iio
import numpy as np
import pytest

from puttstat.synth.video import write_video
from puttstat.video import open_video, read_frame
from swarmfit.errors import InputFileNotFound, UserInputError


def _frames(n, h=48, w=64):
    for i in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[:, : 2 * i + 2] = (200, 50, 50)   # a bar that grows: frame order visible
        yield f


def _bar(f):
    return int((f[:, :, 0].mean(axis=0) > 100).sum())


@pytest.fixture(scope="module")
def small_mp4(tmp_path_factory):
    p = tmp_path_factory.mktemp("video") / "small.mp4"
    write_video(p, _frames(12), fps=210, preset="ultrafast", crf=10)
    return p


def test_video_frames_stream_in_order(small_mp4):
    v = open_video(small_mp4)
    assert (v.info.width, v.info.height, v.info.fps, v.info.kind) == (64, 48, 210.0, "video")
    gen = v.frames()
    assert isinstance(gen, types.GeneratorType)      # streamed, not a list
    frames = list(gen)
    assert len(frames) == 12 and frames[0].shape == (48, 64, 3) and frames[0].dtype == np.uint8
    assert [_bar(f) for f in frames] == [2 * i + 2 for i in range(12)]


def test_rgba_frames_have_the_same_rgb(small_mp4):
    v = open_video(small_mp4)
    for a, b in zip(v.frames(), v.frames(rgba=True)):
        assert b.shape[2] == 4
        np.testing.assert_array_equal(a, b[..., :3])


def test_fps_override_and_start_and_single_frame(small_mp4):
    assert open_video(small_mp4, fps=100).info.fps == 100.0
    assert _bar(next(open_video(small_mp4).frames(start=5))) == 12
    assert _bar(read_frame(small_mp4, 3)) == 8
    with pytest.raises(UserInputError, match="shorter"):
        read_frame(small_mp4, 12)
    with pytest.raises(UserInputError, match="positive"):
        open_video(small_mp4, fps=0)


def test_mjpeg_avi_and_mov(tmp_path):
    for name, codec in (("a.avi", "mjpeg"), ("b.mov", "h264")):
        p = write_video(tmp_path / name, _frames(5), fps=120, codec=codec, preset="ultrafast")
        v = open_video(p)
        assert v.info.fps == 120.0 and sum(1 for _ in v.frames()) == 5


def test_image_folder_sorted_naturally_with_default_fps(tmp_path):
    for i, f in enumerate(_frames(11)):
        iio.imwrite(tmp_path / f"img{i}.png", f)   # img10 must come after img9
    (tmp_path / "notes.txt").write_text("ignored")
    v = open_video(tmp_path)
    assert v.info.kind == "images" and v.info.fps == 210.0 and "210" in v.info.note
    assert [_bar(f) for f in v.frames()] == [2 * i + 2 for i in range(11)]
    assert open_video(tmp_path, fps=50).info.note == ""


def test_image_folder_grey_rgba_and_bad_size(tmp_path):
    iio.imwrite(tmp_path / "a1.png", np.full((8, 10), 7, np.uint8))
    iio.imwrite(tmp_path / "a2.png", np.full((8, 10, 4), 9, np.uint8))
    frames = list(open_video(tmp_path).frames())
    assert all(f.shape == (8, 10, 3) for f in frames) and frames[1][0, 0, 0] == 9
    iio.imwrite(tmp_path / "a3.png", np.zeros((9, 10, 3), np.uint8))
    with pytest.raises(UserInputError, match="a3.png.*10x9"):
        list(open_video(tmp_path).frames())


def test_bad_inputs(tmp_path):
    with pytest.raises(InputFileNotFound):
        open_video(tmp_path / "missing.mp4")
    text = tmp_path / "text.mp4"
    text.write_text("this is not a video\n")
    with pytest.raises(UserInputError, match="not a readable video"):
        open_video(text)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(UserInputError, match="no images"):
        open_video(empty)
    bad_png = tmp_path / "pngs"
    bad_png.mkdir()
    (bad_png / "x.png").write_bytes(b"not a png")
    with pytest.raises(UserInputError, match="cannot read image"):
        open_video(bad_png)


def _noise_video(path, codec, pix_fmt, size, colorspace=None, color_range=None):
    import av

    rng = np.random.default_rng(3)
    with av.open(str(path), "w") as out:
        st = out.add_stream(codec, rate=30)
        st.pix_fmt, (st.width, st.height) = pix_fmt, size
        if colorspace is not None:
            st.codec_context.colorspace, st.codec_context.color_range = colorspace, color_range
        for _ in range(2):
            img = rng.integers(0, 256, (size[1], size[0], 3), dtype=np.uint8)
            for p in st.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                out.mux(p)
        for p in st.encode():
            out.mux(p)
    return path


@pytest.mark.parametrize("name, codec, pix_fmt, size, cs", [
    ("a.mp4", "libx264", "yuv420p", (124, 90), None),
    ("b.mp4", "libx264", "yuv420p", (124, 90), (1, 2)),       # BT.709, full range
    ("c.avi", "mjpeg", "yuvj420p", (124, 90), None),
    ("d.mp4", "libx264", "yuv444p", (64, 48), None),          # not 4:2:0: converted whole
])
def test_roi_crops_are_the_pixels_of_whole_frames(tmp_path, name, codec, pix_fmt, size, cs):
    """Noise frames (every pixel differs from its neighbours, so a shifted or interpolated crop
    fails), crops at odd and even corners, a height not a multiple of 4, the frame's edges."""
    path = _noise_video(tmp_path / name, codec, pix_fmt, size, *(cs or (None, None)))
    v = open_video(path)
    w, h = size
    rois = [(0, 0, w, h), (1, 1, 50, 31), (3, 7, w - 1, h - 1), (10, 3, 17, h), (0, h - 4, w, h)]
    whole = list(v.frames(rgba=True))
    for roi in rois:
        x0, y0, x1, y1 = roi
        crops = list(v.crops(roi))
        assert len(crops) == len(whole) == 2
        for crop, frame in zip(crops, whole):
            assert crop.shape == (y1 - y0, x1 - x0, 4)
            np.testing.assert_array_equal(crop[..., :3], frame[y0:y1, x0:x1, :3])


def test_roi_crops_of_an_image_folder(tmp_path):
    for i, f in enumerate(_frames(3)):
        iio.imwrite(tmp_path / f"f{i}.png", f)
    v = open_video(tmp_path)
    crops = list(v.crops((1, 2, 9, 7)))
    assert [c.shape for c in crops] == [(5, 8, 4)] * 3
    np.testing.assert_array_equal(crops[2][..., :3], list(v.frames())[2][2:7, 1:9])
