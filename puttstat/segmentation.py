"""Stroke segmentation: a marker track (x in pixels per source frame) cut into strokes.

:func:`find_strokes` finds each stroke by its shape (an address rest, a backswing, a
downswing through the address and a follow-through), every threshold from the detection
noise or absolute; :func:`stroke_cloud` cuts one stroke's cloud out of the track (frame 0
at address, backswing negative). :mod:`puttstat.cloud` re-exports both, with
:class:`Stroke`, :func:`check_min_rest` and :data:`MIN_REST_S`.

Examples
--------
>>> import numpy as np
>>> find_strokes(np.full(500, 100.0))
[]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .defaults import MIN_REST_S
from .model import DEFAULT_FPS, positive_number

__all__ = ["Stroke", "find_strokes", "check_min_rest", "MIN_REST_S", "stroke_cloud"]


@dataclass
class Stroke:
    """One stroke found in a track (all frames are source frames of the recording).

    ``start_frame`` is the last address frame before the backswing (frame 0 of the
    stroke's cloud); ``end_frame`` the last frame of the stroke; ``address_px`` the
    putter's x position at address; ``direction`` is +1 when the backswing moves toward
    smaller x in the image (then x_cm = +(x - address)), -1 otherwise.

    Attributes
    ----------
    start_frame, end_frame : int
        First (address) and last source frame of the stroke.
    address_px : float
        The putter's x at address, pixels.
    direction : {1, -1}
        +1 when the backswing moves toward smaller x.
    """

    start_frame: int
    end_frame: int
    address_px: float
    direction: int

    def to_json(self) -> dict:
        """The stroke's frames as JSON values.

        Returns
        -------
        dict
            ``start_frame``, ``end_frame``.
        """
        return {"start_frame": int(self.start_frame), "end_frame": int(self.end_frame)}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open ``(start, stop)`` runs of True in a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def _rolling_range(x: np.ndarray, window: int) -> np.ndarray:
    """max - min of the detected positions in a centred window of ``window`` frames;
    NaN where fewer than half of the window's frames are detected."""
    from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d

    valid = np.isfinite(x)
    hi = maximum_filter1d(np.where(valid, x, -np.inf), window, mode="nearest")
    lo = minimum_filter1d(np.where(valid, x, np.inf), window, mode="nearest")
    frac = uniform_filter1d(valid.astype(float), window, mode="nearest")
    ok = (frac >= 0.5) & np.isfinite(hi) & np.isfinite(lo)
    return np.where(ok, hi - lo, np.nan)


def _leading_rest(x: np.ndarray, tol: float) -> int:
    """End (exclusive) of the rest that opens the recording: the detections from the first
    on while they span less than ``tol``; 0 unless at least two detections qualify. A
    stroke may start sooner than a rest window after the first frame."""
    idx = np.flatnonzero(np.isfinite(x))
    if idx.size < 2:
        return 0
    xv = x[idx]
    wide = np.flatnonzero(np.maximum.accumulate(xv) - np.minimum.accumulate(xv) >= tol)
    n_in = int(wide[0]) if wide.size else xv.size
    return int(idx[n_in - 1]) + 1 if n_in >= 2 else 0


def _rest_mask(x: np.ndarray, window: int, tol: float) -> np.ndarray:
    """Frames at rest: covered by a window of ``window`` frames (at least half of them
    detected) whose detected positions span less than ``tol`` px, or in the rest that
    opens the recording (:func:`_leading_rest`).

    The centred window test is dilated by half a window, so a stillness exactly one
    window long is found whole (a centred test alone trims half a window off each end).
    """
    from scipy.ndimage import maximum_filter1d

    r = _rolling_range(x, window)
    ok = np.isfinite(r) & (r < tol)
    rest = maximum_filter1d(ok.astype(np.uint8), window, mode="constant", cval=0) > 0
    rest[:_leading_rest(x, tol)] = True
    return rest


def _merge_rest_runs(x: np.ndarray, runs: list[tuple[int, int]], window: int,
                     tol: float) -> list[tuple[int, int]]:
    """Join rest runs at the same level (medians less than ``tol`` apart) split by a short
    break (at most ``window + 2`` frames) in which every detection stays within ``2 tol``
    of the joined runs' median: noisy detections fail the window test, which must not
    cut an address in two (and so lose its stroke). ``2 tol`` is the spike filter's
    limit; a movement beyond it, a longer one, or one to another level (the top of a
    small backswing) is never joined (a stroke's excursions are larger)."""
    out: list[tuple[int, int]] = []
    for a, b in runs:
        if out and a - out[-1][1] <= window + 2:
            a0, b0 = out[-1]
            both = x[a0:b]
            level = float(np.nanmedian(both)) if np.isfinite(both).any() else np.nan
            gap = x[b0:a]
            gap = gap[np.isfinite(gap)]
            same = abs(float(np.nanmedian(x[a0:b0])) - float(np.nanmedian(x[a:b]))) < tol
            if same and np.isfinite(level) and (gap.size == 0 or np.max(np.abs(gap - level)) <= 2 * tol):
                out[-1] = (a0, b)
                continue
        out.append((a, b))
    return out


def _jitter_sd(x: np.ndarray) -> float:
    """Robust sd of the detection noise: MAD of second differences / sqrt(6).

    Second differences cancel the smooth motion of a stroke (first differences do not:
    in a recording that is mostly motion they would count the putter's speed as noise).
    """
    d = np.diff(x, 2)
    d = d[np.isfinite(d)]
    if d.size < 3:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(6))


