"""Red-marker detection: the putter head's position per frame (golf paper, Sect. 4).

The paper's algorithm, per frame:

1. take the region of interest (ROI) of the frame;
2. find the pixels whose R, G and B lie inside the RGB range (inclusive at both ends);
3. keep a detection only if such a pixel lies in a connected blob (8-connectivity) of
   at least ``min_area`` pixels (8 in the paper) inside the same range.

Choices made here (documented, consistent across frames):

* **Position**: the sub-pixel centroid of the chosen blob, weighted by each pixel's
  *redness* ``w = R - (G + B) / 2`` (clipped at 1, so every blob pixel counts), in
  full-frame pixel coordinates (x to the right, y down; pixel centres at integers).
  ``weight="uniform"`` gives the plain centroid (for markers that are not red).
* **Several qualifying blobs**: the one nearest to the last detected position when that
  detection is at most ``track_gap`` frames old; otherwise the largest (ties: the
  first in raster order).
* **Missing**: a frame without a qualifying blob is NaN in ``x_px``/``y_px``; it is
  never interpolated.

Frames are decoded in a background thread and detected 64 ROI crops at a time; the results do not
depend on the batch size or the threading (tested). How it is fast: ``docs/puttstat.md`` (Detection).
"""
from __future__ import annotations

import os
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Iterable, Iterator, Sequence

import numpy as np
from scipy import ndimage

from swarmfit.errors import UserInputError

from .model import DEFAULT_FPS
from .video import Video, open_video

__all__ = ["DetectorSettings", "Track", "Detector", "detect_frames", "detect_video",
           "check_roi", "parse_triplet", "parse_roi", "preview_image"]

_EIGHT = np.ones((3, 3), dtype=bool)


def parse_triplet(text: str, name: str) -> tuple[int, int, int]:
    """Parse ``"R,G,B"`` (integers 0..255) for option ``name``.

    Parameters
    ----------
    text : str
        The option's value.
    name : str
        The option's name for the error message.

    Returns
    -------
    (int, int, int)

    Raises
    ------
    UserInputError
        Not three integers in 0..255.

    Examples
    --------
    >>> parse_triplet("150, 0,0", "rgb-min")
    (150, 0, 0)
    """
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) != 3:
        raise UserInputError(f"{name}: expected R,G,B (three integers 0..255), got {text!r}")
    try:
        vals = tuple(int(p) for p in parts)
    except ValueError:
        raise UserInputError(f"{name}: expected R,G,B (three integers 0..255), got {text!r}") from None
    if any(v < 0 or v > 255 for v in vals):
        raise UserInputError(f"{name}: values must lie in 0..255, got {text!r}")
    return vals  # type: ignore[return-value]


