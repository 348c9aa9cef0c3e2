"""Player populations apart from the paper's six (issue 22, item 3): players drawn inside Table
2's ranges, each with its own trial-to-trial variation (8-20 %) and correlated phases.

A population's players (:func:`draw_population`) are drawn from one distribution, and so are its
unseen players (the ones a study never trains on): each of the five free Table 2 phases
(backswing, negative amplitude, downswing, follow-through, positive amplitude) uniform between
the smallest and the largest of the paper's six players (:func:`table2_ranges`), solved into a
realistic 3-sinusoid curve (:func:`puttstat.synth.players.solve_player_params`, a row that allows
none is drawn again). Each player's trials vary lognormally by the player's own ``variation``
(uniform in :data:`VARIATION_RANGE`) with correlated factors (:func:`random_correlation`: a
player whose backswing runs long may run long on the downswing too), unlike the project's study
generator, whose players share one variation with independent factors.

Examples
--------
>>> lo, hi = table2_ranges()["backswing_frames"]
>>> lo, hi
(46.0, 82.0)
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.rng import child_seeds

from ..cloud import write_cloud
from .players import Player, sample_player_params, solve_player_params, synth_stroke, table2

__all__ = ["FREE_PHASES", "VARIATION_RANGE", "PopulationPlayer", "table2_ranges", "random_correlation",
           "random_player", "draw_population", "write_strokes"]

#: the Table 2 phases a population's players are drawn in (the others are their sums)
FREE_PHASES = ("backswing_frames", "neg_amplitude", "downswing_frames", "follow_through_frames", "pos_amplitude")
#: each player's trial-to-trial variation is uniform in this range
VARIATION_RANGE = (0.08, 0.20)
#: the player solve's frequency grid (coarser than the paper players' 40: a second a player)
_GRID = 16


@dataclass(frozen=True)
class PopulationPlayer:
    """One drawn player: its curve, its variation and the correlation of its trial factors.

    Attributes
    ----------
    player : Player
    variation : float
    correlation : ndarray (5, 5)
    """

    player: Player
    variation: float
    correlation: np.ndarray


def table2_ranges() -> dict:
    """``(smallest, largest)`` of each of :data:`FREE_PHASES` over the paper's six players.

    Returns
    -------
    dict
    """
    rows = table2()
    return {k: (min(r[k] for r in rows), max(r[k] for r in rows)) for k in FREE_PHASES}


def random_correlation(rng, d: int = 5, rank: int = 2, strength: float = 0.8) -> np.ndarray:
    """A random correlation matrix ``normalise(W W^T + I)``, ``W`` of shape ``(d, rank)`` with
    entries ``N(0, strength^2)``.

    Parameters
    ----------
    rng : numpy.random.Generator
    d, rank : int
    strength : float

    Returns
    -------
    ndarray (d, d)

    Examples
    --------
    >>> R = random_correlation(np.random.default_rng(0))
    >>> bool(np.allclose(np.diag(R), 1.0)), bool(np.all(np.linalg.eigvalsh(R) > 0))
    (True, True)
    """
    W = strength * rng.standard_normal((d, rank))
    cov = W @ W.T + np.eye(d)
    sd = np.sqrt(np.diag(cov))
    return cov / np.outer(sd, sd)


def _random_row(rng, name: str) -> dict:
    row = {"player": name}
    row.update({k: float(rng.uniform(lo, hi)) for k, (lo, hi) in table2_ranges().items()})
    row["impact_frame"] = row["backswing_frames"] + row["downswing_frames"]
    row["putt_frames"] = row["impact_frame"] + row["follow_through_frames"]
    return row


def random_player(name: str, seed: int, *, max_tries: int = 30) -> PopulationPlayer:
    """One player drawn inside Table 2's ranges (see the module docstring).

    Parameters
    ----------
    name : str
    seed : int
    max_tries : int
        Rows drawn before giving up.

    Returns
    -------
    PopulationPlayer
    """
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        row = _random_row(rng, name)
        variation = float(rng.uniform(*VARIATION_RANGE))
        correlation = random_correlation(rng)
        try:
            params, target = solve_player_params(row, grid=_GRID, downswing_steps=(0.0,))
            player = Player(name, row, params, target)
            sample_player_params(player, rng, max(VARIATION_RANGE), correlation=correlation)
        except RuntimeError:   # no realistic curve for the row, or no well-formed trial: draw again
            continue
        return PopulationPlayer(player, variation, correlation)
    raise RuntimeError(f"player {name}: no realistic stroke in {max_tries} rows drawn inside Table 2's ranges")


def draw_population(seed: int, n_known: int, n_unseen: int) -> tuple[list, list]:
    """The known and the unseen players of one population.

    Parameters
    ----------
    seed : int
    n_known, n_unseen : int

    Returns
    -------
    known, unseen : list of PopulationPlayer
        Named ``Q1, Q2, ...`` and ``U1, U2, ...``.
    """
    known = [random_player(f"Q{i + 1}", s) for i, s in enumerate(child_seeds(seed, "known players", n_known))]
    unseen = [random_player(f"U{i + 1}", s) for i, s in enumerate(child_seeds(seed, "unseen players", n_unseen))]
    return known, unseen


def _draw_trial(pp: PopulationPlayer, seed: int, max_tries: int = 20):
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        params = sample_player_params(pp.player, rng, pp.variation, correlation=pp.correlation)
        try:
            return synth_stroke(params, rng)[0]
        except UserInputError:  # no well-formed stroke on its window: redrawn from the same stream
            continue
    raise RuntimeError(f"player {pp.player.name}: no well-formed stroke in {max_tries} draws")


def write_strokes(folder: str | os.PathLike, pp: PopulationPlayer, n: int, seed: int) -> list[tuple[Path, str]]:
    """``n`` rendered strokes of a player as cloud CSVs ``folder/<name>_<NNN>.csv``.

    Parameters
    ----------
    folder : path
        Created if needed.
    pp : PopulationPlayer
    n : int
    seed : int

    Returns
    -------
    list of (Path, str)
        Each file with its player.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for j, s in enumerate(child_seeds(seed, f"strokes of {pp.player.name}", n)):
        cloud = _draw_trial(pp, s)
        path = folder / f"{pp.player.name}_{j + 1:03d}.csv"
        write_cloud(path, cloud.frame, x_cm=cloud.x_cm, fps=cloud.fps)
        out.append((path, pp.player.name))
    return out
