"""Render phone-like putting recordings: a marker of any hue on a textured still scene.

What a phone on a tripod records (issue 22, item 4): 1280x720 (or 1920x1080) at 60-240 fps,
landscape or portrait, a small saturated marker on a dark putter head that moves along a
line (the stroke axis, at any angle in the image), a textured background that does not move
(mottled, low-saturation colours), a few still saturated objects (which a marker search must
not take for the marker: they never move), sensor noise and motion blur at speed. Strokes
are the synthetic Table-2 players' (:func:`puttstat.synth.video.session_trajectory`) with
short address rests (default 0.1-0.2 s). Encoded with h264 (libx264, yuv420p) through PyAV;
the true marker position per frame is written beside the video (``<stem>_truth.csv``).

Examples
--------
>>> import tempfile, os
>>> from puttstat.synth.phone import PhoneScene, render_phone_video
>>> v = render_phone_video(os.path.join(tempfile.mkdtemp(), "p.mp4"), ["P3"], seed=1,
...                        scene=PhoneScene(width=320, height=180, px_per_cm=1.5))
>>> v.fps, v.x_px.size == v.y_px.size, len(v.trajectory.start_frames)
(120.0, True, 1)
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from swarmfit.rng import make_rng

from .video import SynthVideo, session_trajectory, write_truth, write_video

__all__ = ["PhoneScene", "phone_frames", "render_phone_video", "COLOURS"]

#: marker colours by name (RGB), the ones the tests and the benchmark render
COLOURS = {"yellow": (235, 205, 35), "red": (220, 35, 40), "blue": (40, 90, 225),
           "green": (40, 200, 70), "magenta": (210, 40, 190), "orange": (240, 130, 30),
           "cyan": (40, 200, 215)}


@dataclass
class PhoneScene:
    """Geometry and colours of a phone recording (default 1280x720 landscape, yellow marker).

    Attributes
    ----------
    width, height : int
        Frame size in pixels (portrait: height > width).
    angle_deg : float
        Direction of the stroke axis in the image (0: along x, 90: along y).
    px_per_cm : float
        Image scale in the stroke plane.
    marker_radius : float
        Marker radius, pixels.
    marker_rgb, head_rgb : (int, int, int)
        Colours of the marker and of the putter head it sits on.
    head_size : (float, float)
        Length (along the axis) and width of the head, pixels.
    noise_sd : float
        Sensor noise, grey levels.
    exposure : float
        Share of the frame interval the shutter is open (motion blur).
    n_objects : int
        Still saturated discs in the scene (other hues than the marker's), at least 60 px from the
        path (fewer where the frame has no room).
    """

    width: int = 1280
    height: int = 720
    angle_deg: float = 0.0
    px_per_cm: float = 5.0
    marker_radius: float = 6.0
    marker_rgb: tuple = COLOURS["yellow"]
    head_rgb: tuple = (30, 30, 34)
    head_size: tuple = (70.0, 24.0)
    noise_sd: float = 2.5
    exposure: float = 0.5
    n_objects: int = 3


def _texture(scene: PhoneScene, rng: np.random.Generator) -> np.ndarray:
    """A still background: mottled luminance and low-saturation colour patches, fine grain."""
    h, w = scene.height, scene.width
    from scipy.ndimage import uniform_filter, zoom

    def smooth(cell: int, k: int) -> np.ndarray:
        small = rng.standard_normal((h // cell + 2, w // cell + 2, k)).astype(np.float32)
        big = zoom(small, (cell, cell, 1), order=1)[:h, :w]
        return uniform_filter(big, (cell // 2 + 1, cell // 2 + 1, 1))

    lum = 120.0 + 28.0 * smooth(24, 1)[..., 0] + 10.0 * smooth(6, 1)[..., 0]
    tint = 9.0 * smooth(48, 3)
    grain = 4.0 * rng.standard_normal((h, w, 1)).astype(np.float32)
    base = np.array([0.95, 1.0, 0.9], np.float32)
    return lum[..., None] * base + tint + grain


def _hue_far(rgb, other, min_deg: float = 60.0) -> bool:
    import colorsys

    h1 = colorsys.rgb_to_hsv(*(np.asarray(rgb) / 255.0))[0] * 360
    h2 = colorsys.rgb_to_hsv(*(np.asarray(other) / 255.0))[0] * 360
    d = abs(h1 - h2) % 360
    return min(d, 360 - d) >= min_deg


def _still_objects(scene: PhoneScene, rng, img: np.ndarray, path_xy: np.ndarray) -> list:
    """Draw up to ``n_objects`` still saturated discs of hues far from the marker's, 60 px or more away
    from the path (100 tries each)."""
    others = [c for c in COLOURS.values() if _hue_far(c, scene.marker_rgb)]
    h, w = scene.height, scene.width
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    placed = []
    for _ in range(100 * scene.n_objects):      # a small frame may hold fewer than asked
        if len(placed) == scene.n_objects or not others:
            break
        r = float(rng.uniform(4, 10))
        cx, cy = float(rng.uniform(r + 2, w - r - 2)), float(rng.uniform(r + 2, h - r - 2))
        if np.min(np.hypot(path_xy[:, 0] - cx, path_xy[:, 1] - cy)) < 60:
            continue
        colour = others[int(rng.integers(len(others)))]
        cov = np.clip(r + 0.5 - np.hypot(xx - cx, yy - cy), 0, 1)[..., None]
        img *= 1 - cov
        img += cov * np.asarray(colour, np.float32)
        placed.append((cx, cy, r, colour))
    return placed


def _axis(scene: PhoneScene) -> np.ndarray:
    a = np.deg2rad(scene.angle_deg)
    return np.array([np.cos(a), np.sin(a)])


def _positions(s: np.ndarray, scene: PhoneScene) -> np.ndarray:
    """Image positions ``(n, 2)`` of along-axis offsets ``s`` about the frame's centre."""
    centre = np.array([scene.width / 2.0, scene.height / 2.0])
    return centre + np.asarray(s, float)[:, None] * _axis(scene)


def _draw(patch: np.ndarray, xx, yy, subs: np.ndarray, scene: PhoneScene) -> None:
    """Blend the head (a box along the axis) and the marker disc over the sub-exposure positions."""
    u = _axis(scene)
    hl, hw = scene.head_size[0] / 2, scene.head_size[1] / 2
    head = np.zeros(xx.shape, np.float32)
    disc = np.zeros(xx.shape, np.float32)
    for px, py in subs:
        dx, dy = xx - px, yy - py
        along, across = dx * u[0] + dy * u[1], -dx * u[1] + dy * u[0]
        head += np.clip(hl + 0.5 - np.abs(along), 0, 1) * np.clip(hw + 0.5 - np.abs(across), 0, 1)
        disc += np.clip(scene.marker_radius + 0.5 - np.hypot(dx, dy), 0, 1)
    for cov, rgb in ((head / len(subs), scene.head_rgb), (disc / len(subs), scene.marker_rgb)):
        c = cov[..., None]
        patch *= 1 - c
        patch += c * np.asarray(rgb, np.float32)


def phone_frames(s_px, *, scene: PhoneScene | None = None, seed=0):
    """Yield RGB ``uint8`` frames of the marker at along-axis offsets ``s_px`` (pixels from the
    frame's centre along the scene's axis).

    Parameters
    ----------
    s_px : array_like
        The marker's offset along the stroke axis per frame, pixels.
    scene : PhoneScene, optional
        Size, axis, colours (default :class:`PhoneScene`).
    seed : int or Generator
        Background, still objects and noise.

    Yields
    ------
    ndarray of uint8, shape (height, width, 3)

    Examples
    --------
    >>> f = next(phone_frames(np.zeros(2), scene=PhoneScene(width=64, height=48, n_objects=0)))
    >>> f.shape, f.dtype.name
    ((48, 64, 3), 'uint8')
    """
    scene = scene or PhoneScene()
    s = np.asarray(s_px, float)
    _, rng = make_rng(seed)
    xy = _positions(s, scene)
    background = _texture(scene, rng)
    _still_objects(scene, rng, background, xy)
    h, w = scene.height, scene.width
    bank = np.clip(background[None] + scene.noise_sd * rng.standard_normal((4, h, w, 3)).astype(np.float32)
                   + 0.5, 0, 255).astype(np.uint8)
    reach = int(np.ceil(np.hypot(*scene.head_size) / 2 + scene.marker_radius + 3))
    k = 5
    for i in range(s.size):
        img = bank[int(rng.integers(len(bank)))].copy()
        u = i + scene.exposure * (np.arange(k) + 0.5 - k / 2) / k
        subs = _positions(np.interp(u, np.arange(s.size), s), scene)
        x0, y0 = (max(0, int(np.floor(subs[:, j].min())) - reach) for j in (0, 1))
        x1 = min(w, int(np.ceil(subs[:, 0].max())) + reach + 1)
        y1 = min(h, int(np.ceil(subs[:, 1].max())) + reach + 1)
        if x1 > x0 and y1 > y0:
            patch = img[y0:y1, x0:x1].astype(np.float32)
            noise = patch - background[y0:y1, x0:x1]      # keep this frame's noise over the parts
            patch = background[y0:y1, x0:x1].copy()
            yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float32)
            _draw(patch, xx, yy, subs, scene)
            img[y0:y1, x0:x1] = np.clip(patch + noise + 0.5, 0, 255).astype(np.uint8)
        yield img


