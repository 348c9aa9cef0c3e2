"""The calibration report: a :class:`reports.Document` built from results folders saved by the
microcal commands' ``--save DIR`` (:mod:`microcal.results`), without refitting.

A summary first (:mod:`microcal.report_summary`: each saved result with its uncertainty, the
other methods' value and a verdict against a tolerance), then one section per task present
(focus stack, focus calibration, colour correction, template matching, stitching, point
registration, lens distortion, ruler lengths, heights, camera calibration: per-view errors,
intrinsics with intervals, residual vectors per view, the paper's model against the pinhole
camera when both are saved): its result tables, its figures, and the methods compared across
repeated runs (box plots and
ECDFs of each error from the saved ``runs`` tables; per-run tables in the style of the
microscope paper's Tables 4, 11, 12 and 14). Several folders can be given: the same task
saved in each (for example with different ``--method``) is compared side by side. Tasks
not saved are listed in a :class:`reports.Note` saying why they are absent; the run metadata
(versions, seeds, command lines) is the last section, an appendix.

Examples
--------
>>> import tempfile, pandas as pd
>>> from microcal.results import save_task
>>> d = tempfile.mkdtemp()
>>> _ = save_task(d, "register-points", result={"theta_deg": 10.0, "tx": 1.0, "ty": 2.0, "rms": 0.9,
...               "inliers": 70, "fit_time_s": 0.01, "method": "robust", "nfev": 1, "seed": 0}, seed=0)
>>> doc = build_report([d])
>>> doc.summary.title, [s.title for s in doc.sections][:1], doc.sections[-1].title
('Summary', ['Point-cloud registration'], 'Appendix: run metadata')
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import pandas as pd

from reports import Document, Note, Paragraph, Section, Table
from swarmfit.errors import UserInputError

from . import __version__
from .report_sections import SECTIONS, runs_comparison, summary_table
from .report_summary import CRITERIA, calibration_summary
from .results import TASKS, SavedTask, load_results

__all__ = ["build_report", "load_folders", "Saved", "SECTION_TITLES", "runs_comparison", "summary_table"]

#: section title of every task, in report order
SECTION_TITLES = {
    "focus-stack": "Focus stack", "focus-fit": "Focus calibration", "focus-map": "Focus map",
    "colour": "Colour correction", "match": "Template matching", "stitch": "Stitching",
    "register-points": "Point-cloud registration", "distortion": "Lens distortion", "measure": "Measurements",
    "calibrate": "Camera calibration",
}
#: the command that saves each task (for the notes on absent sections)
_COMMANDS = {"focus-stack": "microcal focus-stack", "focus-fit": "microcal focus-fit",
             "focus-map": "microcal focus-map", "colour": "microcal colour", "match": "microcal match",
             "stitch": "microcal stitch", "register-points": "microcal register-points",
             "distortion": "microcal distortion", "measure": "microcal measure or microcal height",
             "calibrate": "microcal calibrate"}

@dataclass
class Saved:
    """One saved task with a label telling it apart from the same task in other folders.

    Attributes
    ----------
    label : str
        The task's label in the report (with its method, and its folder when several are shown).
    task : microcal.results.SavedTask
        The saved task.
    """

    label: str
    task: SavedTask


def load_folders(folders: Sequence[str | os.PathLike]) -> dict[str, list[Saved]]:
    """The saved tasks of every folder, grouped by task (folder order kept).

    Parameters
    ----------
    folders : sequence of path
        Results folders written by ``--save``.

    Returns
    -------
    dict of str to list of Saved

    Raises
    ------
    InputFileNotFound, UserInputError
        A missing folder, or one holding no readable saved result (one line naming it).
    """
    grouped: dict[str, list[Saved]] = {}
    many = len(folders) > 1
    for k, folder in enumerate(folders, start=1):
        for name, saved in load_results(folder).items():
            method = saved.settings.get("method") or saved.result.get("method")
            label = name if not method else f"{name} ({method})"
            if many:  # folder number as in the subtitle: folder names may repeat
                label = f"[{k}] {Path(folder).name}/{label}"
            grouped.setdefault(saved.task, []).append(Saved(label, saved))
    return grouped


# ----------------------------------------------------------------------- metadata
_SUBCOMMANDS = (*TASKS, "height", "colour-apply")


def _command_line(argv: list) -> str:
    """A saved command line as ``microcal SUBCOMMAND ...`` (commands save their argv in different forms).

    Examples
    --------
    >>> _command_line(["/usr/bin/microcal", "colour", "m.csv"]), _command_line([])
    ('microcal colour m.csv', '–')
    """
    words = [str(a) for a in argv]
    start = next((k for k, w in enumerate(words) if w in _SUBCOMMANDS), None)
    if start is None:
        return " ".join(words) or "–"
    return " ".join(["microcal", *words[start:]])


def _metadata_section(grouped: dict[str, list[Saved]]) -> tuple[dict, Section]:
    """The report's metadata and the appendix listing every saved task (version, seed, date, command)."""
    rows, commands = [], []
    for task in TASKS:
        for s in grouped.get(task, []):
            m = s.task.meta
            ref = f"C{len(commands) + 1}"
            commands.append(Paragraph(f"{ref}: {_command_line(m.get('command') or [])}"))
            rows.append({"task": task, "result": s.label, "created": m.get("created"),
                         "microcal": m.get("microcal_version"), "seed": m.get("seed"), "command": ref})
    frame = pd.DataFrame(rows)
    seeds = sorted({str(r["seed"]) for r in rows if r["seed"] is not None})
    meta = {"report by": f"microcal {__version__}", "results saved by": ", ".join(
        sorted({f"microcal {r['microcal']}" for r in rows})), "saved": f"{min(frame['created'])} to "
            f"{max(frame['created'])}", "seeds": ", ".join(seeds) or "none (deterministic tasks)",
            "tasks": ", ".join(dict.fromkeys(frame["task"]))}
    # the command lines are long: listed below the table at full width, not squeezed into a column
    overview = Table(pd.DataFrame({"field": list(meta), "value": list(meta.values())}),
                     "How this report was made and from which saved results (each result.json).")
    section = Section("Appendix: run metadata", [overview, Table(
        frame, "Every saved result in this report: task, folder name (and method), when and by which microcal "
               "version it was saved, its seed and its command line (listed below the table), from each "
               "result.json.")] + commands)
    return meta, section


