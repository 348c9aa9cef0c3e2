"""Checkpoint folders of :func:`swarmfit.runner.run_units`: one file per finished unit, resumable.

Folder layout: ``checkpoint.json`` (the signature: what changes the results) and
``units/KEY.pkl`` (one pickle per finished unit). A unit file exists only once it is
complete: it is written under a temporary name and renamed, so a kill at any moment
leaves either the whole unit or nothing; stale temporaries are removed on the next open.
A folder whose signature differs is refused naming the first differing field, unless
``force``. The pickles are loaded back: open only folders you (or your runs) wrote.
:mod:`swarmfit.runner` re-exports :class:`Checkpoint`.

Examples
--------
>>> import tempfile
>>> ck = Checkpoint(tempfile.mkdtemp(), {"command": "square", "n": 4})
>>> ck.keys()
[]
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
from pathlib import Path
from typing import Any

from .errors import UserInputError
from .io import atomic_path, check_writable, read_json, write_json_atomic
from .outputs import claim_folder, foreign_entries, record_entries
from .signals import signals_deferred

__all__ = ["Checkpoint", "first_difference", "CHECKPOINT_FORMAT", "MANIFEST", "UNITS_DIR", "UNIT_KEY"]

#: what a checkpoint folder's manifest says it is
CHECKPOINT_FORMAT = "swarmfit-checkpoint/1"
MANIFEST = "checkpoint.json"
UNITS_DIR = "units"
#: a unit's key: its file name in ``units/``
UNIT_KEY = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=@-]*")


def _as_json(value: Any, where: str = "signature") -> Any:
    """``value`` as its JSON round trip (tuples become lists), or a clear error."""
    try:
        return json.loads(json.dumps(value, allow_nan=False, sort_keys=True))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{where}: not JSON-able ({exc})") from None


def _check_place(folder: Path) -> None:
    """``folder`` can be a checkpoint: a folder (or nothing yet) whose nearest existing
    ancestor is a writable folder."""
    if folder.exists() or folder.parent.exists():
        check_writable(folder, folder=True)
        return
    above = folder.parent
    while not above.exists() and above.parent != above:
        above = above.parent
    if not above.is_dir() or not os.access(above, os.W_OK):
        raise UserInputError(f"{folder}: cannot write output: {above} is not a writable folder")


def _check_owned(folder: Path, force: bool) -> None:
    """An existing ``folder`` holds only this toolkit's files (or ``force``), and never a
    ``checkpoint.json`` or ``units/`` it did not write (those would be replaced)."""
    if not folder.is_dir():
        return
    claim_folder(folder, force=force)
    taken = sorted({MANIFEST, UNITS_DIR} & set(foreign_entries(folder)))
    if taken:
        raise UserInputError(f"{folder / taken[0]}: not written by this toolkit, so it is not replaced; "
                             f"move it away or choose another folder")


def first_difference(old: Any, new: Any, path: str = "") -> str | None:
    """The first field where two JSON values differ, as ``"field: OLD -> NEW"``, or None.

    Parameters
    ----------
    old, new : JSON values
    path : str
        Prefix of the field names (dotted).

    Returns
    -------
    str or None

    Examples
    --------
    >>> first_difference({"runs": 10, "seed": 0}, {"runs": 20, "seed": 0})
    'runs: 10 in the folder, 20 now'
    >>> first_difference({"a": {"b": [1, 2]}}, {"a": {"b": [1, 2]}}) is None
    True
    """
    if isinstance(old, dict) and isinstance(new, dict):
        for k in sorted(set(old) | set(new), key=lambda k: (k not in old, k not in new, str(k))):
            sub = f"{path}.{k}" if path else str(k)
            if k not in old:
                return f"{sub}: absent in the folder, {_short(new[k])} now"
            if k not in new:
                return f"{sub}: {_short(old[k])} in the folder, absent now"
            diff = first_difference(old[k], new[k], sub)
            if diff is not None:
                return diff
        return None
    if old != new:
        return f"{path or 'signature'}: {_short(old)} in the folder, {_short(new)} now"
    return None


def _short(value: Any, limit: int = 60) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= limit else text[:limit - 3] + "..."


class Checkpoint:
    """A folder where each finished unit is saved at once, atomically.

    Parameters
    ----------
    folder : str or os.PathLike
        The checkpoint folder (created with its parents' permission checked; usually a
        command's output folder).
    signature : dict
        Everything that changes the results (command, inputs with sizes and mtimes or
        digests, seeds, options), JSON-able.
    force : bool
        Discard whatever the folder holds and start over.
    root : str or os.PathLike, optional
        The command's output folder when the checkpoint sits below it (``root/runs/NAME``):
        each folder made between them is recorded in its parent's manifest
        (:mod:`swarmfit.outputs`), so the whole tree is known as this toolkit's.

    Raises
    ------
    UserInputError
        The folder holds units of a run with another signature (and not ``force``): the
        message names the folder and the first differing field and suggests ``--force``.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> ck = Checkpoint(d, {"runs": 3})
    >>> ck.save("run0", {"fun": 1.5}); ck.done("run0"), ck.load("run0")
    (True, {'fun': 1.5})
    >>> Checkpoint(d, {"runs": 4})
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: ...: holds 1 saved unit(s) of another run (runs: 3 in the folder, 4 now); \
rerun with --force to discard them and start over, or choose another folder
    >>> Checkpoint(d, {"runs": 4}, force=True).keys()
    []
    """

    def __init__(self, folder: str | os.PathLike, signature: dict, *, force: bool = False,
                 root: str | os.PathLike | None = None):
        self.folder = Path(folder)
        self.root = None if root is None else Path(root)
        self.signature = _as_json(signature)
        _check_place(self.folder)
        _check_owned(self.folder, force)
        self.units_dir = self.folder / UNITS_DIR
        manifest = self.folder / MANIFEST
        self.resumed = 0
        self._ready = False
        if manifest.is_file() and not force:
            old = read_json(manifest, "checkpoint manifest")
            old_sig = old.get("signature") if isinstance(old, dict) else None
            if not isinstance(old, dict) or old.get("format") != CHECKPOINT_FORMAT:
                raise UserInputError(f"{manifest}: not a checkpoint manifest of this toolkit "
                                     f"(expected format {CHECKPOINT_FORMAT!r}); rerun with --force to start over")
            diff = first_difference(old_sig, self.signature)
            if diff is not None:
                n = len(self.keys()) if self.units_dir.is_dir() else 0
                raise UserInputError(f"{self.folder}: holds {n} saved unit(s) of another run ({diff}); rerun "
                                     f"with --force to discard them and start over, or choose another folder")
            self._remove_temporaries()
            self.resumed = len(self.keys())
            self._ready = True
        elif manifest.is_file():          # force: the old units go now, not at the first save
            self._ensure()

    def _ensure(self) -> None:
        """Make the folder, its manifest and ``units/`` (a new checkpoint is written at its first
        save, so work that fails before any unit leaves nothing behind)."""
        if self._ready:
            return
        self._make_folder()
        record_entries(self.folder, [MANIFEST, UNITS_DIR])   # ours before they exist
        self.clear()
        write_json_atomic(self.folder / MANIFEST, {"format": CHECKPOINT_FORMAT, "signature": self.signature})
        self._ready = True

    def _make_folder(self) -> None:
        """Make the folder; below ``root``, each level is recorded in its parent's manifest."""
        if self.root is not None and self.root in self.folder.parents:
            above = self.root
            for part in self.folder.relative_to(self.root).parts:
                above.mkdir(exist_ok=True)
                record_entries(above, [part])
                above = above / part
        self.folder.mkdir(parents=True, exist_ok=True)

    def clear(self) -> None:
        """Remove every saved unit (the folder and its manifest stay)."""
        if self.units_dir.is_dir():
            shutil.rmtree(self.units_dir)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.units_dir.mkdir()

    def _path(self, key: str) -> Path:
        if not UNIT_KEY.fullmatch(key):
            raise ValueError(f"checkpoint: key {key!r} is not a filesystem-safe name")
        return self.units_dir / f"{key}.pkl"

    def _remove_temporaries(self) -> None:
        """Temporaries of saves cut short by a kill (never renamed into place)."""
        if self.units_dir.is_dir():
            for p in self.units_dir.glob(".*.tmp*"):
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
        else:
            self.units_dir.mkdir()

    def done(self, key: str) -> bool:
        """Whether the unit ``key`` is saved.

        Parameters
        ----------
        key : str

        Returns
        -------
        bool
        """
        return self._path(key).is_file()

    def load(self, key: str) -> Any:
        """The saved result of unit ``key``.

        Parameters
        ----------
        key : str

        Returns
        -------
        object
        """
        import pickle  # lazy: only a saved unit needs it; command start-up stays fast

        path = self._path(key)
        try:
            with open(path, "rb") as fh:
                return pickle.load(fh)
        except FileNotFoundError:
            raise
        except Exception as exc:  # unpickling can raise nearly anything on a damaged file
            raise UserInputError(f"{path}: damaged saved unit ({type(exc).__name__}); delete it to "
                                 f"recompute it") from None

    def save(self, key: str, result: Any) -> None:
        """Save the result of unit ``key`` atomically (a pickle; numpy arrays are fine).

        Parameters
        ----------
        key : str
        result : object
        """
        import pickle  # lazy: only a saved unit needs it; command start-up stays fast

        path = self._path(key)
        # Ctrl-C or SIGTERM now acts once the unit is saved: none cuts the save (a temporary
        # file would be left behind if it came inside mkstemp)
        with signals_deferred():
            self._ensure()
            with atomic_path(path) as tmp:
                with open(tmp, "wb") as fh:
                    pickle.dump(result, fh, protocol=pickle.HIGHEST_PROTOCOL)

    def copy_into(self, folder: str | os.PathLike) -> None:
        """Put the manifest and (as hard links, no data copied) the saved units into ``folder``.

        For an output folder replaced atomically (:func:`swarmfit.io.atomic_dir`): the new
        version keeps the checkpoint, so a rerun still resumes or is refused; the old files
        stay intact until the swap.

        Parameters
        ----------
        folder : str or os.PathLike
            The new version of the checkpoint folder (being built).
        """
        folder = Path(folder)
        self._ensure()
        shutil.copy2(self.folder / MANIFEST, folder / MANIFEST)
        target = folder / UNITS_DIR
        target.mkdir(exist_ok=True)
        for p in self.units_dir.glob("*.pkl"):
            if not p.name.startswith("."):
                try:
                    os.link(p, target / p.name)
                except OSError:  # a file system without hard links
                    shutil.copy2(p, target / p.name)

    def keys(self) -> list[str]:
        """The keys of the saved units, sorted.

        Returns
        -------
        list of str
        """
        if not self.units_dir.is_dir():
            return []
        return sorted(p.stem for p in self.units_dir.glob("*.pkl") if not p.name.startswith("."))

    def __repr__(self) -> str:
        return f"Checkpoint({str(self.folder)!r}, {len(self.keys())} saved)"
