"""Output folders this toolkit may write, and outputs kept apart from inputs.

A command never deletes or overwrites a file it did not write. An output folder is accepted when
it is new, empty, or one this toolkit wrote: such a folder holds a manifest,
:data:`MANIFEST` (``swarmfit-manifest.json``), listing the top-level entries (files and folders)
that the toolkit put there. A folder holding anything else is refused, naming one foreign entry,
unless ``force``; even then only the listed entries are ever replaced or removed, and a new
output whose name is taken by a foreign entry is refused. A folder entry that is listed is owned
whole (a checkpoint's ``units/``, a study's ``figures/``).

Outputs are kept apart from inputs before any work (:func:`check_apart`): an output equal to an
input, inside an input folder, or a folder containing an input, is refused.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp()) / "model"
>>> claim_folder(d).name                      # new: accepted
'model'
>>> d.mkdir(); _ = (d / "thesis.docx").write_text("years of work")
>>> claim_folder(d)                           # doctest: +ELLIPSIS
Traceback (most recent call last):
...
swarmfit.errors.UserInputError: ...model: not a folder this toolkit wrote: it holds 'thesis.docx'; ...
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Iterable

from .atomic import check_writable, write_json_atomic
from .errors import UserInputError
from .inputs import same_file

__all__ = ["MANIFEST", "MANIFEST_FORMAT", "owned_entries", "foreign_entries", "claim_folder",
           "record_entries", "write_manifest", "check_apart", "is_temporary"]

#: the file listing what this toolkit wrote into a folder
MANIFEST = "swarmfit-manifest.json"
#: what the manifest says it is
MANIFEST_FORMAT = "swarmfit-output/1"
#: names of our own temporaries (``.NAME.XXXX.tmp...``, left by a kill): never foreign
_TEMPORARY = re.compile(r"^\..+\.tmp[^/]*$")


def is_temporary(name: str) -> bool:
    """Whether ``name`` is one of this toolkit's temporary names (an atomic write cut short).

    Parameters
    ----------
    name : str
        An entry's name.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_temporary(".fits.csv.k2j3.tmp.csv"), is_temporary("fits.csv")
    (True, False)
    """
    return bool(_TEMPORARY.match(name))


def owned_entries(folder: str | os.PathLike) -> set[str] | None:
    """The entries the manifest of ``folder`` lists, or None when it has no manifest.

    Parameters
    ----------
    folder : path

    Returns
    -------
    set of str or None

    Raises
    ------
    UserInputError
        A manifest that is not ours (another format, not JSON).

    Examples
    --------
    >>> import tempfile
    >>> owned_entries(tempfile.mkdtemp()) is None
    True
    """
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        doc = None
    entries = doc.get("entries") if isinstance(doc, dict) and doc.get("format") == MANIFEST_FORMAT else None
    if not isinstance(entries, list) or not all(isinstance(e, str) for e in entries):
        raise UserInputError(f"{path}: not a manifest of this toolkit (expected format {MANIFEST_FORMAT!r}); "
                             f"move it away or choose another folder")
    return set(entries)


def foreign_entries(folder: str | os.PathLike) -> list[str]:
    """Entries of ``folder`` that this toolkit did not write (sorted; ``[]`` for a new folder).

    Parameters
    ----------
    folder : path

    Returns
    -------
    list of str

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()); _ = (d / "notes.txt").write_text("mine")
    >>> foreign_entries(d)
    ['notes.txt']
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    owned = owned_entries(folder) or set()
    return sorted(n for n in os.listdir(folder) if n != MANIFEST and n not in owned and not is_temporary(n))


