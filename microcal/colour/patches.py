"""Patch tables of a colour chart: reading, matching by number or name, and the checks of their colours.

Patches are numbered or named: the ColorChecker's 24 names (:data:`COLORCHECKER_NAMES`) stand
for its patches 1-24, so a named reference matches a numbered measurement. Patch colours that
span (or nearly span) fewer than three dimensions, and a patch given twice, are refused with a
message naming the patches.

Examples
--------
>>> patch_key("Dark Skin"), patch_key(" 7 ")
(1, 7)
"""
from __future__ import annotations

import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from swarmfit.csvio import numeric_columns, read_text_table
from swarmfit.errors import UserInputError

from .space import ENCODING_SCALE, ENCODINGS, linearise

__all__ = ["RANK_RTOL", "CONDITION_RTOL", "DUPLICATE_RTOL", "COLORCHECKER_NAMES", "TABLE6", "TABLE8", "table5",
           "patch_key", "read_patches", "check_patches", "check_colour_rank", "check_duplicates"]

#: patch colours whose smallest singular value is below this share of the largest span fewer than
#: three colour dimensions (exact degeneracy: an 8-bit chart's rounding leaves ratios far above it)
RANK_RTOL = 1e-6
#: patch colours whose smallest singular value is below this share of the largest nearly span fewer
#: than three dimensions: the matrix would be set by the noise (a ColorChecker through the measured
#: sensitivities of microcal.synth.colour.CAMERAS: 0.01 for the Foveon sensor, 0.08-0.1 else; Table 5: 0.09)
CONDITION_RTOL = 2e-3
#: two patches closer than this share of the largest value in both tables are the same patch twice
DUPLICATE_RTOL = 1e-6
#: the ColorChecker's 24 patch names (colour-science's spelling), patches 1-24 in order
COLORCHECKER_NAMES = ("dark skin", "light skin", "blue sky", "foliage", "blue flower", "bluish green", "orange",
                      "purplish blue", "moderate red", "purple", "yellow green", "orange yellow", "blue", "green",
                      "red", "yellow", "magenta", "cyan", "white 9.5 (.05 D)", "neutral 8 (.23 D)",
                      "neutral 6.5 (.44 D)", "neutral 5 (.70 D)", "neutral 3.5 (1.05 D)", "black 2 (1.5 D)")
#: the paper's Table 6 (pseudo-inverse) and Table 8 (PSO, no outliers)
TABLE6 = ((1.855, -0.750, -0.174), (-0.252, 1.567, -0.382), (0.079, -0.649, 1.471))
TABLE8 = ((1.856, -0.751, -0.174), (-0.252, 1.567, -0.382), (0.078, -0.639, 1.470))




def table5() -> tuple[np.ndarray, np.ndarray]:
    """The paper's Table 5: measured and reference linear RGB of 24 chart patches.

    Returns
    -------
    measured, reference : ndarray, shape (24, 3)

    Examples
    --------
    >>> m, r = table5()
    >>> m.shape, float(r[18, 0])
    ((24, 3), 0.899)
    """
    with resources.files("microcal.data").joinpath("table5.csv").open() as f:
        t = pd.read_csv(f)
    return (t[["measured_r", "measured_g", "measured_b"]].to_numpy(float),
            t[["reference_r", "reference_g", "reference_b"]].to_numpy(float))


# ----------------------------------------------------------------------- input
def patch_key(label: Any) -> int | str:
    """The key a patch label matches by: its number, a ColorChecker name's number, else the name.

    Parameters
    ----------
    label : int or str
        As written in a patch table (``7``, ``"7"``, ``"Dark Skin"``, ``"neutral 8"``).

    Returns
    -------
    int or str
        The patch number (1-24 for the ColorChecker's names, which match with or without their
        density in brackets, in any case), else the name lower-cased with single spaces.

    Examples
    --------
    >>> patch_key(" 3 "), patch_key("Dark  Skin"), patch_key("white 9.5"), patch_key("my grey")
    (3, 1, 19, 'my grey')
    """
    text = " ".join(str(label).split()).lower()
    try:
        number = float(text)
    except ValueError:
        number = None
    if number is not None and math.isfinite(number) and number == round(number):
        return int(number)
    full = [n.lower() for n in COLORCHECKER_NAMES]
    for names in (full, [n.split(" (")[0] for n in full]):
        if text in names:
            return names.index(text) + 1
    return text