def _rest_spread(x: np.ndarray, window: int) -> float:
    """The 5 % quantile of the rolling window range: how much the positions spread
    within a window at the quietest rests (slow sway at address that the frame-to-frame
    jitter misses); 0 when no window has enough detections."""
    r = _rolling_range(x, window)
    r = r[np.isfinite(r)]
    return float(np.quantile(r, 0.05)) if r.size else 0.0


def _despike(x: np.ndarray, tol: float) -> np.ndarray:
    """A copy of ``x`` with isolated spurious detections set to NaN: detections more
    than ``2 * tol`` away from the median of their 5 neighbouring detections (a red
    glove or a reflection for one or two frames) must not break a rest or fake a
    stroke. Used for segmentation only; clouds keep every detection."""
    from scipy.ndimage import median_filter

    valid = np.flatnonzero(np.isfinite(x))
    if valid.size < 5:
        return x
    xv = x[valid]
    med = median_filter(xv, size=5, mode="nearest")
    out = x.copy()
    out[valid[np.abs(xv - med) > 2 * tol]] = np.nan
    return out


def _address_band(seg: np.ndarray) -> float:
    """Noise band around the address position: 4 sd of the address run's frame-to-frame
    differences / sqrt(2), at least 0.5 px."""
    d = np.diff(seg[np.isfinite(seg)])
    sd = 1.4826 * np.median(np.abs(d - np.median(d))) / np.sqrt(2) if d.size > 2 else 0.0
    return max(0.5, 4.0 * sd)


@dataclass
class _Lobe:
    """A maximal run of motion frames on one side of the address (indices in the motion)."""

    first: int
    last: int
    sign: int
    peak_index: int
    peak: float   # |motion| at the peak


def _lobes(motion: np.ndarray, level: float) -> list[_Lobe]:
    """Split a motion (offsets from address, NaN where missing) into lobes: the frames
    more than ``level`` from the address, grouped into runs of the same side (frames
    within ``level`` or missing between two frames of the same side do not split)."""
    sig = np.flatnonzero(np.isfinite(motion) & (np.abs(motion) > level))
    if sig.size == 0:
        return []
    side = np.sign(motion[sig])
    out = []
    for g in np.split(sig, np.flatnonzero(np.diff(side) != 0) + 1):
        j = int(g[np.argmax(np.abs(motion[g]))])
        out.append(_Lobe(int(g[0]), int(g[-1]), int(np.sign(motion[j])), j, float(abs(motion[j]))))
    return out


