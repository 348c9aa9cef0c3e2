"""The saved-results layout: what every microcal command's ``--save DIR`` writes and the
calibration report reads back without refitting.

Layout (version :data:`LAYOUT_VERSION`)::

    DIR/
      <name>/                 one folder per saved task; <name> defaults to the task
        result.json           {"layout": "microcal-results", "layout_version": 1,
                               "task", "name", "created", "microcal_version", "command",
                               "inputs", "settings", "seed", "result"}
        <table>.csv           named tables (for example ``runs.csv``, ``lookup.csv``)
        <artefact>            other files copied in by name (for example ``mosaic.png``)

Tasks are the command names: ``focus-stack``, ``focus-fit``, ``colour``, ``match``,
``stitch``, ``register-points``, ``distortion``, ``measure``. ``inputs`` names the input
files, ``settings`` the options that shaped the result, ``result`` the command's JSON
output, and ``runs.csv`` (when a command ran ``--runs N``) one row per seeded run. A task
folder is replaced whole and atomically when saved again; other tasks in ``DIR`` are kept.
Results saved before JSON schema version 3 call the compute time ``time_s``;
:func:`current_result` (and :meth:`SavedTask.table` for ``runs``) read them under today's names.

Examples
--------
>>> import tempfile, pandas as pd
>>> d = tempfile.mkdtemp()
>>> _ = save_task(d, "colour", inputs={"measured": "m.csv"}, settings={"method": "pinv"},
...               seed=1, result={"total_abs_error_255": 310.0},
...               tables={"runs": pd.DataFrame({"seed": [1, 2], "loss": [0.5, 0.4]})})
>>> saved = load_results(d)
>>> list(saved), saved["colour"].result["total_abs_error_255"], len(saved["colour"].table("runs"))
(['colour'], 310.0, 2)
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.io import atomic_dir, check_writable, folder_made, read_json, with_time_key
from swarmfit.outputs import claim_folder, record_entries

__all__ = ["LAYOUT", "LAYOUT_VERSION", "TASKS", "TIME_KEYS", "SavedTask", "current_result", "save_task",
           "load_results", "jsonable",
           "check_save_dir"]

LAYOUT = "microcal-results"
LAYOUT_VERSION = 1
#: the task names that commands save under
TASKS = ("focus-stack", "focus-fit", "focus-map", "colour", "match", "stitch", "register-points",
         "distortion", "measure", "calibrate")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
#: the name of a task's compute time since JSON schema version 3 (``fit_time_s`` where not listed)
TIME_KEYS = {"focus-map": "map_time_s"}


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays, tuples and paths made plain JSON values.

    Non-finite floats are refused (a saved result never hides a NaN).

    Parameters
    ----------
    obj : any
        Nested dicts, lists, tuples, numpy arrays and scalars, paths, strings, numbers.

    Returns
    -------
    object
        The same structure built of dict, list, str, int, float, bool and None.

    Examples
    --------
    >>> jsonable({"a": np.arange(2), "b": np.float64(0.5), "c": (1, Path("x.csv"))})
    {'a': [0, 1], 'b': 0.5, 'c': [1, 'x.csv']}
    """
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        if not math.isfinite(value):
            raise ValueError(f"refusing to save a non-finite number ({value})")
        return value
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"cannot save a value of type {type(obj).__name__}")