def parse_roi(text: str) -> tuple[int, int, int, int]:
    """Parse ``"X0,Y0,X1,Y1"`` (pixels; X1, Y1 exclusive).

    Parameters
    ----------
    text : str
        The option's value.

    Returns
    -------
    (int, int, int, int)

    Raises
    ------
    UserInputError
        Not four integers, or an empty rectangle.

    Examples
    --------
    >>> parse_roi("10,20,200,120")
    (10, 20, 200, 120)
    """
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = tuple(int(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 4:
        raise UserInputError(f"roi: expected X0,Y0,X1,Y1 (four integers), got {text!r}")
    return vals  # type: ignore[return-value]


def check_roi(roi: Sequence[int], width: int, height: int, where: str = "roi") -> tuple[int, int, int, int]:
    """The ROI must lie inside the ``width`` x ``height`` frame and be non-empty.

    Parameters
    ----------
    roi : sequence of 4 int
        ``x0, y0, x1, y1`` (end exclusive).
    width, height : int
        Frame size.
    where : str
        Prefix of the error message (file and option).

    Returns
    -------
    (int, int, int, int)
        The ROI as integers.

    Raises
    ------
    UserInputError
        An empty ROI or one outside the frame.
    """
    x0, y0, x1, y1 = (int(v) for v in roi)
    if not (0 <= x0 < x1 <= width and 0 <= y0 < y1 <= height):
        raise UserInputError(f"{where}: ROI {x0},{y0},{x1},{y1} is not inside the "
                             f"{width}x{height} frame (need 0 <= X0 < X1 <= {width}, "
                             f"0 <= Y0 < Y1 <= {height})")
    return x0, y0, x1, y1


@dataclass(frozen=True)
class DetectorSettings:
    """Detector parameters (the paper's ROI, RGB range and minimum blob area).

    Attributes
    ----------
    roi : (int, int, int, int)
        ``x0, y0, x1, y1`` in pixels (end exclusive): where the marker is looked for.
    rgb_min, rgb_max : (int, int, int)
        Inclusive RGB range of marker pixels (0..255).
    min_area : int
        Smallest blob, in pixels, taken for the marker (the paper: 8).
    weight : {"redness", "uniform"}
        Centroid weights: each pixel's redness, or plain.
    track_gap : int
        Among several blobs, the one nearest the last detection if it is at most this many
        frames old; otherwise the largest.
    """

    roi: tuple
    rgb_min: tuple
    rgb_max: tuple
    min_area: int = 8
    weight: str = "redness"
    track_gap: int = 10

    def __post_init__(self):
        lo, hi = tuple(int(v) for v in self.rgb_min), tuple(int(v) for v in self.rgb_max)
        for name, t in (("rgb-min", lo), ("rgb-max", hi)):
            if len(t) != 3 or any(v < 0 or v > 255 for v in t):
                raise UserInputError(f"{name}: expected three integers 0..255, got {t}")
        bad = [c for c, a, b in zip("RGB", lo, hi) if a > b]
        if bad:
            raise UserInputError(f"rgb range: min > max in channel {','.join(bad)} "
                                 f"(rgb-min {lo}, rgb-max {hi})")
        if int(self.min_area) < 1:
            raise UserInputError(f"min_area must be a positive integer, got {self.min_area}", parameter="min_area")
        if self.weight not in ("redness", "uniform"):
            raise UserInputError(f"weight must be 'redness' or 'uniform', got {self.weight!r}")
        object.__setattr__(self, "rgb_min", lo)
        object.__setattr__(self, "rgb_max", hi)
        object.__setattr__(self, "roi", tuple(int(v) for v in self.roi))
        object.__setattr__(self, "min_area", int(self.min_area))


@dataclass
class Track:
    """Per-frame detections of a recording (NaN where the marker was not found).

    Attributes
    ----------
    x_px, y_px : ndarray, shape (n_frames,)
        Marker position per frame in pixels, NaN where not found.
    area : ndarray of int, shape (n_frames,)
        Blob area per frame, 0 where not found.
    fps : float
        Frame rate of the recording.
    seconds : float
        Wall time of the detection (decoding included).
    meta : dict
        Recording and settings details for the JSON output.
    """

    x_px: np.ndarray
    y_px: np.ndarray
    area: np.ndarray
    fps: float
    seconds: float = 0.0
    meta: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.x_px.size)

    @property
    def detected(self) -> np.ndarray:
        return np.isfinite(self.x_px)

    @property
    def frames_per_s(self) -> float:
        return self.n_frames / self.seconds if self.seconds > 0 else float("nan")


_PLANE8 = np.zeros((3, 3, 3), dtype=bool)
_PLANE8[1] = True  # 8-connectivity inside a frame, never across frames of a batch


class Detector:
    """Stateful detector (state: the last detected position and its frame number).

    Frames can be given one at a time (:meth:`detect`) or as a batch of ROI crops
    (:meth:`detect_rois`); both give identical results, the batch is faster because
    thresholding, labelling and centroids run once for many frames.

    Parameters
    ----------
    settings : DetectorSettings
        ROI, colour range and blob rules.

    Examples
    --------
    >>> img = np.zeros((40, 60, 3), np.uint8); img[10:14, 20:24] = (220, 20, 20)
    >>> d = Detector(DetectorSettings(roi=(0, 0, 60, 40), rgb_min=(150, 0, 0), rgb_max=(255, 80, 80)))
    >>> d.detect(img)
    (21.5, 11.5, 16)
    """

    def __init__(self, settings: DetectorSettings):
        self.s = settings
        self.lo = np.array(settings.rgb_min, np.uint8)
        self.width = (np.array(settings.rgb_max, np.int16) - self.lo).astype(np.uint8)
        self._w4 = -1
        self._last: tuple[float, float] | None = None
        self._last_i = -(10**9)
        self._i = 0  # index of the next frame

    def in_range(self, roi_rgb: np.ndarray) -> np.ndarray:
        """Boolean mask of pixels inside the RGB range (inclusive), any leading shape.

        Accepts RGB or RGBA (alpha ignored) pixels. Per channel, one wrapping uint8
        subtraction and one comparison: ``lo <= v <= hi``  <=>  ``(v - lo) mod 256 <=
        hi - lo``; the four per-channel answers of a pixel are then read as one uint32.

        Parameters
        ----------
        roi_rgb : ndarray of uint8, shape (..., 3 or 4)
            Pixels.

        Returns
        -------
        ndarray of bool, shape (...)
            True where every channel is inside ``[rgb_min, rgb_max]``.
        """
        if roi_rgb.shape[-1] == 3:
            pad = np.zeros(roi_rgb.shape[:-1] + (4,), np.uint8)
            pad[..., :3] = roi_rgb
            roi_rgb = pad
        shape = roi_rgb.shape
        w4 = shape[-2] * 4
        if self._w4 != w4:  # range tiled along a whole row: long inner loops
            self._lo_row = np.tile(np.r_[self.lo, np.uint8(0)].astype(np.uint8), w4 // 4)
            self._width_row = np.tile(np.r_[self.width, np.uint8(255)].astype(np.uint8), w4 // 4)
            self._w4 = w4
        rows = np.ascontiguousarray(roi_rgb).reshape(-1, w4)
        ok = np.less_equal(rows - self._lo_row, self._width_row)
        return (ok.view(np.uint32) == 0x01010101).reshape(shape[:-1])

    def detect(self, frame: np.ndarray) -> tuple[float, float, int]:
        """``(x, y, area)`` of the marker in one RGB frame; ``(nan, nan, 0)`` if missing.

        Parameters
        ----------
        frame : ndarray, shape (H, W, 3) or (H, W, 4)
            One RGB (or RGBA) ``uint8`` frame.

        Returns
        -------
        x, y : float
            Full-frame pixel position of the marker, NaN when missing.
        area : int
            Its blob's area in pixels, 0 when missing.
        """
        x0, y0, x1, y1 = self.s.roi
        x, y, a = self.detect_rois(frame[None, y0:y1, x0:x1])
        return float(x[0]), float(y[0]), int(a[0])

    def detect_rois(self, rois: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Detect in a batch ``(n, h, w, 3 or 4)`` of consecutive frames' ROI crops.

        Returns full-frame ``x``, ``y`` (NaN where missing) and blob ``area`` (0).

        Parameters
        ----------
        rois : ndarray, shape (n, h, w, 3 or 4)
            ROI crops of ``n`` consecutive frames.

        Returns
        -------
        x, y : ndarray, shape (n,)
            Full-frame pixel positions, NaN where the marker was not found.
        area : ndarray of int, shape (n,)
            Blob areas, 0 where not found.
        """
        n = rois.shape[0]
        x_out = np.full(n, np.nan)
        y_out = np.full(n, np.nan)
        a_out = np.zeros(n, np.int64)
        start = self._i
        self._i += n
        mask = self.in_range(rois)
        counts = np.count_nonzero(mask.reshape(n, -1), axis=1)
        cand = np.flatnonzero(counts >= self.s.min_area)  # cheap rejection
        if cand.size == 0:
            return x_out, y_out, a_out
        sub = mask if cand.size == n else mask[cand]
        # label only the bounding box of in-range pixels over the batch
        rows = np.flatnonzero(sub.any(axis=(0, 2)))
        cols = np.flatnonzero(sub.any(axis=(0, 1)))
        r0, c0 = int(rows[0]), int(cols[0])
        sub = sub[:, r0:rows[-1] + 1, c0:cols[-1] + 1]
        labels, n_lab = ndimage.label(sub, structure=_PLANE8)
        flat = labels.ravel()
        areas = np.bincount(flat, minlength=n_lab + 1)
        areas[0] = 0
        good = areas >= self.s.min_area
        if not good.any():
            return x_out, y_out, a_out
        idx = np.flatnonzero(flat)
        lab = flat[idx]
        keep = good[lab]
        idx, lab = idx[keep], lab[keep]
        f, yy, xx = np.unravel_index(idx, sub.shape)
        w = self._weights(rois, cand[f], yy + r0, xx + c0)
        sw = np.bincount(lab, weights=w, minlength=n_lab + 1)
        glab = np.flatnonzero(good)
        cx = np.bincount(lab, weights=w * xx, minlength=n_lab + 1)[glab] / sw[glab] + (c0 + self.s.roi[0])
        cy = np.bincount(lab, weights=w * yy, minlength=n_lab + 1)[glab] / sw[glab] + (r0 + self.s.roi[1])
        frame_of = np.zeros(n_lab + 1, np.int64)
        frame_of[lab] = cand[f]
        gframe = frame_of[glab]            # ascending: labels are numbered frame by frame
        garea = areas[glab]
        self._resolve(gframe, cx, cy, garea, start, x_out, y_out, a_out)
        return x_out, y_out, a_out

    def _resolve(self, gframe, cx, cy, garea, start, x_out, y_out, a_out) -> None:
        """Pick one blob per frame; only frames with several blobs need the sequential
        nearest-to-previous rule."""
        first = np.flatnonzero(np.r_[True, gframe[1:] != gframe[:-1]])
        stop = np.r_[first[1:], gframe.size]
        multi = np.flatnonzero(stop - first > 1)
        single = stop - first == 1
        sf = first[single]
        x_out[gframe[sf]], y_out[gframe[sf]], a_out[gframe[sf]] = cx[sf], cy[sf], garea[sf]
        if multi.size:
            det_frames = np.flatnonzero(np.isfinite(x_out))
            for m in multi:
                a, b = first[m], stop[m]
                fr = gframe[a]
                prev = det_frames[det_frames < fr]
                if prev.size:  # the last detection in this batch before fr
                    p = prev[-1]
                    self._last, self._last_i = (x_out[p], y_out[p]), start + p
                if self._last is not None and start + fr - self._last_i <= self.s.track_gap:
                    k = a + int(np.argmin((cx[a:b] - self._last[0]) ** 2 + (cy[a:b] - self._last[1]) ** 2))
                else:
                    k = a + int(np.argmax(garea[a:b]))
                x_out[fr], y_out[fr], a_out[fr] = cx[k], cy[k], garea[k]
                det_frames = np.flatnonzero(np.isfinite(x_out))
        last = np.flatnonzero(np.isfinite(x_out))
        if last.size:
            p = last[-1]
            self._last, self._last_i = (float(x_out[p]), float(y_out[p])), start + int(p)

    def _weights(self, rois: np.ndarray, f, ys, xs) -> np.ndarray:
        if self.s.weight == "uniform":
            return np.ones(ys.size)
        px = rois[f, ys, xs].astype(np.float64)
        return np.maximum(px[:, 0] - 0.5 * (px[:, 1] + px[:, 2]), 1.0)


def _batches(frames: Iterable[np.ndarray], roi, batch: int) -> Iterator[np.ndarray]:
    """Group ROI crops of consecutive frames into RGBA arrays ``(<=batch, h, w, 4)``."""
    x0, y0, x1, y1 = roi
    buf, k = None, 0
    for frame in frames:
        if buf is None:  # RGBA batch buffer (alpha unused): fast range test
            buf = np.zeros((batch, y1 - y0, x1 - x0, 4), np.uint8)
        if frame.shape[2] == 4:
            buf[k] = frame[y0:y1, x0:x1]
        else:
            buf[k, :, :, :3] = frame[y0:y1, x0:x1]
        k += 1
        if k == batch:
            yield buf
            buf, k = None, 0
    if k:
        yield buf[:k]


_DONE = object()


def _batches_in_thread(make_frames, roi, batch: int, depth: int = 4) -> Iterator[np.ndarray]:
    """:func:`_batches` run in a background thread, so decoding (which releases the
    GIL inside ffmpeg) overlaps detection. At most ``depth`` batches wait in the queue
    (frames stay streamed); the producer's exceptions are re-raised here."""
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(item) -> bool:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for b in _batches(make_frames(), roi, batch):
                if not put(b):
                    return
            put(_DONE)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            put(exc)

    worker = threading.Thread(target=produce, name="puttstat-decode", daemon=True)
    worker.start()
    try:
        while True:
            item = q.get()
            if item is _DONE:
                return
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()
        worker.join()


def _detect_batches(batches: Iterable[np.ndarray], settings: DetectorSettings, fps: float) -> Track:
    det = Detector(settings)
    xs, ys, areas = [], [], []
    t0 = time.perf_counter()
    for b in batches:
        x, y, a = det.detect_rois(b)
        xs.append(x)
        ys.append(y)
        areas.append(a)
    seconds = time.perf_counter() - t0
    def cat(v, dt):
        return np.concatenate(v) if v else np.zeros(0, dt)
    return Track(x_px=cat(xs, float), y_px=cat(ys, float), area=cat(areas, np.int64),
                 fps=float(fps), seconds=seconds)


def detect_frames(frames: Iterable[np.ndarray], settings: DetectorSettings, *,
                  fps: float = DEFAULT_FPS, batch: int = 64) -> Track:
    """Run the detector over a stream of RGB (or RGBA) frames, ``batch`` ROI crops at a
    time. :attr:`Track.seconds` includes producing the frames.

    Parameters
    ----------
    frames : iterable of ndarray
        RGB or RGBA ``uint8`` frames, all of one size.
    settings : DetectorSettings
        ROI, colour range and blob rules.
    fps : float
        Frame rate recorded in the track.
    batch : int
        Frames detected at a time.

    Returns
    -------
    Track
    """
    return _detect_batches(_batches(frames, settings.roi, batch), settings, fps)


def detect_video(video: str | os.PathLike | Video, settings: DetectorSettings, *,
                 fps: float | None = None, require_marker: bool = True, batch: int = 64,
                 threaded: bool = True) -> Track:
    """Decode and detect a whole recording (streamed); the timing includes decoding.

    With ``threaded`` (default) frames are decoded in a background thread while the
    main thread detects; the results do not depend on it. Only the ROI of each frame is
    converted to RGB (:meth:`Video.crops`: the same pixels as whole frames give).

    Raises :class:`~swarmfit.errors.UserInputError` for an ROI outside the frame, a
    recording without frames and (``require_marker``) a marker never found.

    Parameters
    ----------
    video : path or Video
        A video file or a folder of images (:func:`puttstat.video.open_video`).
    settings : DetectorSettings
        ROI, colour range and blob rules.
    fps : float, optional
        Overrides the recording's frame rate.
    require_marker : bool
        Refuse a recording in which the marker is never found.
    batch : int
        Frames detected at a time.
    threaded : bool
        Decode in a background thread.

    Returns
    -------
    Track

    Raises
    ------
    UserInputError
        An ROI outside the frame, a recording without frames, or (``require_marker``) no marker.
    """
    v = video if isinstance(video, Video) else open_video(video, fps=fps)
    info = v.info
    check_roi(settings.roi, info.width, info.height, where=f"{info.path}: roi")
    x0, y0, x1, y1 = settings.roi
    crop = (0, 0, x1 - x0, y1 - y0)       # frames come as ROI crops (only they are converted)
    if threaded:
        batches = _batches_in_thread(lambda: v.crops(settings.roi), crop, batch)
    else:
        batches = _batches(v.crops(settings.roi), crop, batch)
    track = _detect_batches(batches, settings, info.fps)
    track.meta.update(path=str(info.path), width=info.width, height=info.height,
                      codec=info.codec, note=info.note)
    if track.n_frames == 0:
        raise UserInputError(f"{info.path}: the recording has no frames")
    if require_marker and not track.detected.any():
        lo, hi = settings.rgb_min, settings.rgb_max
        raise UserInputError(
            f"{info.path}: marker never found in {track.n_frames} frames (roi {settings.roi}, "
            f"rgb {lo}..{hi}, min-area {settings.min_area}); check them with --preview")
    return track


def preview_image(frame: np.ndarray, settings: DetectorSettings) -> tuple[np.ndarray, tuple]:
    """The frame with the ROI outlined (yellow), in-range pixels (cyan) and the chosen
    blob's centroid (magenta cross). Returns ``(image, (x, y, area))``.

    Parameters
    ----------
    frame : ndarray, shape (H, W, 3)
        One RGB frame.
    settings : DetectorSettings
        ROI and colour range to show.

    Returns
    -------
    image : ndarray, shape (H, W, 3)
        The annotated copy.
    detection : (float, float, int)
        ``(x, y, area)`` as :meth:`Detector.detect` finds it.
    """
    h, w = frame.shape[:2]
    x0, y0, x1, y1 = check_roi(settings.roi, w, h)
    img = frame.copy()
    det = Detector(settings)
    x, y, area = det.detect(frame)
    mask = det.in_range(frame[y0:y1, x0:x1])
    img[y0:y1, x0:x1][mask] = (0, 255, 255)
    yellow = (255, 255, 0)
    img[y0, x0:x1] = yellow
    img[y1 - 1, x0:x1] = yellow
    img[y0:y1, x0] = yellow
    img[y0:y1, x1 - 1] = yellow
    if np.isfinite(x):
        xi, yi = int(round(x)), int(round(y))
        magenta = (255, 0, 255)
        img[max(0, yi - 6):min(h, yi + 7), min(max(xi, 0), w - 1)] = magenta
        img[min(max(yi, 0), h - 1), max(0, xi - 6):min(w, xi + 7)] = magenta
    return img, (x, y, area)
