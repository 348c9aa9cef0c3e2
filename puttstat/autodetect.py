"""Finding the marker on its own: the ROI and colour range of a recording nobody set by hand.

The golf paper's detector (Sect. 4, :mod:`puttstat.detect`) needs a region of interest and an
RGB range chosen for its camera. A phone recording (issue 22, item 4) comes without them; the
marker is then what is left when everything still is taken away: a small, saturated blob that
moves along a line (the stroke axis) while the scene stays put. :func:`find_marker` looks for it
in a first, cheap pass over the start of the recording:

1. decode the first ``window_s`` seconds (the loop filter skipped: :meth:`Video.decoded`) and keep
   every k-th frame's planes at chroma resolution (half the luma's in each direction; at most
   ``samples`` frames), without converting any frame to RGB;
2. the still scene is the per-pixel median of those frames; a pixel is *moving and saturated* in
   a frame when its chroma differs from the scene's by more than ``max(16, 6 x`` the median
   difference ``)`` and its own chroma (``|U - 128| + |V - 128|``) exceeds 30 levels;
3. such pixels form blobs (8-connectivity) in each frame; blobs larger than 0.2 % of the frame are
   not a marker. Blobs are grouped by hue (peaks of the hue histogram, +-25 degrees), and
   within a group each frame's largest blob is a point of the candidate's track;
4. a candidate qualifies when it is seen in at least 3 frames, moves (its track's extent along its
   principal axis is at least 12 px and 3 blob diameters) and moves along a line (the RMS
   distance from that axis at most 3 px or 15 % of the extent); the one seen in most frames
   wins. ``colour`` (a name or R,G,B) keeps only blobs within 35 degrees of that hue;
5. its ROI is the box around the track, stretched at both ends of the axis by the track's span (at
   least 25 % of the frame along the axis: the search may see only part of a stroke) and by three
   marker radii plus 12 px across; its RGB range spans the 2nd to 98th percentiles of the core
   pixels (chroma at least 75 % of the blob's largest) widened by ``max(30, 30 %`` of the span ``)``
   per channel, then narrowed while more than 0.05 % of the ROI's other pixels fall inside
   (:func:`_colour_range`); the minimum blob area is a quarter of the median blob area (never below
   ``min_area``).

Nothing found in the window: the window doubles (decoding goes on where it stopped) up to the
whole recording, then :class:`MarkerNotFound` (a :class:`~swarmfit.errors.UserInputError`) says so.
The detection pass then reads the ROI crops straight from the YUV planes (:meth:`Video.crops`)
with plain centroids (``weight="uniform"``: the marker may have any hue), and the stroke axis is the
principal axis of the detected positions (:func:`track_axis`) unless one is given.
"""
from __future__ import annotations

import colorsys
import math
import os
from dataclasses import asdict, dataclass
from typing import Iterator, Sequence

import numpy as np
from scipy import ndimage

from swarmfit.errors import UserInputError

from .detect import DetectorSettings, parse_triplet
from .video import Video, open_video, plane_array, yuv_to_rgb

__all__ = ["MarkerChoice", "MarkerNotFound", "find_marker", "parse_colour", "parse_axis", "track_axis", "along_axis",
           "COLOUR_NAMES", "colour_name"]

#: colours a marker hint may name (RGB); any other is given as R,G,B
COLOUR_NAMES = {"red": (220, 30, 30), "orange": (240, 130, 30), "yellow": (235, 210, 30),
                "green": (40, 200, 60), "cyan": (30, 200, 220), "blue": (40, 80, 230),
                "purple": (140, 40, 220), "magenta": (220, 40, 200), "pink": (240, 80, 160)}

_PLANE8 = np.zeros((3, 3, 3), dtype=bool)
_PLANE8[1] = True  # 8-connectivity inside a frame, never across frames
_SAT_MIN = 30          # |U - 128| + |V - 128| of a saturated pixel
_HUE_GROUP_DEG = 25.0
_HINT_DEG = 35.0


