"""Colour correction: a 3x3 matrix from measured to reference linear RGB.

After the microscope paper (Ryan et al. 2022, *Appl. Sci.* 12:7827, section 5, Tables
5-8): patches of a colour chart are measured by the camera, both the measured and the
reference values are linearised (8-bit values divided by 255, to the power 2.2), and a
colour-correction matrix ``CCM`` with ``corrected = CCM @ rgb`` is fitted.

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

Metrics: the paper's total absolute error over the 0-255 sRGB values (corrected values
clipped to [0, 1] and encoded with the same power 2.2), and CIEDE2000 per patch
(scikit-image's ``rgb2lab`` and ``deltaE_ciede2000``).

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
from .repeats import execution_of, repeat_options

__all__ = ["ENCODINGS", "METHODS", "GAMMA", "RANK_RTOL", "CCMFit", "table5", "read_patches", "check_patches",
           "check_colour_rank", "linearise", "encode", "fit_colour", "repeat_colour", "colour_metrics", "ccm_problem",
           "apply_ccm", "TABLE6", "TABLE8"]

__getattr__ = renamed(__name__, {"fit_ccm": "fit_colour"})

ENCODINGS = COLOUR_ENCODINGS
GAMMA = 2.2
MAX_SUBSETS = 2_000_000
#: patch colours whose smallest singular value is below this share of the largest span fewer than
#: three colour dimensions (exact degeneracy: an 8-bit chart's rounding leaves ratios far above it)
RANK_RTOL = 1e-6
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
def read_patches(path: str | os.PathLike) -> pd.DataFrame:
    """Read a patch table (CSV columns ``patch, r, g, b``).

    Parameters
    ----------
    path : path

    Returns
    -------
    DataFrame
        ``patch`` (int) and ``r, g, b`` (float).

    Raises
    ------
    InputFileNotFound, UserInputError
        Missing file or column, a value that is not a number (row named), NaN.
    """
    path = Path(path)
    raw = read_text_table(path, "patch table")
    values = numeric_columns(raw, ("patch", "r", "g", "b"), str(path), "patch table")
    out = dict(zip(("patch", "r", "g", "b"), values.T))
    if np.any(out["patch"] != np.round(out["patch"])):
        raise UserInputError(f"{path}: patch numbers must be integers")
    frame = pd.DataFrame(out)
    frame["patch"] = frame["patch"].astype(int)
    if frame["patch"].duplicated().any():
        dup = int(frame["patch"][frame["patch"].duplicated()].iloc[0])
        raise UserInputError(f"{path}: patch {dup} appears twice")
    return frame


def check_patches(measured: pd.DataFrame, reference: pd.DataFrame, encoding: str = "srgb8",
                  names: tuple[str, str] = ("measured", "reference")) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check two patch tables against each other and the encoding; linearise them.

    Parameters
    ----------
    measured, reference : DataFrame
        From :func:`read_patches`.
    encoding : {"srgb8", "linear"}
        ``srgb8``: values 0-255; ``linear``: values 0-1 (as Table 5 prints them).
    names : (str, str)
        File names for messages.

    Returns
    -------
    patch : ndarray of int
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values, in the measured table's patch order.

    Examples
    --------
    >>> t = pd.DataFrame({"patch": [1, 2, 3], "r": [0.1] * 3, "g": [0.2] * 3, "b": [0.3] * 3})
    >>> check_patches(t, t, "linear", ("m.csv", "r.csv"))
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: m.csv: 3 patches; a 3x3 matrix needs at least 4
    """
    if encoding not in ENCODINGS:
        raise UserInputError(f"--encoding: unknown {encoding!r}; expected linear or srgb8")
    if len(measured) != len(reference):
        raise UserInputError(f"{names[0]}, {names[1]}: different numbers of patches "
                             f"({len(measured)} and {len(reference)})")
    if set(measured["patch"]) != set(reference["patch"]):
        diff = sorted(set(measured["patch"]) ^ set(reference["patch"]))
        raise UserInputError(f"{names[0]}, {names[1]}: different patch numbers (e.g. patch {diff[0]} "
                             f"is in only one)")
    if len(measured) < 4:
        raise UserInputError(f"{names[0]}: {len(measured)} patches; a 3x3 matrix needs at least 4")
    top = 255.0 if encoding == "srgb8" else 1.0
    for frame, name in zip((measured, reference), names):
        values = frame[["r", "g", "b"]].to_numpy(float)
        bad = np.argwhere((values < 0) | (values > top))
        if bad.size:
            i, j = bad[0]
            raise UserInputError(f"{name}: row {i + 1}: {'rgb'[j]} = {values[i, j]:g} is outside the "
                                 f"{encoding} range 0..{top:g}")
    ref = reference.set_index("patch").loc[measured["patch"]]
    M = linearise(measured[["r", "g", "b"]].to_numpy(float), encoding)
    R = linearise(ref[["r", "g", "b"]].to_numpy(float), encoding)
    for values, name, which in ((M, names[0], "measured"), (R, names[1], "reference")):
        check_colour_rank(values, f"{name}: the {which} patches")
    return measured["patch"].to_numpy(int), M, R