def _main_swing(lobes: list[_Lobe], thr: float, ratio: float) -> tuple[_Lobe, _Lobe] | None:
    """The (backswing, follow-through) pair: two consecutive lobes on opposite sides, both
    reaching ``thr``, the smaller at least ``ratio`` times the larger; of those, the pair
    with the largest swing (backswing peak + follow-through peak, i.e. the downswing).
    A forward press before the backswing, or a return overshooting the address, makes a
    smaller swing with its neighbour and is therefore never taken as the stroke."""
    best, best_swing = None, -np.inf
    for back, through in zip(lobes, lobes[1:]):
        small, large = sorted((back.peak, through.peak))
        if small < thr or small < ratio * large:
            continue
        if back.peak + through.peak > best_swing:
            best, best_swing = (back, through), back.peak + through.peak
    return best


def _motion_onset(x: np.ndarray, lo: int, hi: int, address: float, band: float) -> int:
    """First frame in ``[lo, hi]`` that is more than ``band`` from the address, as is the
    next detected frame on the same side (one noisy frame does not start a movement);
    ``hi`` when there is none."""
    idx = np.flatnonzero(np.isfinite(x[lo:hi + 1])) + lo
    off = x[idx] - address
    out = np.abs(off) > band
    both = out[:-1] & out[1:] & (np.sign(off[:-1]) == np.sign(off[1:]))
    k = np.flatnonzero(both)
    return int(idx[k[0]]) if k.size else hi


def _last_address_frame(x: np.ndarray, a: int, onset: int, address: float, band: float) -> int:
    """Walk back from the motion's onset to the last detected frame still within the
    address noise band (not before the address run's start ``a``)."""
    for i in range(onset, a - 1, -1):
        if np.isfinite(x[i]) and abs(x[i] - address) <= band:
            return i
    return a


def _end_of_follow_through(ft: np.ndarray, j0: int, frac: float) -> int:
    """Index in ``ft`` (follow-through side positive) of the first frame after ``j0``
    where the putter has come back by ``frac`` of the follow-through's peak so far;
    the last index when it never does."""
    seg = ft[j0:]
    peak = np.fmax.accumulate(np.where(np.isfinite(seg), seg, -np.inf))
    back = np.flatnonzero(np.isfinite(seg) & (seg < (1.0 - frac) * peak))
    return j0 + int(back[0]) if back.size else ft.size - 1


#: the hinge fit of a stroke's start covers the departure up to this far from the address (px)
HINGE_REACH_PX = 12.0
#: ... or this fraction of the first lobe's peak, when smaller (a quadratic does not follow the
#: rounding at the top of a small backswing: 20 px strokes at 0.5 px noise, test_cloud.py)
HINGE_LOBE_FRACTION = 0.85
#: ... and needs at least this many detections of the departure after the band exit
HINGE_MIN_DEPARTURE = 6