def render_phone_video(path: str | os.PathLike, players: Sequence[str] = ("P1", "P3", "P5"), *,
                       scene: PhoneScene | None = None, fps: float = 120.0, seed=0,
                       rest_s: tuple = (0.1, 0.2), first_rest_s: float = 0.3, direction: int = 1,
                       crf: int = 18, preset: str = "veryfast", truth: bool = True) -> SynthVideo:
    """Render and encode a phone-like recording of one stroke per player (h264 through PyAV).

    Parameters
    ----------
    path : str or os.PathLike
        The video file (``.mp4``, ``.mov``, ``.mkv``).
    players : sequence of str
        One stroke of each synthetic Table-2 player, in order.
    scene : PhoneScene, optional
        Size, axis, scale and colours.
    fps : float
        Frame rate.
    seed : int or Generator
        Strokes, rests, background, objects and noise.
    rest_s : (float, float)
        Range of the address rests between strokes, seconds.
    first_rest_s : float
        The rest before the first stroke, seconds.
    direction : {1, -1}
        Backswing towards smaller (1) or larger (-1) offsets along the axis.
    crf : int
        x264 quality.
    preset : str
        x264 speed preset.
    truth : bool
        Write ``<stem>_truth.csv`` (frame, x_px, y_px, hidden) beside the video.

    Returns
    -------
    SynthVideo
        ``trajectory.x_px`` holds the along-axis offsets, ``x_px``/``y_px`` the image positions;
        ``roi`` is a box around the path, ``rgb_min``/``rgb_max`` a range around the marker colour.
    """
    scene = scene or PhoneScene()
    _, rng = make_rng(seed)
    tr = session_trajectory(list(players), seed=rng, fps=fps, px_per_cm=scene.px_per_cm, address_px=0.0,
                            rest_s=rest_s, first_rest_s=first_rest_s, direction=direction)
    xy = _positions(tr.x_px, scene)
    path = Path(path)
    write_video(path, phone_frames(tr.x_px, scene=scene, seed=rng), fps=fps, crf=crf, preset=preset)
    hidden = np.zeros(tr.x_px.size, bool)
    truth_path = write_truth(path.with_name(path.stem + "_truth.csv"), xy[:, 0], xy[:, 1], hidden) if truth else None
    pad = 3 * scene.marker_radius + 10
    roi = (int(max(0, xy[:, 0].min() - pad)), int(max(0, xy[:, 1].min() - pad)),
           int(min(scene.width, xy[:, 0].max() + pad + 1)), int(min(scene.height, xy[:, 1].max() + pad + 1)))
    lo = tuple(int(max(0, c - 60)) for c in scene.marker_rgb)
    hi = tuple(int(min(255, c + 60)) for c in scene.marker_rgb)
    return SynthVideo(path=path, truth_path=truth_path, x_px=xy[:, 0], y_px=xy[:, 1], hidden=hidden,
                      specks=np.zeros((0, 2)), roi=roi, rgb_min=lo, rgb_max=hi, fps=float(fps), trajectory=tr)
