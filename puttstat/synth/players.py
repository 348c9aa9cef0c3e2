"""Six synthetic players modelled on the golf paper's Table 2, and strokes with known truth.

:func:`players` / :func:`player_params`: per Table 2 row, a 3-sinusoid vector inside the
paper's bounds whose phases are that row's (:func:`player_targets`; P1's and P3's
downswings are 2 % and 16 % longer, where no realistic curve in the paper's box has Table 2's),
stored in ``puttstat/data/synth_players.json`` (``python -m puttstat.synth.players``
re-solves them, :func:`solve_player_params`). :func:`sample_player_params`: one trial, its
phases varied lognormally by ``variation``, redrawn until it is one well-formed stroke that
starts at address (forward press at most :data:`MAX_FORWARD_PRESS`). :func:`synth_stroke`:
a noisy cloud with gaps, and its truth. How the curves are solved, and how often trials
are redrawn: ``docs/puttstat.md`` (Synthetic players).

Examples
--------
>>> import numpy as np
>>> names = [p.name for p in players()]
>>> names
['P1', 'P2', 'P3', 'P4', 'P5', 'P6']
>>> rng = np.random.default_rng(0)
>>> x = sample_player_params("P3", rng)
>>> cloud, truth = synth_stroke(x, rng)
>>> bool(cloud.frame[0] >= 0), bool(truth["forward_press"] <= MAX_FORWARD_PRESS)
(True, True)
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.io import write_json_atomic
from swarmfit.rng import make_rng

from .. import model
from ..cloud import Cloud
from ..phases import DEFAULT_FPS, PHASE_NAMES, phases_batch

__all__ = ["Player", "players", "player", "player_params", "player_targets", "table2",
           "solve_player_params", "sample_player_params", "synth_stroke", "stroke_window",
           "stroke_shape", "forward_press", "PHASE_TOLERANCE", "SOLVER_VERSION",
           "MAX_FORWARD_PRESS", "PLAYER_FORWARD_PRESS", "PLAYER_AMPLITUDE", "PLAYER_SHARPNESS"]

#: the package holding ``table2.csv`` and ``synth_players.json``
DATA_PACKAGE = "puttstat.data"
TABLE2_FILE = "table2.csv"
PARAMS_FILE = "synth_players.json"
#: bump when the solver changes, so stale stored parameters are not used
SOLVER_VERSION = 2
#: relative tolerance of every phase of a stored player against its target (and of
#: every Table 2 phase, except P3's downswing, impact and putt: see the module docstring)
PHASE_TOLERANCE = 0.02
#: the largest forward press (cm) of any synthetic stroke (players and trials)
MAX_FORWARD_PRESS = 0.5
#: a player's own stroke: forward press and forward-swing reversal at most this (cm)
PLAYER_FORWARD_PRESS = 0.05
#: a player's amplitudes stay at or below this (cm), off the paper's 35 cm bound
PLAYER_AMPLITUDE = 30.0
#: a player's top and finish are at least this sharp (curvature relative to the template's)
PLAYER_SHARPNESS = 0.25
#: a trial's candidates counted as moving back monotonically (cm)
_TRIAL_MONOTONE = 0.05
#: frequency grid points per axis of the player solve
_GRID = 40
#: downswing lengthening steps (1 %) tried when Table 2's phases allow no realistic stroke
_DOWNSWING_STEPS = tuple(round(0.01 * i, 2) for i in range(31))
#: a trial's frequencies: the player's, scaled by the putt duration, times these factors
#: (a coarse set first, the fine one when no coarse candidate moves back monotonically)
_TRIAL_FACTORS = (np.exp(np.linspace(math.log(0.8), math.log(1.25), 5)),
                  np.exp(np.linspace(math.log(0.8), math.log(1.25), 9)))
#: the window of a stroke's shape checks (frames after the finish) and its grid step
_TAIL = 15
_SHAPE_STEP = 1.0

_TABLE2_COLUMNS = ("backswing_frames", "neg_amplitude", "downswing_frames", "impact_frame",
                   "follow_through_frames", "pos_amplitude", "putt_frames", "time_s")
#: the phases a player or trial is solved for (the others follow from them)
_TARGET_KEYS = ("backswing_frames", "neg_amplitude", "downswing_frames", "impact_frame",
                "follow_through_frames", "pos_amplitude", "putt_frames")


@dataclass(frozen=True)
class Player:
    """One Table 2 row, the phases its curve was solved for, and its parameter vector.

    Attributes
    ----------
    name : str
        ``"P1"`` .. ``"P6"``.
    table2 : dict
        The player's row of the paper's Table 2.
    params : ndarray, shape (9,)
        The solved canonical 3-sinusoid parameters.
    target : dict
        The phases the curve was solved for.
    """

    name: str
    table2: dict
    params: np.ndarray
    target: dict

    @property
    def t_max(self) -> float:
        """Window end for phases: the putt plus the default tail."""
        return float(self.target["putt_frames"]) + _TAIL


def _data_text(name: str) -> str:
    return resources.files(DATA_PACKAGE).joinpath(name).read_text(encoding="utf-8")


def table2() -> list[dict]:
    """The rows of Table 2 (``puttstat/data/table2.csv``) as dicts.

    Returns
    -------
    list of dict
        ``player`` and the Table 2 columns per row.

    Examples
    --------
    >>> [r["player"] for r in table2()][:2], table2()[0]["impact_frame"]
    (['P1', 'P2'], 112.0)
    """
    lines = [ln for ln in _data_text(TABLE2_FILE).splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    rows = []
    for ln in lines[1:]:
        cells = ln.split(",")
        row = {"player": cells[0]}
        row.update({h: float(v) for h, v in zip(header[1:], cells[1:])})
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- shapes
def forward_press(params, t_top: float, step: float = 0.25) -> float:
    """The largest forward movement (cm) before the top of the backswing ``t_top``.

    ``max_t (x(t) - min_{s <= t} x(s))`` over ``[0, t_top]``: 0 for a curve that moves
    back monotonically from frame 0, the forward press for one that first moves forwards.

    Parameters
    ----------
    params : array_like, shape (3K,)
        Canonical parameters.
    t_top : float
        Frame of the top of the backswing.
    step : float
        Grid step, frames.

    Returns
    -------
    float
        The forward press in cm (0 or more).

    Examples
    --------
    >>> forward_press(np.array([10.0, np.pi / 100, -np.pi]), 50.0)
    0.0
    >>> round(forward_press(np.array([10.0, np.pi / 100, 0.3]), 150.0), 3)
    7.045
    """
    x = np.asarray(params, dtype=float)
    t = np.append(np.arange(0.0, float(t_top), step), float(t_top))
    X = model.curve(x, t)
    return float(np.max(X - np.minimum.accumulate(X)))


def _template(row: dict, t: np.ndarray) -> np.ndarray:
    """A smooth reference stroke with the row's phases (half-cosine backswing, quarter
    cosine downswing, quarter-sine follow-through, mirrored tail): the misfit of a
    candidate is reported against it."""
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


def _design_rows(theta: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values and time derivatives of the design columns ``sin(b t), cos(b t)``:
    two arrays ``(n, len(t), 2K)`` for frequencies ``theta (n, K)``."""
    arg = theta[:, None, :] * t[None, :, None]
    s, c = np.sin(arg), np.cos(arg)
    b = theta[:, None, :]
    A = np.stack([s, c], -1).reshape(theta.shape[0], t.size, -1)
    D = np.stack([b * c, -b * s], -1).reshape(theta.shape[0], t.size, -1)
    return A, D