def _hinge_start(x: np.ndarray, a: int, e: int, excursion: int, address: float,
                 window: int) -> int:
    """Refine the last address frame by a change-point fit: least squares of a hinge, a
    rest at a constant level ``L`` up to frame ``tau``, then ``L + b1 (t - tau) + b2 (t -
    tau)^2`` (the putter leaving with some speed and a constant acceleration), to the
    frames from ``3 window`` before the band exit ``e`` until the departure reaches
    :data:`HINGE_REACH_PX` from ``address`` or :data:`HINGE_LOBE_FRACTION` of the
    first lobe's peak (the lobe's peak ``excursion``, at most ``3 window`` after ``e``).
    ``L``, ``b1`` and ``b2`` are solved for every ``tau`` in ``[e - 2 window, e]`` (not
    before the address run's start ``a``) at once, and the ``tau`` with the smallest
    residual sum of squares is the start.

    The level is a parameter of the fit, not the median of the rest: a rest's median
    taken beforehand sits a fraction of the noise off and reads as an early departure.
    The reach is a bias-variance choice: a quadratic follows the first centimetres of a
    backswing, while further out the growing acceleration of the stroke (a cubic term)
    is matched by a quadratic starting too early; on the synthetic players' sessions
    (``python tests/puttstat/segmentation_errors.py 48``: 672 strokes per noise level)
    12 px put more starts within +-3 frames (95.7 % at 0.17 px, 90.3 % at 0.4 px) than
    8, 10, 15 or 20 px (the script rerun with :data:`HINGE_REACH_PX` changed).
    The band exit alone is late by the frames the putter needs to leave the noise band;
    with fewer than :data:`HINGE_MIN_DEPARTURE` detections after ``e`` (a forward press
    whose peak comes a few frames after the exit) it stands: three parameters fitted
    to four frames of departure could put the start anywhere in the rest."""
    lo = max(a, e - 3 * window)
    cap = min(excursion, e + 3 * window, x.size - 1)
    ahead = np.abs(x[e:cap + 1] - address)
    if not np.isfinite(ahead).any():
        return e
    # up to the reach, and never into the turn at the top of a small backswing
    reach = min(HINGE_REACH_PX, HINGE_LOBE_FRACTION * float(np.nanmax(ahead)))
    far = np.flatnonzero(np.isfinite(ahead) & (ahead >= reach))
    hi = e + int(far[0]) if far.size else cap
    taus = np.arange(max(a, e - 2 * window), e + 1)
    if hi <= e or taus.size < 2:
        return e
    t = np.arange(lo, hi + 1)
    y = x[lo:hi + 1] - address
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    if np.count_nonzero(t > e) < HINGE_MIN_DEPARTURE:
        return e      # too little of the departure to fit: the walk back stands
    h = np.clip(t[None, :] - taus[:, None], 0, None).astype(float)
    design = np.stack([np.ones_like(h), h, h * h], axis=-1)           # (tau, frame, 3)
    gram = np.einsum("tnp,tnq->tpq", design, design)
    rhs = design.transpose(0, 2, 1) @ y
    # a tau leaving fewer than 3 distinct departure frames makes the normal equations
    # singular: those get an infinite residual
    good = np.linalg.matrix_rank(gram) == 3
    coef = np.zeros_like(rhs)
    coef[good] = np.linalg.solve(gram[good], rhs[good][..., None])[..., 0]
    sse = np.where(good, float(y @ y) - np.einsum("tp,tp->t", rhs, coef), np.inf)
    if not np.isfinite(sse).any():
        return e
    return int(taus[int(np.argmin(sse))])


#: smallest backswing and follow-through (px) of a stroke unless ``min_excursion_px`` is given
MIN_EXCURSION_PX = 5.0
#: the smaller of backswing and follow-through must be at least this fraction of the larger
MIN_SWING_RATIO = 0.2
#: the longest ``min_rest_s`` accepted (seconds): a player does not stand at address for ten
#: minutes, and a longer rest (a typo such as 8e300) would overflow the frame counts
MAX_REST_S = 600.0
#: a rest after the downswing this long (seconds) or longer is a held finish ...
HELD_FINISH_S = 0.3
#: ... and the cloud ends this far (seconds) into it
FINISH_LOOK_S = 0.1


def check_min_rest(min_rest_s: float) -> float:
    """Validate a shortest address rest in seconds (positive, finite).

    Parameters
    ----------
    min_rest_s : float
        The option's value, seconds.

    Returns
    -------
    float

    Raises
    ------
    UserInputError
        Not a positive finite number, or beyond :data:`MAX_REST_S`.
    """
    return positive_number(min_rest_s, "min_rest_s", "seconds", within=(0.0, MAX_REST_S))