def check_colour_rank(values: np.ndarray, what: str) -> None:
    """Refuse patch colours that span fewer than three colour dimensions.

    A 3x3 matrix is determined only by colours in general position: patches that are all the
    same colour (rank 1 with black), all grey (r = g = b) or mixtures of two colours give a
    matrix with exit 0 that the data do not determine. The rank is numerical: singular values
    below :data:`RANK_RTOL` of the largest count as zero.

    Parameters
    ----------
    values : ndarray, shape (n, 3)
        Linear RGB of the patches.
    what : str
        The patches, for messages ("m.csv: the measured patches").

    Raises
    ------
    UserInputError
        Naming the file, the rank and the kind of degeneracy.

    Examples
    --------
    >>> grey = np.outer(np.linspace(0.1, 0.9, 6), [1.0, 1.0, 1.0])
    >>> check_colour_rank(grey, "m.csv: the measured patches")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: m.csv: the measured patches span 1 of the 3 colour dimensions (all ...
    """
    s = np.linalg.svd(np.asarray(values, float), compute_uv=False)
    rank = int(np.sum(s > RANK_RTOL * s[0])) if s[0] > 0 else 0
    if rank < 3:
        kind = {0: "all black", 1: "all one colour or grey, at any brightness"}.get(rank, "all mixtures of two colours")
        raise UserInputError(f"{what} span {rank} of the 3 colour dimensions ({kind}): a 3x3 colour-correction "
                             f"matrix is not determined")


def linearise(values: np.ndarray, encoding: str = "srgb8") -> np.ndarray:
    """Linear RGB as the paper computes it: ``(v / 255) ** 2.2`` (``srgb8``) or as given.

    Parameters
    ----------
    values : array_like
        Colour values (any shape).
    encoding : {"srgb8", "linear"}
        ``"srgb8"``: 0-255 display values; ``"linear"``: already linear, returned as floats.

    Returns
    -------
    ndarray
        Linear RGB, same shape.

    Examples
    --------
    >>> linearise(np.array([255.0, 0.0])).tolist()
    [1.0, 0.0]
    """
    v = np.asarray(values, dtype=float)
    return (v / 255.0) ** GAMMA if encoding == "srgb8" else v


