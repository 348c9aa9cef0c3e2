"""Stroke phases from a fitted curve: the columns of the golf paper's Table 2 (Sect. 6.2).

All times are in frames measured from **frame 0, the address** (the detection contract of
:mod:`puttstat.cloud`: frame 0 of a stroke's cloud is the last address frame before the
backswing). The curve is examined on the window ``[0, t_max]`` (for a fit, ``t_max`` is
the cloud's last frame). With ``x(t)`` the fitted position (cm):

``backswing_frames``
    ``t_top``: the location of the most negative position of ``x`` on ``[0, t_max]``
    (the top of the backswing); the backswing runs from frame 0 to it.
``neg_amplitude``
    ``x(t_top)`` (cm, negative).
``impact_frame``
    ``t_imp``: the first time after ``t_top`` where ``x`` comes back to the address
    position, ``x = 0`` (an upward zero crossing): the ball impact.
``downswing_frames``
    ``t_imp - t_top``.
``follow_through_frames``
    ``t_fin - t_imp``, where ``t_fin`` is the location of the most positive position of
    ``x`` on ``[t_imp, t_max]``.
``pos_amplitude``
    ``x(t_fin)`` (cm).
``putt_frames``
    backswing + downswing + follow-through ``= t_fin``.
``time_s``
    ``putt_frames / fps`` (210 fps, the paper's camera, by default).
``impact_speed``
    ``dx/dt`` at impact in m/s: ``x'(t_imp)`` (cm/frame) ``* fps / 100``.

As in Table 2, ``impact_frame = backswing_frames + downswing_frames``. Frame counts are
real numbers (sub-frame resolution).

Extrema and the zero crossing are bracketed on a grid of ``step`` frames (default 0.25) and refined
by Newton steps (numerics: ``docs/puttstat.md``, Phases).

Edge cases (never a silent NaN). :func:`phases_batch` returns a ``status`` code per row:

* ``0`` - ok;
* ``3`` - ok, but the most positive position is at the window end ``t_max`` (the curve is
  still rising when the recording ends: the follow-through values are lower bounds);
* ``1`` - no backswing: ``x >= 0`` on the whole window. Fallback: ``t_top`` is still the
  location of the minimum (``neg_amplitude >= 0``) and the rest is computed from it;
* ``2`` - no impact: ``x`` never comes back to 0 after ``t_top``. Fallback:
  ``t_imp = t_fin = t_max``, so ``follow_through_frames = 0`` and ``pos_amplitude = x(t_max)``.

Rows with status 1 or 2 have ``valid = False``; :func:`stroke_phases` raises
:class:`PhaseError` (a :class:`~swarmfit.errors.UserInputError`) for them.

Examples
--------
>>> import numpy as np
>>> x = np.array([10.0, np.pi / 100, -np.pi])     # -10 sin(pi t / 100)
>>> ph = stroke_phases(x, fps=200, t_max=160)
>>> [round(ph[k], 3) for k in ("backswing_frames", "neg_amplitude", "impact_frame")]
[50.0, -10.0, 100.0]
>>> round(ph["follow_through_frames"], 3), round(ph["impact_speed"], 4)
(50.0, 0.6283)
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from swarmfit.errors import UserInputError

from .model import DEFAULT_FPS, as_params

__all__ = ["PHASE_NAMES", "PHASE_OUTPUT_NAMES", "phase_output_name", "phases_from_output", "DEFAULT_FPS",
           "DEFAULT_T_MAX", "PhaseError", "phases_batch", "stroke_phases"]

#: the Table 2 columns (plus the impact speed), in order
PHASE_NAMES = ("backswing_frames", "neg_amplitude", "downswing_frames", "impact_frame",
               "follow_through_frames", "pos_amplitude", "putt_frames", "time_s", "impact_speed")
#: how the phases are named in what the commands write (``fit --json``): the unit in every name
#: (``frames``, ``cm``, ``s``, ``m_s``); ``time_s`` of the phases is the stroke's duration, not a
#: compute time. Readers take both spellings (:func:`phases_from_output`).
PHASE_OUTPUT_NAMES = {"backswing_frames": "backswing_frames", "neg_amplitude": "neg_amplitude_cm",
                      "downswing_frames": "downswing_frames", "impact_frame": "impact_frame",
                      "follow_through_frames": "follow_through_frames", "pos_amplitude": "pos_amplitude_cm",
                      "putt_frames": "putt_frames", "time_s": "putt_duration_s", "impact_speed": "impact_speed_m_s"}


def phase_output_name(name: str) -> str:
    """The written name of a phase quantity (:data:`PHASE_OUTPUT_NAMES`), with its unit.

    Parameters
    ----------
    name : str
        One of :data:`PHASE_NAMES`.

    Returns
    -------
    str

    Examples
    --------
    >>> phase_output_name("impact_speed"), phase_output_name("time_s")
    ('impact_speed_m_s', 'putt_duration_s')
    """
    return PHASE_OUTPUT_NAMES.get(name, name)


def phases_from_output(written: dict) -> dict:
    """Phases read back from an output (new names with units, or the old ones): by :data:`PHASE_NAMES`.

    Parameters
    ----------
    written : dict
        A ``phases`` object of ``fit --json`` (any schema version).

    Returns
    -------
    dict
        The values present, keyed by :data:`PHASE_NAMES`.

    Examples
    --------
    >>> phases_from_output({"impact_speed_m_s": 1.2, "neg_amplitude": -9.0})
    {'neg_amplitude': -9.0, 'impact_speed': 1.2}
    """
    out = {}
    for k in PHASE_NAMES:
        name = next((n for n in (PHASE_OUTPUT_NAMES[k], k) if n in written), None)
        if name is not None:
            out[k] = written[name]
    return out


#: default window when no cloud says where the recording ends (covers Table 2's strokes)
DEFAULT_T_MAX = 260.0

_STATUS_TEXT = {
    1: "the fitted curve has no backswing (it never goes below the address position x = 0)",
    2: "the fitted curve never comes back to the address position x = 0 after the backswing "
       "(no impact inside the recording)",
}


class PhaseError(UserInputError):
    """The phases of a curve are undefined (no backswing, or no return to address)."""


class _Rows:
    """The curves of a chunk of rows: ``x^(order)(t)`` and Newton refinement, vectorised.

    ``a, b, c`` have shape (n, K); times are (n,) (one per row) or (n, m).
    """

    def __init__(self, a, b, c):
        self.a, self.b, self.c = a, b, c

    def value(self, t, order=0):
        """``x^(order)(t)`` (analytic derivatives)."""
        a, b, c = self.a, self.b, self.c
        t = np.asarray(t, dtype=float)
        squeeze = t.ndim == 1
        tt = t[:, None] if squeeze else t
        arg = b[:, :, None] * tt[:, None, :] + c[:, :, None] + order * (np.pi / 2)
        out = np.einsum("nk,nkm->nm", a * b ** order, np.sin(arg))
        return out[:, 0] if squeeze else out

    def newton_zero(self, t0, lo, hi, order, iters=6):
        """Refine zeros of the ``order``-th derivative of ``x`` (0: roots, 1: extrema) from
        the guesses ``t0`` (n,), every step clipped into ``[lo, hi]``."""
        t = t0.copy()
        for _ in range(iters):
            f = self.value(t, order)
            d = self.value(t, order + 1)
            ok = np.abs(d) > 1e-300
            step = np.where(ok, f / np.where(ok, d, 1.0), 0.0)
            t = np.clip(t - step, lo, hi)
        return t


class _OneRow(_Rows):
    """The same operations for a chunk of ONE row (:func:`stroke_phases`) in scalar
    ``math`` arithmetic, term by term in the same order as :class:`_Rows` (equal to it to
    the rounding of ``sin``), a few microseconds instead of tens per Newton step. Times
    are arrays of shape (1,).

    Newton stops early once an iterate repeats: the next steps would recompute the very
    same numbers, so the result is that of all ``iters`` steps.
    """

    def __init__(self, a, b, c):
        super().__init__(a, b, c)
        self.abc = tuple(zip(a[0].tolist(), b[0].tolist(), c[0].tolist()))

    def _terms(self, order):
        """``(b, c, a b^order)`` per sinusoid, and the phase shift of that derivative."""
        return [(b, c, a * b ** order) for a, b, c in self.abc], order * (math.pi / 2)

    def _x(self, t, order):
        terms, shift = self._terms(order)
        s = 0.0
        for b, c, coef in terms:
            s += coef * math.sin(b * t + c + shift)
        return s

    def value(self, t, order=0):
        return np.array([self._x(float(t[0]), order)])

    def newton_zero(self, t0, lo, hi, order, iters=6):
        t, lo, hi = float(t0[0]), float(lo[0]), float(hi[0])
        (f_terms, f_shift), (d_terms, d_shift) = self._terms(order), self._terms(order + 1)
        terms = [(b, c, cf, cd) for (b, c, cf), (_, _, cd) in zip(f_terms, d_terms)]
        sin = math.sin
        for _ in range(iters):
            f = d = 0.0
            for b, c, cf, cd in terms:
                u = b * t + c
                f += cf * sin(u + f_shift)
                d += cd * sin(u + d_shift)
            t_new = min(max(t - (f / d if abs(d) > 1e-300 else 0.0), lo), hi)
            if t_new == t:
                break
            t = t_new
        return np.array([t])


def _check_window(fps, t_max, step):
    for label, v in (("fps", fps), ("t_max", t_max), ("step", step)):
        if not (np.isfinite(v) and v > 0):
            raise UserInputError(f"{label}: expected a positive number, got {v!r}")


@lru_cache(maxsize=32)
def _grid(t_max: float, step: float) -> np.ndarray:
    """The search grid ``0, step, 2 step, ...`` ending exactly at ``t_max`` (read-only: it
    is shared between calls)."""
    grid = np.arange(0.0, t_max + 1e-9, step)
    if grid[-1] < t_max:
        grid = np.append(grid, t_max)
    grid.setflags(write=False)
    return grid


def phases_batch(params, fps: float = DEFAULT_FPS, t_max: float = DEFAULT_T_MAX, *,
                 step: float = 0.25, chunk: int = 2048) -> dict[str, np.ndarray]:
    """Phases of many parameter sets at once.

    Parameters
    ----------
    params : array_like, shape (n, 3K) or (3K,)
        Parameter vectors (any sign/phase convention: the curve is what counts).
    fps : float
        Frame rate for ``time_s`` and ``impact_speed``.
    t_max : float
        End of the window (frames; the cloud's last frame).
    step : float
        Grid spacing in frames before refinement.
    chunk : int
        Rows evaluated together (memory ~ ``chunk * t_max / step * K`` floats).

    Returns
    -------
    dict of ndarray, shape (n,)
        :data:`PHASE_NAMES`, plus ``status`` (int, see the module docstring), ``valid``
        (bool) and the refined times ``t_top``, ``t_impact``, ``t_finish``. All finite.

    Examples
    --------
    >>> x = np.array([[10.0, np.pi / 100, -np.pi], [5.0, np.pi / 100, -np.pi]])
    >>> phases_batch(x, t_max=160)["neg_amplitude"].round(6).tolist()
    [-10.0, -5.0]
    """
    _check_window(fps, t_max, step)
    P = as_params(np.atleast_2d(np.asarray(params, dtype=float)))
    n = P.shape[0]
    if not np.all(np.isfinite(P)):
        raise UserInputError("params: NaN or infinite parameter values")
    grid = _grid(float(t_max), float(step))
    parts = [_phases_chunk(P[s:s + chunk], grid, float(t_max)) for s in range(0, n, chunk)]
    columns = [np.concatenate(c) for c in zip(*parts)] if parts else [np.empty(0)] * 6 + [np.zeros(0, np.int64)]
    t_top, x_top, t_imp, t_fin, x_fin, speed, status = columns
    res: dict[str, np.ndarray] = {}
    res["backswing_frames"] = t_top
    res["neg_amplitude"] = x_top
    res["downswing_frames"] = t_imp - t_top
    res["impact_frame"] = t_imp
    res["follow_through_frames"] = t_fin - t_imp
    res["pos_amplitude"] = x_fin
    res["putt_frames"] = t_fin
    res["time_s"] = t_fin / float(fps)
    res["impact_speed"] = speed * float(fps) / 100.0
    res["status"] = status
    res["valid"] = (status == 0) | (status == 3)
    res["t_top"], res["t_impact"], res["t_finish"] = t_top, t_imp, t_fin
    return res


def _phases_chunk(P, grid, t_max):
    """``t_top, x_top, t_impact, t_finish, x_finish, x'(t_impact), status`` of the rows
    ``P`` (n, K, 3): the grid search on every row at once, then the Newton refinements."""
    a, b, c = P[..., 0], P[..., 1], P[..., 2]
    n, g = P.shape[0], grid.size
    curves = _OneRow(a, b, c) if n == 1 else _Rows(a, b, c)
    rows, cols = np.arange(n), np.arange(g)
    # edge-padded grid: ``pad[i] = grid[max(i - 1, 0)]``, ``pad[i + 2] = grid[min(i + 1, g - 1)]``
    pad = np.concatenate([grid[:1], grid, grid[-1:]])
    X = np.einsum("nk,nkm->nm", a, np.sin(b[:, :, None] * grid + c[:, :, None]))
    h = grid[1] - grid[0]

    # top of the backswing: global minimum on the window, refined inside its cell pair
    i_top = np.argmin(X, axis=1)
    t_grid, x_grid = grid[i_top], X[rows, i_top]
    t_top = curves.newton_zero(t_grid, pad[i_top], pad[i_top + 2], 1)
    x_top = curves.value(t_top)
    better = x_grid < x_top                  # refinement must never make it worse
    t_top = np.where(better, t_grid, t_top)
    x_top = np.where(better, x_grid, x_top)
    no_back = x_top >= 0

    # impact: first upward zero crossing after the top (cells starting at i_top or later)
    up = X[:, :-1] < 0
    up &= X[:, 1:] >= 0
    up &= cols[:-1] >= i_top[:, None]
    j = np.argmax(up, axis=1)                # first True (0 when none); j + 1 <= g - 1
    has_imp = up[rows, j]
    j1 = j + 1
    x0 = X[rows, j]
    dx = X[rows, j1] - x0
    denom = np.where(dx == 0, 1.0, dx)
    lo_i, hi_i = grid[j], grid[j1]
    guess = lo_i + h * (-x0) / denom
    t_imp = curves.newton_zero(np.clip(guess, lo_i, hi_i), lo_i, hi_i, 0)
    t_imp = np.maximum(t_imp, t_top)
    t_imp = np.where(has_imp, t_imp, t_max)

    # finish: most positive position on [impact, t_max]
    i_fin = np.argmax(np.where(cols >= j1[:, None], X, -np.inf), axis=1)
    t_grid, x_grid = grid[i_fin], X[rows, i_fin]
    lo_f = np.maximum(pad[i_fin], t_imp)
    t_fin = curves.newton_zero(t_grid, lo_f, np.maximum(pad[i_fin + 2], lo_f), 1)
    x_fin = curves.value(t_fin)
    worse = x_grid > x_fin
    t_fin = np.where(worse, t_grid, t_fin)
    x_fin = np.where(worse, x_grid, x_fin)
    t_fin = np.where(has_imp, np.maximum(t_fin, t_imp), t_max)
    x_fin = np.where(has_imp, x_fin, curves.value(np.full(n, t_max)))

    status = np.zeros(n, dtype=np.int64)
    status[has_imp & (i_fin == g - 1)] = 3
    status[~has_imp] = 2
    status[no_back] = 1
    return t_top, x_top, t_imp, t_fin, x_fin, curves.value(t_imp, 1), status


def stroke_phases(params, fps: float = DEFAULT_FPS, t_max: float = DEFAULT_T_MAX, *,
                  step: float = 0.25, name: str = "") -> dict[str, float]:
    """Phases of one fitted curve as a dict of floats (:data:`PHASE_NAMES`).

    Parameters
    ----------
    params : array_like, shape (3K,) or (K, 3)
        Fitted canonical parameters.
    fps : float
        Frame rate for ``time_s`` and ``impact_speed``.
    t_max : float
        End of the window, in frames (for a fit: its last frame).
    step : float
        Grid step in frames on which the extremes are bracketed.
    name : str
        The stroke's name in error messages.

    Returns
    -------
    dict of str to float
        :data:`PHASE_NAMES` -> value.

    Raises
    ------
    PhaseError
        When the curve has no backswing or never returns to the address position
        (status 1 or 2 of :func:`phases_batch`); the message names ``name``.

    Examples
    --------
    >>> ph = stroke_phases(np.array([10.0, np.pi / 100, -np.pi]), t_max=160)
    >>> ph["putt_frames"], round(ph["time_s"], 4)
    (150.0, 0.7143)
    >>> stroke_phases(np.array([10.0, np.pi / 100, 0.0]), t_max=90)
    Traceback (most recent call last):
    ...
    puttstat.phases.PhaseError: the fitted curve has no backswing (it never goes below the address position x = 0)
    """
    r = phases_batch(np.asarray(params, dtype=float)[None, :], fps, t_max, step=step)
    st = int(r["status"][0])
    if st in _STATUS_TEXT:
        where = f"{name}: " if name else ""
        raise PhaseError(f"{where}{_STATUS_TEXT[st]}")
    return {k: float(r[k][0]) for k in PHASE_NAMES}