@dataclass
class _Segmenter:
    """The despiked track, its rest runs and their levels, and the thresholds (px, frames)."""

    x: np.ndarray
    runs: list
    levels: list
    tol: float
    thr: float
    window: int
    look: int
    held: int

    def stop(self, j: int) -> int:
        """First frame of rest run ``j`` (the track's end past the last run)."""
        return self.runs[j][0] if j < len(self.runs) else self.x.size

    def _side_of_move(self, seg: np.ndarray, level: float, last: bool) -> float:
        """Sign of the first (``last``: the last) detection in ``seg`` more than ``tol``
        from ``level``; 0 when there is none."""
        far = np.flatnonzero(np.isfinite(seg) & (np.abs(seg - level) > self.tol))
        return 0.0 if far.size == 0 else float(np.sign(seg[far[-1 if last else 0]] - level))

    def turning_pause(self, j: int, address: float, reach: float) -> bool:
        """Rest run ``j`` is a pause inside a movement from ``address``, not the next
        address: at least ``reach`` from the address and an extreme of the movement
        (the putter comes to it from the address's side and turns back toward it), as
        at the top of the backswing, the end of a forward press or a held finish. The
        next address is not: the putter reaches it coming back from the follow-through,
        or it lies within ``reach`` of the address."""
        a, b = self.runs[j]
        level = self.levels[j]
        if abs(level - address) < reach:
            return False
        toward = np.sign(address - level)
        # from the previous rest's start to the next rest's end: the putter may move less
        # than ``tol`` between two rests
        came = self._side_of_move(self.x[self.runs[j - 1][0]:a], level, last=True)
        after = self.runs[j + 1][1] if j + 1 < len(self.runs) else self.x.size
        goes = self._side_of_move(self.x[b:after], level, last=False)
        return bool(came == toward and goes == toward)

    def span_end(self, k: int) -> int:
        """Index of the rest run that ends the movement after address run ``k``: the first
        later run that is not a :meth:`turning_pause` at least ``thr`` from the address
        (``len(runs)``: the track's end)."""
        j = k + 1
        while j < len(self.runs) and self.turning_pause(j, self.levels[k], self.thr):
            j += 1
        return j

    def stroke(self, k: int, return_frac: float) -> Stroke | None:
        """The stroke from address run ``k``, or None when its movement is no stroke."""
        x, (a, b), address = self.x, self.runs[k], self.levels[k]
        j = self.span_end(k)
        lobes = _lobes(x[b:self.stop(j)] - address, self.tol)
        swing = _main_swing(lobes, self.thr, MIN_SWING_RATIO)
        if swing is None:
            return None
        back, through = swing
        seg = x[a:b]
        band = _address_band(seg)
        onset = _motion_onset(x, max(a, b - self.window), b + back.first, address, band)
        start = _hinge_start(x, a, _last_address_frame(x, a, onset, address, band),
                             min(b + lobes[0].peak_index, b + back.peak_index), address,
                             self.window)
        # the follow-through ends by the first rest after the downswing that is a held
        # finish (long) or back at the address; the cloud looks ``look`` frames into it
        # (the rest test starts early, so the follow-through's peak is inside)
        hold = next((r[0] for r, level in zip(self.runs[k + 1:], self.levels[k + 1:])
                     if r[0] > b + through.first
                     and (r[1] - r[0] >= self.held or abs(level - address) < self.thr)), x.size)
        ft = -back.sign * (x[b:min(x.size, hold + self.look)] - address)
        last = min(through.last + 1, ft.size)
        lobe = ft[through.first:last]
        j0 = through.first + int(np.argmax(np.where(np.isfinite(lobe), lobe, -np.inf)))
        end = b + _end_of_follow_through(ft, j0, return_frac)
        return Stroke(start_frame=start, end_frame=int(end), address_px=address,
                      direction=int(-back.sign))


def _segmenter(x_px, fps: float, rest_tol_px, min_excursion_px, min_rest_s: float) -> _Segmenter | None:
    """Thresholds (steps 0-2 of :func:`find_strokes`) and the rest runs of a track."""
    x = np.asarray(x_px, dtype=float)
    if np.isfinite(x).sum() < 3:
        return None
    window = max(3, int(round(check_min_rest(min_rest_s) * fps)) | 1)
    if rest_tol_px is None:
        tol = max(1.5, 6.0 * _jitter_sd(x), 2.0 * _rest_spread(x, window))
    else:
        tol = float(rest_tol_px)
    x = _despike(x, tol)
    thr = max(MIN_EXCURSION_PX if min_excursion_px is None else float(min_excursion_px), 2 * tol)
    runs = _merge_rest_runs(x, _runs(_rest_mask(x, window, tol)), window, tol)
    levels = [float(np.nanmedian(x[a:b])) for a, b in runs]
    look = max(1, int(round(FINISH_LOOK_S * fps)))
    return _Segmenter(x, runs, levels, tol, thr, window, look, int(round(HELD_FINISH_S * fps)))