@dataclass
class SavedTask:
    """One saved task folder, as :func:`load_results` reads it.

    Attributes
    ----------
    name, task : str
        The folder name and the command that wrote it.
    path : Path
        The task folder.
    meta : dict
        The whole ``result.json``.
    """

    name: str
    task: str
    path: Path
    meta: dict = field(repr=False)

    @property
    def result(self) -> dict:
        """The command's JSON output."""
        return self.meta["result"]

    @property
    def settings(self) -> dict:
        """The options that shaped the result."""
        return self.meta.get("settings", {})

    @property
    def inputs(self) -> dict:
        """The input files by role."""
        return self.meta.get("inputs", {})

    @property
    def seed(self):
        """The seed the command ran with (None for deterministic tasks)."""
        return self.meta.get("seed")

    def tables(self) -> list[str]:
        """Names of the saved tables (CSV files without the suffix), sorted.

        Returns
        -------
        list of str
        """
        return sorted(p.stem for p in self.path.glob("*.csv"))

    def table(self, name: str):
        """The saved table ``name`` as a pandas DataFrame.

        Parameters
        ----------
        name : str
            Table name (the CSV file's stem).

        Returns
        -------
        pandas.DataFrame

        Raises
        ------
        UserInputError
            When the table is missing or not a readable CSV.
        """
        import pandas as pd  # heavy; only the report reads tables

        path = self.path / f"{name}.csv"
        if not path.is_file():
            raise UserInputError(f"{path}: no such saved table ({self.name} has {self.tables()})")
        try:
            frame = pd.read_csv(path)
        except (ValueError, UnicodeDecodeError) as exc:
            raise UserInputError(f"{path}: unreadable saved table ({exc})") from None
        return with_time_key(frame) if name == "runs" else frame   # runs.csv saved before: ``time_s``

    def artefact(self, name: str) -> Path:
        """Path of a saved artefact file; a one-line error when it is missing.

        Parameters
        ----------
        name : str
            File name inside the task folder.

        Returns
        -------
        Path
        """
        path = self.path / name
        if not path.is_file():
            raise UserInputError(f"{path}: no such saved file")
        return path


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise UserInputError(f"name: invalid result name {name!r} (letters, digits, '.', '_', '-')", parameter="name")
    return name