def parse_colour(text: str) -> tuple[int, int, int]:
    """A marker colour hint: a name of :data:`COLOUR_NAMES` or ``"R,G,B"``; it must be saturated.

    Parameters
    ----------
    text : str
        The hint.

    Returns
    -------
    (int, int, int)

    Raises
    ------
    UserInputError
        Neither a known name nor R,G,B, or a grey (no hue to look for).

    Examples
    --------
    >>> parse_colour("Yellow"), parse_colour("20,40,200")
    ((235, 210, 30), (20, 40, 200))
    """
    name = str(text).strip().lower()
    if name in COLOUR_NAMES:
        return COLOUR_NAMES[name]
    if "," not in name:
        raise UserInputError(f"marker_colour: {text!r} is not a colour name ({', '.join(COLOUR_NAMES)}) "
                             "nor R,G,B")
    rgb = parse_triplet(text, "marker_colour")
    if _saturation(rgb) < 0.3:
        raise UserInputError(f"marker_colour: {text!r} is nearly grey (saturation {_saturation(rgb):.2f}); "
                             "the marker search looks for a saturated hue")
    return rgb


def parse_axis(text: str | None) -> float | None:
    """The stroke axis: ``"x"`` (0 degrees), ``"y"`` (90), an angle in degrees, or ``"auto"`` (None).

    Parameters
    ----------
    text : str or None
        The axis.

    Returns
    -------
    float or None
        Degrees in [-90, 90), None to find it from the track.

    Examples
    --------
    >>> parse_axis("x"), parse_axis("y"), parse_axis("120"), parse_axis("auto")
    (0.0, 90.0, -60.0, None)
    """
    if text is None or str(text).strip().lower() == "auto":
        return None
    t = str(text).strip().lower()
    if t in ("x", "y"):
        return 0.0 if t == "x" else 90.0
    try:
        deg = float(t)
    except ValueError:
        raise UserInputError(f"axis: expected x, y, auto or an angle in degrees, got {text!r}") from None
    if not math.isfinite(deg):
        raise UserInputError(f"axis: the angle must be finite, got {text!r}")
    deg = (deg + 90.0) % 180.0 - 90.0
    return 90.0 if deg == -90.0 else deg


def _saturation(rgb) -> float:
    return colorsys.rgb_to_hsv(*(np.asarray(rgb, float) / 255.0))[1]


def _hue_deg(rgb) -> float:
    return 360.0 * colorsys.rgb_to_hsv(*(np.asarray(rgb, float) / 255.0))[0]


def colour_name(rgb) -> str:
    """The name in :data:`COLOUR_NAMES` whose hue is nearest to ``rgb``'s.

    Parameters
    ----------
    rgb : (int, int, int)
        A colour.

    Returns
    -------
    str

    Examples
    --------
    >>> colour_name((250, 220, 60)), colour_name((30, 60, 200))
    ('yellow', 'blue')
    """
    h = _hue_deg(rgb)
    return min(COLOUR_NAMES, key=lambda n: _angle_between(h, _hue_deg(COLOUR_NAMES[n])))


def _angle_between(a, b):
    d = np.abs(np.asarray(a, float) - b) % 360.0
    return np.minimum(d, 360.0 - d)


def _uv_angle(rgb) -> float:
    """The hue as the angle of (U, V) (BT.601), the way the search measures it."""
    r, g, b = (float(c) for c in rgb)
    u = -0.168736 * r - 0.331264 * g + 0.5 * b
    v = 0.5 * r - 0.418688 * g - 0.081312 * b
    return math.degrees(math.atan2(v, u)) % 360.0


class MarkerNotFound(UserInputError):
    """No moving saturated blob in a recording: ``where`` (the recording) and ``what`` (how much was
    searched), with the parameters that would help in the message.

    Parameters
    ----------
    where : str
        The recording.
    what : str
        What was not found, in how many frames.
    """

    def __init__(self, where: str, what: str):
        self.where, self.what = where, what
        super().__init__(f"{where}: {what}; give the marker's colour (colour), or the region and colour "
                         "range (roi, rgb_min, rgb_max)")