def _task_section(task: str, items: list[Saved]) -> Section:
    try:
        blocks = SECTIONS[task](items)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        where = ", ".join(str(s.task.path) for s in items)
        raise UserInputError(f"{where}: saved {task} result is incomplete or unreadable ({exc!r})") from None
    return Section(SECTION_TITLES[task], blocks)


def build_report(folders: Sequence[str | os.PathLike], title: str = "Microscope calibration report", *,
                 tolerances: Mapping[str, float] | None = None) -> Document:
    """The calibration report of one or more results folders.

    Parameters
    ----------
    folders : sequence of path
        Results folders written by the microcal commands' ``--save DIR``.
    title : str
    tolerances : mapping of str to float, optional
        The summary's tolerance per task (:data:`microcal.report_summary.CRITERIA`; default: their defaults).

    Returns
    -------
    reports.Document
        A summary (each saved result against its tolerance), one section per task present (in
        :data:`SECTION_TITLES` order: its results, the comparison across runs and methods, the
        per-run tables), an "Absent sections" note when tasks are absent, and the run metadata
        as an appendix.

    Raises
    ------
    InputFileNotFound, UserInputError
        A folder missing, holding no saved result or a result that cannot be read.
    """
    grouped = load_folders(folders)
    tol = {k: c.default for k, c in CRITERIA.items()}
    tol.update(tolerances or {})
    _, metadata = _metadata_section(grouped)
    sections = [_task_section(t, grouped[t]) for t in SECTION_TITLES if t in grouped]
    absent = [t for t in SECTION_TITLES if t not in grouped]
    if absent:
        sections.append(Section("Absent sections", [Note(
            f"{SECTION_TITLES[t]}: not in the results folder(s) (no {t} result saved; run {_COMMANDS[t]} "
            f"... --save DIR).") for t in absent]))
    try:
        summary = calibration_summary(grouped, list(SECTION_TITLES), tol)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise UserInputError(f"{', '.join(map(str, folders))}: a saved result is incomplete ({exc!r})") from None
    return Document(title, sections=[*sections, metadata], summary=summary,
                    subtitle="Results folder: " + str(folders[0]) if len(folders) == 1 else
                    "Results folders: " + ", ".join(f"[{k}] {f}" for k, f in enumerate(folders, start=1)))