def save_task(save_dir: str | os.PathLike, task: str, *, result: Mapping[str, Any],
              inputs: Mapping[str, Any] | None = None, settings: Mapping[str, Any] | None = None,
              seed: int | None = None, tables: Mapping[str, Any] | None = None,
              artefacts: Mapping[str, str | os.PathLike] | None = None,
              command: list[str] | None = None, name: str | None = None) -> Path:
    """Save one task's results into ``save_dir/<name>/`` atomically.

    Parameters
    ----------
    save_dir : path
        The results folder (created if missing; its parent must exist).
    task : str
        One of :data:`TASKS`.
    result : mapping
        The command's JSON output.
    inputs, settings : mapping, optional
        Input file names by role; the options that shaped the result.
    seed : int, optional
        The seed used (None when the task is deterministic).
    tables : mapping of str to DataFrame, optional
        Written as ``<name>.csv`` without the index.
    artefacts : mapping of str to path, optional
        Files copied into the folder under the given names.
    command : list of str, optional
        The command line (for the report's metadata).
    name : str, optional
        Folder name (default ``task``), to keep several results of one task.

    Returns
    -------
    Path
        The task folder.
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; expected one of {', '.join(TASKS)}")
    name = _check_name(name or task)
    root = Path(save_dir)
    if root.exists() and not root.is_dir():
        raise UserInputError(f"{root}: --save expects a folder, found a file")
    meta = jsonable({
        "layout": LAYOUT, "layout_version": LAYOUT_VERSION, "task": task, "name": name,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "microcal_version": _version(), "command": list(command or []),
        "inputs": dict(inputs or {}), "settings": dict(settings or {}), "seed": seed,
        "result": dict(result),
    })
    if root.is_dir():
        claim_folder(root / name)         # a task folder this toolkit did not write is never replaced
    with folder_made(root):
        record_entries(root, [name])          # the save folder lists what this toolkit put there
        with atomic_dir(root / name) as tmp:
            (tmp / "result.json").write_text(json.dumps(meta, indent=2, allow_nan=False) + "\n")
            for table_name, frame in (tables or {}).items():
                frame.to_csv(tmp / f"{_check_name(table_name)}.csv", index=False)
            for file_name, source in (artefacts or {}).items():
                shutil.copyfile(source, tmp / _check_name(file_name))
    return root / name


def check_save_dir(save_dir: str | os.PathLike | None) -> Path | None:
    """Fail early, before any work, when ``--save DIR`` cannot be written.

    Parameters
    ----------
    save_dir : path or None
        The folder (it may not exist yet; its parent must).

    Returns
    -------
    Path or None

    Examples
    --------
    >>> import tempfile, os
    >>> check_save_dir(os.path.join(tempfile.mkdtemp(), "results")).name
    'results'
    >>> check_save_dir(None) is None
    True
    """
    if save_dir is None:
        return None
    root = Path(save_dir)
    if root.exists() and not root.is_dir():
        raise UserInputError(f"{root}: --save expects a folder, found a file")
    if root.is_dir():
        if not os.access(root, os.W_OK):
            raise UserInputError(f"{root}: --save folder is not writable")
        return root
    check_writable(root)
    return root


def _version() -> str:
    from . import __version__

    return __version__


def _read_task(folder: Path) -> SavedTask:
    meta = read_json(folder / "result.json", "saved result")
    if not isinstance(meta, dict) or meta.get("layout") != LAYOUT:
        raise UserInputError(f"{folder / 'result.json'}: not a microcal saved result")
    version = meta.get("layout_version")
    if version != LAYOUT_VERSION:
        raise UserInputError(f"{folder / 'result.json'}: saved with results layout version {version}; "
                             f"this microcal reads version {LAYOUT_VERSION} (re-run the command with --save)")
    if meta.get("task") not in TASKS or not isinstance(meta.get("result"), dict):
        raise UserInputError(f"{folder / 'result.json'}: missing or unknown 'task' or 'result'")
    meta = {**meta, "result": current_result(meta["task"], meta["result"])}
    return SavedTask(name=folder.name, task=meta["task"], path=folder, meta=meta)


def current_result(task: str, result: dict) -> dict:
    """A saved ``result`` in the current layout: the bare ``time_s`` of results saved before JSON
    schema version 3 is ``fit_time_s`` (``map_time_s`` for ``focus-map``), in each of its ``runs``
    too, and ``sampling_time_s`` in its ``posterior``.

    Parameters
    ----------
    task : str
        The command that saved it (one of :data:`TASKS`).
    result : dict
        Its ``result`` object, old or new.

    Returns
    -------
    dict

    Examples
    --------
    >>> current_result("match", {"x": 3, "time_s": 0.1, "runs": [{"seed": 1, "time_s": 0.1}]})
    {'x': 3, 'fit_time_s': 0.1, 'runs': [{'seed': 1, 'fit_time_s': 0.1}]}
    """
    out = with_time_key(result, TIME_KEYS.get(task, "fit_time_s"))
    if isinstance(out.get("runs"), list):
        out = {**out, "runs": [with_time_key(r) if isinstance(r, dict) else r for r in out["runs"]]}
    if isinstance(out.get("posterior"), dict):
        out = {**out, "posterior": with_time_key(out["posterior"], "sampling_time_s")}
    return out


def load_results(save_dir: str | os.PathLike) -> dict[str, SavedTask]:
    """Every saved task in ``save_dir``, by folder name (sorted).

    Parameters
    ----------
    save_dir : path
        A folder written by ``--save``.

    Returns
    -------
    dict of str to SavedTask

    Raises
    ------
    InputFileNotFound
        When the folder does not exist.
    UserInputError
        When it is not a folder, holds no saved task, or a task folder is corrupted or
        from another layout version.
    """
    root = Path(save_dir)
    if not root.exists():
        raise InputFileNotFound(f"{root}: no such results folder")
    if not root.is_dir():
        raise UserInputError(f"{root}: expected a results folder written by --save, found a file")
    folders = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    tasks = {p.name: _read_task(p) for p in folders if (p / "result.json").exists()}
    if not tasks:
        raise UserInputError(f"{root}: no saved results (expected <task>/result.json written by --save)")
    return tasks
