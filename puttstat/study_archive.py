"""What a study keeps beside its tables for reports (``puttstat report``): the fitted
points and a thinned posterior of every trial (``trials.npz``) and the run's metadata
(``run.json``: versions, seeds, settings, date, machine, timings).

``trials.npz`` holds, per usable trial ``i`` (the order of ``fits.csv``), the arrays
``t{i}_frames`` and ``t{i}_x_cm`` (the points as fitted: after the direction and start
checks of :func:`puttstat.fit.prepare_cloud`) and, when the study sampled posteriors,
``t{i}_draws`` (up to :data:`REPORT_DRAWS` canonical parameter draws, evenly thinned,
float32) and ``t{i}_sigma`` (their noise draws); ``players`` and ``trials`` name the
rows. Nothing in it is needed to attribute strokes; it lets a report draw the fits and
their bands without refitting.

Examples
--------
>>> import tempfile, pathlib, types, numpy as np
>>> rows = [types.SimpleNamespace(player="P1", trial="t1", arrays={"frames": np.arange(3.0),
...                                                               "x_cm": np.zeros(3)})]
>>> path = pathlib.Path(tempfile.mkdtemp()) / "trials.npz"
>>> write_trial_arrays(path, rows)
>>> got = read_trial_arrays(path)
>>> got[0]["player"], got[0]["frames"].tolist(), got[0]["draws"]
('P1', [0.0, 1.0, 2.0], None)
"""
from __future__ import annotations

import datetime
import os
import platform
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from swarmfit.errors import UserInputError

__all__ = ["REPORT_DRAWS", "TRIALS_FILE", "RUN_FILE", "trial_arrays", "write_trial_arrays",
           "read_trial_arrays", "run_metadata", "check_trial_rows"]

#: posterior draws kept per trial for reports (bands, corner plots)
REPORT_DRAWS = 200
TRIALS_FILE = "trials.npz"
RUN_FILE = "run.json"


def trial_arrays(fit, post=None, n_draws: int = REPORT_DRAWS) -> dict[str, np.ndarray]:
    """The fitted points of ``fit`` and (``post``) up to ``n_draws`` evenly thinned draws.

    Parameters
    ----------
    fit : puttstat.fit.StrokeFit
    post : puttstat.posterior.StrokePosterior, optional
    n_draws : int

    Returns
    -------
    dict of str to ndarray
        ``frames``, ``x_cm`` and, with a posterior, ``draws`` and ``sigma``.
    """
    out = {"frames": np.asarray(fit.frames, dtype=float), "x_cm": np.asarray(fit.x_cm, dtype=float)}
    if post is not None:
        samples = np.asarray(post.samples)
        keep = np.unique(np.linspace(0, len(samples) - 1, min(n_draws, len(samples))).round().astype(int))
        out["draws"] = samples[keep].astype(np.float32)
        out["sigma"] = np.asarray(post.sigma_samples)[keep].astype(np.float32)
    return out


def write_trial_arrays(path: str | os.PathLike, rows: Sequence[Any]) -> None:
    """Write the ``arrays`` of every row (:func:`trial_arrays`) to one ``.npz`` file.

    Parameters
    ----------
    path : path
    rows : sequence
        Trial records with the attributes ``player``, ``trial`` and ``arrays``
        (:class:`puttstat.trials.TrialRecord`).

    Returns
    -------
    None
    """
    data: dict[str, Any] = {"players": np.array([str(r.player) for r in rows]),
                            "trials": np.array([str(r.trial) for r in rows])}
    for i, r in enumerate(rows):
        for key, arr in (r.arrays or {}).items():
            data[f"t{i}_{key}"] = arr
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **data)


def read_trial_arrays(path: str | os.PathLike) -> list[dict]:
    """The trials of a ``trials.npz``: ``player``, ``trial``, ``frames``, ``x_cm``,
    ``draws`` and ``sigma`` (None without a posterior).

    Parameters
    ----------
    path : path

    Returns
    -------
    list of dict

    Raises
    ------
    UserInputError
        When the file cannot be read or lacks a trial's points.
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            files = dict(z.items())
    except (OSError, ValueError, EOFError) as exc:
        raise UserInputError(f"{path}: unreadable trial arrays ({type(exc).__name__}: {exc})") from None
    if "players" not in files or "trials" not in files:
        raise UserInputError(f"{path}: not a study's trial arrays (no 'players'/'trials')")
    out = []
    for i, (p, t) in enumerate(zip(files["players"], files["trials"])):
        if f"t{i}_frames" not in files or f"t{i}_x_cm" not in files:
            raise UserInputError(f"{path}: trial {p}/{t} has no points")
        out.append({"player": str(p), "trial": str(t), "frames": files[f"t{i}_frames"],
                    "x_cm": files[f"t{i}_x_cm"], "draws": files.get(f"t{i}_draws"),
                    "sigma": files.get(f"t{i}_sigma")})
    return out


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("swarmfit", "numpy", "scipy", "emcee", "scikit-learn", "pandas"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def run_metadata(settings: dict, timings: dict | None = None) -> dict:
    """The run's metadata: package versions, settings (seeds included), date, machine.

    Parameters
    ----------
    settings : dict
        The study's options (``seed``, ``method``, ...), JSON-ready.
    timings : dict, optional

    Returns
    -------
    dict

    Examples
    --------
    >>> m = run_metadata({"seed": 3})
    >>> m["settings"]["seed"], "puttstat" in m["versions"], "cpus" in m["machine"]
    (3, True, True)
    """
    from . import __version__

    return {
        "versions": {"puttstat": __version__, **_versions()},
        "settings": dict(settings),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "processor": platform.machine(),
                    "cpus": os.cpu_count(), "host": platform.node()},
        "command": " ".join(Path(sys.argv[0]).name.split() + sys.argv[1:]),
        "timings": dict(timings or {}),
    }


def check_trial_rows(arrays: list[dict], players: Sequence[str], trials: Sequence[str], path) -> None:
    """Raise a one-line error when ``arrays`` do not match the ``fits.csv`` rows.

    Parameters
    ----------
    arrays : list of dict
        From :func:`read_trial_arrays`.
    players, trials : sequence of str
        The ``player`` and ``trial`` columns of ``fits.csv``.
    path : path
        For the message.

    Returns
    -------
    None
    """
    got = [(a["player"], a["trial"]) for a in arrays]
    want = [(str(p), str(t)) for p, t in zip(players, trials)]
    if got != want:
        raise UserInputError(f"{path}: its {len(got)} trials do not match the {len(want)} rows of fits.csv")
