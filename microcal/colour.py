"""Colour correction: a 3x3 matrix from measured to reference linear RGB.

After the microscope paper (Ryan et al. 2022, *Appl. Sci.* 12:7827, section 5, Tables
5-8): patches of a colour chart are measured by the camera, both the measured and the
reference values are linearised, and a colour-correction matrix ``CCM`` with
``corrected = CCM @ rgb`` is fitted.

Encodings (``encoding=``, :data:`ENCODINGS`): ``srgb8``, ``srgb16`` and ``srgb`` (0-255,
0-65535, 0-1) are decoded with the IEC 61966-2-1 sRGB transfer function (linear segment
below 0.04045, power 2.4 above); ``gamma2.2-8`` is the paper's ``(v / 255) ** 2.2``;
``linear`` is taken as given, out-of-gamut values (negative, above 1) included, as published
linear references have them. Patches are numbered or named (``dark skin``: the 24 names of
the ColorChecker stand for its patches 1-24, so a named reference matches a numbered
measurement).

Methods (``method=``):

``"pinv"``
    The Moore-Penrose pseudo-inverse (the paper's Table 6, OpenCV ``DECOMP_SVD``).
``"trimmed"`` (default)
    Exact trimmed least squares: the matrix minimising the paper's loss (sum of squared
    linear errors) over the best choice of ``k`` dropped patches, every subset solved at
    once from updated normal equations. ``k = 0`` is the pseudo-inverse.
``"pso"``
    The paper's PSO with outlier rejection (Table 7: NP = 50, velocity +-0.3, c1 = 0.9,
    c2 = 0.5, w = 0.9, entries in (-2.5, 2.5), stop when the loss has not changed for
    100 cycles; per particle the ``k`` worst patches are dropped from the loss).

Metrics: the paper's total absolute error over the 0-255 values (corrected values clipped to
[0, 1] and encoded with the paper's power 2.2), and CIEDE2000 per patch between the linear
values themselves (linear sRGB -> XYZ -> CIELAB, D65, no clipping: out-of-gamut colours keep
their colour; scikit-image's ``deltaE_ciede2000``).

Examples
--------
>>> measured, reference = table5()
>>> fit = fit_colour(measured, reference, "pinv")
>>> np.round(fit.ccm[0], 3).tolist()   # Table 6: 1.855, -0.750, -0.174
[1.857, -0.751, -0.175]
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from swarmfit import Problem, minimize
from swarmfit.csvio import numeric_columns, read_text_table
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution
from swarmfit.rng import spawn_seeds

from .aliases import renamed
from .choices import COLOUR_ENCODINGS, choose
from .colourmodels import choose_model, fit_ciede2000, loo_delta_e, terms
from .repeats import execution_of, repeat_options

__all__ = ["ENCODINGS", "METHODS", "GAMMA", "RANK_RTOL", "CONDITION_RTOL", "COLORCHECKER_NAMES", "CCMFit", "table5",
           "read_patches", "patch_key", "check_patches", "check_colour_rank", "check_duplicates", "linearise",
           "encode", "encode_as", "srgb_decode", "srgb_encode", "linear_to_lab", "delta_e00", "fit_colour",
           "repeat_colour",
           "predict", "polish", "check_against_closed_form", "colour_metrics", "mean_delta_e", "ccm_problem",
           "apply_ccm", "ENCODING_SCALE", "TABLE6", "TABLE8"]

__getattr__ = renamed(__name__, {"fit_ccm": "fit_colour"})

ENCODINGS = COLOUR_ENCODINGS
#: full scale of each encoding's values (``None``: linear, any finite value)
ENCODING_SCALE = {"srgb8": 255.0, "srgb16": 65535.0, "srgb": 1.0, "gamma2.2-8": 255.0, "linear": None}
#: the paper's display gamma (``gamma2.2-8`` and its total absolute error)
GAMMA = 2.2
MAX_SUBSETS = 2_000_000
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
                  names: tuple[str, str] = ("measured", "reference")) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    from .choices import check_choice

    check_choice(encoding, ENCODINGS, "--encoding")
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
    top = ENCODING_SCALE[encoding]
    for frame, name in zip((measured, reference), names):
        values = frame[["r", "g", "b"]].to_numpy(float)
        bad = np.argwhere((values < 0) | (values > top)) if top is not None else np.argwhere(~np.isfinite(values))
        if bad.size:
            i, j = bad[0]
            raise UserInputError(f"{name}: row {i + 1}: {'rgb'[j]} = {values[i, j]:g} is outside the "
                                 f"{encoding} range 0..{top:g}")
    order = {k: i for i, k in enumerate(rkeys)}
    ref = reference[["r", "g", "b"]].to_numpy(float)[[order[k] for k in mkeys]]
    patch = np.asarray(list(measured["patch"]), dtype=object)
    if all(isinstance(p, (int, np.integer)) for p in patch):
        patch = patch.astype(int)
    M = linearise(measured[["r", "g", "b"]].to_numpy(float), encoding)
    R = linearise(ref, encoding)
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


def srgb_decode(values: np.ndarray) -> np.ndarray:
    """Linear values of sRGB-encoded values in [0, 1]: the IEC 61966-2-1 transfer function.

    Parameters
    ----------
    values : array_like
        Encoded values (any shape), nominally in [0, 1].

    Returns
    -------
    ndarray
        ``v / 12.92`` for ``v <= 0.04045``, else ``((v + 0.055) / 1.055) ** 2.4``.

    Examples
    --------
    >>> srgb_decode(np.array([0.0, 0.04045, 1.0])).round(6).tolist()
    [0.0, 0.003131, 1.0]
    """
    v = np.asarray(values, float)
    return np.where(v <= 0.04045, v / 12.92, ((np.abs(v) + 0.055) / 1.055) ** 2.4)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """sRGB-encoded values of linear values: the inverse of :func:`srgb_decode` (no clipping).

    Parameters
    ----------
    linear : array_like
        Linear values (any shape).

    Returns
    -------
    ndarray
        ``12.92 l`` for ``l <= 0.0031308``, else ``1.055 l ** (1 / 2.4) - 0.055``.

    Examples
    --------
    >>> float(srgb_encode(srgb_decode(np.array(0.5))))
    0.5
    """
    x = np.asarray(linear, float)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.abs(x) ** (1 / 2.4) - 0.055)


def linearise(values: np.ndarray, encoding: str = "srgb8") -> np.ndarray:
    """Linear RGB of patch or pixel values in an encoding (:data:`ENCODINGS`).

    Parameters
    ----------
    values : array_like
        Colour values (any shape).
    encoding : str
        ``"srgb8"``, ``"srgb16"``, ``"srgb"``: values over 255, 65535 or 1 through the sRGB curve
        (:func:`srgb_decode`); ``"gamma2.2-8"``: the paper's ``(v / 255) ** 2.2``; ``"linear"``:
        returned as floats.

    Returns
    -------
    ndarray
        Linear RGB, same shape.

    Examples
    --------
    >>> linearise(np.array([255.0, 0.0])).tolist()
    [1.0, 0.0]
    >>> round(float(linearise(np.array(128.0), "srgb8")), 4), round(float(linearise(np.array(128.0), "gamma2.2-8")), 4)
    (0.2159, 0.2195)
    """
    v = np.asarray(values, dtype=float)
    if encoding == "linear":
        return v
    scaled = v / ENCODING_SCALE[encoding]
    return scaled ** GAMMA if encoding == "gamma2.2-8" else srgb_decode(scaled)


def encode(linear: np.ndarray, curve: str = "gamma2.2") -> np.ndarray:
    """Display values in [0, 1]: clipped linear values encoded by the paper's power ``1/2.2``
    (its total absolute error) or the sRGB curve (``curve="srgb"``).

    Parameters
    ----------
    linear : array_like
        Linear RGB values (any shape).
    curve : {"gamma2.2", "srgb"}

    Returns
    -------
    ndarray
        The display values, same shape, in [0, 1].

    Examples
    --------
    >>> encode(np.array([1.5, -0.1])).tolist()
    [1.0, 0.0]
    """
    x = np.clip(np.asarray(linear, float), 0.0, 1.0)
    return srgb_encode(x) if curve == "srgb" else x ** (1.0 / GAMMA)


def encode_as(linear: np.ndarray, encoding: str) -> np.ndarray:
    """Values in an encoding's own range (the inverse of :func:`linearise`; clipped but for ``linear``).

    Parameters
    ----------
    linear : array_like
    encoding : str
        One of :data:`ENCODINGS`.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> encode_as(linearise(np.array([10.0, 128.0])), "srgb8").round(6).tolist()
    [10.0, 128.0]
    """
    if encoding == "linear":
        return np.asarray(linear, float)
    shown = encode(linear, "gamma2.2" if encoding == "gamma2.2-8" else "srgb")
    return ENCODING_SCALE[encoding] * shown


#: linear sRGB (D65) -> CIE XYZ, IEC 61966-2-1
_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
_D65_WHITE = _RGB_TO_XYZ.sum(axis=1)


def linear_to_lab(linear: np.ndarray) -> np.ndarray:
    """CIELAB (D65 white) of linear sRGB values, without clipping (out-of-gamut colours keep theirs).

    Parameters
    ----------
    linear : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)
        ``L*, a*, b*``.

    Examples
    --------
    >>> linear_to_lab(np.array([1.0, 1.0, 1.0])).round(6).tolist()
    [100.0, 0.0, 0.0]
    """
    xyz = np.asarray(linear, float) @ _RGB_TO_XYZ.T / _D65_WHITE
    eps = (6 / 29) ** 3
    f = np.where(xyz > eps, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)


def delta_e00(a_linear: np.ndarray, b_linear: np.ndarray) -> np.ndarray:
    """CIEDE2000 between linear sRGB colours (:func:`linear_to_lab`, scikit-image's ``deltaE_ciede2000``).

    Parameters
    ----------
    a_linear, b_linear : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> float(delta_e00(np.array([0.2, 0.3, 0.4]), np.array([0.2, 0.3, 0.4])))
    0.0
    """
    from skimage.color import deltaE_ciede2000  # only for the metrics

    return deltaE_ciede2000(linear_to_lab(a_linear), linear_to_lab(b_linear))


# ----------------------------------------------------------------------- fits
@dataclass
class CCMFit:
    """A fitted colour-correction matrix.

    Attributes
    ----------
    ccm : ndarray, shape (3, 3)
        ``corrected = ccm @ rgb`` (linear RGB).
    dropped : list of int
        0-based indices of the patches left out as outliers.
    loss : float
        The paper's loss over the kept patches (sum of squared linear errors).
    method : str
    info : dict
        ``nfev``, ``time_s`` and the optimiser's result for PSO; ``loo_delta_e00`` (the
        leave-one-patch-out mean CIEDE2000 over the kept patches) from :func:`fit_colour`,
        ``models`` (every candidate's) with ``model="auto"``.
    model : str
        The model (:data:`microcal.colourmodels.MODELS`); ``ccm`` is ``3 x T`` for its ``T`` terms.
    """

    ccm: np.ndarray
    dropped: list[int]
    loss: float
    method: str
    info: dict = field(default_factory=dict)
    model: str = "3x3"


def _pinv(M: np.ndarray, R: np.ndarray) -> np.ndarray:
    return (np.linalg.pinv(M) @ R).T


def _trimmed(M: np.ndarray, R: np.ndarray, k: int) -> tuple[np.ndarray, list[int], float]:
    """Best subset of ``n - k`` patches, all subsets at once (rank-k updates of the normal equations);
    ``M`` may be any model's terms (``n x T``)."""
    n = M.shape[0]
    if k == 0:
        C = _pinv(M, R)
        return C, [], float(np.sum((M @ C.T - R) ** 2))
    count = math.comb(n, k)
    if count > MAX_SUBSETS:
        raise UserInputError(f"--outliers {k}: {count} subsets of {n} patches are too many for the exact "
                             f"trimmed fit; use --method pso")
    D = np.array(list(combinations(range(n), k)), dtype=np.intp)
    G = M.T @ M
    B = M.T @ R
    MD, RD = M[D], R[D]
    Gs = G[None] - np.einsum("ski,skj->sij", MD, MD)
    Bs = B[None] - np.einsum("ski,skj->sij", MD, RD)
    with np.errstate(all="ignore"):
        X = np.linalg.solve(Gs + 1e-15 * np.eye(M.shape[1]), Bs)  # X = C^T for each subset
    sse = (np.sum(R * R) - np.einsum("ski,ski->s", RD, RD)) - np.einsum("sij,sij->s", Bs, X)
    sse = np.where(np.isfinite(sse), sse, np.inf)
    best = int(np.argmin(sse))
    keep = np.setdiff1d(np.arange(n), D[best])
    C = _pinv(M[keep], R[keep])
    return C, D[best].tolist(), float(np.sum((M[keep] @ C.T - R[keep]) ** 2))


def ccm_problem(M: np.ndarray, R: np.ndarray, k: int = 0, bound: float = 2.5) -> Problem:
    """The CCM search as a swarmfit problem: nine entries, the paper's loss with outlier rejection.

    The loss of a matrix is the sum over patches of the squared linear error, after
    dropping its ``k`` largest patch losses (the paper's section 5).

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.
    k : int
        Patches dropped per evaluation.
    bound : float
        Entries in ``(-bound, bound)`` (Table 7: 2.5).

    Returns
    -------
    Problem

    Examples
    --------
    >>> m, r = table5()
    >>> p = ccm_problem(m, r)
    >>> p.dim, bool(p.fun(np.eye(3).reshape(1, 9))[0] > 0)
    (9, True)
    """
    keep_n = M.shape[0] - k

    def fun(X):
        C = X.reshape(-1, 3, 3)
        E = np.einsum("nij,pj->npi", C, M) - R[None]
        per_patch = np.einsum("npi,npi->np", E, E)
        if k:
            per_patch = np.partition(per_patch, keep_n - 1, axis=1)[:, :keep_n]
        return per_patch.sum(axis=1)

    names = [f"c{i}{j}" for i in range(3) for j in range(3)]
    return Problem(fun=fun, bounds=[(-bound, bound)] * 9, names=names, name=f"ccm-k{k}")


def fit_colour(M: np.ndarray, R: np.ndarray, method: str = "trimmed", outliers: int = 0, *, model: str = "3x3",
               seed=None, options: dict | None = None, max_iter: int = 5000, where: str = "patches") -> CCMFit:
    """Fit a colour-correction model: the 3x3 matrix (default) or another model's ``3 x T`` matrix.

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.
    method : {"trimmed", "pinv", "pso", "ciede2000"}
        ``ciede2000``: the matrix minimising the mean CIEDE2000 over the kept patches, started
        from least squares on them (:func:`microcal.colourmodels.fit_ciede2000`).
    outliers : int
        Patches that may be dropped (0..5 as in the paper; ``pinv`` takes none).
    model : str
        One of :data:`microcal.choices.COLOUR_MODELS`; ``"auto"`` takes the model (and, for
        ``ciede2000``, the least-squares or the CIEDE2000 fit) with the lowest leave-one-patch-out
        mean CIEDE2000 over the kept patches (outliers are those of the 3x3 trimmed fit).
        ``pso`` searches the 3x3 matrix only.
    seed : int or Generator, optional
        For PSO.
    options : dict, optional
        PSO options (default the ``microscope-colour`` preset, Table 7).
    max_iter : int
        PSO iteration cap besides the 100-cycle stall rule.
    where : str
        The measured file, for messages.

    Returns
    -------
    CCMFit
        ``info['loo_delta_e00']``: the leave-one-patch-out mean CIEDE2000 of the model and fit on
        the kept patches (for ``pso``, of least squares on them, which its polish ends at).

    Raises
    ------
    UserInputError
        A bad method, model or outlier count, or patches kept that span fewer than three colour
        dimensions (:func:`check_colour_rank`) or too few for the model's terms.

    Examples
    --------
    >>> m, r = table5()
    >>> fit_colour(m, r, "trimmed", 1).dropped
    [15]
    >>> fit = fit_colour(m, r, model="rp2")
    >>> fit.ccm.shape, bool(fit.info["loo_delta_e00"] > 0)
    ((3, 6), True)
    """
    from .choices import COLOUR_MODELS, check_choice

    M = np.asarray(M, float)
    R = np.asarray(R, float)
    k = int(outliers)
    fitter = choose(METHODS, method)
    check_choice(model, COLOUR_MODELS, "model")
    if not 0 <= k <= M.shape[0] - 4:
        raise UserInputError(f"--outliers: {k} of {M.shape[0]} patches leaves fewer than 4")
    if method == "pinv" and k:
        raise UserInputError("--outliers: the pseudo-inverse drops no patches (use --method trimmed or pso)")
    if method == "pso" and model != "3x3":
        raise UserInputError(f"--model {model}: pso searches the 3x3 matrix only (use --method trimmed or ciede2000)")
    if model == "auto":
        return _fit_auto(M, R, method, k, where)
    X = _model_terms(M, model, k, where)
    fit = fitter(X, R, k, method, seed=seed, options=options, max_iter=max_iter)
    fit.model = model
    if fit.dropped:
        kept = np.setdiff1d(np.arange(M.shape[0]), fit.dropped)
        check_colour_rank(M[kept], f"{where}: the {kept.size} patches kept (with {k} outliers dropped)")
    kept = np.setdiff1d(np.arange(M.shape[0]), fit.dropped)
    objective = "ciede2000" if method == "ciede2000" else "least-squares"
    fit.info["loo_delta_e00"] = loo_delta_e(M[kept], R[kept], model, objective)
    return fit


def _model_terms(M: np.ndarray, model: str, k: int, where: str) -> np.ndarray:
    """The model's terms of the measured patches, refused when the patches cannot determine them."""
    X = terms(M, model)
    T = X.shape[1]
    if M.shape[0] - k < T + 1:
        raise UserInputError(f"{where}: {M.shape[0] - k} patches (after {k} outliers) are too few for model "
                             f"{model}'s {T} terms (needs at least {T + 1})")
    s = np.linalg.svd(X, compute_uv=False)
    if T > 3 and s[-1] <= RANK_RTOL * s[0]:
        raise UserInputError(f"{where}: the patches do not determine model {model}'s {T} terms (its terms of "
                             f"these colours are linearly dependent); use a smaller model")
    return X


def _fit_auto(M: np.ndarray, R: np.ndarray, method: str, k: int, where: str) -> CCMFit:
    """``model="auto"``: outliers by the 3x3, then the model (and fit) with the lowest leave-one-out CIEDE2000."""
    dropped = _trimmed(M, R, k)[1] if k else []
    kept = np.setdiff1d(np.arange(M.shape[0]), dropped)
    best, table = choose_model(M[kept], R[kept], where=where)
    for row in table:
        row["fit"] = "least-squares"
    if method == "ciede2000":                      # the CIEDE2000 fit of the three best, kept where it predicts better
        ranked = sorted((r for r in table if np.isfinite(r["loo_delta_e00"])), key=lambda r: r["loo_delta_e00"])
        table += [{"model": r["model"], "terms": r["terms"], "fit": "ciede2000",
                   "loo_delta_e00": loo_delta_e(M[kept], R[kept], r["model"], "ciede2000")} for r in ranked[:3]]
    choice = min((r for r in table if np.isfinite(r["loo_delta_e00"])), key=lambda r: r["loo_delta_e00"])
    fit_method = "ciede2000" if choice["fit"] == "ciede2000" else ("trimmed" if method == "ciede2000" else method)
    fit = fit_colour(M, R, fit_method, k, model=choice["model"], where=where)
    fit.info["models"] = table
    return fit


def predict(ccm: np.ndarray, M: np.ndarray, model: str = "3x3") -> np.ndarray:
    """Corrected linear colours: ``ccm @ terms(rgb)``.

    Parameters
    ----------
    ccm : ndarray, shape (3, T)
    M : ndarray, shape (..., 3)
        Linear measured colours.
    model : str
        The model ``ccm`` belongs to.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> predict(np.eye(3), np.array([[0.1, 0.2, 0.3]])).tolist()
    [[0.1, 0.2, 0.3]]
    """
    return terms(M, model) @ np.asarray(ccm, float).T


def _fit_closed(M, R, k, method, *, seed, options, max_iter) -> CCMFit:
    """``pinv`` and ``trimmed``: the closed form (with ``k`` patches dropped by the trimmed search)."""
    import time

    start = time.perf_counter()
    C, dropped, loss = _trimmed(M, R, k)
    return CCMFit(C, dropped, loss, method, {"time_s": time.perf_counter() - start})


def _fit_de(X, R, k, method, *, seed, options, max_iter) -> CCMFit:
    """``ciede2000``: the trimmed least-squares fit's kept patches, then the mean CIEDE2000 minimised from it."""
    import time

    start = time.perf_counter()
    C0, dropped, _ = _trimmed(X, R, k)
    kept = np.setdiff1d(np.arange(X.shape[0]), dropped)
    C, info = fit_ciede2000(X[kept], R[kept], C0)
    loss = float(np.sum((X[kept] @ C.T - R[kept]) ** 2))
    return CCMFit(C, dropped, loss, method, {**info, "time_s": time.perf_counter() - start})


def _fit_pso(M, R, k, method, *, seed, options, max_iter) -> CCMFit:
    """``pso``: the paper's PSO (preset ``microscope-colour``, Table 7) on the trimmed loss, then
    polished (:func:`polish`) and compared with the closed form (:func:`check_against_closed_form`)."""
    opts = {"preset": "microscope-colour", "max_iter": max_iter, **(options or {})}
    res = minimize(ccm_problem(M, R, k), method="pso", seed=seed, options=opts)
    fit = _from_search(res, M, R, k, method)
    return check_against_closed_form(polish(fit, M, R, k), M, R, k)


def polish(fit: CCMFit, M: np.ndarray, R: np.ndarray, k: int = 0, max_steps: int = 100) -> CCMFit:
    """Least squares on the patches a search kept, repeated until the kept patches stop changing.

    Each step keeps the ``n - k`` patches the matrix fits best and solves least squares on them
    (a concentration step of trimmed least squares): the trimmed loss never rises, so the result
    is at least as good as the swarm's best; with ``k = 0`` it is the pseudo-inverse.

    Parameters
    ----------
    fit : CCMFit
        A search's fit.
    M, R : ndarray, shape (n, 3)
    k : int
        Patches dropped.
    max_steps : int

    Returns
    -------
    CCMFit
        ``info['swarm_loss']`` keeps the search's own loss.

    Examples
    --------
    >>> m, r = table5()
    >>> rough = CCMFit(np.eye(3), [], 1.0, "pso")
    >>> np.allclose(polish(rough, m, r).ccm, fit_colour(m, r, "pinv").ccm)
    True
    """
    n = M.shape[0]
    C, loss = np.asarray(fit.ccm, float), float(fit.loss)
    keep = None
    for _ in range(max_steps):
        per_patch = np.sum((M @ C.T - R) ** 2, axis=1)
        new_keep = np.sort(np.argsort(per_patch, kind="stable")[:n - k])
        if keep is not None and np.array_equal(new_keep, keep):
            break
        keep = new_keep
        C_new = _pinv(M[keep], R[keep])
        new_loss = float(np.sum((M[keep] @ C_new.T - R[keep]) ** 2))
        if new_loss > loss:
            break
        C, loss = C_new, new_loss
    per_patch = np.sum((M @ C.T - R) ** 2, axis=1)
    dropped = sorted(np.argsort(per_patch, kind="stable")[n - k:].tolist()) if k else []
    return CCMFit(C, dropped, float(np.sort(per_patch)[:n - k].sum()), fit.method,
                  {**fit.info, "swarm_loss": float(fit.loss)})


def check_against_closed_form(fit: CCMFit, M: np.ndarray, R: np.ndarray, k: int = 0) -> CCMFit:
    """Say so (a warning, ``info['warning']``) when a search's fit is worse than the exact closed form.

    Parameters
    ----------
    fit : CCMFit
    M, R : ndarray, shape (n, 3)
    k : int
        Patches dropped.

    Returns
    -------
    CCMFit
        The same fit, ``info['closed_form_loss']`` added (absent when the exact trimmed fit has
        too many subsets to compare with).

    Examples
    --------
    >>> import warnings
    >>> m, r = table5()
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     out = check_against_closed_form(CCMFit(np.eye(3), [], 1.0, "pso"), m, r)
    >>> "worse than the closed form" in out.info["warning"], len(caught)
    (True, 1)
    """
    import warnings

    if math.comb(M.shape[0], k) > MAX_SUBSETS:
        return fit
    _, dropped, closed = _trimmed(M, R, k)
    fit.info["closed_form_loss"] = closed
    if fit.loss > closed * (1 + 1e-9) + 1e-15:
        fit.info["warning"] = (f"{fit.method}: the search's loss {fit.loss:.6g} is worse than the closed form's "
                               f"{closed:.6g} (--method trimmed, {k} outliers); use that or more iterations")
        warnings.warn(fit.info["warning"], RuntimeWarning, stacklevel=3)
    return fit


#: the fits, name -> ``fn(M, R, k, method, *, seed, options, max_iter) -> CCMFit``; the names are
#: :data:`microcal.choices.COLOUR_METHODS`
METHODS = {"trimmed": _fit_closed, "pinv": _fit_closed, "pso": _fit_pso, "ciede2000": _fit_de}


def _from_search(res, M, R, k, method) -> CCMFit:
    C = np.asarray(res.x, float).reshape(3, 3)
    per_patch = np.sum((M @ C.T - R) ** 2, axis=1)
    dropped = sorted(np.argsort(per_patch)[M.shape[0] - k:].tolist()) if k else []
    info = {"time_s": float(res.time_s), "nfev": int(res.nfev)}
    if hasattr(res, "nit"):  # a run of swarmfit.minimize (a study's table row has no nit nor result)
        info.update(nit=int(res.nit), result=res)
    return CCMFit(C, dropped, float(res.fun), method, info)



def repeat_colour(M: np.ndarray, R: np.ndarray, method: str = "trimmed", outliers: int = 0, runs: int = 10, *,
                  seed: int = 0, where: str = "patches", execution: Execution | None = None,
                  checkpoint: Any = None, model: str = "3x3") -> list[CCMFit]:
    """The fit repeated over ``runs`` derived seeds: PSO through :func:`swarmfit.repeat` (the
    problem sent as a :class:`swarmfit.study.ProblemSpec`, built where the runs go), the closed
    forms once per seed (the same fit, timed anew).

    Parameters
    ----------
    M, R, method, outliers, where, model
        As :func:`fit_colour` (``pso`` takes the 3x3 model only).
    runs : int
    seed : int
        Study seed (run seeds derive from it, :func:`swarmfit.rng.spawn_seeds`).
    execution : swarmfit.execution.Execution, optional
        Where the PSO runs go: executor, workers, progress bar.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Saves each finished PSO run.

    Returns
    -------
    list of CCMFit
        In run order; each fit's ``info`` holds its ``seed`` and ``time_s``.

    Examples
    --------
    >>> m, r = table5()
    >>> fits = repeat_colour(m, r, "trimmed", 1, runs=2, seed=0)
    >>> [f.dropped for f in fits], fits[0].info["seed"] != fits[1].info["seed"]
    ([[15], [15]], True)
    """
    from swarmfit.study import ProblemSpec, repeat  # study machinery only for repeated runs

    execution = execution_of("microcal.colour.repeat_colour", execution)
    choose(METHODS, method)
    seeds = spawn_seeds(seed, runs)
    if method != "pso":
        fits = [fit_colour(M, R, method, outliers, model=model, where=where) for _ in seeds]
        for f, s in zip(fits, seeds):
            f.info["seed"] = int(s)
        return fits
    if model != "3x3":
        raise UserInputError(f"--model {model}: pso searches the 3x3 matrix only (use --method trimmed or ciede2000)")
    spec = ProblemSpec("ccm", ccm_problem, {"M": M, "R": R, "k": outliers})
    study = repeat("pso", spec, runs=runs, seed=seed, options={"preset": "microscope-colour", "max_iter": 5000},
                   keep_traces=False, checkpoint=checkpoint, **repeat_options(execution))
    fits = []
    for row in study.table.itertuples():
        fit = _from_search(row, M, R, outliers, "pso")
        fit.info["seed"] = int(row.seed)
        fit = check_against_closed_form(polish(fit, M, R, outliers), M, R, outliers)
        kept = np.setdiff1d(np.arange(M.shape[0]), fit.dropped)
        fit.info["loo_delta_e00"] = loo_delta_e(M[kept], R[kept], "3x3")
        fits.append(fit)
    return fits


# ----------------------------------------------------------------------- metrics
def colour_metrics(ccm: np.ndarray, M: np.ndarray, R: np.ndarray, model: str = "3x3") -> dict:
    """The paper's total absolute 0-255 error and CIEDE2000 per patch, over every patch.

    Parameters
    ----------
    ccm : ndarray, shape (3, T)
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.
    model : str
        The model ``ccm`` belongs to (:data:`microcal.colourmodels.MODELS`).

    Returns
    -------
    dict
        ``total_abs_error_255``, ``abs_error_255`` (n,), ``delta_e00`` (n,).

    Examples
    --------
    >>> m, r = table5()
    >>> round(colour_metrics(np.eye(3), r, r)["total_abs_error_255"], 6)
    0.0
    """
    linear = predict(ccm, np.asarray(M, float), model)
    corrected = encode(linear)
    reference = encode(R)
    abs_err = np.abs(255.0 * corrected - 255.0 * reference).sum(axis=1)
    de = delta_e00(np.asarray(R, float), linear)
    return {"total_abs_error_255": float(abs_err.sum()), "abs_error_255": abs_err, "delta_e00": de}


def mean_delta_e(ccms: np.ndarray, M: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Mean CIEDE2000 over patches for a batch of matrices ``ccms[n, 3, 3]``.

    Parameters
    ----------
    ccms : ndarray, shape (n, 3, 3)
        Colour-correction matrices acting on linear RGB column vectors.
    M : ndarray, shape (p, 3)
        Measured linear RGB of the patches.
    R : ndarray, shape (p, 3)
        Reference linear RGB of the patches.

    Returns
    -------
    ndarray, shape (n,)
        Mean CIEDE2000 difference between each corrected chart and the reference.

    Examples
    --------
    >>> m, r = table5()
    >>> mean_delta_e(np.eye(3)[None], r, r).tolist()
    [0.0]
    """
    corrected = np.einsum("nij,pj->npi", ccms, M)
    ref = np.broadcast_to(np.asarray(R, float)[None], corrected.shape)
    return delta_e00(ref, corrected).mean(axis=1)


def apply_ccm(image: np.ndarray, ccm: np.ndarray, encoding: str = "srgb8", model: str = "3x3") -> np.ndarray:
    """Apply a CCM to an 8- or 16-bit (or float) image, in the encoding it was fitted in.

    ``srgb8``, ``srgb16``, ``srgb`` (the sRGB curve) and ``gamma2.2-8`` (power 2.2): pixel values
    scaled to [0, 1] by the dtype's maximum are linearised, corrected, clipped and re-encoded
    with the same curve; ``linear``: corrected directly. The dtype and any alpha channel are kept.

    Parameters
    ----------
    image : ndarray, shape (h, w, 3|4)
    ccm : ndarray, shape (3, T)
    encoding : str
        One of :data:`ENCODINGS`.
    model : str
        The model ``ccm`` belongs to (:data:`microcal.colourmodels.MODELS`).

    Returns
    -------
    ndarray
        Same shape and dtype.

    Examples
    --------
    >>> img = np.full((2, 2, 3), 128, dtype=np.uint8)
    >>> apply_ccm(img, np.eye(3)).tolist() == img.tolist()
    True
    """
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise UserInputError(f"image: expected an RGB or RGBA image, got shape {img.shape}")
    integer = np.issubdtype(img.dtype, np.integer)
    top = float(np.iinfo(img.dtype).max) if integer else 1.0
    rgb = img[..., :3].astype(float) / top
    curve = {"linear": None, "gamma2.2-8": "gamma2.2"}.get(encoding, "srgb")
    lin = rgb if curve is None else (rgb ** GAMMA if curve == "gamma2.2" else srgb_decode(rgb))
    out = np.clip(predict(ccm, lin, model), 0.0, 1.0)
    if curve is not None:
        out = encode(out, curve)
    result = img.copy()
    result[..., :3] = np.round(out * top).astype(img.dtype) if integer else out.astype(img.dtype)
    return result