def find_strokes(x_px, *, fps: float = DEFAULT_FPS, rest_tol_px: float | None = None,
                 min_excursion_px: float | None = None, min_rest_s: float = MIN_REST_S,
                 return_frac: float = 0.25) -> list[Stroke]:
    """Split a track (x in pixels per source frame, NaN where missing) into strokes.

    A stroke is found by its shape: an address rest (at least ``min_rest_s``), a backswing
    away from it, a fast downswing through the address and a follow-through on the other
    side, every threshold from the detection noise or absolute (a short putt is found next
    to a long one). ``start_frame`` is the last address frame before the movement (a
    forward press included), ``end_frame`` the frame where the putter has come back by
    ``return_frac`` of the follow-through's peak. The method step by step, and why:
    ``docs/puttstat.md`` (Stroke segmentation).

    Parameters
    ----------
    x_px : array_like
        Marker x per source frame, pixels (NaN where missing).
    fps : float
        Frame rate (rest lengths are seconds).
    rest_tol_px : float, optional
        Largest spread of a rest, pixels (default from the detection noise, at least 1.5 px).
    min_excursion_px : float, optional
        Smallest lobe of a stroke, pixels (default :data:`MIN_EXCURSION_PX`).
    min_rest_s : float
        Shortest address rest, seconds.
    return_frac : float
        Share of the follow-through's peak the putter must come back by to end the stroke.

    Returns
    -------
    list of Stroke
        In recording order.

    Examples
    --------
    >>> t = np.arange(600)
    >>> x = np.where((t > 200) & (t < 410), -40 * np.sin(2 * np.pi * (t - 200) / 210), 0.0) + 100
    >>> [(s.start_frame, s.end_frame, s.direction) for s in find_strokes(x)]
    [(200, 382, 1)]
    """
    seg = _segmenter(x_px, fps, rest_tol_px, min_excursion_px, min_rest_s)
    strokes: list[Stroke] = []
    if seg is None:
        return strokes
    for k, (a, _) in enumerate(seg.runs):
        if strokes and a <= strokes[-1].end_frame:
            continue
        stroke = seg.stroke(k, return_frac)
        if stroke is not None:
            strokes.append(stroke)
    return strokes


def stroke_cloud(x_px, stroke: Stroke, px_per_cm: float | None = None, *,
                 fps: float = DEFAULT_FPS) -> dict:
    """Columns of one stroke's cloud: frame (0 at address), source_frame, x_px, x_cm.

    ``x_cm = direction * (x_px - address_px) / px_per_cm`` so the backswing is negative
    and the follow-through positive whichever way the camera looks; NaN without scale.

    Parameters
    ----------
    x_px : array_like
        Marker x per source frame, pixels.
    stroke : Stroke
        The stroke to cut out.
    px_per_cm : float, optional
        Scale (without it ``x_cm`` is NaN).
    fps : float
        Frame rate.

    Returns
    -------
    dict of str to ndarray
        ``frame``, ``source_frame``, ``x_px``, ``x_cm``.

    Examples
    --------
    >>> s = Stroke(start_frame=2, end_frame=4, address_px=100.0, direction=-1)
    >>> d = stroke_cloud(np.array([100, 100, 100, 104, 96.0]), s, px_per_cm=2.0)
    >>> d["frame"].tolist(), d["x_cm"].tolist()
    ([0, 1, 2], [-0.0, -2.0, 2.0])
    """
    x = np.asarray(x_px, dtype=float)
    src = np.arange(stroke.start_frame, stroke.end_frame + 1)
    xs = x[src]
    if px_per_cm is None:
        x_cm = np.full(xs.shape, np.nan)
    else:
        x_cm = stroke.direction * (xs - stroke.address_px) / float(px_per_cm)
    return {"frame": src - stroke.start_frame, "source_frame": src, "x_px": xs, "x_cm": x_cm}
