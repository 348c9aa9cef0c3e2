"""Synthetic recordings of strokes in a row: the marker's x in pixels, frame by frame, with the
true start of each stroke (what the demo and the examples render as videos with
:func:`puttstat.synth.video.render_video`).

Examples
--------
>>> from puttstat.synth.recording import recording_trajectory
>>> x_px, starts = recording_trajectory(["P1", "P3"], seed=0)
>>> len(starts), bool(x_px.min() > 0 and x_px.max() < 480)
(2, True)
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from swarmfit.rng import make_rng

from .. import model
from .players import sample_player_params, stroke_window

__all__ = ["PX_PER_CM", "REFERENCE_MM", "ADDRESS_PX", "strokes_trajectory", "recording_trajectory"]

#: pixels per cm of the rendered recordings, and the paper's reference length (585 mm)
PX_PER_CM = 5.0
REFERENCE_MM = 585.0
#: the marker's x at address, in pixels
ADDRESS_PX = 200.0


def _stroke_cm(params: np.ndarray, rest_frames: int, return_frames: int) -> np.ndarray:
    """Rest at address, the model stroke, a smooth return to address, rest again."""
    tail = 15
    end = int(stroke_window(params, tail_frames=tail)) - tail  # the follow-through's peak
    stroke = model.curve(params, np.arange(end + 1, dtype=float))
    peak = float(stroke[-1])
    back = peak * 0.5 * (1 + np.cos(np.linspace(0, np.pi, return_frames)))
    # the last rest frame is the model's t = 0 (x(0) = 0, the fit's frame 0), as in
    # puttstat.synth.video.session_trajectory: stroke[0] is not repeated after the rest
    return np.concatenate([np.zeros(rest_frames), stroke[1:], back, np.zeros(rest_frames)])


def strokes_trajectory(params: Sequence[np.ndarray], *, rest_frames: int = 90,
                       return_frames: int = 80) -> tuple[np.ndarray, list[int]]:
    """Marker x in pixels for a recording of the given strokes in a row, and the true start
    frames (the last address frame before each backswing).

    Parameters
    ----------
    params : sequence of ndarray
        Each stroke's canonical parameters (flat, 3K).
    rest_frames, return_frames : int
        Frames at address before and after each stroke, and of the return to address.

    Returns
    -------
    x_px : ndarray
    starts : list of int
    """
    pieces, starts, offset = [], [], 0
    for p in params:
        cm = _stroke_cm(np.asarray(p, dtype=float), rest_frames, return_frames)
        starts.append(offset + rest_frames - 1)
        pieces.append(cm)
        offset += cm.size
    return ADDRESS_PX + PX_PER_CM * np.concatenate(pieces), starts


def recording_trajectory(players: list[str], seed=0, *, rest_frames: int = 90,
                         return_frames: int = 80) -> tuple[np.ndarray, list[int]]:
    """Marker x in pixels for a recording of one stroke per player, and the true start frames.

    Parameters
    ----------
    players : list of str
        One stroke of each, drawn in order from one seeded stream.
    seed : int or Generator
    rest_frames, return_frames : int
        As :func:`strokes_trajectory`.

    Returns
    -------
    x_px : ndarray
    starts : list of int
    """
    _, rng = make_rng(seed)
    return strokes_trajectory([sample_player_params(name, rng) for name in players],
                              rest_frames=rest_frames, return_frames=return_frames)