def claim_folder(folder: str | os.PathLike, *, force: bool = False) -> Path:
    """Check, before any work, that ``folder`` may receive this toolkit's outputs.

    Accepted: a folder that does not exist yet (its parent must), an empty one, one whose every
    entry this toolkit wrote (its manifest lists them) and, with ``force``, one holding other
    files too (they are kept: only listed entries are ever replaced).

    Parameters
    ----------
    folder : path
    force : bool
        Accept a folder holding files this toolkit did not write (they are left alone).

    Returns
    -------
    Path

    Raises
    ------
    UserInputError
        A file where the folder should be, a missing parent, or a folder holding files this
        toolkit did not write (naming one) without ``force``.

    Examples
    --------
    >>> import tempfile
    >>> claim_folder(tempfile.mkdtemp()).is_dir()
    True
    """
    folder = check_writable(folder, folder=True)
    foreign = foreign_entries(folder)
    if foreign and not force:
        more = f" and {len(foreign) - 1} more" if len(foreign) > 1 else ""
        raise UserInputError(f"{folder}: not a folder this toolkit wrote: it holds {foreign[0]!r}{more}; "
                             f"choose a new or empty folder, or rerun with --force to write there "
                             f"(only files this toolkit wrote are ever replaced)")
    return folder


def write_manifest(folder: str | os.PathLike, entries: Iterable[str]) -> Path:
    """Write the manifest of ``folder`` listing ``entries`` (atomically, replacing it).

    Parameters
    ----------
    folder : path
        An existing folder.
    entries : iterable of str
        Top-level names this toolkit wrote there.

    Returns
    -------
    Path
        The manifest.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> _ = write_manifest(d, ["b.csv", "a.json"])
    >>> sorted(owned_entries(d))
    ['a.json', 'b.csv']
    """
    names = sorted({str(e) for e in entries} - {MANIFEST})
    return write_json_atomic(Path(folder) / MANIFEST, {"format": MANIFEST_FORMAT, "entries": names})


def record_entries(folder: str | os.PathLike, entries: Iterable[str]) -> Path:
    """Add ``entries`` to the manifest of ``folder`` (made when missing), before writing them.

    Parameters
    ----------
    folder : path
        An existing folder.
    entries : iterable of str
        Top-level names about to be written there.

    Returns
    -------
    Path
        The manifest.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> _ = record_entries(d, ["units"]); _ = record_entries(d, ["checkpoint.json"])
    >>> sorted(owned_entries(d))
    ['checkpoint.json', 'units']
    """
    owned = owned_entries(folder) or set()
    new = set(entries)
    if new <= owned:
        return Path(folder) / MANIFEST
    return write_manifest(folder, owned | new)


def _real(path: str | os.PathLike) -> Path:
    return Path(os.path.realpath(os.path.expanduser(os.fspath(path))))


def check_apart(outputs: Iterable[str | os.PathLike | None], inputs: Iterable[str | os.PathLike | None]) -> None:
    """Refuse, before any work, an output equal to an input, inside an input folder, or a folder
    containing an input.

    Paths are compared after resolving links (so ``./a.csv``, ``a.csv`` and a link to it are the
    same file; hard links too); ``None`` entries are skipped.

    Parameters
    ----------
    outputs : iterable of path
        Files or folders the command will write.
    inputs : iterable of path
        Files or folders it reads.

    Raises
    ------
    UserInputError
        Naming the output and the input it would overwrite, write into, or contain.

    Examples
    --------
    >>> check_apart(["out/model"], ["data/study"])
    >>> check_apart(["proj"], ["proj/study"])
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: proj: output folder contains the input proj/study; choose an output outside it
    """
    ins = [(Path(p), _real(p)) for p in inputs if p is not None and str(p) != "-"]
    for out in outputs:
        if out is None or str(out) == "-":
            continue
        real = _real(out)
        for given, source in ins:
            if real == source or same_file(real, source):
                raise UserInputError(f"{out}: the output is the input {given}; choose another output name")
            if source in real.parents:
                raise UserInputError(f"{out}: output inside the input folder {given}; choose an output outside it")
            if real in source.parents:
                raise UserInputError(f"{out}: output folder contains the input {given}; choose an output outside it")
