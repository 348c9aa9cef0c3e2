"""The report of a saved player study (``puttstat report MODEL_DIR -o REPORT.html|.pdf``).

Reads what ``puttstat study`` wrote (:mod:`puttstat.study`: ``fits.csv``,
``signatures.csv``, ``evaluation.json``, ``model.json``, and -- from studies written by
this version on -- ``trials.npz`` and ``run.json``, see :mod:`puttstat.study_archive`)
and, when present, the JSON of ``puttstat compare-optimisers --json`` saved as
``compare_optimisers.json`` and of ``puttstat compare-models --json`` (one object per
line, one per stroke) saved as ``compare_models.json`` in the same folder. Nothing is
refitted: curves, bands, ellipses and average trajectories are computed from the saved
parameters and posterior draws. The document (:class:`reports.Document`) opens with a
summary (:mod:`puttstat.report_summary`: each part's result, uncertainty, comparison and
verdict against a tolerance), then the sections in the order a reader asks: the results --
attribution evaluation (with the model chosen by nested cross-validation), unknown players
(ours against the Mahalanobis rule, leave-one-player-out), signatures (Table 2) --, how sure
(posterior diagnostics), how they compare (optimiser and model comparisons), the details
(data, trial fits, outliers: Figs. 11-13, average trajectories: Fig. 14), and the appendices
(every trial, run metadata); a part the folder does not hold is a note saying why and how to
get it.

A missing folder or a missing or unreadable required file is a one-line
:class:`swarmfit.errors.UserInputError` naming it.

Examples
--------
>>> load_study("no-such-model-folder")
Traceback (most recent call last):
...
swarmfit.errors.InputFileNotFound: no-such-model-folder: no such model folder (written by puttstat study)
"""
from __future__ import annotations

import csv
import datetime
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from reports import Document
from reports.style import style
from swarmfit.csvio import check_unique_columns
from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.io import read_json

from . import __version__
from . import report_sections as rs
from .columns import library_name, library_names
from .model import param_names
from .report_summary import CRITERIA, study_summary
from .study_archive import RUN_FILE, TRIALS_FILE, check_trial_rows, read_trial_arrays

__all__ = ["REQUIRED_FILES", "OPTIMISERS_FILE", "MODELS_FILE", "SavedStudy", "load_study", "build_report"]

#: what every study folder holds
REQUIRED_FILES = ("fits.csv", "signatures.csv", "evaluation.json", "model.json")
#: ``puttstat compare-optimisers ... --json > MODEL_DIR/compare_optimisers.json``
OPTIMISERS_FILE = "compare_optimisers.json"
#: ``puttstat compare-models STROKE.csv --json >> MODEL_DIR/compare_models.json``
MODELS_FILE = "compare_models.json"
_FITS_COLUMNS = ("player", "trial", "mse", "n_points", "outlier", "outlier_paper", "outlier_calibrated")


@dataclass
class SavedStudy:
    """A study folder as read by :func:`load_study`.

    Attributes
    ----------
    folder : Path
    fits, signatures : pandas.DataFrame
    evaluation, model : dict
    trials : list of dict or None
        ``trials.npz`` (points and draws per ``fits.csv`` row), None when absent.
    run : dict or None
        ``run.json``.
    optimisers : dict or None
        ``compare_optimisers.json``.
    models : list of dict or None
        ``compare_models.json``.
    """

    folder: Path
    fits: object
    signatures: object
    evaluation: dict
    model: dict
    trials: list | None = None
    run: dict | None = None
    optimisers: dict | None = None
    models: list | None = None
    absent: dict = field(default_factory=dict)

    @property
    def components(self) -> int:
        """Sinusoids per stroke."""
        return int(self.model.get("info", {}).get("fit", {}).get("components", 3))

    @property
    def fps(self) -> float:
        """Frame rate of the study."""
        return float(self.model.get("info", {}).get("fit", {}).get("fps", 210.0))

    def param_names(self) -> list[str]:
        """``a1, b1, c1, ...``.

        Returns
        -------
        list of str
        """
        return param_names(self.components)

    def params(self) -> np.ndarray:
        """The fitted parameters, one row per trial (``fits.csv`` order).

        Returns
        -------
        ndarray, shape (n_trials, 3K)
        """
        return self.fits[self.param_names()].to_numpy(dtype=float)


def _read_csv(path: Path, required: tuple = ()):
    import pandas as pd

    try:
        frame = library_names(pd.read_csv(path, dtype={"player": str, "trial": str}))   # units dropped (either layout)
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{path}: unreadable ({type(exc).__name__}: {str(exc).splitlines()[0]})") from None
    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise UserInputError(f"{path}: missing column(s) {', '.join(missing)} (not written by puttstat study?)")
    with open(path, encoding="utf-8", errors="replace", newline="") as fh:  # pandas renames a repeat x to x.1
        check_unique_columns([library_name(c) for c in next(csv.reader(fh), [])], required, str(path))
    if frame.empty:
        raise UserInputError(f"{path}: no rows")
    return frame