def read_patches(path: str | os.PathLike) -> pd.DataFrame:
    """Read a patch table (CSV columns ``patch, r, g, b``); patches numbered or named.

    Parameters
    ----------
    path : path

    Returns
    -------
    DataFrame
        ``patch`` (int when every label is a whole number, else the labels as written), ``key``
        (:func:`patch_key`, what the tables are matched by) and ``r, g, b`` (float).

    Raises
    ------
    InputFileNotFound, UserInputError
        Missing file or column, a value that is not a number (row named), NaN, an empty or
        repeated patch label.
    """
    path = Path(path)
    raw = read_text_table(path, "patch table")
    values = numeric_columns(raw, ("r", "g", "b"), str(path), "patch table")
    header = [str(c).strip().lower() for c in raw.columns]
    if "patch" not in header:
        raise UserInputError(f"{path}: patch table has no column 'patch' (expected patch, r, g, b)")
    labels = [" ".join(str(v).split()) for v in raw.iloc[:, header.index("patch")]]
    for row, label in enumerate(labels, start=1):
        if not label or label.lower() == "nan":
            raise UserInputError(f"{path}: row {row}: patch is empty (expected a number or a name)")
    keys = [patch_key(v) for v in labels]
    numbered = all(isinstance(k, int) for k in keys) and all(_is_number(v) for v in labels)
    frame = pd.DataFrame({"patch": keys if numbered else labels, "key": keys})
    for j, c in enumerate("rgb"):
        frame[c] = values[:, j]
    seen: dict = {}
    for row, (label, key) in enumerate(zip(labels, keys), start=1):
        if key in seen:
            raise UserInputError(f"{path}: row {row}: patch {label!r} appears twice (first in row {seen[key]})")
        seen[key] = row
    return frame


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _keys(frame: pd.DataFrame) -> list:
    return list(frame["key"]) if "key" in frame else [patch_key(p) for p in frame["patch"]]


