"""Frames from putting recordings: video files through PyAV, or folders of images.

Frames are streamed one at a time (a generator), never all held in memory. Video files
(mp4, mov, avi, mkv; h264, MJPEG, anything the ffmpeg bundled with PyAV decodes) give
their frame rate from the container (``average_rate``, else ``guessed_rate``), which
``fps=`` overrides. A folder of images (PNG, JPG, BMP, TIFF; sorted naturally, so
``f2.png`` comes before ``f10.png``) has no frame rate: it is ``fps=`` or the golf
paper's 210 frames per second (Sect. 3.2), with a note in :attr:`VideoInfo.note`.

Every frame is an RGB ``uint8`` array ``(height, width, 3)``; video frames are converted
by ffmpeg's swscale (``to_ndarray(format="rgb24")``), so PNGs saved from them are the
same pixels.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.extras import import_optional

from .model import DEFAULT_FPS, check_fps

__all__ = ["VideoInfo", "Video", "open_video", "iter_frames", "read_frame", "IMAGE_SUFFIXES", "yuv_to_rgb"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass
class VideoInfo:
    """What is known about a recording before reading all of it.

    Attributes
    ----------
    path : Path
        The file or folder.
    kind : {"video", "images"}
        A video container or a folder of images.
    width, height : int
        Frame size in pixels.
    fps : float
        Frame rate (the override, the container's, or 210 for images).
    n_frames : int or None
        The container's frame count (may be missing or wrong for videos).
    codec : str
        The video codec, if any.
    note : str
        What was assumed (for example the frame rate of an image folder).
    """

    path: Path
    kind: str            # "video" or "images"
    width: int
    height: int
    fps: float
    n_frames: int | None  # container's count (may be None or wrong for videos)
    codec: str = ""
    note: str = ""


def _natural_key(name: str):
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def _as_rgb(img: np.ndarray, where: str) -> np.ndarray:
    if img.dtype != np.uint8:
        if img.dtype == np.uint16:
            img = (img >> 8).astype(np.uint8)
        else:
            raise UserInputError(f"{where}: unsupported image type {img.dtype}, expected 8-bit")
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]
    elif not (img.ndim == 3 and img.shape[2] == 3):
        raise UserInputError(f"{where}: unsupported image shape {img.shape}, expected RGB")
    return np.ascontiguousarray(img)


class Video:
    """A recording opened for streaming. Use :func:`open_video`.

    Parameters
    ----------
    path : str or os.PathLike
        A video file or a folder of images.
    fps : float, optional
        Overrides the container's frame rate (an image folder has none: default 210).

    Examples
    --------
    >>> import tempfile, os, imageio.v3 as iio
    >>> d = tempfile.mkdtemp()
    >>> for i in (1, 2, 10):
    ...     iio.imwrite(os.path.join(d, f"f{i}.png"), np.full((4, 6, 3), i, np.uint8))
    >>> v = open_video(d)
    >>> [int(f[0, 0, 0]) for f in v.frames()], v.info.fps
    ([1, 2, 10], 210.0)
    """

    def __init__(self, path: str | os.PathLike, fps: float | None = None):
        self.path = Path(path)
        if not self.path.exists():
            raise InputFileNotFound(f"{self.path}: no such file or folder")
        self._fps_override = None if fps is None else check_fps(fps)
        if self.path.is_dir():
            self._open_images()
        else:
            self._open_container()

    # ---------------------------------------------------------------- images
    def _open_images(self) -> None:
        files = [p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
        files.sort(key=lambda p: _natural_key(p.name))
        if not files:
            raise UserInputError(f"{self.path}: folder holds no images ({', '.join(IMAGE_SUFFIXES)})")
        self._files = files
        first = self._read_image(files[0])
        note = ""
        fps = self._fps_override
        if fps is None:
            fps = DEFAULT_FPS
            note = f"{self.path}: a folder of images has no frame rate; assuming {DEFAULT_FPS:g} fps (use --fps)"
        self.info = VideoInfo(path=self.path, kind="images", width=first.shape[1],
                              height=first.shape[0], fps=fps, n_frames=len(files),
                              codec=files[0].suffix.lower().lstrip("."), note=note)

    def _read_image(self, f: Path) -> np.ndarray:
        import imageio.v3 as iio

        try:
            img = iio.imread(f)
        except Exception as exc:  # imageio raises many kinds for unreadable files
            raise UserInputError(f"{f}: cannot read image ({type(exc).__name__})") from None
        return _as_rgb(np.asarray(img), str(f))

    def _image_frames(self, start: int = 0) -> Iterator[np.ndarray]:
        w, h = self.info.width, self.info.height
        for f in self._files[start:]:
            img = self._read_image(f)
            if img.shape[:2] != (h, w):
                raise UserInputError(f"{f}: image is {img.shape[1]}x{img.shape[0]}, "
                                     f"the first frame is {w}x{h}")
            yield img

    # ---------------------------------------------------------------- video files
    def _open_container(self):
        av = import_optional("av", "reading a video")

        try:
            container = av.open(str(self.path))
        except (av.error.FFmpegError, UnicodeDecodeError, ValueError) as exc:
            raise UserInputError(f"{self.path}: not a readable video ({_av_reason(exc)})") from None
        try:
            if not container.streams.video:
                raise UserInputError(f"{self.path}: no video stream (not a video, or a video without frames)")
            stream = container.streams.video[0]
            cc = stream.codec_context
            width, height = int(cc.width or 0), int(cc.height or 0)
            if width <= 0 or height <= 0:
                raise UserInputError(f"{self.path}: not a video (no frame size)")
            rate = stream.average_rate or stream.guessed_rate
            note = ""
            if self._fps_override is not None:
                fps = self._fps_override
            elif rate:
                fps = check_fps(float(rate), f"{self.path}: the file's frame rate (override it with --fps)")
            else:
                fps = DEFAULT_FPS
                note = f"{self.path}: no frame rate in the file; assuming {DEFAULT_FPS:g} fps (use --fps)"
            n = int(stream.frames or 0) or None
            self.info = VideoInfo(path=self.path, kind="video", width=width, height=height,
                                  fps=fps, n_frames=n, codec=str(cc.name), note=note)
        finally:
            container.close()

    def _video_frames(self, start: int = 0, rgba: bool = False) -> Iterator[np.ndarray]:
        av = import_optional("av", "reading a video")

        container = av.open(str(self.path))
        try:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"  # frame + slice threads: decoding is the bottleneck
            fmt = "rgba" if rgba else "rgb24"
            i = 0
            try:
                for frame in container.decode(stream):
                    if i >= start:
                        yield frame.to_ndarray(format=fmt)
                    i += 1
            except av.error.FFmpegError as exc:
                raise UserInputError(f"{self.path}: cannot decode frame {i} ({_av_reason(exc)})") from None
        finally:
            container.close()

    def decoded(self, *, fast: bool = False) -> Iterator:
        """Yield the decoded PyAV frames of a video file (frame and slice threads).

        ``fast`` skips the h264 loop filter (deblocking): about a third cheaper, slightly
        blockier pixels; for a quick look at a recording (the marker search), never for positions.

        Parameters
        ----------
        fast : bool
            Skip the loop filter.

        Yields
        ------
        av.VideoFrame
        """
        av = import_optional("av", "reading a video")

        if self.info.kind != "video":
            raise ValueError(f"{self.path}: decoded() needs a video file, not a folder of images")
        container = av.open(str(self.path))
        try:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            if fast:
                stream.codec_context.options = {"skip_loop_filter": "all"}
            i = 0
            try:
                for frame in container.decode(stream):
                    yield frame
                    i += 1
            except av.error.FFmpegError as exc:
                raise UserInputError(f"{self.path}: cannot decode frame {i} ({_av_reason(exc)})") from None
        finally:
            container.close()

    def crops(self, roi) -> Iterator[np.ndarray]:
        """Yield the ``roi`` crop of every frame as RGBA ``uint8`` ``(y1 - y0, x1 - x0, 4)``.

        Video frames in YUV 4:2:0 are cropped in their planes and only the crop is converted
        (:func:`frame_roi_rgba`): the same pixels as :meth:`frames` gives, without the cost of
        converting a phone's whole 1280x720 frames (one swscale context: :class:`RoiConverter`).

        Parameters
        ----------
        roi : (int, int, int, int)
            ``x0, y0, x1, y1`` inside the frame (end exclusive).

        Yields
        ------
        ndarray of uint8, shape (y1 - y0, x1 - x0, 4)
        """
        x0, y0, x1, y1 = roi
        if self.info.kind == "images":
            for img in self._image_frames():
                crop = np.zeros((y1 - y0, x1 - x0, 4), np.uint8)
                crop[..., :3] = img[y0:y1, x0:x1]
                yield crop
            return
        convert = RoiConverter(roi)
        for frame in self.decoded():
            yield convert(frame)

    # ---------------------------------------------------------------- public
    def frames(self, start: int = 0, rgba: bool = False) -> Iterator[np.ndarray]:
        """Yield RGB ``uint8`` frames ``(height, width, 3)`` from frame ``start`` on.

        ``rgba=True`` lets video frames come as ``(height, width, 4)`` RGBA (same RGB
        values; the detector's fast path); image folders always give RGB.

        Parameters
        ----------
        start : int
            First frame number.
        rgba : bool
            Allow RGBA frames from videos.

        Returns
        -------
        iterator of ndarray
            ``uint8`` frames, one at a time (decoded as they are read).
        """
        if self.info.kind == "images":
            return self._image_frames(start)
        return self._video_frames(start, rgba=rgba)

    def frame(self, index: int) -> np.ndarray:
        """One frame (for previews); :class:`~swarmfit.errors.UserInputError` past the end.

        Parameters
        ----------
        index : int
            Frame number, from 0.

        Returns
        -------
        ndarray of uint8, shape (height, width, 3)

        Raises
        ------
        UserInputError
            A negative index or one past the end.
        """
        if index < 0:
            raise UserInputError(f"{self.path}: frame {index}: frame numbers start at 0")
        for img in self.frames(start=index):
            return img
        raise UserInputError(f"{self.path}: frame {index}: the recording is shorter")


#: (Kr, Kb) of the luma weights per ffmpeg colour space: 1 BT.709, 5/6 BT.601; anything else
#: (2: unspecified) is read as BT.601, as swscale does
_KR_KB = {1: (0.2126, 0.0722), 5: (0.299, 0.114), 6: (0.299, 0.114)}


def yuv_to_rgb(y: np.ndarray, u: np.ndarray, v: np.ndarray, *, colorspace: int = 2,
               full_range: bool = False) -> np.ndarray:
    """RGB ``uint8`` pixels from Y, U and V planes of one size (any leading shape).

    The standard matrices (ITU-R BT.601, or BT.709 for ``colorspace=1``), limited range (Y 16-235,
    U and V 16-240) unless ``full_range``; rounded and clipped to 0..255.

    Parameters
    ----------
    y, u, v : ndarray of uint8
        The planes, already at one resolution.
    colorspace : int
        ffmpeg's colour space number (``VideoFrame.colorspace``).
    full_range : bool
        JPEG (full) range samples.

    Returns
    -------
    ndarray of uint8, shape (..., 3)

    Examples
    --------
    >>> one = lambda n: np.array([[n]], np.uint8)
    >>> yuv_to_rgb(one(235), one(128), one(128)).tolist(), yuv_to_rgb(one(81), one(90), one(240)).tolist()
    ([[[255, 255, 255]]], [[[254, 0, 0]]])
    """
    kr, kb = _KR_KB.get(int(colorspace), _KR_KB[5])
    kg = 1.0 - kr - kb
    yf = y.astype(np.float32)
    uf = u.astype(np.float32) - 128.0
    vf = v.astype(np.float32) - 128.0
    if not full_range:
        yf = (yf - 16.0) * np.float32(255.0 / 219.0)
        uf *= np.float32(255.0 / 224.0)
        vf *= np.float32(255.0 / 224.0)
    r = yf + np.float32(2 * (1 - kr)) * vf
    b = yf + np.float32(2 * (1 - kb)) * uf
    g = yf - np.float32(2 * kb * (1 - kb) / kg) * uf - np.float32(2 * kr * (1 - kr) / kg) * vf
    out = np.stack([r, g, b], axis=-1)
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def plane_array(frame, index: int) -> np.ndarray:
    """One plane of a PyAV frame as a 2-D ``uint8`` view of its buffer (no copy).

    Parameters
    ----------
    frame : av.VideoFrame
        A decoded frame in a planar 8-bit format.
    index : int
        The plane (0: Y, 1: U, 2: V).

    Returns
    -------
    ndarray of uint8, shape (plane height, plane width)
    """
    plane = frame.planes[index]
    rows = np.frombuffer(plane, np.uint8).reshape(plane.height, plane.line_size)
    return rows[:, :plane.width]


def _even_box(roi, width: int, height: int) -> tuple[int, int, int, int]:
    """The smallest box holding ``roi`` whose corners are even and whose height is a multiple of 4
    (a YUV 4:2:0 frame of it has whole chroma rows), inside a ``width`` x ``height`` frame."""
    x0, y0, x1, y1 = roi
    bx0, by0 = x0 - x0 % 2, y0 - y0 % 2
    bx1, by1 = min(width - width % 2, x1 + x1 % 2), min(height - height % 2, y1 + y1 % 2)
    if bx1 < x1 or by1 < y1:            # an odd frame size: the last row or column stays out
        return x0, y0, x1, y1
    if (by1 - by0) % 4:
        if by1 + 2 <= height - height % 2:
            by1 += 2
        elif by0 >= 2:
            by0 -= 2
        else:
            return x0, y0, x1, y1
    return bx0, by0, bx1, by1


def _crop_planes(frame, box) -> np.ndarray:
    """The Y, U, V planes of an even ``box`` (height a multiple of 4) as one yuv420p buffer."""
    bx0, by0, bx1, by1 = box
    h, w = by1 - by0, bx1 - bx0
    buf = np.empty((h * 3 // 2, w), np.uint8)
    buf[:h] = plane_array(frame, 0)[by0:by1, bx0:bx1]
    for k, rows in ((1, slice(h, h + h // 4)), (2, slice(h + h // 4, None))):
        buf[rows] = plane_array(frame, k)[by0 // 2:by1 // 2, bx0 // 2:bx1 // 2].reshape(h // 4, w)
    return buf


def _convert(frame, box, reformatter=None) -> np.ndarray:
    """RGBA of an even ``box`` of a YUV 4:2:0 frame, by swscale (a reused reformatter when given)."""
    av = import_optional("av", "reading a video")

    crop = av.VideoFrame.from_ndarray(_crop_planes(frame, box), format=frame.format.name)
    crop.colorspace, crop.color_range = frame.colorspace, frame.color_range
    if reformatter is None:
        return crop.to_ndarray(format="rgba")
    return reformatter.reformat(crop, format="rgba").to_ndarray()


def frame_roi_rgba(frame, roi) -> np.ndarray:
    """The ``roi`` crop of a decoded PyAV frame as RGBA ``uint8`` ``(y1 - y0, x1 - x0, 4)``.

    A YUV 4:2:0 frame is cropped in its planes (to even corners) and only the crop is converted,
    by the same swscale call as a whole frame (``to_ndarray(format="rgba")``): the same pixels
    (tested), a fraction of the cost on a phone's large frames. Other pixel formats, and odd
    frame sizes whose last row or column the crop needs, are converted whole and cropped.

    Parameters
    ----------
    frame : av.VideoFrame
        A decoded frame.
    roi : (int, int, int, int)
        ``x0, y0, x1, y1`` inside the frame (end exclusive).

    Returns
    -------
    ndarray of uint8
    """
    return RoiConverter(roi)(frame)


class RoiConverter:
    """Converts the ROI of decoded frames to RGBA (:func:`frame_roi_rgba`), reusing one swscale context
    (a new context per frame costs more than converting a small ROI).

    Parameters
    ----------
    roi : (int, int, int, int)
        ``x0, y0, x1, y1`` (end exclusive).

    Examples
    --------
    >>> RoiConverter((2, 0, 8, 4)).roi
    (2, 0, 8, 4)
    """

    def __init__(self, roi):
        VideoReformatter = import_optional("av.video.reformatter", "reading a video").VideoReformatter

        self.roi = tuple(int(v) for v in roi)
        self._reformatter = VideoReformatter()

    def __call__(self, frame) -> np.ndarray:
        """The ROI of ``frame`` as RGBA ``uint8``.

        Parameters
        ----------
        frame : av.VideoFrame
            A decoded frame.

        Returns
        -------
        ndarray of uint8, shape (y1 - y0, x1 - x0, 4)
        """
        x0, y0, x1, y1 = self.roi
        box = _even_box(self.roi, frame.width, frame.height)
        if frame.format.name not in ("yuv420p", "yuvj420p") or (box[0] % 2 or box[1] % 2 or (box[3] - box[1]) % 4):
            return np.ascontiguousarray(frame.to_ndarray(format="rgba")[y0:y1, x0:x1])
        return _convert(frame, box, self._reformatter)[y0 - box[1]:y1 - box[1], x0 - box[0]:x1 - box[0]]


def _av_reason(exc: Exception) -> str:
    text = getattr(exc, "strerror", None) or str(exc)
    return str(text).strip().splitlines()[0] if str(text).strip() else type(exc).__name__


def open_video(path: str | os.PathLike, fps: float | None = None) -> Video:
    """Open a video file or a folder of images for streaming; ``fps`` overrides.

    Parameters
    ----------
    path : str or os.PathLike
        A video file or a folder of images.
    fps : float, optional
        Overrides the recording's frame rate.

    Returns
    -------
    Video

    Raises
    ------
    InputFileNotFound
        No such file or folder.
    """
    return Video(path, fps=fps)


def iter_frames(path: str | os.PathLike, fps: float | None = None) -> Iterator[np.ndarray]:
    """Stream the RGB frames of a recording (see :class:`Video`).

    Parameters
    ----------
    path : str or os.PathLike
        A video file or a folder of images.
    fps : float, optional
        Overrides the recording's frame rate.

    Returns
    -------
    iterator of ndarray
        RGB ``uint8`` frames.
    """
    return open_video(path, fps=fps).frames()


def read_frame(path: str | os.PathLike, index: int) -> np.ndarray:
    """Read one frame of a recording.

    Parameters
    ----------
    path : str or os.PathLike
        A video file or a folder of images.
    index : int
        Frame number, from 0.

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
    """
    return open_video(path).frame(index)