def _read_json_lines(path: Path) -> list[dict]:
    text = path.read_text(encoding="utf-8", errors="replace").strip()
    try:
        obj = json.loads(text)
        rows = obj if isinstance(obj, list) else [obj]
    except json.JSONDecodeError:
        try:
            rows = [json.loads(line) for line in text.splitlines() if line.strip()]
        except json.JSONDecodeError as exc:
            raise UserInputError(f"{path}: not JSON or JSON lines ({exc})") from None
    if not rows or not all(isinstance(r, dict) and "models" in r for r in rows):
        raise UserInputError(f"{path}: expected the output of puttstat compare-models --json")
    return rows


def _read_optional(folder: Path, study: SavedStudy) -> None:
    run = folder / RUN_FILE
    study.run = read_json(run, "run metadata") if run.is_file() else None
    trials = folder / TRIALS_FILE
    if trials.is_file():
        study.trials = read_trial_arrays(trials)
        check_trial_rows(study.trials, study.fits["player"], study.fits["trial"], trials)
    opt = folder / OPTIMISERS_FILE
    if opt.is_file():
        study.optimisers = read_json(opt, "optimiser comparison")
        if not isinstance(study.optimisers, dict) or "paper" not in study.optimisers:
            raise UserInputError(f"{opt}: expected the output of puttstat compare-optimisers --json")
    models = folder / MODELS_FILE
    if models.is_file():
        study.models = _read_json_lines(models)


def load_study(model_dir: str | os.PathLike) -> SavedStudy:
    """Read a study folder written by ``puttstat study``.

    Parameters
    ----------
    model_dir : path

    Returns
    -------
    SavedStudy

    Raises
    ------
    UserInputError
        A missing folder or required file, or an unreadable one (one line naming it).
    """
    folder = Path(model_dir)
    if not folder.exists():
        raise InputFileNotFound(f"{folder}: no such model folder (written by puttstat study)")
    if not folder.is_dir():
        raise UserInputError(f"{folder}: not a folder (a model folder is written by puttstat study)")
    missing = [n for n in REQUIRED_FILES if not (folder / n).is_file()]
    if missing:
        raise UserInputError(f"{folder}: not a study folder, missing {', '.join(missing)} (written by puttstat study)")
    fits = _read_csv(folder / "fits.csv", _FITS_COLUMNS)
    signatures = _read_csv(folder / "signatures.csv", ("player", "n_trials", "n_inliers"))
    evaluation = read_json(folder / "evaluation.json", "evaluation")
    model = read_json(folder / "model.json", "model")
    for name, obj, key in (("evaluation.json", evaluation, "models"), ("model.json", model, "classes")):
        if not isinstance(obj, dict) or key not in obj:
            raise UserInputError(f"{folder / name}: no {key!r} (not written by puttstat study?)")
    study = SavedStudy(folder, fits, signatures, evaluation, model)
    missing_params = [n for n in study.param_names() if n not in fits.columns]
    if missing_params:
        raise UserInputError(f"{folder / 'fits.csv'}: missing column(s) {', '.join(missing_params)}")
    _read_optional(folder, study)
    return study


def _metadata(study: SavedStudy) -> dict:
    run = study.run or {}
    info = study.model.get("info", {})
    meta = {"model folder": str(study.folder), "puttstat (report)": __version__,
            "study seed": info.get("study", {}).get("seed", "–")}
    if run:
        meta["puttstat (study)"] = run.get("versions", {}).get("puttstat", "–")
        meta["study date"] = run.get("date", "–")
        m = run.get("machine", {})
        meta["machine"] = f"{m.get('platform', '?')}, {m.get('cpus', '?')} CPUs"
    meta["report built"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return meta


def build_report(model_dir: str | os.PathLike | SavedStudy, *, trial: str | None = None,
                 n_worst: int = 3, tolerances: Mapping[str, float] | None = None) -> Document:
    """The report of a saved study as a :class:`reports.Document`.

    Parameters
    ----------
    model_dir : path or SavedStudy
    trial : str, optional
        ``PLAYER/TRIAL`` of the corner plot (default: the trial with the largest tau).
    n_worst : int
        Trials with the largest MSE shown beside the typical ones.
    tolerances : mapping of str to float, optional
        The summary's tolerance per part (:data:`puttstat.report_summary.CRITERIA`; default: their defaults).

    Returns
    -------
    reports.Document
        The summary first; then the results (attribution, unknown players, signatures), how sure
        they are (posterior diagnostics), how they compare (optimisers, models), the details (data,
        fits, outliers, average trajectories) and the appendices (every trial, run metadata).
    """
    study = model_dir if isinstance(model_dir, SavedStudy) else load_study(model_dir)
    tol = {k: c.default for k, c in CRITERIA.items()}
    tol.update(tolerances or {})
    with style():
        sections = [rs.attribution_section(study), rs.unknown_players_section(study), rs.signature_section(study),
                    rs.posterior_section(study, trial),
                    rs.optimisers_section(study), rs.models_section(study),
                    rs.data_section(study), rs.fits_section(study, n_worst), rs.outliers_section(study),
                    rs.average_section(study),
                    rs.appendix_section(study), rs.metadata_section(study, _metadata(study))]
        summary = study_summary(study, tol)
    n = len(study.fits)
    players = study.fits["player"].nunique()
    return Document(f"Putting study: {players} players, {n} trials", sections=sections, summary=summary,
                    subtitle=f"puttstat report of {study.folder.name} (golf paper Sect. 6, from saved results)")
