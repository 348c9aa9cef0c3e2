"""Synthetic player studies with known truth (golf paper, Sect. 6.2: 6 players x 30 trials).

The six players are :mod:`puttstat.synth.players`' Table 2 players; each trial draws its
parameters with the given trial-to-trial ``variation`` and is rendered as a cloud (noise,
gaps) by :func:`puttstat.synth.players.synth_stroke`. :func:`write_synth_study` writes a
study folder that ``puttstat study`` reads::

    FOLDER/P1/trial01.csv ... FOLDER/P6/trial30.csv    clouds (frame, x_cm)
    FOLDER/truth.csv                                   true parameters and phases per trial

The true parameters sit *beside* the player folders (``truth.csv``), which the study
ignores. :func:`seventh_player_params` is a player unlike the six (for the unknown-player
test): a slow, wide, symmetric stroke -- backswing, downswing and follow-through of
about 95 frames each and 26 cm either side, outside every Table 2 player's range
(backswing 46-82, downswing 28-71, follow-through 33-79 frames).

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp()) / "study"
>>> _ = write_synth_study(d, n_trials=3, seed=1)
>>> sorted(p.name for p in d.iterdir())
['P1', 'P2', 'P3', 'P4', 'P5', 'P6', 'truth.csv']
"""
from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.io import atomic_path
from swarmfit.rng import make_rng, spawn_seeds

from ..cloud import write_cloud
from ..model import canonical, param_names
from ..phases import PHASE_NAMES
from .players import players as table2_players
from .players import sample_player_params, synth_stroke

__all__ = [
    "SEVENTH",
    "player_names",
    "seventh_player_params",
    "write_synth_study",
    "synth_test_strokes",
]

#: name of the player unlike the six
SEVENTH = "P7"
#: the seventh player's typical parameters (K = 3, canonical): one slow carrier
#: (half period ~190 frames) plus two small harmonics
_SEVENTH_BASE = np.array([[26.0, 0.0165, -math.pi + 0.05], [1.2, 0.035, 0.4], [0.6, 0.045, -1.2]])


def player_names() -> list[str]:
    """The six Table 2 players' names (``P1`` .. ``P6``).

    Returns
    -------
    list of str
    """
    return [p.name for p in table2_players()]


def seventh_player_params(rng, variation: float = 0.10) -> np.ndarray:
    """One trial of the seventh player (flat ``(9,)`` canonical parameters).

    Amplitudes and frequencies vary multiplicatively by ``variation`` (sd), phases by
    ``variation`` radians.

    Parameters
    ----------
    rng : int or Generator
        The trial's randomness.
    variation : float
        Relative trial-to-trial variation.

    Returns
    -------
    ndarray, shape (9,)
    """
    _, rng = make_rng(rng)
    p = _SEVENTH_BASE.copy()
    p[:, 0] *= 1 + variation * rng.standard_normal(3)
    p[:, 1] *= 1 + variation * rng.standard_normal(3)
    p[:, 2] += variation * rng.standard_normal(3)
    p[0, 1] = min(p[0, 1], 0.03)
    return canonical(p.reshape(-1))


def _trial_params(name: str, rng, variation: float) -> np.ndarray:
    if name == SEVENTH:
        return seventh_player_params(rng, variation)

    if name not in player_names():
        raise UserInputError(f"player: unknown synthetic player {name!r} (known: {', '.join(player_names())}, "
                             f"{SEVENTH})")
    return np.asarray(sample_player_params(name, rng, variation), dtype=float).reshape(-1)


def _draw_trial(name: str, seed: int, variation: float, max_tries: int = 50):
    """Parameters and a rendered stroke for one trial; a draw that the stroke renderer
    refuses (no well-formed stroke on its window) is redrawn from the same seeded stream."""
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        params = _trial_params(name, rng, variation)
        try:
            cloud, truth = synth_stroke(params, rng)
        except UserInputError:
            continue
        return params, cloud, truth
    raise RuntimeError(f"player {name}: no well-formed stroke in {max_tries} draws at variation {variation}")