@dataclass
class MarkerChoice:
    """What :func:`find_marker` chose, and from how much of the recording.

    Attributes
    ----------
    roi : (int, int, int, int)
        ``x0, y0, x1, y1`` (end exclusive).
    rgb_min, rgb_max : (int, int, int)
        The colour range.
    min_area : int
        Smallest blob for the detection pass.
    hue_deg : float
        The marker's hue (HSV, degrees) and ``colour``, the nearest name.
    colour : str
        The nearest name in :data:`COLOUR_NAMES`.
    area_px : float
        Median blob area in full-resolution pixels.
    axis_deg : float
        Direction of the track in the search (0: along x, 90: along y).
    seen : int
        Sampled frames the marker was seen in, of ``sampled`` frames from the first ``frames``.
    sampled, frames : int
        Frames looked at, and frames decoded for the search.
    """

    roi: tuple
    rgb_min: tuple
    rgb_max: tuple
    min_area: int
    hue_deg: float
    colour: str
    area_px: float
    axis_deg: float
    seen: int
    sampled: int
    frames: int

    def settings(self) -> DetectorSettings:
        """The detector settings of the detection pass (plain centroids).

        Returns
        -------
        DetectorSettings
        """
        return DetectorSettings(roi=self.roi, rgb_min=self.rgb_min, rgb_max=self.rgb_max,
                                min_area=self.min_area, weight="uniform")

    def describe(self) -> str:
        """One line saying what was chosen (and the options that would choose it by hand).

        Returns
        -------
        str
        """
        x0, y0, x1, y1 = self.roi
        return (f"marker found: hue {self.hue_deg:.0f} deg ({self.colour}), about {self.area_px:.0f} px, "
                f"region {x0},{y0}-{x1},{y1}, moving at {int(round(self.axis_deg))} deg (seen in {self.seen} of "
                f"{self.sampled} frames sampled from the first {self.frames}); as options: "
                f"--roi {x0},{y0},{x1},{y1} --rgb-min {','.join(map(str, self.rgb_min))} "
                f"--rgb-max {','.join(map(str, self.rgb_max))} --min-area {self.min_area}")

    def to_json(self) -> dict:
        """The choice as JSON-ready values.

        Returns
        -------
        dict
        """
        d = asdict(self)
        for k in ("roi", "rgb_min", "rgb_max"):
            d[k] = [int(v) for v in d[k]]
        d["hue_deg"], d["area_px"], d["axis_deg"] = (round(float(d[k]), 1) for k in ("hue_deg", "area_px", "axis_deg"))
        return d