def _curves(theta: np.ndarray, beta: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``x(t)`` of the curves ``(theta (n, K), beta (n, 2K))``: shape ``(n, len(t))``."""
    arg = theta[:, None, :] * t[None, :, None]
    return (np.einsum("nmk,nk->nm", np.sin(arg), beta[:, 0::2])
            + np.einsum("nmk,nk->nm", np.cos(arg), beta[:, 1::2]))


def _exact_beta(theta: np.ndarray, target: dict) -> np.ndarray:
    """The linear coefficients (n, 2K) whose curve meets the six phase equations exactly
    (NaN rows where the equations are singular for that ``theta``)."""
    te = np.array([0.0, target["backswing_frames"], target["impact_frame"], target["putt_frames"]])
    A, D = _design_rows(theta, te)
    M = np.stack([A[:, 0], A[:, 1], D[:, 1], A[:, 2], A[:, 3], D[:, 3]], 1)
    rhs = np.array([0.0, target["neg_amplitude"], 0.0, 0.0, target["pos_amplitude"], 0.0])
    beta = np.full((theta.shape[0], M.shape[-1]), np.nan)
    with np.errstate(all="ignore"):
        scale = np.abs(M).max(axis=(1, 2))
        ok = np.abs(np.linalg.det(M / scale[:, None, None])) > 1e-12
    if ok.any():
        beta[ok] = np.linalg.solve(M[ok], np.broadcast_to(rhs, (int(ok.sum()), rhs.size))[..., None])[..., 0]
    return beta


def stroke_shape(theta: np.ndarray, beta: np.ndarray, target: dict, step: float = _SHAPE_STEP) -> dict:
    """Shape measures of curves ``(theta, beta)`` solved for ``target``'s phases.

    Returns a dict of arrays (one value per row): ``forward_press`` (cm, see
    :func:`forward_press`), ``forward_reversal`` (cm: the largest backward movement from
    the top of the backswing to the finish), ``amplitude`` (the largest ``a_k``),
    ``total_amplitude``, ``misfit`` (RMS cm against a smooth template with the same
    phases), ``sharpness`` (the smaller of the curvatures ``|x''|`` at the top and at the
    finish, each relative to the template's there: a flat top or finish, whose frame the
    data barely determine, scores near 0) and ``stroke`` (bool: the top is the lowest point of the window ``[0, putt +
    15]``, the curve stays below 0 from the top to impact, above 0 from impact to the
    finish and at or below the finish after it -- the phases of :mod:`puttstat.phases`
    are then the target's).

    Parameters
    ----------
    theta : ndarray, shape (n, K)
        Frequencies of ``n`` candidate curves.
    beta : ndarray, shape (n, 2K)
        Their linear coefficients.
    target : dict
        The phases they were solved for.
    step : float
        Grid step, frames.

    Returns
    -------
    dict of str to ndarray
        The measures above, one value per candidate.
    """
    B, N = target["backswing_frames"], target["neg_amplitude"]
    I, E, P = target["impact_frame"], target["putt_frames"], target["pos_amplitude"]
    t = np.append(np.arange(0.0, E + _TAIL, step), E + _TAIL)
    X = _curves(theta, beta, t)
    amps = np.hypot(beta[:, 0::2], beta[:, 1::2])
    back = X[:, t <= B]
    fwd = X[:, (t >= B) & (t <= E)]
    tol = 1e-6 * max(1.0, P - N)
    stroke = ((X.min(axis=1) >= N - tol)
              & np.all(X[:, (t > B + 0.5) & (t < I - 0.5)] < 0, axis=1)
              & np.all(X[:, (t > I + 0.5) & (t <= E)] > 0, axis=1)
              & np.all(X[:, t > E] <= P + tol, axis=1))
    te = np.array([B, E])
    arg = theta[:, None, :] * te[None, :, None]
    b2 = theta[:, None, :] ** 2
    curv = -(np.einsum("nmk,nk->nm", b2 * np.sin(arg), beta[:, 0::2])
             + np.einsum("nmk,nk->nm", b2 * np.cos(arg), beta[:, 1::2]))
    ref = np.array([-N * (np.pi / B) ** 2 / 2, P * (np.pi / (2 * (E - I))) ** 2])
    return {
        "forward_press": np.max(back - np.minimum.accumulate(back, axis=1), axis=1),
        "sharpness": np.min(curv * np.array([1.0, -1.0]) / ref, axis=1),
        "forward_reversal": np.max(np.maximum.accumulate(fwd, axis=1) - fwd, axis=1),
        "amplitude": amps.max(axis=1), "total_amplitude": amps.sum(axis=1),
        "misfit": np.sqrt(np.mean((X - _template(target, t)) ** 2, axis=1)),
        "stroke": stroke,
    }


def _frequency_grid(n: int = _GRID) -> np.ndarray:
    """Frequency vectors over the paper's box, ``b2 < b3`` (components 2, 3 exchangeable)."""
    tb = model.theta_bounds(3)
    b1 = np.linspace(tb[0, 1] / (2 * n), tb[0, 1], n)
    b = np.linspace(tb[1, 1] / (2 * n), tb[1, 1], n)
    G = np.stack(np.meshgrid(b1, b, b, indexing="ij"), -1).reshape(-1, 3)
    return G[G[:, 1] < G[:, 2]]


def _with_downswing(row: dict, factor: float) -> dict:
    B, D, F = row["backswing_frames"], row["downswing_frames"] * factor, row["follow_through_frames"]
    return {"backswing_frames": B, "neg_amplitude": row["neg_amplitude"], "downswing_frames": D,
            "impact_frame": B + D, "follow_through_frames": F,
            "pos_amplitude": row["pos_amplitude"], "putt_frames": B + D + F}


def _best_player_curve(target: dict, grid: np.ndarray, chunk: int = 2000):
    """The realistic curve with the smallest total amplitude for ``target``, or None."""
    best = None
    for s in range(0, grid.shape[0], chunk):
        theta = grid[s:s + chunk]
        beta = _exact_beta(theta, target)
        fin = np.all(np.isfinite(beta), axis=1)
        theta, beta = theta[fin], beta[fin]
        if theta.shape[0] == 0:
            continue
        sh = stroke_shape(theta, beta, target)
        good = (sh["stroke"] & (sh["forward_press"] <= PLAYER_FORWARD_PRESS)
                & (sh["forward_reversal"] <= PLAYER_FORWARD_PRESS) & (sh["amplitude"] <= PLAYER_AMPLITUDE)
                & (sh["sharpness"] >= PLAYER_SHARPNESS))
        if not good.any():
            continue
        i = int(np.argmin(np.where(good, sh["total_amplitude"], np.inf)))
        if best is None or sh["total_amplitude"][i] < best[0]:
            best = (float(sh["total_amplitude"][i]), theta[i], beta[i])
    if best is None:
        return None
    return model.from_linear(best[1], best[2])


def solve_player_params(row: dict, *, grid: int = _GRID,
                        downswing_steps=_DOWNSWING_STEPS) -> tuple[np.ndarray, dict]:
    """A realistic canonical 3-sinusoid vector whose phases are one Table 2 ``row``'s.

    Deterministic (a grid search; see the module docstring for the method and the rules).

    Parameters
    ----------
    row : dict
        A row of :func:`table2`.
    grid : int
        Frequency grid points per axis.
    downswing_steps : sequence of float
        Relative downswing lengthenings tried in turn (default 0 to 30 % in 1 % steps).

    Returns
    -------
    params : ndarray (9,)
        Canonical parameters inside the paper's bounds.
    target : dict
        The phases solved for: the row's, with the downswing lengthened where the row
        allows no realistic stroke (``downswing_factor`` says by how much).

    Examples
    --------
    >>> x, target = solve_player_params(table2()[1], grid=16)
    >>> target["downswing_factor"], bool(x[0::3].max() <= PLAYER_AMPLITUDE)
    (1.0, True)
    """
    G = _frequency_grid(grid)
    for step in downswing_steps:
        target = _with_downswing(row, 1.0 + step)
        x = _best_player_curve(target, G)
        if x is not None:
            target["downswing_factor"] = 1.0 + step
            return x, target
    raise RuntimeError(f"player {row['player']}: no realistic stroke with the downswing "
                       f"lengthened by up to {max(downswing_steps):.0%}")


def _write_params(path=None) -> dict:
    """Solve the six players and write ``synth_players.json`` (``path``: default the
    package's data file; a developer's tool, run by ``python -m puttstat.synth.players``)."""
    out = {"solver_version": SOLVER_VERSION,
           "source": "puttstat.synth.players.solve_player_params on puttstat/data/table2.csv "
                     "(the golf paper, Sect. 6.2, Table 2)",
           "names": model.param_names(3), "players": {}, "targets": {}}
    for row in table2():
        x, target = solve_player_params(row)
        out["players"][row["player"]] = [float(v) for v in x]
        out["targets"][row["player"]] = {k: float(v) for k, v in target.items()}
    if path is None:
        path = resources.files(DATA_PACKAGE).joinpath(PARAMS_FILE)
    write_json_atomic(path, out)
    return out


@lru_cache(maxsize=1)
def _stored() -> dict:
    data = json.loads(_data_text(PARAMS_FILE))
    if data.get("solver_version") != SOLVER_VERSION:
        raise RuntimeError(f"{DATA_PACKAGE}/{PARAMS_FILE} was written by solver version "
                           f"{data.get('solver_version')}, this is {SOLVER_VERSION}: run "
                           f"python -m puttstat.synth.players to re-solve the players")
    return data


@lru_cache(maxsize=1)
def players() -> tuple[Player, ...]:
    """The six Table 2 players (P1..P6) with their solved parameter vectors."""
    stored = _stored()
    return tuple(Player(name=row["player"], table2=row,
                        params=np.asarray(stored["players"][row["player"]], dtype=float),
                        target=dict(stored["targets"][row["player"]]))
                 for row in table2())


def player(name: str | Player) -> Player:
    """Look a player up by name (``"P1"``..``"P6"``).

    Parameters
    ----------
    name : str or Player
        The player's name (a Player is returned as it is).

    Returns
    -------
    Player

    Raises
    ------
    UserInputError
        An unknown name.
    """
    if isinstance(name, Player):
        return name
    for p in players():
        if p.name == name:
            return p
    raise UserInputError(f"player: unknown player {name!r}; known: "
                         f"{', '.join(p.name for p in players())}")


def player_params(name: str | Player) -> np.ndarray:
    """The player's canonical 3-sinusoid vector (a copy).

    Parameters
    ----------
    name : str or Player
        The player.

    Returns
    -------
    ndarray, shape (9,)
    """
    return player(name).params.copy()


def player_targets(name: str | Player) -> dict:
    """The phases the player's curve was solved for (Table 2's, see the module docstring).

    Parameters
    ----------
    name : str or Player
        The player.

    Returns
    -------
    dict of str to float

    Examples
    --------
    >>> round(player_targets("P3")["downswing_frames"], 1), player_targets("P2")["downswing_frames"]
    (32.5, 51.0)
    """
    return dict(player(name).target)


# --------------------------------------------------------------------------- trials
def _trial_row(row: dict, z: np.ndarray, variation: float) -> dict:
    f = np.exp(variation * z)
    B, D, F = row["backswing_frames"] * f[0], row["downswing_frames"] * f[1], row["follow_through_frames"] * f[2]
    return {"backswing_frames": B, "neg_amplitude": row["neg_amplitude"] * f[3],
            "downswing_frames": D, "impact_frame": B + D, "follow_through_frames": F,
            "pos_amplitude": row["pos_amplitude"] * f[4], "putt_frames": B + D + F}


def _trial_candidates(base: np.ndarray, row: dict, target: dict, factors: np.ndarray) -> np.ndarray:
    """Frequency vectors near the player's, scaled to the trial's putt duration."""
    tb = model.theta_bounds(3)
    theta0 = base[1::3] * row["putt_frames"] / target["putt_frames"]
    F = np.stack(np.meshgrid(factors, factors, factors, indexing="ij"), -1).reshape(-1, 3)
    return np.clip(theta0 * F, tb[:, 0] + 1e-6, tb[:, 1])


def _best_trial_candidate(base: np.ndarray, row: dict, target: dict, factors: np.ndarray):
    """The candidate nearest the player's frequencies among those moving back
    monotonically (else the smallest forward press): ``(params, forward press)``."""
    theta = _trial_candidates(base, row, target, factors)
    beta = _exact_beta(theta, target)
    fin = np.all(np.isfinite(beta), axis=1)
    theta, beta = theta[fin], beta[fin]
    if theta.shape[0] == 0:
        return None, math.inf
    sh = stroke_shape(theta, beta, target)
    usable = sh["stroke"] & (sh["amplitude"] <= model.A_MAX)
    if not usable.any():
        return None, math.inf
    theta0 = base[1::3] * row["putt_frames"] / target["putt_frames"]
    distance = np.sum(np.log(theta / theta0) ** 2, axis=1)
    excess = np.maximum(sh["forward_press"] - _TRIAL_MONOTONE, 0.0)
    i = int(np.argmin(np.where(usable, 1e3 * excess + distance, np.inf)))
    return model.from_linear(theta[i], beta[i]), float(sh["forward_press"][i])


def _solve_trial(base: np.ndarray, row: dict, target: dict) -> tuple[np.ndarray | None, float]:
    """The trial's curve (exact target phases) and its forward press on the shape grid."""
    best = (None, math.inf)
    for factors in _TRIAL_FACTORS:
        x, fp = _best_trial_candidate(base, row, target, factors)
        if fp < best[1]:
            best = (x, fp)
        if best[1] <= _TRIAL_MONOTONE:
            break
    return best


def _trial_ok(x: np.ndarray, target: dict, tail_frames: int) -> bool:
    """One well-formed stroke on :func:`stroke_window`'s window (the one :func:`synth_stroke`
    uses), forward press at most :data:`MAX_FORWARD_PRESS`, phases within
    :data:`PHASE_TOLERANCE` of the target."""
    t_max = stroke_window(x, tail_frames=tail_frames)
    if t_max is None:
        return False
    ph = phases_batch(x, DEFAULT_FPS, t_max)
    if forward_press(x, float(ph["backswing_frames"][0])) > MAX_FORWARD_PRESS:
        return False
    return all(abs(float(ph[k][0]) - target[k]) <= PHASE_TOLERANCE * abs(target[k]) for k in _TARGET_KEYS)


def sample_player_params(name: str | Player, rng=None, variation: float = 0.10, *,
                         max_tries: int = 50, tail_frames: int = _TAIL, correlation=None) -> np.ndarray:
    """One trial of a player (see "Trial-to-trial variation" in the module docstring).

    Parameters
    ----------
    name : str or Player
    rng : int or Generator, optional
    variation : float
        Relative trial-to-trial variation of each phase (lognormal sd).
    max_tries : int
        Draws before giving up.
    tail_frames : int
        The stroke window's tail (as in :func:`synth_stroke`) on which the trial is checked.
    correlation : array (5, 5), optional
        Correlation of the five factors' logs (backswing, negative amplitude, downswing,
        follow-through, positive amplitude); default independent.

    Returns
    -------
    ndarray (9,)
        Canonical parameters whose phases are the player's target phases times
        lognormal factors ``exp(variation * z)`` (``z`` standard normal, correlated by ``correlation``).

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
    root = None if correlation is None else np.linalg.cholesky(np.asarray(correlation, dtype=float))
    for _ in range(max_tries):
        z = rng.standard_normal(5)
        if root is not None:
            z = root @ z
        if variation == 0:
            return p.params.copy()
        target = _trial_row(p.target, z, variation)
        x, _ = _solve_trial(p.params, p.target, target)
        if x is not None and _trial_ok(x, target, tail_frames):
            return x
    raise RuntimeError(f"player {p.name}: no well-formed stroke in {max_tries} draws "
                       f"at variation {variation}")


def stroke_window(params, tail_frames: int = _TAIL, limit: float = 400.0) -> float | None:
    """End frame of the cloud of a synthetic stroke, or None when the curve is no stroke.

    Follows the first stroke of the curve: the first frame below -0.5 cm (the backswing
    has started), the first upward zero crossing after it (impact), the first local
    maximum after that (finish); the window ends ``tail_frames`` after the finish. The
    curve is a stroke when :func:`puttstat.phases.phases_batch` on ``[0, t_max]`` then
    finds that same impact and finish (status 0).

    Parameters
    ----------
    params : array_like, shape (3K,)
        Canonical parameters.
    tail_frames : int
        Frames kept after the finish.
    limit : float
        Frames searched for the stroke.

    Returns
    -------
    float or None

    Examples
    --------
    >>> stroke_window(player_params("P1"))
    207.0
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
    ph = phases_batch(x, DEFAULT_FPS, t_max)
    if int(ph["status"][0]) != 0 or abs(float(ph["t_finish"][0]) - t_fin) > 1.0 \
            or abs(float(ph["t_impact"][0]) - grid[jc]) > 1.0:
        return None
    return t_max


@dataclass
class SynthCloud:
    """A synthetic cloud with the :class:`puttstat.cloud.Cloud` attributes used by fits.

    Attributes
    ----------
    frame : ndarray
        Frame numbers of the detected points (0 = address).
    x_cm : ndarray
        Positions in cm.
    fps : float
        Frame rate.
    name : str
        Label for messages.
    path, source_frame : None
        As a :class:`puttstat.cloud.Cloud` read from no file.
    """

    frame: np.ndarray
    x_cm: np.ndarray
    fps: float = DEFAULT_FPS
    name: str = ""
    path: None = None
    source_frame: None = None

    def __len__(self) -> int:
        return int(self.frame.size)


def _as_cloud(frame, x_cm, fps, name):
    try:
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
                 clustered_gap_near_impact: bool = True, fps: float = DEFAULT_FPS, *,
                 tail_frames: int = _TAIL, name: str = ""):
    """A noisy, gappy cloud of the curve ``params`` and its truth.

    ``params`` are per frame at the paper's 210 fps (the players' Table 2 frames). With
    another ``fps`` the cloud records the same physical stroke with that camera: the
    frequencies are scaled by ``210 / fps`` (:func:`puttstat.model.rescale_frame_rate`),
    the window by ``fps / 210``, and ``truth["params"]`` are the scaled ones.

    Parameters
    ----------
    params : array_like, shape (3K,)
        The true curve, per frame at 210 fps.
    rng : int or Generator, optional
        Noise, gaps and their sizes.
    noise_sigma : float or (float, float)
        Noise sd in cm, or a range it is drawn from uniformly.
    gap_fraction : float or (float, float)
        Share of missing frames, or a range it is drawn from.
    clustered_gap_near_impact : bool
        Put one run of the missing frames near impact (where a fast putter blurs).
    fps : float
        The camera's frame rate.
    tail_frames : int
        Frames kept after the finish.
    name : str
        The cloud's name.

    Returns
    -------
    cloud : puttstat.cloud.Cloud
        Detected frames only (missing ones removed), frame 0 = address.
    truth : dict
        ``params`` (canonical), ``components``, ``phases`` (dict, :data:`PHASE_NAMES`),
        ``sigma``, ``gap_fraction`` (realised), ``missing`` (frame numbers),
        ``t_max``, ``fps``, ``forward_press`` (cm, :func:`forward_press`; at most
        :data:`MAX_FORWARD_PRESS` for every player and trial of this module).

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
        "forward_press": forward_press(x, float(phases["backswing_frames"][0])),
    }
    return cloud, truth


if __name__ == "__main__":  # pragma: no cover - the developer's re-solve of the stored players
    for name, x in _write_params()["players"].items():
        print(name, " ".join(f"{v:.6g}" for v in x))
