"""Render putting videos from a known trajectory (truth for detection tests and the demo).

The scene imitates the golf paper's recordings (Sect. 3.2: 480x360 at 210 fps, a red
marker on the putter head, noisy images): a green carpet texture, a dark putter head
with a grey shaft, a red marker disc, sensor noise, motion blur at speed (the marker is
averaged over the exposure), frames where the marker is hidden behind an occluder,
and small static red specks smaller than the detector's minimum blob area. The video is
encoded with h264 (libx264, yuv420p) or MJPEG through PyAV and the true positions are
written beside it as CSV (``frame, x_px, y_px, hidden``).

Any trajectory array ``x_px[n]`` (pixels, per frame) may be rendered;
:func:`default_trajectory` makes a simple multi-stroke session of its own.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarmfit.extras import import_optional
from swarmfit.io import atomic_path
from swarmfit.rng import make_rng

from .. import model
from ..model import DEFAULT_FPS
from .players import sample_player_params, stroke_window

__all__ = ["Scene", "Trajectory", "SynthVideo", "default_trajectory", "session_trajectory",
           "render_frames",
           "write_video", "render_video", "write_truth", "random_hidden", "speck_centres"]


@dataclass
class Scene:
    """Geometry and colours of the rendered scene (defaults: the paper's 480x360).

    Attributes
    ----------
    width, height : int
        Frame size, pixels.
    marker_radius : float
        Radius of the red marker, pixels.
    marker_rgb, head_rgb, shaft_rgb, occluder_rgb : (int, int, int)
        Colours of the marker, the putter head, its shaft and the occluder.
    head_size : (int, int)
        Width and height of the head, pixels.
    marker_offset : (float, float)
        Marker centre relative to the head centre, pixels.
    noise_sd : float
        Sensor noise, grey levels.
    exposure : float
        Share of the frame interval the shutter is open (motion blur).
    n_specks : int
        Small red specks on the carpet (below the detector's minimum area).
    speck_max_area : int
        Their largest area, pixels.
    rgb_min, rgb_max : (int, int, int)
        Detector colour range suggested for this scene.
    """

    width: int = 480
    height: int = 360
    marker_radius: float = 3.6          # px; area ~ 40 px, well above min-area 8
    marker_rgb: tuple = (225, 30, 35)
    head_rgb: tuple = (28, 28, 32)
    shaft_rgb: tuple = (150, 150, 158)
    head_size: tuple = (44, 14)         # width, height in px
    marker_offset: tuple = (0.0, -1.0)  # marker centre relative to head centre
    noise_sd: float = 3.0               # sensor noise, grey levels
    exposure: float = 0.5               # fraction of the frame interval the shutter is open
    n_specks: int = 14
    speck_max_area: int = 6             # px; below the default min-area 8
    occluder_rgb: tuple = (70, 60, 55)
    #: suggested detector settings for this scene
    rgb_min: tuple = (150, 0, 0)
    rgb_max: tuple = (255, 100, 100)


@dataclass
class Trajectory:
    """A known putter trajectory: ``x_px`` per frame and the true stroke start frames.

    Attributes
    ----------
    x_px : ndarray
        Putter x per frame, pixels.
    start_frames : list of int
        Last address frame before each stroke.
    fps : float
        Frame rate.
    address_px : list of float
        Address position of each stroke.
    rest_s : list of float
        Address rest before each stroke, seconds.
    params : list of ndarray
        Model parameters of each stroke (cm, frames at 210 fps; the curve's ``t = 0`` is
        the start frame), filled by :func:`session_trajectory`.
    """

    x_px: np.ndarray
    start_frames: list
    fps: float = DEFAULT_FPS
    address_px: list = field(default_factory=list)
    #: address rest before each stroke, seconds (filled by :func:`session_trajectory`)
    rest_s: list = field(default_factory=list)
    params: list = field(default_factory=list)


@dataclass
class SynthVideo:
    """What :func:`render_video` wrote and the truth behind it.

    Attributes
    ----------
    path : Path
        The video.
    truth_path : Path or None
        ``<stem>_truth.csv`` (true position per frame).
    x_px, y_px : ndarray
        True marker position per frame.
    hidden : ndarray of bool
        Frames where an occluder covers the marker.
    specks : ndarray, shape (k, 2)
        Speck centres.
    roi : (int, int, int, int)
        A suggested detector ROI.
    rgb_min, rgb_max : (int, int, int)
        The suggested colour range.
    fps : float
        Frame rate.
    trajectory : Trajectory or None
        The trajectory rendered, when one was made here.
    """

    path: Path
    truth_path: Path | None
    x_px: np.ndarray
    y_px: np.ndarray
    hidden: np.ndarray
    specks: np.ndarray       # (k, 2) x, y of speck centres
    roi: tuple               # suggested ROI x0, y0, x1, y1
    rgb_min: tuple
    rgb_max: tuple
    fps: float
    trajectory: Trajectory | None = None


def _stroke_shape(fps: float, back_px: float, through_px: float, back_s: float,
                  return_s: float) -> np.ndarray:
    """Offsets from address for one stroke: backswing+downswing as one negative half
    sine (``back_s`` long), follow-through as a quarter sine with the impact speed, a
    half-cosine return to address."""
    n1 = int(round(back_s * fps))
    t1 = np.arange(1, n1 + 1)
    phase1 = -back_px * np.sin(np.pi * t1 / n1)
    # speed at impact back_px*pi/n1 = through_px*pi/(2*n2)  =>  n2
    n2 = max(2, int(round(through_px * n1 / (2 * back_px))))
    t2 = np.arange(1, n2 + 1)
    phase2 = through_px * np.sin(0.5 * np.pi * t2 / n2)
    n3 = max(2, int(round(return_s * fps)))
    t3 = np.arange(1, n3 + 1)
    phase3 = through_px * 0.5 * (1 + np.cos(np.pi * t3 / n3))
    return np.concatenate([phase1, phase2, phase3])


def default_trajectory(n_strokes: int = 2, *, fps: float = DEFAULT_FPS, seed=0,
                       address_px: float = 240.0, back_px: float = 55.0,
                       through_px: float = 70.0, rest_s: tuple = (0.5, 0.8),
                       back_s: tuple = (0.65, 0.85), return_s: tuple = (0.4, 0.6),
                       direction: int = 1) -> Trajectory:
    """A multi-stroke session: rest at address, stroke, return, rest, ... (x in px).

    ``direction=1`` puts the backswing toward smaller x (camera in front of a
    right-handed player), ``-1`` mirrors it. Amplitudes, durations (``rest_s``,
    ``back_s`` = backswing + downswing, ``return_s``: uniform ranges in seconds) and the
    address position vary from stroke to stroke (seeded).

    Parameters
    ----------
    n_strokes : int
        Strokes in the session.
    fps : float
        Frame rate.
    seed : int or Generator
        Per-stroke variation.
    address_px, back_px, through_px : float
        Address position, backswing and follow-through amplitudes, pixels.
    rest_s, back_s, return_s : (float, float)
        Ranges of the rest, backswing + downswing and return durations, seconds.
    direction : {1, -1}
        Backswing towards smaller x (1) or larger x (-1).

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> tr = default_trajectory(2, seed=1)
    >>> len(tr.start_frames), bool(tr.x_px.min() < 200 < 280 < tr.x_px.max())
    (2, True)
    """
    _, rng = make_rng(seed)
    pieces, starts, addresses = [], [], []
    n = 0
    address = address_px
    for _ in range(n_strokes):
        rest = int(round(rng.uniform(*rest_s) * fps))
        pieces.append(np.full(rest, address))
        n += rest
        starts.append(n - 1)
        addresses.append(address)
        shape = _stroke_shape(fps, back_px * rng.uniform(0.85, 1.15),
                              through_px * rng.uniform(0.85, 1.15),
                              back_s=rng.uniform(*back_s), return_s=rng.uniform(*return_s))
        pieces.append(address + direction * shape)
        n += shape.size
        address = address_px + rng.uniform(-4, 4)
        # settle onto the new address over a few frames
        settle = np.linspace(address_px if not pieces else pieces[-1][-1], address, 12)[1:]
        pieces.append(settle)
        n += settle.size
    rest = int(round(rng.uniform(*rest_s) * fps))
    pieces.append(np.full(rest, address))
    return Trajectory(x_px=np.concatenate(pieces), start_frames=starts, fps=fps,
                      address_px=addresses)


def _player_stroke_px(params: np.ndarray, fps: float, px_per_cm: float) -> np.ndarray:
    """One model stroke (cm, frames at the paper's 210 fps) resampled at ``fps`` and in px,
    from address (x = 0) to the follow-through's peak."""
    tail = 15
    end = float(stroke_window(params, tail_frames=tail)) - tail      # the follow-through peak
    t = np.arange(int(np.floor(end * fps / DEFAULT_FPS)) + 1) * (DEFAULT_FPS / fps)
    return px_per_cm * model.curve(params, t)


def session_trajectory(players, *, seed=0, fps: float = DEFAULT_FPS, px_per_cm: float = 2.0,
                       address_px: float = 160.0, rest_s: tuple = (0.08, 2.0),
                       first_rest_s: float | None = None, return_s: tuple = (0.25, 0.6),
                       address_shift_px: float = 3.0, variation: float = 0.10,
                       direction: int = 1) -> Trajectory:
    """A practice session: strokes of the synthetic Table-2 players in succession (x in px).

    Each stroke (one trial of ``players[i]``, :func:`puttstat.synth.players.sample_player_params`)
    is preceded by an address rest drawn log-uniformly from ``rest_s`` seconds (short rests
    as common as long ones); the first rest is ``first_rest_s`` when given. After the
    follow-through's peak the putter returns to a new address (shifted uniformly by up to
    ``address_shift_px``) over a half-cosine lasting ``return_s`` (uniform, seconds); a rest
    from ``rest_s`` ends the session. Rest lengths are converted to frames with ``fps``;
    the model strokes (frames at the paper's 210 fps) are resampled at ``fps``.
    ``start_frames`` are the last address frames (the curve's ``x(0) = 0``).

    Parameters
    ----------
    players : sequence of str
        One stroke per name, in order.
    seed : int or Generator
        Trials, rests and returns.
    fps : float
        Frame rate of the recording.
    px_per_cm : float
        Scale of the recording.
    address_px : float
        First address position, pixels.
    rest_s : (float, float)
        Range of the address rests, seconds (log-uniform).
    first_rest_s : float, optional
        The first rest, seconds.
    return_s : (float, float)
        Range of the return durations, seconds.
    address_shift_px : float
        Largest change of the address between strokes, pixels.
    variation : float
        Trial-to-trial variation of the players' parameters.
    direction : {1, -1}
        Backswing towards smaller x (1) or larger x (-1).

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> tr = session_trajectory(["P3", "P5"], seed=1, first_rest_s=0.05)
    >>> len(tr.start_frames), tr.start_frames[0], bool(tr.x_px.min() < 150 < 170 < tr.x_px.max())
    (2, 9, True)
    """
    _, rng = make_rng(seed)
    lo, hi = np.log(rest_s[0]), np.log(rest_s[1])
    pieces, starts, addresses, rests, params = [], [], [], [], []
    n, address = 0, float(address_px)
    for i, name in enumerate(players):
        rest = first_rest_s if (i == 0 and first_rest_s is not None) else float(np.exp(rng.uniform(lo, hi)))
        k = max(1, int(round(rest * fps)))
        params.append(sample_player_params(name, rng, variation))
        stroke = address + direction * _player_stroke_px(params[-1], fps, px_per_cm)
        new = float(address_px + rng.uniform(-address_shift_px, address_shift_px))
        m = max(2, int(round(rng.uniform(*return_s) * fps)))
        w = 0.5 * (1 + np.cos(np.linspace(0.0, np.pi, m + 1)[1:]))
        back = new + (stroke[-1] - new) * w
        pieces += [np.full(k, address), stroke[1:], back]
        starts.append(n + k - 1)   # the last rest frame stands for stroke[0] (x = 0)
        addresses.append(address)
        rests.append(rest)
        n += k + stroke.size - 1 + m
        address = new
    pieces.append(np.full(max(1, int(round(np.exp(rng.uniform(lo, hi)) * fps))), address))
    return Trajectory(x_px=np.concatenate(pieces), start_frames=starts, fps=fps,
                      address_px=addresses, rest_s=rests, params=params)


# --------------------------------------------------------------------------- drawing
def _carpet(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """Static green carpet: smooth mottling plus fine fibre grain (float32 RGB)."""
    h, w = scene.height, scene.width
    coarse = rng.standard_normal((h // 8 + 2, w // 8 + 2)).astype(np.float32)
    coarse = np.kron(coarse, np.ones((8, 8), np.float32))[:h, :w]
    from scipy.ndimage import uniform_filter

    coarse = uniform_filter(coarse, 9)
    grain = rng.standard_normal((h, w)).astype(np.float32)
    lum = 1.0 + 0.10 * coarse + 0.05 * grain
    base = np.array([55.0, 118.0, 52.0], np.float32)
    img = lum[..., None] * base
    img[: h // 6] = np.array([150.0, 140.0, 125.0], np.float32)  # a wall behind
    return img


def _coverage(xx: np.ndarray, yy: np.ndarray, cx: np.ndarray, cy: float, r: float) -> np.ndarray:
    """Anti-aliased disc coverage averaged over sub-exposure centres ``cx``."""
    d = np.sqrt((xx[None] - cx[:, None, None]) ** 2 + (yy[None] - cy) ** 2)
    return np.clip(r + 0.5 - d, 0.0, 1.0).mean(axis=0)


def _box_coverage(xx, yy, cx: np.ndarray, cy: float, half_w: float, half_h: float):
    cov_x = np.clip(half_w + 0.5 - np.abs(xx[None] - cx[:, None, None]), 0, 1)
    cov_y = np.clip(half_h + 0.5 - np.abs(yy[None] - cy), 0, 1)
    return (cov_x * cov_y).mean(axis=0)


def _blend(patch: np.ndarray, cov: np.ndarray, rgb) -> None:
    c = cov[..., None]
    patch *= 1.0 - c
    patch += c * np.asarray(rgb, np.float32)


def _sub_positions(x: np.ndarray, i: int, exposure: float, k: int = 7) -> np.ndarray:
    """Positions over the open shutter, symmetric around frame ``i`` (linear interp)."""
    u = i + exposure * (np.arange(k) + 0.5 - k / 2) / k
    return np.interp(u, np.arange(x.size), x)


def render_frames(x_px, *, y_px: float = 250.0, hidden=None, scene: Scene | None = None,
                  seed=0):
    """Yield RGB uint8 frames ``(height, width, 3)`` of the putter following ``x_px``.

    ``y_px`` is the marker row, ``hidden`` a boolean array of frames where an occluder
    covers the marker. Frames are generated one at a time (vectorised numpy drawing in
    small patches around the moving parts).

    Parameters
    ----------
    x_px : array_like
        Marker x per frame, pixels.
    y_px : float
        Marker row, pixels.
    hidden : array_like of bool, optional
        Frames where the marker is covered.
    scene : Scene, optional
        Geometry and colours (default :class:`Scene`).
    seed : int or Generator
        Carpet, specks and sensor noise.

    Yields
    ------
    ndarray of uint8, shape (height, width, 3)

    Examples
    --------
    >>> f = next(render_frames(np.array([240.0, 241.0])))
    >>> f.shape, f.dtype.name
    ((360, 480, 3), 'uint8')
    """
    scene = scene or Scene()
    x = np.asarray(x_px, dtype=float)
    hidden = np.zeros(x.size, bool) if hidden is None else np.asarray(hidden, bool)
    _, rng = make_rng(seed)
    carpet = _carpet(scene, rng)
    specks = _speck_pixels(scene, rng, x, y_px)
    for sx, sy in specks:
        carpet[sy, sx] = scene.marker_rgb
    h, w = scene.height, scene.width
    noise_bank = (scene.noise_sd * rng.standard_normal((8, h, w, 3))).astype(np.float32)
    backgrounds = np.clip(carpet[None] + noise_bank + 0.5, 0, 255).astype(np.uint8)
    hw, hh = scene.head_size[0] / 2, scene.head_size[1] / 2
    head_y = y_px - scene.marker_offset[1]
    top = h // 6                                   # the shaft rises to the wall
    by0, by1 = top, int(min(h, np.ceil(head_y + hh + 3)))
    lean = 0.15                                    # shaft x shift per row above the head
    pad = int(np.ceil(hw + 4))
    for i in range(x.size):
        k = int(rng.integers(8))
        img = backgrounds[k].copy()
        cx = _sub_positions(x, i, scene.exposure)
        x0 = int(max(0, np.floor(cx.min() - pad - lean * (head_y - top))))
        x1 = int(min(w, np.ceil(cx.max() + pad)))
        patch = carpet[by0:by1, x0:x1].copy()
        yy, xx = np.mgrid[by0:by1, x0:x1].astype(np.float32)
        shaft_x = cx.mean() + lean * (yy - (head_y - hh))
        shaft = np.clip(2.0 - np.abs(xx - shaft_x), 0, 1) * (yy < head_y - hh + 1)
        _blend(patch, shaft, scene.shaft_rgb)
        band = slice(int(head_y - hh - 2) - by0, by1 - by0)
        hy, hx = yy[band], xx[band]
        _blend(patch[band], _box_coverage(hx, hy, cx, head_y, hw, hh), scene.head_rgb)
        mx = cx + scene.marker_offset[0]
        _blend(patch[band], _coverage(hx, hy, mx, y_px, scene.marker_radius), scene.marker_rgb)
        if hidden[i]:
            oy0, oy1 = int(y_px - 9) - by0, int(y_px + 10) - by0
            ox0, ox1 = int(max(x0, x[i] - 12)) - x0, int(min(x1, x[i] + 13)) - x0
            patch[oy0:oy1, ox0:ox1] = scene.occluder_rgb
        patch += noise_bank[k, by0:by1, x0:x1]
        img[by0:by1, x0:x1] = np.clip(patch + 0.5, 0, 255).astype(np.uint8)
        yield img


def _speck_pixels(scene: Scene, rng: np.random.Generator, x: np.ndarray, y_px: float):
    """Pixels of small red specks (1..speck_max_area px each) on the carpet, kept at
    least 14 px away (vertically) from the marker's row so they never touch it."""
    out = []
    centres = []
    lo, hi = float(np.nanmin(x)) - 40, float(np.nanmax(x)) + 40
    while len(centres) < scene.n_specks:
        sx = int(rng.uniform(max(2, lo), min(scene.width - 3, hi)))
        sy = int(rng.uniform(y_px - 45, y_px + 45))
        if abs(sy - y_px) < 14:
            continue
        centres.append((sx, sy))
        area = int(rng.integers(1, scene.speck_max_area + 1))
        shape = [(0, 0), (1, 0), (0, 1), (1, 1), (0, 2), (1, 2)][:area]
        out += [(sx + dx, sy + dy) for dx, dy in shape]
    return out


def speck_centres(scene: Scene, seed, x_px, y_px: float = 250.0) -> np.ndarray:
    """The speck positions :func:`render_frames` draws for the same arguments.

    Parameters
    ----------
    scene : Scene
        The scene.
    seed : int or Generator
        As given to :func:`render_frames`.
    x_px : array_like
        Marker x per frame.
    y_px : float
        Marker row.

    Returns
    -------
    ndarray, shape (k, 2)
    """
    _, rng = make_rng(seed)
    _carpet(scene, rng)
    pix = np.array(_speck_pixels(scene, rng, np.asarray(x_px, float), y_px), float)
    return pix


# --------------------------------------------------------------------------- encoding
def write_video(path: str | os.PathLike, frames, *, fps: float = DEFAULT_FPS, codec: str = "h264",
                crf: int = 18, preset: str = "veryfast") -> Path:
    """Encode RGB frames with PyAV, atomically. ``codec``: ``"h264"`` (libx264,
    yuv420p, ``crf``, x264 ``preset``) or ``"mjpeg"`` (yuvj420p, high quality).

    Parameters
    ----------
    frames : iterable of ndarray
        RGB ``uint8`` frames of one size.
    path : str or os.PathLike
        The video file; its suffix chooses the container.
    fps : float
        Frame rate.
    codec : {"h264", "mjpeg"}
        The encoder.
    crf : int
        x264 quality.
    preset : str
        x264 speed preset.

    Returns
    -------
    Path
    """
    from fractions import Fraction

    av = import_optional("av", "writing a video")

    path = Path(path)
    rate = Fraction(fps).limit_denominator(1001)
    with atomic_path(path) as tmp:
        with av.open(str(tmp), mode="w", format=_container_format(path)) as out:
            if codec == "h264":
                st = out.add_stream("libx264", rate=rate)
                st.pix_fmt = "yuv420p"
                st.options = {"crf": str(crf), "preset": preset}
            elif codec == "mjpeg":
                st = out.add_stream("mjpeg", rate=rate)
                st.pix_fmt = "yuvj420p"
                st.options = {"q:v": "2"}
                st.codec_context.qmin = 1
                st.codec_context.qmax = 3
            else:
                raise ValueError(f"codec must be 'h264' or 'mjpeg', got {codec!r}")
            first = True
            for f in frames:
                if first:
                    st.height, st.width = f.shape[:2]
                    first = False
                for packet in st.encode(av.VideoFrame.from_ndarray(f, format="rgb24")):
                    out.mux(packet)
            for packet in st.encode():
                out.mux(packet)
    return path


def _container_format(path: Path) -> str:
    ext = path.suffix.lower()
    return {".mp4": "mp4", ".mov": "mov", ".avi": "avi", ".mkv": "matroska"}.get(ext, "mp4")


def write_truth(path: str | os.PathLike, x_px, y_px, hidden) -> Path:
    """Write the true positions CSV ``frame, x_px, y_px, hidden`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    x_px, y_px : array_like
        True position per frame.
    hidden : array_like of bool
        Covered frames.

    Returns
    -------
    Path
    """
    x, y, hid = np.asarray(x_px, float), np.asarray(y_px, float), np.asarray(hidden, bool)
    lines = ["frame,x_px,y_px,hidden"]
    lines += [f"{i},{x[i]:.6f},{y[i]:.6f},{int(hid[i])}" for i in range(x.size)]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


def random_hidden(n: int, *, seed=0, n_runs: int = 6, max_run: int = 4) -> np.ndarray:
    """Boolean mask of ``n_runs`` short runs (1..max_run frames) of hidden frames.

    Parameters
    ----------
    n : int
        Frames.
    seed : int or Generator
        Where the runs fall.
    n_runs : int
        Runs of hidden frames.
    max_run : int
        Longest run, frames.

    Returns
    -------
    ndarray of bool, shape (n,)
    """
    _, rng = make_rng(seed)
    hidden = np.zeros(n, bool)
    for _ in range(n_runs):
        a = int(rng.integers(5, max(6, n - max_run - 5)))
        hidden[a:a + int(rng.integers(1, max_run + 1))] = True
    return hidden


def render_video(path: str | os.PathLike, x_px=None, *, y_px: float = 250.0, hidden=None,
                 scene: Scene | None = None, seed=0, codec: str = "h264", crf: int = 18,
                 preset: str = "veryfast", fps: float = DEFAULT_FPS, truth: bool = True) -> SynthVideo:
    """Render and encode a putting video; write ``<stem>_truth.csv`` beside it.

    ``x_px=None`` uses :func:`default_trajectory` (two strokes); ``hidden=None`` hides
    the marker in a few random short runs (:func:`random_hidden`).

    Parameters
    ----------
    path : str or os.PathLike
        The video file (``.mp4``, ``.avi``, ``.mkv``).
    x_px : array_like, optional
        Marker x per frame (default :func:`default_trajectory`).
    y_px : float
        Marker row.
    hidden : array_like of bool, optional
        Frames where the marker is covered (default :func:`random_hidden`).
    scene : Scene, optional
        Geometry and colours.
    seed : int or Generator
        Carpet, specks, noise and hidden frames.
    codec : {"h264", "mjpeg"}
        As :func:`write_video`.
    crf : int
        x264 quality (lower is better).
    preset : str
        x264 speed preset.
    fps : float
        Frame rate.
    truth : bool
        Write the truth CSV beside the video.

    Returns
    -------
    SynthVideo

    Examples
    --------
    >>> import tempfile, os
    >>> v = render_video(os.path.join(tempfile.mkdtemp(), "p.mp4"), np.full(5, 240.0), hidden=np.zeros(5, bool))
    >>> v.path.exists(), v.truth_path.name
    (True, 'p_truth.csv')
    """
    scene = scene or Scene()
    path = Path(path)
    traj = None
    if x_px is None:
        traj = default_trajectory(2, fps=fps, seed=seed)
        x_px = traj.x_px
    x = np.asarray(x_px, dtype=float)
    if hidden is None:
        hidden = random_hidden(x.size, seed=seed)
    hidden = np.asarray(hidden, bool)
    write_video(path, render_frames(x, y_px=y_px, hidden=hidden, scene=scene, seed=seed),
                fps=fps, codec=codec, crf=crf, preset=preset)
    truth_path = None
    y = np.full(x.size, float(y_px))
    if truth:
        truth_path = write_truth(path.with_name(path.stem + "_truth.csv"), x, y, hidden)
    lo, hi = float(x.min()), float(x.max())
    roi = (int(max(0, lo - 40)), int(y_px - 40), int(min(scene.width, hi + 40)), int(y_px + 40))
    return SynthVideo(path=path, truth_path=truth_path, x_px=x, y_px=y, hidden=hidden,
                      specks=speck_centres(scene, seed, x, y_px), roi=roi,
                      rgb_min=scene.rgb_min, rgb_max=scene.rgb_max, fps=fps, trajectory=traj)