def encode(linear: np.ndarray) -> np.ndarray:
    """Display values in [0, 1]: clipped linear values to the power ``1/2.2``.

    Parameters
    ----------
    linear : array_like
        Linear RGB values (any shape).

    Returns
    -------
    ndarray
        The display values, same shape, in [0, 1].

    Examples
    --------
    >>> encode(np.array([1.5, -0.1])).tolist()
    [1.0, 0.0]
    """
    return np.clip(np.asarray(linear, float), 0.0, 1.0) ** (1.0 / GAMMA)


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
        ``nfev``, ``time_s`` and the optimiser's result for PSO.
    """

    ccm: np.ndarray
    dropped: list[int]
    loss: float
    method: str
    info: dict = field(default_factory=dict)


def _pinv(M: np.ndarray, R: np.ndarray) -> np.ndarray:
    return (np.linalg.pinv(M) @ R).T


def _trimmed(M: np.ndarray, R: np.ndarray, k: int) -> tuple[np.ndarray, list[int], float]:
    """Best subset of ``n - k`` patches, all subsets at once (rank-k updates of the normal equations)."""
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
        X = np.linalg.solve(Gs + 1e-15 * np.eye(3), Bs)  # X = C^T for each subset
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


def fit_colour(M: np.ndarray, R: np.ndarray, method: str = "trimmed", outliers: int = 0, *, seed=None,
               options: dict | None = None, max_iter: int = 5000, where: str = "patches") -> CCMFit:
    """Fit the colour-correction matrix.

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.
    method : {"trimmed", "pinv", "pso"}
    outliers : int
        Patches that may be dropped (0..5 as in the paper; ``pinv`` takes none).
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

    Raises
    ------
    UserInputError
        A bad method or outlier count, or patches kept that span fewer than three colour
        dimensions (:func:`check_colour_rank`).

    Examples
    --------
    >>> m, r = table5()
    >>> fit_colour(m, r, "trimmed", 1).dropped
    [15]
    """
    M = np.asarray(M, float)
    R = np.asarray(R, float)
    k = int(outliers)
    fitter = choose(METHODS, method)
    if not 0 <= k <= M.shape[0] - 4:
        raise UserInputError(f"--outliers: {k} of {M.shape[0]} patches leaves fewer than 4")
    if method == "pinv" and k:
        raise UserInputError("--outliers: the pseudo-inverse drops no patches (use --method trimmed or pso)")
    fit = fitter(M, R, k, method, seed=seed, options=options, max_iter=max_iter)
    if fit.dropped:
        kept = np.setdiff1d(np.arange(M.shape[0]), fit.dropped)
        check_colour_rank(M[kept], f"{where}: the {kept.size} patches kept (with {k} outliers dropped)")
    return fit


def _fit_closed(M, R, k, method, *, seed, options, max_iter) -> CCMFit:
    """``pinv`` and ``trimmed``: the closed form (with ``k`` patches dropped by the trimmed search)."""
    import time

    start = time.perf_counter()
    C, dropped, loss = _trimmed(M, R, k)
    return CCMFit(C, dropped, loss, method, {"time_s": time.perf_counter() - start})


def _fit_pso(M, R, k, method, *, seed, options, max_iter) -> CCMFit:
    """``pso``: the paper's PSO (preset ``microscope-colour``, Table 7) on the trimmed loss."""
    opts = {"preset": "microscope-colour", "max_iter": max_iter, **(options or {})}
    res = minimize(ccm_problem(M, R, k), method="pso", seed=seed, options=opts)
    return _from_search(res, M, R, k, method)


#: the fits, name -> ``fn(M, R, k, method, *, seed, options, max_iter) -> CCMFit``; the names are
#: :data:`microcal.choices.COLOUR_METHODS`
METHODS = {"trimmed": _fit_closed, "pinv": _fit_closed, "pso": _fit_pso}


def _from_search(res, M, R, k, method) -> CCMFit:
    C = np.asarray(res.x, float).reshape(3, 3)
    per_patch = np.sum((M @ C.T - R) ** 2, axis=1)
    dropped = sorted(np.argsort(per_patch)[M.shape[0] - k:].tolist()) if k else []
    return CCMFit(C, dropped, float(res.fun), method,
                  {"time_s": float(res.time_s), "nfev": int(res.nfev), "nit": int(res.nit), "result": res})



