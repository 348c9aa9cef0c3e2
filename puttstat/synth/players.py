"""Six synthetic players modelled on the golf paper's Table 2, and strokes with known truth.

Players (:func:`players`, :func:`player_params`)
-------------------------------------------------
Each row of Table 2 (Sect. 6.2, ``data/table2.csv``) gives a player's average stroke:
backswing, downswing and follow-through durations (frames at 210 fps) and the negative
and positive amplitudes (cm). For each player we find a 3-sinusoid parameter vector
(paper's bounds) whose phases (:mod:`puttstat.phases`) match that row:

1. a smooth template with exactly those phases (half-cosine backswing from rest at
   address, quarter-cosine downswing to ``x = 0`` at impact, quarter-sine follow-through,
   a mirrored tail) is sampled at every frame;
2. the 3-sinusoid model is least-squares fitted to the template (deterministic
   multistart, seed 0);
3. starting there, a local least-squares step matches the phase equations exactly
   (``x(0) = 0``, ``x(B) = neg``, ``x'(B) = 0``, ``x(I) = 0``, ``x(E) = pos``, ``x'(E) = 0``,
   and a tail that falls below the finish) while staying close to the template fit; this
   is done from the six best template fits and the one closest to Table 2 is kept.

:func:`solve_player_params` does this (a few seconds per player); the results are stored
in ``data/synth_players.json`` (with the solver version) and read on first use. The test
suite checks that the stored vectors reproduce Table 2 within :data:`PHASE_TOLERANCE`.

Trial-to-trial variation (:func:`sample_player_params`)
-------------------------------------------------------
Variation is applied to the stroke, not to the raw parameters (whose cancelling
sinusoids would turn 10 % parameter noise into a very different stroke): a trial's
backswing, downswing and follow-through durations and its negative and positive
amplitudes are the player's Table 2 values times independent lognormal factors
``exp(s * z)``, ``z ~ N(0, 1)``, ``s = variation`` (0.10 = 10 %). The trial's parameter
vector is then found by the local phase-equation step (3. above) started from the
player's vector rescaled in time and amplitude, so trials stay close to the player's
shape. Draws whose phases miss their targets by more than twice
:data:`PHASE_TOLERANCE`, or whose curve is not a single well-formed stroke, are redrawn.

Strokes (:func:`synth_stroke`)
------------------------------
The cloud runs from frame 0 (address) to the end of the follow-through plus a short
tail (``tail_frames``, default 15); noise is Gaussian with sigma drawn uniformly from
``noise_sigma``; a fraction of frames drawn uniformly from ``gap_fraction`` is missing,
made of random single frames plus (``clustered_gap_near_impact``) one run of
consecutive frames around impact (the fast part where a real marker blurs).

Examples
--------
>>> import numpy as np
>>> names = [p.name for p in players()]
>>> names
['P1', 'P2', 'P3', 'P4', 'P5', 'P6']
>>> rng = np.random.default_rng(0)
>>> x = sample_player_params("P3", rng)
>>> cloud, truth = synth_stroke(x, rng)
>>> bool(cloud.frame[0] >= 0), sorted(truth)[:3]
(True, ['components', 'fps', 'gap_fraction'])
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.rng import make_rng

from .. import model
from ..phases import PHASE_NAMES, phases_batch

__all__ = ["Player", "players", "player", "player_params", "table2", "solve_player_params",
           "sample_player_params", "synth_stroke", "PHASE_TOLERANCE", "SOLVER_VERSION"]

_DATA = Path(__file__).resolve().parents[2] / "data"
TABLE2_PATH = _DATA / "table2.csv"
PARAMS_PATH = _DATA / "synth_players.json"
#: bump when the solver changes, so stale stored parameters are not used
SOLVER_VERSION = 1
#: how closely the stored players reproduce Table 2 (frames, cm); P3 is the hardest
#: (its fast 28-frame downswing: backswing 56.4 instead of 57 frames, -8.7 instead of -8.9 cm)
PHASE_TOLERANCE = {"frames": 1.5, "cm": 0.3}

_TABLE2_COLUMNS = ("backswing_frames", "neg_amplitude", "downswing_frames", "impact_frame",
                   "follow_through_frames", "pos_amplitude", "putt_frames", "time_s")


@dataclass(frozen=True)
class Player:
    """One Table 2 row and its 3-sinusoid parameter vector (canonical)."""

    name: str
    table2: dict
    params: np.ndarray

    @property
    def t_max(self) -> float:
        """Window end for phases: the putt plus the default tail."""
        return float(self.table2["putt_frames"]) + 15.0


def table2() -> list[dict]:
    """The rows of ``data/table2.csv`` (the paper's Table 2) as dicts."""
    lines = [ln for ln in TABLE2_PATH.read_text().splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    rows = []
    for ln in lines[1:]:
        cells = ln.split(",")
        row = {"player": cells[0]}
        row.update({h: float(v) for h, v in zip(header[1:], cells[1:])})
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- solving
def _template(row: dict, t: np.ndarray) -> np.ndarray:
    B, N = row["backswing_frames"], row["neg_amplitude"]
    D, F, P = row["downswing_frames"], row["follow_through_frames"], row["pos_amplitude"]
    I, E = B + D, B + D + F
    x = np.empty_like(t)
    m1 = t <= B
    x[m1] = N * (1 - np.cos(np.pi * t[m1] / B)) / 2
    m2 = (t > B) & (t <= I)
    x[m2] = N * np.cos(np.pi / 2 * (t[m2] - B) / D)
    m3 = (t > I) & (t <= E)
    x[m3] = P * np.sin(np.pi / 2 * (t[m3] - I) / F)
    m4 = t > E
    x[m4] = P * np.cos(np.pi / 2 * (t[m4] - E) / F)
    return x


def _phase_equations(x, row, x_ref, w_ref):
    B, N = row["backswing_frames"], row["neg_amplitude"]
    I, E, P = row["impact_frame"], row["putt_frames"], row["pos_amplitude"]
    t = np.array([0.0, B, I, E])
    f = model.curve(x, t)
    d = model.curve_derivative(x, t)
    eq = np.array([f[0], f[1] - N, 20 * d[1], f[2], f[3] - P, 20 * d[3]])
    # the tail must fall below the finish, as the template does
    t_tail = E + np.array([5.0, 10.0, 15.0, 20.0])
    tail = np.maximum(model.curve(x, t_tail) - _template(row, t_tail), 0.0)
    return np.concatenate([eq, tail, w_ref * (x - x_ref) / (model.bounds(3)[:, 1] - model.bounds(3)[:, 0])])


#: ridge on the amplitudes of the template fit: prefers curves made of moderate,
#: non-cancelling sinusoids (so that trial-to-trial variation stays stroke-like)
_AMPLITUDE_RIDGE = 0.05


def _template_residuals(x, t, y):
    return np.concatenate([model.curve(x, t) - y, _AMPLITUDE_RIDGE * x[0::3]])


def _template_jacobian(x, t, y):
    J = np.zeros((t.size + 3, 9))
    J[:t.size] = model.jacobian(x, t)
    J[t.size + np.arange(3), np.arange(0, 9, 3)] = _AMPLITUDE_RIDGE
    return J


def _derivative_jacobian(x, t):
    """d x'(t) / d params, shape (len(t), 9)."""
    p = model.as_params(x)
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    arg = b[:, None] * t + c[:, None]
    co, si = np.cos(arg), np.sin(arg)
    J = np.empty((t.size, x.size))
    J[:, 0::3] = (b[:, None] * co).T
    J[:, 1::3] = (a[:, None] * co - a[:, None] * b[:, None] * t * si).T
    J[:, 2::3] = (-a[:, None] * b[:, None] * si).T
    return J


def _phase_jacobian(x, row, x_ref, w_ref):
    B, I, E = row["backswing_frames"], row["impact_frame"], row["putt_frames"]
    t = np.array([0.0, B, I, E])
    Jf = model.jacobian(x, t)
    Jd = _derivative_jacobian(x, t)
    t_tail = E + np.array([5.0, 10.0, 15.0, 20.0])
    active = (model.curve(x, t_tail) - _template(row, t_tail)) > 0
    Jt = model.jacobian(x, t_tail) * active[:, None]
    Jr = np.diag(w_ref / (model.bounds(3)[:, 1] - model.bounds(3)[:, 0]))
    return np.vstack([Jf[0], Jf[1], 20 * Jd[1], Jf[2], Jf[3], 20 * Jd[3], Jt, Jr])


def solve_player_params(row: dict, *, starts: int = 24, candidates: int = 6, seed: int = 0) -> np.ndarray:
    """Find a canonical 3-sinusoid vector whose phases match one Table 2 ``row``.

    Deterministic for a given ``seed`` (see the module docstring for the method).
    """
    from scipy.optimize import least_squares

    lo, hi = model.bounds(3).T
    E = row["putt_frames"]
    t = np.arange(0.0, E + 16.0)
    y = _template(row, t)
    _, rng = make_rng(seed)
    fits = []
    for _ in range(starts):
        x0 = lo + (hi - lo) * rng.random(9)
        r = least_squares(_template_residuals, x0, jac=_template_jacobian, args=(t, y),
                          bounds=(lo, hi), method="trf")
        fits.append((r.cost, r.x))
    fits.sort(key=lambda f: f[0])
    best, best_err = None, math.inf
    for _, x_fit in fits[:candidates]:
        r = least_squares(_phase_equations, x_fit, jac=_phase_jacobian, args=(row, x_fit, 0.005),
                          bounds=(lo, hi), method="trf", xtol=1e-12, ftol=1e-12)
        x = model.canonical(r.x)
        frames, cm = _phase_error(x, row)
        err = max(frames / PHASE_TOLERANCE["frames"], cm / PHASE_TOLERANCE["cm"])
        if err < best_err:
            best, best_err = x, err
    return best


def _phase_error(x: np.ndarray, row: dict) -> tuple[float, float]:
    ph = phases_batch(x, model.DEFAULT_FPS, row["putt_frames"] + 15.0)
    if int(ph["status"][0]) != 0:
        return math.inf, math.inf
    frames = max(abs(float(ph[k][0]) - row[k]) for k in
                 ("backswing_frames", "impact_frame", "putt_frames"))
    cm = max(abs(float(ph[k][0]) - row[k]) for k in ("neg_amplitude", "pos_amplitude"))
    return frames, cm


def _write_params(path: Path = PARAMS_PATH) -> dict:
    from swarmfit.io import write_json_atomic

    out = {"solver_version": SOLVER_VERSION,
           "source": "puttstat.synth.players.solve_player_params on data/table2.csv "
                     "(the golf paper, Sect. 6.2, Table 2)",
           "names": model.param_names(3), "players": {}}
    for row in table2():
        x = solve_player_params(row)
        out["players"][row["player"]] = [float(v) for v in x]
    write_json_atomic(path, out)
    return out


@lru_cache(maxsize=1)
def _stored() -> dict:
    if PARAMS_PATH.exists():
        data = json.loads(PARAMS_PATH.read_text())
        if data.get("solver_version") == SOLVER_VERSION:
            return data
    return _write_params()


@lru_cache(maxsize=1)
def players() -> tuple[Player, ...]:
    """The six Table 2 players (P1..P6) with their solved parameter vectors."""
    stored = _stored()["players"]
    return tuple(Player(name=row["player"], table2=row,
                        params=np.asarray(stored[row["player"]], dtype=float))
                 for row in table2())


def player(name: str | Player) -> Player:
    """Look a player up by name (``"P1"``..``"P6"``)."""
    if isinstance(name, Player):
        return name
    for p in players():
        if p.name == name:
            return p
    raise UserInputError(f"player: unknown player {name!r}; known: "
                         f"{', '.join(p.name for p in players())}")


def player_params(name: str | Player) -> np.ndarray:
    """The player's canonical 3-sinusoid vector (a copy)."""
    return player(name).params.copy()


# --------------------------------------------------------------------------- trials
def _trial_row(row: dict, z: np.ndarray, variation: float) -> dict:
    f = np.exp(variation * z)
    B, D, F = row["backswing_frames"] * f[0], row["downswing_frames"] * f[1], row["follow_through_frames"] * f[2]
    return {"backswing_frames": B, "neg_amplitude": row["neg_amplitude"] * f[3],
            "downswing_frames": D, "impact_frame": B + D, "follow_through_frames": F,
            "pos_amplitude": row["pos_amplitude"] * f[4], "putt_frames": B + D + F}


def _solve_trial(base: np.ndarray, row: dict, target: dict) -> np.ndarray:
    from scipy.optimize import least_squares

    lo, hi = model.bounds(3).T
    s_t = target["putt_frames"] / row["putt_frames"]
    s_a = (target["pos_amplitude"] - target["neg_amplitude"]) / (row["pos_amplitude"] - row["neg_amplitude"])
    x0 = base.copy()
    x0[0::3] = np.minimum(x0[0::3] * s_a, hi[0::3])
    x0[1::3] = np.clip(x0[1::3] / s_t, lo[1::3], hi[1::3])
    r = least_squares(_phase_equations, x0, jac=_phase_jacobian, args=(target, x0, 0.005),
                      bounds=(lo, hi), method="trf", xtol=1e-10, ftol=1e-10, max_nfev=100)
    return model.canonical(r.x)


def sample_player_params(name: str | Player, rng=None, variation: float = 0.10, *,
                         max_tries: int = 50) -> np.ndarray:
    """One trial of a player (see "Trial-to-trial variation" in the module docstring).

    Returns a canonical ``(9,)`` vector whose phases are the player's Table 2 phases times
    independent lognormal factors ``exp(variation * z)``.

    Examples
    --------
    >>> x = sample_player_params("P1", np.random.default_rng(1))
    >>> x.shape, bool(np.all(x[1::3] <= model.bounds(3)[1::3, 1]))
    ((9,), True)
    """
    if not (np.isfinite(variation) and variation >= 0):
        raise UserInputError(f"variation: expected a non-negative number, got {variation!r}")
    p = player(name)
    _, rng = make_rng(rng)
    row = p.table2
    for _ in range(max_tries):
        z = rng.standard_normal(5)
        target = _trial_row(row, z, variation)
        x = p.params.copy() if variation == 0 else _solve_trial(p.params, row, target)
        if stroke_window(x) is None:
            continue
        frames, cm = _phase_error(x, target)
        if frames <= 2 * PHASE_TOLERANCE["frames"] and cm <= 2 * PHASE_TOLERANCE["cm"]:
            return x
    raise RuntimeError(f"player {p.name}: no well-formed stroke in {max_tries} draws "
                       f"at variation {variation}")


def stroke_window(params, tail_frames: int = 15, limit: float = 400.0) -> float | None:
    """End frame of the cloud of a synthetic stroke, or None when the curve is no stroke.

    Follows the first stroke of the curve: the first frame below -0.5 cm (the backswing
    has started), the first upward zero crossing after it (impact), the first local
    maximum after that (finish); the window ends ``tail_frames`` after the finish. The
    curve is a stroke when :func:`puttstat.phases.phases_batch` on ``[0, t_max]`` then
    finds that same impact and finish (status 0).

    Examples
    --------
    >>> stroke_window(player_params("P1"))
    206.0
    """
    x = np.asarray(params, dtype=float)
    grid = np.arange(0.0, limit, 0.5)
    X = model.curve(x, grid)
    below = np.flatnonzero(X < -0.5)
    if below.size == 0:
        return None
    j0 = below[0]
    up = np.flatnonzero((X[j0:-1] < 0) & (X[j0 + 1:] >= 0))
    if up.size == 0:
        return None
    jc = j0 + up[0] + 1
    d = np.diff(X[jc:])
    peak = np.flatnonzero((d[:-1] > 0) & (d[1:] <= 0))
    if peak.size == 0:
        return None
    t_fin = grid[jc + peak[0] + 1]
    t_max = float(math.ceil(t_fin)) + int(tail_frames)
    ph = phases_batch(x, model.DEFAULT_FPS, t_max)
    if int(ph["status"][0]) != 0 or abs(float(ph["t_finish"][0]) - t_fin) > 1.0 \
            or abs(float(ph["t_impact"][0]) - grid[jc]) > 1.0:
        return None
    return t_max


@dataclass
class SynthCloud:
    """A synthetic cloud with the :class:`puttstat.cloud.Cloud` attributes used by fits."""

    frame: np.ndarray
    x_cm: np.ndarray
    fps: float = model.DEFAULT_FPS
    name: str = ""
    path: None = None
    source_frame: None = None

    def __len__(self) -> int:
        return int(self.frame.size)


def _as_cloud(frame, x_cm, fps, name):
    try:
        from ..cloud import Cloud
        return Cloud(frame=frame, x_cm=x_cm, fps=fps, name=name)
    except ImportError:  # pragma: no cover - cloud.py is part of the package
        return SynthCloud(frame=frame, x_cm=x_cm, fps=fps, name=name)


def _draw_range(rng, value, label):
    if np.isscalar(value):
        v = float(value)
        lo = hi = v
    else:
        lo, hi = (float(v) for v in value)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo <= hi):
        raise UserInputError(f"{label}: expected a non-negative number or (low, high), got {value!r}")
    return lo if lo == hi else float(rng.uniform(lo, hi))


def synth_stroke(params, rng=None, noise_sigma=(0.6, 1.0), gap_fraction=(0.05, 0.20),
                 clustered_gap_near_impact: bool = True, fps: float = model.DEFAULT_FPS, *,
                 tail_frames: int = 15, name: str = ""):
    """A noisy, gappy cloud of the curve ``params`` and its truth.

    ``params`` are per frame at the paper's 210 fps (the players' Table 2 frames). With
    another ``fps`` the cloud records the same physical stroke with that camera: the
    frequencies are scaled by ``210 / fps`` (:func:`puttstat.model.rescale_frame_rate`),
    the window by ``fps / 210``, and ``truth["params"]`` are the scaled ones.

    Returns
    -------
    cloud : puttstat.cloud.Cloud
        Detected frames only (missing ones removed), frame 0 = address.
    truth : dict
        ``params`` (canonical), ``components``, ``phases`` (dict, :data:`PHASE_NAMES`),
        ``sigma``, ``gap_fraction`` (realised), ``missing`` (frame numbers),
        ``t_max``, ``fps``.

    Examples
    --------
    >>> c, tr = synth_stroke(player_params("P5"), np.random.default_rng(2), noise_sigma=0.8)
    >>> tr["sigma"], round(tr["phases"]["impact_frame"])
    (0.8, 77)
    """
    _, rng = make_rng(rng)
    x = model.canonical(np.asarray(params, dtype=float))
    k = x.size // 3
    t_max = stroke_window(x, tail_frames=tail_frames)
    if t_max is None:
        raise UserInputError("params: the curve has no well-formed stroke (no backswing, "
                             "no impact or no finish within 400 frames)")
    if model.frequency_scale(fps) != 1.0:     # the same stroke seen by another camera
        x = model.rescale_frame_rate(x, model.DEFAULT_FPS, fps)
        t_max = float(math.ceil(t_max * fps / model.DEFAULT_FPS))
    ph0 = phases_batch(x, fps, t_max)
    frames = np.arange(0, int(t_max) + 1)
    sigma = _draw_range(rng, noise_sigma, "noise_sigma")
    frac = _draw_range(rng, gap_fraction, "gap_fraction")
    if frac >= 0.9:
        raise UserInputError(f"gap_fraction: {frac} leaves too few points")
    n = frames.size
    n_missing = int(round(frac * n))
    missing = np.zeros(n, dtype=bool)
    if clustered_gap_near_impact and n_missing >= 2:
        run = max(1, n_missing // 2)
        impact = float(ph0["t_impact"][0])
        centre = int(round(impact + rng.uniform(-0.5, 0.5) * run))
        start = int(np.clip(centre - run // 2, 1, n - run))
        missing[start:start + run] = True
    rest = n_missing - int(missing.sum())
    if rest > 0:
        free = np.flatnonzero(~missing)
        free = free[free > 0]  # keep the address frame: the cloud's origin is detected
        missing[rng.choice(free, size=min(rest, free.size), replace=False)] = True
    y = model.curve(x, frames.astype(float)) + sigma * rng.standard_normal(n)
    keep = ~missing
    cloud = _as_cloud(frames[keep], y[keep], fps, name)
    phases = phases_batch(x, fps, t_max)
    truth = {
        "params": x, "components": k, "sigma": sigma, "gap_fraction": float(missing.mean()),
        "missing": frames[missing], "t_max": t_max, "fps": float(fps),
        "phases": {p: float(phases[p][0]) for p in PHASE_NAMES},
    }
    return cloud, truth
