"""Checks of a command's inputs before any work (issue 24: degenerate data is named, never
answered): the same file given twice (:func:`swarmfit.inputs.check_distinct_files`), a study's trials that
are one (:func:`check_no_duplicate_trials`: a link to another trial, byte-identical copies),
a study's dangling links (:func:`dangling_links`: listed in ``excluded``, the study goes on)
and a player whose trials are fewer distinct strokes than it needs
(:func:`check_distinct_strokes`, after the fits and before any training).

Examples
--------
>>> check_distinct_strokes.__name__
'check_distinct_strokes'
"""
from __future__ import annotations

import errno
import hashlib
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files

from .trials import CLOUD_SUFFIXES, VIDEO_SUFFIXES, TrialRecord, _natural_key

__all__ = ["DISTINCT_TOL", "check_unknown_apart", "check_no_duplicate_trials",
           "dangling_links", "check_distinct_strokes", "study_frame_rate"]

#: two trials whose features all differ by at most this, in units of each feature's standard
#: deviation over the study's usable trials, are one stroke (:func:`check_distinct_strokes`):
#: refits of the same data with other seeds agree to ~5e-4 of it (the optimiser's and the phase
#: search's tolerances), two real strokes of one player differ by tenths in some feature
DISTINCT_TOL = 1e-2


def _is_dangling(path: Path) -> bool:
    return path.is_symlink() and not path.exists()


def _dangling_record(player: str, link: Path, what: str = "") -> TrialRecord:
    target = os.readlink(link)
    try:
        os.stat(link)
        why = f"dangling link to {target}"
    except OSError as exc:
        why = f"link loop (to {target})" if exc.errno == errno.ELOOP else f"dangling link to {target}"
    return TrialRecord(player, "" if what else link.stem, str(link), error=f"{what}{why}")


#: names in a study folder that are files beside the player folders (ignored), not player folders
_FILE_SUFFIXES = CLOUD_SUFFIXES + VIDEO_SUFFIXES + (".json", ".txt", ".md", ".npz", ".pdf", ".html")


def dangling_links(data_dir: str | os.PathLike, exclude: Sequence[str | os.PathLike] = (), *,
                   unknown: bool = False) -> list[TrialRecord]:
    """The symbolic links of a study folder whose target is gone, as excluded trials (``ok``
    False, ``error`` "dangling link to TARGET"): a trial's link in a player's folder, and a
    player folder's link in the study folder (a name without a file's suffix; its record has
    an empty ``trial``). :func:`discover_study` does not see them (they are neither files
    nor folders); the study lists them in ``excluded`` and goes on.

    Parameters
    ----------
    data_dir : path
        The study folder (or, with ``unknown``, the ``--unknown`` folder).
    exclude : sequence of path
        Sub-folders left out, as in :func:`discover_study`.
    unknown : bool
        ``data_dir`` is an ``--unknown`` folder: its own trial links count too, labelled with
        its name (as :func:`discover_unknown` labels its strokes).

    Returns
    -------
    list of TrialRecord
        In natural name order.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> (d / "P1").mkdir(); (d / "P1" / "t1.csv").symlink_to(d / "gone.csv")
    >>> [(r.player, r.trial, r.error.startswith("dangling link to")) for r in dangling_links(d)]
    [('P1', 't1', True)]
    """
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        return []
    left_out = {os.path.realpath(p) for p in exclude}
    found: list[TrialRecord] = []
    subs = sorted(data_dir.iterdir(), key=lambda p: _natural_key(p.name))
    if unknown:
        found += [_dangling_record(data_dir.name, f) for f in subs if _is_trial_name(f) and _is_dangling(f)]
    for sub in subs:
        if sub.name.startswith(".") or os.path.realpath(sub) in left_out:  # realpath: a link loop does not raise
            continue
        if _is_dangling(sub) and sub.suffix.lower() not in _FILE_SUFFIXES:
            found.append(_dangling_record(sub.name, sub, "player folder: "))
        elif sub.is_dir():
            found += [_dangling_record(sub.name, f) for f in sorted(sub.iterdir(), key=lambda p: _natural_key(p.name))
                      if _is_trial_name(f) and _is_dangling(f)]
    return found


def _is_trial_name(path: Path) -> bool:
    return not path.name.startswith(".") and path.suffix.lower() in CLOUD_SUFFIXES + VIDEO_SUFFIXES


def check_unknown_apart(data_dir: str | os.PathLike, unknown: str | os.PathLike) -> None:
    """Refuse an ``--unknown`` folder that is the study folder or holds it: its strokes would
    be the known players' own (a sub-folder of the study folder is fine: the study leaves it out).

    Parameters
    ----------
    data_dir : path
        The study folder.
    unknown : path
        The folder of unknown players' strokes.

    Raises
    ------
    UserInputError
        Naming both folders.

    Examples
    --------
    >>> check_unknown_apart("study", "study/P7")
    >>> check_unknown_apart("study", ".")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: unknown .: holds the study folder study (its strokes would be known and unknown)
    """
    data, strangers = Path(os.path.realpath(data_dir)), Path(os.path.realpath(unknown))
    if data == strangers or strangers in data.parents:
        what = "is the study folder" if data == strangers else f"holds the study folder {data_dir}"
        raise UserInputError(f"unknown {unknown}: {what} (its strokes would be known and unknown)")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_no_duplicate_trials(paths: Sequence[str | os.PathLike], what: str = "trial") -> None:
    """Refuse two trials that are one: the same file (a link, another name) or byte-identical
    copies. A copied trial is almost surely a copying mistake (the trial it replaced is lost,
    or one stroke is counted twice): it would understate a player's spread, or give two players
    the same stroke, so the study refuses it, naming both files, before any fit.

    Parameters
    ----------
    paths : sequence of path
        Every trial of the study (and of ``--unknown``), in order.
    what : str
        What they are, for the message.

    Raises
    ------
    UserInputError
        ``B: the same trial as A (...)``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "t1.csv").write_text("frame,x_cm\\n0,0\\n"); _ = (d / "t2.csv").write_text("frame,x_cm\\n0,1\\n")
    >>> check_no_duplicate_trials([d / "t1.csv", d / "t2.csv"])
    """
    check_distinct_files(paths, f"{what}s")
    by_size: dict[int, list[Path]] = {}
    for p in map(Path, paths):
        try:
            by_size.setdefault(p.stat().st_size, []).append(p)
        except OSError:
            continue  # unreadable: fit_trial excludes it with the reason
    for group in (g for g in by_size.values() if len(g) > 1):
        first: dict[str, Path] = {}
        for p in group:
            digest = _sha256(p)
            if digest in first:
                raise UserInputError(f"{p}: the same {what} as {first[digest]} (byte-identical files: a copy "
                                     f"counts one stroke twice; remove it or restore the {what} it replaced)")
            first[digest] = p