def repeat_colour(M: np.ndarray, R: np.ndarray, method: str = "trimmed", outliers: int = 0, runs: int = 10, *,
                  seed: int = 0, where: str = "patches", execution: Execution | None = None,
                  checkpoint: Any = None) -> list[CCMFit]:
    """The fit repeated over ``runs`` derived seeds: PSO through :func:`swarmfit.repeat` (the
    problem sent as a :class:`swarmfit.study.ProblemSpec`, built where the runs go), the closed
    forms once per seed (the same fit, timed anew).

    Parameters
    ----------
    M, R, method, outliers, where
        As :func:`fit_colour`.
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
        fits = [fit_colour(M, R, method, outliers, where=where) for _ in seeds]
        for f, s in zip(fits, seeds):
            f.info["seed"] = int(s)
        return fits
    spec = ProblemSpec("ccm", ccm_problem, {"M": M, "R": R, "k": outliers})
    study = repeat("pso", spec, runs=runs, seed=seed, options={"preset": "microscope-colour", "max_iter": 5000},
                   keep_traces=False, checkpoint=checkpoint, **repeat_options(execution))
    fits = []
    for row in study.table.itertuples():
        fit = CCMFit(np.asarray(row.x, float).reshape(3, 3), [], float(row.fun), "pso",
                     {"time_s": float(row.time_s), "nfev": int(row.nfev), "seed": int(row.seed)})
        per_patch = np.sum((M @ fit.ccm.T - R) ** 2, axis=1)
        worst_first = np.argsort(per_patch)[M.shape[0] - outliers:]
        fit.dropped = sorted(worst_first.tolist()) if outliers else []
        fits.append(fit)
    return fits

# ----------------------------------------------------------------------- metrics
def colour_metrics(ccm: np.ndarray, M: np.ndarray, R: np.ndarray) -> dict:
    """The paper's total absolute 0-255 error and CIEDE2000 per patch, over every patch.

    Parameters
    ----------
    ccm : ndarray, shape (3, 3)
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.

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
    from skimage.color import deltaE_ciede2000, rgb2lab  # heavy; only for the metrics

    corrected = encode(np.asarray(M, float) @ np.asarray(ccm, float).T)
    reference = encode(R)
    abs_err = np.abs(255.0 * corrected - 255.0 * reference).sum(axis=1)
    de = deltaE_ciede2000(rgb2lab(reference[None]), rgb2lab(corrected[None]))[0]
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
    from skimage.color import deltaE_ciede2000, rgb2lab

    corrected = encode(np.einsum("nij,pj->npi", ccms, M))
    ref = rgb2lab(encode(R)[None])
    return deltaE_ciede2000(np.broadcast_to(ref, corrected.shape), rgb2lab(corrected)).mean(axis=1)


def apply_ccm(image: np.ndarray, ccm: np.ndarray, encoding: str = "srgb8") -> np.ndarray:
    """Apply a CCM to an 8- or 16-bit (or float) image, in the encoding it was fitted in.

    ``srgb8``: pixel values scaled to [0, 1] by the dtype's maximum are linearised (power
    2.2), corrected, clipped and re-encoded; ``linear``: corrected directly. The dtype and
    any alpha channel are kept.

    Parameters
    ----------
    image : ndarray, shape (h, w, 3|4)
    ccm : ndarray, shape (3, 3)
    encoding : {"srgb8", "linear"}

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
    lin = rgb ** GAMMA if encoding == "srgb8" else rgb
    out = np.clip(lin @ np.asarray(ccm, float).T, 0.0, 1.0)
    if encoding == "srgb8":
        out = out ** (1.0 / GAMMA)
    result = img.copy()
    result[..., :3] = np.round(out * top).astype(img.dtype) if integer else out.astype(img.dtype)
    return result