# --------------------------------------------------------------------------- sampling
def _rgb_to_planes(img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BT.601 limited-range Y (full resolution), U and V (2x2 means) of an RGB image."""
    f = img[..., :3].astype(np.float32)
    r, g, b = f[..., 0], f[..., 1], f[..., 2]
    y = 16 + (65.481 * r + 128.553 * g + 24.966 * b) / 255
    h, w = (img.shape[0] // 2) * 2, (img.shape[1] // 2) * 2
    half = f[:h, :w].reshape(h // 2, 2, w // 2, 2, 3).mean(axis=(1, 3))
    r, g, b = half[..., 0], half[..., 1], half[..., 2]
    u = 128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255
    v = 128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255
    return tuple(np.clip(c + 0.5, 0, 255).astype(np.uint8) for c in (y, u, v))


def _planes(frame) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, bool]:
    """(Y at full resolution (a view of the frame's buffer), U, V, colour space, full range) of a
    decoded PyAV frame."""
    if frame.format.name not in ("yuv420p", "yuvj420p"):
        return (*_rgb_to_planes(frame.to_ndarray(format="rgb24")), 5, False)
    full = frame.format.name == "yuvj420p" or int(getattr(frame, "color_range", 0) or 0) == 2
    return plane_array(frame, 0), plane_array(frame, 1).copy(), plane_array(frame, 2).copy(), \
        int(frame.colorspace), full


def _frames_and_planes(video: Video) -> tuple[Iterator, object]:
    """The frames of a recording for the search, and the function giving one's half-resolution planes
    (called only for the frames kept)."""
    if video.info.kind == "images":
        return video.frames(), lambda img: (*_rgb_to_planes(img), 5, False)
    return video.decoded(fast=True), _planes


class _Sampler:
    """Every ``step``-th frame's half-resolution planes, at most ``samples`` of them (thinned by two
    and the step doubled when full), read on demand from one decoding pass."""

    def __init__(self, video: Video, samples: int):
        self.frames_in, self.planes_of = _frames_and_planes(video)
        self.samples = max(8, int(samples))
        self.step = 1
        self.kept: list[tuple] = []
        self.decoded = 0
        self.exhausted = False

    def read_until(self, n_frames: int) -> None:
        """Decode up to frame ``n_frames`` (or the end), keeping the sampled frames' planes.

        Parameters
        ----------
        n_frames : int
            Frames decoded in all after the call.
        """
        while self.decoded < n_frames and not self.exhausted:
            try:
                frame = next(self.frames_in)
            except StopIteration:
                self.exhausted = True
                return
            if self.decoded % self.step == 0:
                self.kept.append(self.planes_of(frame))
                if len(self.kept) > self.samples:
                    self.kept = self.kept[::2]
                    self.step *= 2
            self.decoded += 1

    def close(self) -> None:
        """Stop decoding (the container is closed)."""
        close = getattr(self.frames_in, "close", None)
        if close:
            close()


# --------------------------------------------------------------------------- the search
@dataclass
class _Blobs:
    frame: np.ndarray   # sample index
    x: np.ndarray       # full-resolution centroid
    y: np.ndarray
    area: np.ndarray    # full-resolution pixels
    hue: np.ndarray     # angle of (U, V), degrees
    label: np.ndarray   # label number in the labelled stack


def _moving_saturated(uv: np.ndarray, hint_deg: float | None) -> np.ndarray:
    """Boolean stack: pixels far in chroma from the still scene and saturated themselves."""
    u, v = uv[:, 0].astype(np.int16), uv[:, 1].astype(np.int16)
    pick = np.linspace(0, len(u) - 1, min(len(u), 9)).round().astype(int)
    bg_u = np.median(u[pick], axis=0).astype(np.int16)
    bg_v = np.median(v[pick], axis=0).astype(np.int16)
    diff = np.abs(u - bg_u) + np.abs(v - bg_v)
    thr = max(16.0, 6.0 * float(np.median(diff)))
    mask = (diff > thr) & (np.abs(u - 128) + np.abs(v - 128) > _SAT_MIN)
    if hint_deg is not None:
        ang = np.degrees(np.arctan2(v - 128, u - 128)) % 360.0
        mask &= _angle_between(ang, hint_deg) <= _HINT_DEG
    return mask


def _blobs(mask: np.ndarray, uv: np.ndarray) -> tuple[_Blobs, np.ndarray]:
    """Blobs of the moving saturated pixels, frame by frame (too large ones dropped)."""
    labels, n = ndimage.label(mask, structure=_PLANE8)
    flat = labels.ravel()
    area = np.bincount(flat, minlength=n + 1).astype(float)
    idx = np.flatnonzero(flat)
    lab = flat[idx]
    f, yy, xx = np.unravel_index(idx, mask.shape)
    u = uv[:, 0].ravel()[idx].astype(float) - 128
    v = uv[:, 1].ravel()[idx].astype(float) - 128

    def mean(w):
        return np.bincount(lab, weights=w, minlength=n + 1)[1:] / np.maximum(area[1:], 1)

    frame = np.zeros(n + 1, np.int64)
    frame[lab] = f
    keep = (area[1:] >= 2) & (area[1:] <= 0.002 * mask[0].size + 50)
    b = _Blobs(frame=frame[1:][keep], x=2 * mean(xx)[keep] + 0.5, y=2 * mean(yy)[keep] + 0.5,
               area=4 * area[1:][keep], hue=np.degrees(np.arctan2(mean(v), mean(u)))[keep] % 360.0,
               label=np.arange(1, n + 1)[keep])
    return b, labels


def _hue_peaks(hue: np.ndarray, n: int = 4) -> list[float]:
    """Up to ``n`` peaks of the circular hue histogram (10-degree bins, smoothed)."""
    hist = np.bincount((hue // 10).astype(int) % 36, minlength=36).astype(float)
    smooth = hist + 0.5 * (np.roll(hist, 1) + np.roll(hist, -1))
    peaks = [i for i in range(36) if smooth[i] > 0 and smooth[i] >= smooth[i - 1] and smooth[i] > smooth[(i + 1) % 36]]
    peaks.sort(key=lambda i: -smooth[i])
    return [10.0 * i + 5.0 for i in peaks[:n]]


def _track_of(b: _Blobs, members: np.ndarray) -> np.ndarray:
    """Indices (into ``b``) of each frame's largest member blob."""
    order = members[np.lexsort((-b.area[members], b.frame[members]))]
    first = np.r_[True, b.frame[order][1:] != b.frame[order][:-1]]
    return order[first]


def _line_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """(extent along the principal axis (5th-95th percentile), RMS distance from it, angle in degrees)."""
    p = np.c_[x, y] - [x.mean(), y.mean()]
    _, _, vt = np.linalg.svd(p, full_matrices=False)
    along, across = p @ vt[0], p @ vt[1]
    extent = float(np.percentile(along, 95) - np.percentile(along, 5))
    angle = math.degrees(math.atan2(vt[0, 1], vt[0, 0]))
    angle = (angle + 90.0) % 180.0 - 90.0
    return extent, float(np.sqrt(np.mean(across ** 2))), angle


def _best_candidate(b: _Blobs) -> tuple[np.ndarray, float] | None:
    """The qualifying hue group seen in most frames: (its track's blob indices, axis angle)."""
    best = None
    for peak in _hue_peaks(b.hue):
        members = np.flatnonzero(_angle_between(b.hue, peak) <= _HUE_GROUP_DEG)
        track = _track_of(b, members)
        if track.size < 3:
            continue
        extent, off, angle = _line_fit(b.x[track], b.y[track])
        diameter = 2.0 * math.sqrt(float(np.median(b.area[track])) / math.pi)
        if extent < max(12.0, 3.0 * diameter) or off > max(3.0, 0.15 * extent):
            continue
        if best is None or track.size > best[0].size:
            best = (track, angle)
    return best


def _core_rgb(b: _Blobs, track: np.ndarray, labels: np.ndarray, uv: np.ndarray, lumas: list,
              cspace: int, full: bool) -> np.ndarray:
    """RGB of the marker's core pixels (chroma at least 75 % of the blob's largest), each chroma
    sample with its four luma pixels."""
    flat = labels.ravel()
    idx = np.flatnonzero(np.isin(flat, b.label[track]))
    f, yy, xx = np.unravel_index(idx, labels.shape)
    u, v = uv[f, 0, yy, xx], uv[f, 1, yy, xx]
    sat = np.abs(u.astype(int) - 128) + np.abs(v.astype(int) - 128)
    lab = flat[idx]
    top = np.zeros(labels.max() + 1)
    np.maximum.at(top, lab, sat)
    core = sat >= 0.75 * top[lab]
    f, yy, xx, u, v = f[core], yy[core], xx[core], u[core], v[core]
    ys, us, vs = [], [], []
    for k in np.unique(f):
        at, luma = f == k, lumas[k]
        for dr in (0, 1):
            for dc in (0, 1):
                ys.append(luma[np.minimum(2 * yy[at] + dr, luma.shape[0] - 1),
                               np.minimum(2 * xx[at] + dc, luma.shape[1] - 1)])
                us.append(u[at])
                vs.append(v[at])
    return yuv_to_rgb(*(np.concatenate(c).astype(np.uint8) for c in (ys, us, vs)), colorspace=cspace,
                      full_range=full).astype(np.int16)


def _background_rgb(kept: list, roi: tuple, b: _Blobs, track: np.ndarray, radius: float,
                    n: int = 4) -> np.ndarray:
    """RGB of the ROI's pixels in ``n`` sampled frames where the marker was seen moving, away (4 radii
    + 4 px) from it (a frame where it rests would count the marker itself as background)."""
    x0, y0, x1, y1 = roi
    x0, y0 = x0 - x0 % 2, y0 - y0 % 2
    out = []
    seen = np.unique(b.frame[track])
    for k in seen[np.linspace(0, seen.size - 1, min(n, seen.size)).round().astype(int)]:
        luma, u, v, cspace, full = kept[k]
        y = luma[y0:y1, x0:x1]
        h, w = y.shape
        uu, vv = (np.repeat(np.repeat(c[y0 // 2:, x0 // 2:], 2, 0), 2, 1)[:h, :w] for c in (u, v))
        rgb = yuv_to_rgb(y, uu, vv, colorspace=cspace, full_range=full)
        keep = np.ones((h, w), bool)
        for j in track[b.frame[track] == k]:
            yy, xx = np.ogrid[y0:y0 + h, x0:x0 + w]
            keep &= np.hypot(xx - b.x[j], yy - b.y[j]) > 4 * radius + 4
        out.append(rgb[keep])
    return np.concatenate(out).astype(np.int16) if out else np.zeros((0, 3), np.int16)


def _inside(px: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.all((px >= lo) & (px <= hi), axis=1)


def _colour_range(core: np.ndarray, background: np.ndarray) -> tuple[tuple, tuple]:
    """The RGB range of the core pixels: their 2nd to 98th percentiles widened by ``max(30, 30 %`` of
    the span ``)`` (motion blur dims the marker), then narrowed bound by bound (a quarter of the way
    to the core's median each time, the bound that lets in fewest background pixels first) while
    more than 0.05 % of the background lies inside and at least 60 % of the core stays in."""
    p2, p98, med = (np.percentile(core, q, axis=0) for q in (2, 98, 50))
    margin = np.maximum(30.0, 0.3 * (p98 - p2))
    lo, hi = np.clip(np.floor(p2 - margin), 0, 255), np.clip(np.ceil(p98 + margin), 0, 255)
    for _ in range(24):
        if background.shape[0] == 0 or _inside(background, lo, hi).mean() <= 5e-4:
            break
        best = None
        for c in range(3):
            for side in (0, 1):
                tlo, thi = lo.copy(), hi.copy()
                if side == 0:
                    tlo[c] = np.floor(lo[c] + 0.25 * (med[c] - lo[c]))
                else:
                    thi[c] = np.ceil(hi[c] - 0.25 * (hi[c] - med[c]))
                if _inside(core, tlo, thi).mean() < 0.6:
                    continue
                leak = _inside(background, tlo, thi).mean()
                if best is None or leak < best[0]:
                    best = (leak, tlo, thi)
        if best is None:
            break
        _, lo, hi = best
    return tuple(int(v) for v in lo), tuple(int(v) for v in hi)


def _roi(x: np.ndarray, y: np.ndarray, angle: float, radius: float, width: int, height: int) -> tuple:
    """The box around the track stretched along its axis (at each end by the track's span, at least
    25 % of the frame along the axis: the first second may hold only part of a stroke) and across."""
    a = math.radians(angle)
    u, n = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
    c = np.array([x.mean(), y.mean()])
    along = (np.c_[x, y] - c) @ u
    lo, hi = float(along.min()), float(along.max())
    stretch = max(hi - lo, 3 * radius, 0.25 * (abs(u[0]) * width + abs(u[1]) * height))
    across = 3 * radius + 12
    corners = [c + s * u + t * n for s in (lo - stretch, hi + stretch) for t in (-across, across)]
    xs, ys = [p[0] for p in corners], [p[1] for p in corners]
    return (int(max(0, math.floor(min(xs)))), int(max(0, math.floor(min(ys)))),
            int(min(width, math.ceil(max(xs)) + 1)), int(min(height, math.ceil(max(ys)) + 1)))


def _search(sampler: _Sampler, hint_deg, min_area: int, width: int, height: int) -> MarkerChoice | None:
    uv = np.stack([np.stack(p[1:3]) for p in sampler.kept])      # (n, 2, h/2, w/2)
    cspace, full = sampler.kept[0][3], sampler.kept[0][4]
    b, labels = _blobs(_moving_saturated(uv, hint_deg), uv)
    found = _best_candidate(b) if b.x.size else None
    if found is None:
        return None
    track, angle = found
    area = float(np.median(b.area[track]))
    radius = math.sqrt(area / math.pi)
    roi = _roi(b.x[track], b.y[track], angle, radius, width, height)
    core = _core_rgb(b, track, labels, uv, [p[0] for p in sampler.kept], cspace, full)
    lo, hi = _colour_range(core, _background_rgb(sampler.kept, roi, b, track, radius))
    median_rgb = tuple(int(c) for c in np.median(core, axis=0))
    return MarkerChoice(roi=roi, rgb_min=lo, rgb_max=hi, min_area=max(int(min_area), int(round(area / 4))),
                        hue_deg=_hue_deg(median_rgb), colour=colour_name(median_rgb), area_px=area,
                        axis_deg=angle, seen=int(track.size), sampled=len(sampler.kept), frames=sampler.decoded)


def find_marker(video: str | os.PathLike | Video, *, colour: Sequence[int] | None = None, min_area: int = 8,
                window_s: float = 1.0, samples: int = 24) -> MarkerChoice:
    """Find the marker of a recording: a small saturated blob moving along a line (module docstring).

    Parameters
    ----------
    video : path or Video
        A video file or a folder of images.
    colour : (int, int, int), optional
        A hint (:func:`parse_colour`): only blobs within 35 degrees of its hue.
    min_area : int
        The detection pass's minimum blob area is never below it.
    window_s : float
        Seconds decoded first; doubled while nothing qualifies, up to the whole recording.
    samples : int
        Frames kept for the statistics, at most.

    Returns
    -------
    MarkerChoice

    Raises
    ------
    MarkerNotFound
        No moving saturated blob anywhere in the recording (a :class:`UserInputError`).

    Examples
    --------
    >>> import tempfile, os
    >>> from puttstat.synth.phone import PhoneScene, render_phone_video
    >>> v = render_phone_video(os.path.join(tempfile.mkdtemp(), "p.mp4"), ["P3"], seed=1,
    ...                        scene=PhoneScene(width=320, height=180, px_per_cm=1.5))
    >>> find_marker(v.path).colour
    'yellow'
    """
    v = video if isinstance(video, Video) else open_video(video)
    hint = None if colour is None else _uv_angle(colour)
    sampler = _Sampler(v, samples)
    n = max(30, int(round(window_s * v.info.fps)))
    try:
        while True:
            sampler.read_until(n)
            if len(sampler.kept) >= 3:
                choice = _search(sampler, hint, min_area, v.info.width, v.info.height)
                if choice is not None:
                    return choice
            if sampler.exhausted:
                break
            n *= 2
    finally:
        sampler.close()
    hue = "" if colour is None else f" of the hue of {','.join(map(str, colour))}"
    raise MarkerNotFound(str(v.info.path), f"no moving saturated blob{hue} found in {sampler.decoded} frames "
                         "(the marker search looks for a small saturated blob moving along a line in a "
                         "still scene)")


# --------------------------------------------------------------------------- the stroke axis
def track_axis(x_px, y_px) -> float:
    """The stroke axis of a track: the principal axis of its detected positions, in degrees.

    Parameters
    ----------
    x_px, y_px : array_like
        Positions per frame (NaN where missing).

    Returns
    -------
    float
        In [-90, 90): 0 along x, 90 along y (0 for fewer than two detections).

    Examples
    --------
    >>> t = np.arange(50.0)
    >>> round(track_axis(100 + t, 20 + 0.01 * t), 2), round(track_axis(np.full(50, 3.0), t), 1)
    (0.57, 90.0)
    """
    x, y = np.asarray(x_px, float), np.asarray(y_px, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return 0.0
    angle = _line_fit(x[ok], y[ok])[2]
    return 90.0 if angle == -90.0 else angle


def along_axis(x_px, y_px, axis_deg: float) -> np.ndarray:
    """Positions along the axis: ``x cos(a) + y sin(a)`` (``x`` itself for ``a = 0``).

    Parameters
    ----------
    x_px, y_px : array_like
        Positions per frame.
    axis_deg : float
        The axis, degrees.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> along_axis([1.0, 2.0], [5.0, 7.0], 0.0).tolist(), along_axis([1.0, 2.0], [5.0, 7.0], 90.0).tolist()
    ([1.0, 2.0], [5.0, 7.0])
    """
    x, y = np.asarray(x_px, float), np.asarray(y_px, float)
    if axis_deg == 0.0:
        return x.copy()
    if axis_deg == 90.0:
        return y.copy()
    a = math.radians(axis_deg)
    return x * math.cos(a) + y * math.sin(a)