def _same_stroke_pairs(Z: np.ndarray, tol: float) -> tuple[int, tuple[int, int] | None]:
    """How many distinct rows ``Z`` has (a row within ``tol`` of an earlier kept one in every
    column is the same) and the first pair found the same."""
    kept: list[int] = []
    pair = None
    for i, row in enumerate(Z):
        twin = next((j for j in kept if np.all(np.abs(row - Z[j]) <= tol)), None)
        if twin is None:
            kept.append(i)
        elif pair is None:
            pair = (twin, i)
    return len(kept), pair


def check_distinct_strokes(usable: dict[str, list[TrialRecord]], data_dir, *, min_trials: int,
                           tol: float = DISTINCT_TOL) -> None:
    """Refuse a player whose usable trials hold fewer than ``min_trials`` distinct strokes.

    A player's strokes are its trials' attribution features, standardised by each feature's
    standard deviation over the study's usable trials (so the test does not depend on the
    units); two trials whose standardised features all agree within ``tol`` are one stroke (the
    same recording exported twice, say). With fewer distinct strokes than the trials a player
    needs, its feature covariance is singular in the cross-validation's training parts (all
    trials identical: zero) and no classifier can be trained on it: the study stops before the
    outlier rules and the training, naming the player.

    Parameters
    ----------
    usable : dict
        Player -> usable trials (:func:`puttstat.study.usable_trials`).
    data_dir : path
        The study folder (the player's folder is named).
    min_trials : int
        Distinct strokes a player needs (as :func:`puttstat.study.usable_trials`).
    tol : float
        In standard deviations (:data:`DISTINCT_TOL`).

    Raises
    ------
    UserInputError
        Naming the player's folder, its distinct strokes and two trials that are one.

    Examples
    --------
    >>> one = TrialRecord("P1", "t1", "t1.csv", ok=True, features=[60.0, -9.0])
    >>> other = TrialRecord("P1", "t2", "t2.csv", ok=True, features=[61.0, -9.5])
    >>> check_distinct_strokes({"P1": [one, other]}, "study", min_trials=2)
    """
    rows = [r for p in usable for r in usable[p]]
    if not rows:
        return
    F_all = np.array([r.features for r in rows], dtype=float).reshape(len(rows), -1)
    sd = F_all.std(axis=0)
    sd = np.where(sd > 0, sd, 1.0)  # a feature constant over the study: compared as it is
    for p, trials in usable.items():
        Z = np.array([r.features for r in trials], dtype=float).reshape(len(trials), -1) / sd
        n_distinct, pair = _same_stroke_pairs(Z, tol)
        if n_distinct < min_trials:
            same = "" if pair is None else (f"; {trials[pair[0]].trial} and {trials[pair[1]].trial} fit to the "
                                            "same features (copies of one stroke?)")
            raise UserInputError(f"{Path(data_dir) / p}: its {len(trials)} usable trials are only {n_distinct} "
                                 f"distinct stroke(s), a player needs at least {min_trials} (with fewer, the "
                                 f"covariance of its strokes is singular and no classifier can be trained){same}")


def study_frame_rate(usable: dict[str, list[TrialRecord]], data_dir) -> float:
    """The one frame rate of a study's usable trials (each read from its file).

    The parameters of a stroke are per frame (:mod:`puttstat.model`), so a player's average
    curve and signature mean something only when every trial shares one frame rate.

    Parameters
    ----------
    usable : dict
        Player -> usable trials (:func:`puttstat.study.usable_trials`).
    data_dir : path
        The study folder, for the message.

    Returns
    -------
    float
        The trials' frame rate.

    Raises
    ------
    UserInputError
        Two trials at different frame rates (naming both with their rates).

    Examples
    --------
    >>> one = TrialRecord("P1", "t1", "t1.csv", ok=True, fps=120.0)
    >>> study_frame_rate({"P1": [one, TrialRecord("P1", "t2", "t2.csv", ok=True, fps=120.0)]}, "study")
    120.0
    """
    first: dict[float, str] = {}
    for trials in usable.values():
        for r in trials:
            first.setdefault(float(r.fps), r.file)
    if len(first) > 1:
        (fps_a, file_a), (fps_b, file_b) = list(first.items())[:2]
        raise UserInputError(f"{data_dir}: trials at different frame rates ({file_a}: {fps_a:g} fps, "
                             f"{file_b}: {fps_b:g} fps); a study's strokes must share one")
    return next(iter(first))