def check_patches(measured: pd.DataFrame, reference: pd.DataFrame, encoding: str = "srgb8",
                  names: tuple[str, str] = ("measured", "reference"), reference_encoding: str | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check two patch tables against each other and the encoding; linearise them.

    Parameters
    ----------
    measured, reference : DataFrame
        From :func:`read_patches` (or columns ``patch, r, g, b``).
    encoding : str
        One of :data:`ENCODINGS`: the ``srgb*`` and ``gamma2.2-8`` values lie in ``0..scale``;
        ``linear`` values may be any finite number (out of gamut included).
    names : (str, str)
        File names for messages.
    reference_encoding : str, optional
        The reference table's encoding when it differs (a published linear reference beside 8-bit
        camera values); default ``encoding``.

    Returns
    -------
    patch : ndarray
        The measured table's patch labels (int, or str for named patches).
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values, in the measured table's patch order.

    Raises
    ------
    UserInputError
        Tables that do not match, values out of range, patch colours that (nearly) span fewer
        than three dimensions (:func:`check_colour_rank`) or patches given twice
        (:func:`check_duplicates`), naming the file and the patches.

    Examples
    --------
    >>> t = pd.DataFrame({"patch": [1, 2, 3], "r": [0.1] * 3, "g": [0.2] * 3, "b": [0.3] * 3})
    >>> check_patches(t, t, "linear", ("m.csv", "r.csv"))
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: m.csv: 3 patches; a 3x3 matrix needs at least 4
    """
    from ..choices import check_choice

    check_choice(encoding, ENCODINGS, "encoding")
    reference_encoding = encoding if reference_encoding is None else reference_encoding
    check_choice(reference_encoding, ENCODINGS, "reference_encoding")
    if len(measured) != len(reference):
        raise UserInputError(f"{names[0]}, {names[1]}: different numbers of patches "
                             f"({len(measured)} and {len(reference)})")
    mkeys, rkeys = _keys(measured), _keys(reference)
    if set(mkeys) != set(rkeys):
        only = next(k for k in mkeys + rkeys if (k in mkeys) != (k in rkeys))
        raise UserInputError(f"{names[0]}, {names[1]}: different patch numbers or names (e.g. patch {only!r} "
                             f"is in only one)")
    if len(measured) < 4:
        raise UserInputError(f"{names[0]}: {len(measured)} patches; a 3x3 matrix needs at least 4")
    for frame, name, enc in zip((measured, reference), names, (encoding, reference_encoding)):
        top = ENCODING_SCALE[enc]
        values = frame[["r", "g", "b"]].to_numpy(float)
        bad = np.argwhere((values < 0) | (values > top)) if top is not None else np.argwhere(~np.isfinite(values))
        if bad.size:
            i, j = bad[0]
            raise UserInputError(f"{name}: row {i + 1}: {'rgb'[j]} = {values[i, j]:g} is outside the "
                                 f"{enc} range 0..{top:g}")
    order = {k: i for i, k in enumerate(rkeys)}
    ref = reference[["r", "g", "b"]].to_numpy(float)[[order[k] for k in mkeys]]
    patch = np.asarray(list(measured["patch"]), dtype=object)
    if all(isinstance(p, (int, np.integer)) for p in patch):
        patch = patch.astype(int)
    M = linearise(measured[["r", "g", "b"]].to_numpy(float), encoding)
    R = linearise(ref, reference_encoding)
    for values, name, which in ((M, names[0], "measured"), (R, names[1], "reference")):
        check_colour_rank(values, f"{name}: the {which} patches", patch)
    check_duplicates(M, R, patch, names)
    return patch, M, R


def _patch_list(patch: Any, index: np.ndarray | None = None) -> str:
    """``patches 1-24`` / ``patches 'dark skin', 'cyan'``: the patches named, runs of numbers joined."""
    labels = list(patch) if index is None else [list(patch)[i] for i in index]
    if labels and all(isinstance(p, (int, np.integer)) for p in labels):
        nums, parts = sorted(int(p) for p in labels), []
        start = prev = nums[0]
        for n in nums[1:] + [None]:
            if n is not None and n == prev + 1:
                prev = n
                continue
            parts.append(f"{start}" if start == prev else f"{start}-{prev}")
            start = prev = n
        text = ", ".join(parts)
    else:
        text = ", ".join(repr(str(p)) for p in labels[:6]) + (", ..." if len(labels) > 6 else "")
    return f"patch{'es' if len(labels) != 1 else ''} {text}"


def check_colour_rank(values: np.ndarray, what: str, patch: Any = None) -> None:
    """Refuse patch colours that span, or nearly span, fewer than three colour dimensions.

    A 3x3 matrix is determined only by colours in general position: patches that are all the
    same colour (rank 1 with black), all grey (r = g = b) or mixtures of two colours give a
    matrix with exit 0 that the data do not determine. The rank is numerical: singular values
    below :data:`RANK_RTOL` of the largest count as zero; below :data:`CONDITION_RTOL` the
    patches are near-duplicates of fewer colours (greys that differ by rounding, one colour at a
    few brightnesses plus noise) and the matrix would be the noise's.

    Parameters
    ----------
    values : ndarray, shape (n, 3)
        Linear RGB of the patches.
    what : str
        The patches, for messages ("m.csv: the measured patches").
    patch : sequence, optional
        The patches' labels, named by the message.

    Raises
    ------
    UserInputError
        Naming the file, the patches, the rank and the kind of degeneracy.

    Examples
    --------
    >>> grey = np.outer(np.linspace(0.1, 0.9, 6), [1.0, 1.0, 1.0])
    >>> check_colour_rank(grey, "m.csv: the measured patches")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: m.csv: the measured patches span 1 of the 3 colour dimensions (all ...
    """
    values = np.asarray(values, float)
    s = np.linalg.svd(values, compute_uv=False)
    rank = int(np.sum(s > RANK_RTOL * s[0])) if s[0] > 0 else 0
    named = f" ({_patch_list(patch)})" if patch is not None else ""
    if rank < 3:
        kind = {0: "all black", 1: "all one colour or grey, at any brightness"}.get(rank, "all mixtures of two colours")
        raise UserInputError(f"{what} span {rank} of the 3 colour dimensions ({kind}){named}: a 3x3 "
                             f"colour-correction matrix is not determined")
    near = int(np.sum(s > CONDITION_RTOL * s[0]))
    if near < 3:
        kind = "near-duplicates of one colour or grey" if near == 1 else "near-mixtures of two colours"
        raise UserInputError(f"{what} nearly span only {near} of the 3 colour dimensions ({kind}; smallest "
                             f"singular value {s[-1] / s[0]:.1e} of the largest, below {CONDITION_RTOL:g}){named}: "
                             f"the matrix would be set by the noise")


def check_duplicates(M: np.ndarray, R: np.ndarray, patch: Any, names: tuple[str, str] = ("measured", "reference"),
                     rtol: float = DUPLICATE_RTOL) -> None:
    """Refuse two patches with the same measured and the same reference colour (one patch given twice).

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.
    patch : sequence
        The patches' labels.
    names : (str, str)
        File names for messages.
    rtol : float
        Closer than this share of the largest value in both tables counts as the same.

    Raises
    ------
    UserInputError
        Naming the two patches.

    Examples
    --------
    >>> M = np.array([[0.2, 0.1, 0.1], [0.1, 0.3, 0.1], [0.1, 0.1, 0.4], [0.2, 0.1, 0.1]])
    >>> check_duplicates(M, M, [1, 2, 3, 4], ("m.csv", "r.csv"))
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: m.csv, r.csv: patches 1 and 4 have the same measured and reference colour ...
    """
    both = np.hstack([np.asarray(M, float), np.asarray(R, float)])
    tol = rtol * max(float(np.max(np.abs(both))), 1e-300)
    gap = np.max(np.abs(both[:, None, :] - both[None, :, :]), axis=2)
    i, j = np.nonzero(np.triu(gap <= tol, k=1))
    if i.size:
        a, b = list(patch)[int(i[0])], list(patch)[int(j[0])]
        raise UserInputError(f"{names[0]}, {names[1]}: patches {a} and {b} have the same measured and reference "
                             f"colour (one patch given twice?); give each patch once")