def _write_trial(path: Path, cloud) -> None:
    write_cloud(path, cloud.frame, x_cm=cloud.x_cm, fps=cloud.fps)


def _truth_row(player: str, trial: str, path: Path, params: np.ndarray, truth: dict) -> dict:
    row = {"player": player, "trial": trial, "file": str(path)}
    row.update(dict(zip(param_names(len(params) // 3), params.tolist())))
    ph = truth.get("phases") if isinstance(truth.get("phases"), dict) else truth
    for name in PHASE_NAMES:
        if name in ph:
            row[name] = float(ph[name])
    for key in ("sigma", "noise_sigma", "gap_fraction"):
        if key in truth and np.isscalar(truth[key]):
            row[key] = float(truth[key])
    return row


def _write_truth(path: Path, rows: list[dict]) -> None:
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)


def _check(variation: float, n: int, label: str) -> None:
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise UserInputError(f"{label}: expected a positive integer, got {n!r}")
    if not (0 <= variation < 1):
        raise UserInputError(f"variation: expected a fraction in [0, 1), got {variation!r}")


def write_synth_study(folder: str | os.PathLike, *, n_trials: int = 30, variation: float = 0.10, seed=0,
                      players: Sequence[str] | None = None) -> Path:
    """Write a synthetic study folder (see the module docstring); returns the folder.

    Parameters
    ----------
    folder : path
        Created (with parents); existing trial files of the same names are replaced.
    n_trials : int
        Trials per player (the paper: 30).
    variation : float
        Trial-to-trial variation of the players' parameters (0.10, 0.15, ...).
    seed : int
        Every trial has its own seed from ``spawn_seeds(seed, n_players * n_trials)``.
    players : list of str, optional
        Default the six Table 2 players; may include :data:`SEVENTH`.

    Returns
    -------
    Path
        ``folder``.
    """
    _check(variation, n_trials, "n_trials")
    names = list(players) if players is not None else player_names()
    seed_int, _ = make_rng(seed)
    seeds = spawn_seeds(seed_int, len(names) * n_trials)
    folder = Path(folder)
    rows = []
    for i, name in enumerate(names):
        sub = folder / name
        sub.mkdir(parents=True, exist_ok=True)
        for j in range(n_trials):
            params, cloud, truth = _draw_trial(name, seeds[i * n_trials + j], variation)
            trial = f"trial{j + 1:02d}"
            path = sub / f"{trial}.csv"
            _write_trial(path, cloud)
            rows.append(_truth_row(name, trial, path, params, truth))
    _write_truth(folder / "truth.csv", rows)
    return folder


def synth_test_strokes(folder: str | os.PathLike, *, players: Sequence[str] | None = None, n_per_player: int = 10,
                       variation: float = 0.10, seed=1) -> list[tuple[Path, str]]:
    """Fresh strokes (cloud CSVs in ``folder``) from the given players, e.g. for testing a
    trained model; ``[(path, player), ...]``. Use a seed other than the study's.

    Parameters
    ----------
    folder : str or os.PathLike
        Created if needed.
    players : sequence of str, optional
        Default the six Table 2 players; may include :data:`SEVENTH`.
    n_per_player : int
        Strokes per player.
    variation : float
        Trial-to-trial variation of the players' parameters.
    seed : int
        Every stroke has its own seed from ``spawn_seeds(seed, n)``.

    Returns
    -------
    list of (Path, str)
        Each file, named ``<player>_test<NNN>.csv``, with its true player.
    """
    _check(variation, n_per_player, "n_per_player")
    names = list(players) if players is not None else player_names()
    seed_int, _ = make_rng(seed)
    seeds = spawn_seeds(seed_int, len(names) * n_per_player)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for i, name in enumerate(names):
        for j in range(n_per_player):
            params, cloud, _ = _draw_trial(name, seeds[i * n_per_player + j], variation)
            path = folder / f"{name}_test{j + 1:03d}.csv"
            _write_trial(path, cloud)
            out.append((path, name))
    return out
