"""Colour-correction models beside the 3x3 matrix, a CIEDE2000 fit and leave-one-patch-out choice.

A model expands each linear RGB colour into terms and a ``3 x T`` matrix maps the terms to the
corrected colour, ``corrected = C @ terms(rgb)``; the 3x3 matrix is the model whose terms are
``r, g, b``. Models (:data:`MODELS`):

``"3x3"``
    ``r, g, b`` (the paper's matrix).
``"rp2"``, ``"rp3"``
    Root-polynomials of degree 2 and 3 (Finlayson, Mackiewicz & Hurlbert 2015, *IEEE TIP*
    24:1460): every monomial of degree ``d <= D`` to the power ``1/d``
    (``sqrt(rg)``, ``cbrt(r g^2)``, ...), so that the model scales with exposure as the 3x3
    does; 6 and 13 terms.
``"affine"``
    ``r, g, b, 1``: the 3x3 with an offset (a black level left in the measurement).
``"cheung5"``, ``"cheung7"``, ``"cheung8"``, ``"cheung10"``, ``"cheung11"``
    Polynomials with an offset after Cheung, Westland, Connah & Ripamonti 2004 (*Coloration
    Technology* 120:19): ``r, g, b, rgb, 1`` (5), ``r, g, b, rg, rb, gb, 1`` (7), the same with
    ``rgb`` (8), with ``r^2, g^2, b^2`` (10) and with both (11).

Powers of products are sign-preserving (``sign(x) |x|^p``): noisy dark patches may be negative.

:func:`loo_delta_e` is the leave-one-patch-out mean CIEDE2000 of a model and fit (closed form for
least squares: the prediction without a patch is ``r - e / (1 - h)`` with ``h`` its leverage);
:func:`choose_model` picks the model with the lowest (``--model auto``). :func:`fit_ciede2000`
minimises the mean CIEDE2000 over the patches, from the least-squares matrix.

Examples
--------
>>> from microcal.colour import table5
>>> m, r = table5()
>>> terms(m, "rp2").shape, TERM_NAMES["rp2"][3]
((24, 6), 'sqrt(rg)')
>>> round(loo_delta_e(m, r, "3x3"), 2) > 0
True
"""
from __future__ import annotations

import time
from typing import Callable

import numpy as np

from swarmfit.errors import UserInputError

from .space import delta_e00, linear_to_lab

__all__ = ["MODELS", "TERM_NAMES", "terms", "fit_least_squares", "fit_ciede2000", "loo_predictions",
           "loo_delta_e", "choose_model", "MODEL_CHOICES"]


def _spow(x: np.ndarray, p: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** p


def _rgb(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return M[..., 0], M[..., 1], M[..., 2]


def _linear(M):
    return [*_rgb(M)]


def _affine(M):
    r, g, b = _rgb(M)
    return [r, g, b, np.ones_like(r)]


def _root2(M):
    r, g, b = _rgb(M)
    return [r, g, b, _spow(r * g, 1 / 2), _spow(g * b, 1 / 2), _spow(r * b, 1 / 2)]


def _root3(M):
    r, g, b = _rgb(M)
    third = [_spow(x, 1 / 3) for x in (r * g * g, g * b * b, r * b * b, g * r * r, b * g * g, b * r * r, r * g * b)]
    return _root2(M) + third


def _cheung(n: int) -> Callable:
    def expand(M):
        r, g, b = _rgb(M)
        one = np.ones_like(r)
        cross = [r * g, r * b, g * b]
        squares = [r * r, g * g, b * b]
        return {5: [r, g, b, r * g * b, one], 7: [r, g, b, *cross, one], 8: [r, g, b, *cross, r * g * b, one],
                10: [r, g, b, *cross, *squares, one], 11: [r, g, b, *cross, *squares, r * g * b, one]}[n]
    return expand


#: model name -> expansion (a list of term arrays of an ``(..., 3)`` array)
MODELS: dict[str, Callable] = {"3x3": _linear, "affine": _affine, "rp2": _root2, "rp3": _root3,
                               **{f"cheung{n}": _cheung(n) for n in (5, 7, 8, 10, 11)}}
#: the names ``--model`` takes: the models and ``auto`` (:data:`microcal.choices.COLOUR_MODELS`)
MODEL_CHOICES = (*MODELS, "auto")
_ROOT2 = ["r", "g", "b", "sqrt(rg)", "sqrt(gb)", "sqrt(rb)"]
_CROSS = ["rg", "rb", "gb"]
#: model name -> its terms' names, in the matrix's column order
TERM_NAMES: dict[str, list[str]] = {
    "3x3": ["r", "g", "b"], "affine": ["r", "g", "b", "1"], "rp2": _ROOT2,
    "rp3": _ROOT2 + ["cbrt(rgg)", "cbrt(gbb)", "cbrt(rbb)", "cbrt(grr)", "cbrt(bgg)", "cbrt(brr)", "cbrt(rgb)"],
    "cheung5": ["r", "g", "b", "rgb", "1"], "cheung7": ["r", "g", "b", *_CROSS, "1"],
    "cheung8": ["r", "g", "b", *_CROSS, "rgb", "1"], "cheung10": ["r", "g", "b", *_CROSS, "rr", "gg", "bb", "1"],
    "cheung11": ["r", "g", "b", *_CROSS, "rr", "gg", "bb", "rgb", "1"]}


def terms(M: np.ndarray, model: str = "3x3") -> np.ndarray:
    """The model's terms of linear RGB colours.

    Parameters
    ----------
    M : array_like, shape (..., 3)
        Linear RGB.
    model : str
        One of :data:`MODELS`.

    Returns
    -------
    ndarray, shape (..., T)

    Examples
    --------
    >>> terms(np.array([[0.25, 1.0, 0.04]]), "rp2").round(3).tolist()
    [[0.25, 1.0, 0.04, 0.5, 0.2, 0.1]]
    """
    from ..choices import choose

    expand = choose(MODELS, model, "model")
    return np.stack(expand(np.asarray(M, float)), axis=-1)


def fit_least_squares(X: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The ``3 x T`` matrix minimising the squared linear error (pseudo-inverse).

    Parameters
    ----------
    X : ndarray, shape (n, T)
        Terms of the measured patches.
    R : ndarray, shape (n, 3)
        Linear reference values.

    Returns
    -------
    ndarray, shape (3, T)

    Examples
    --------
    >>> X = np.eye(3)[[0, 1, 2, 0]]
    >>> fit_least_squares(X, X).round(6).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return (np.linalg.pinv(np.asarray(X, float)) @ np.asarray(R, float)).T


def _delta_e_lab(lab_ref: np.ndarray, pred_linear: np.ndarray) -> np.ndarray:
    from skimage.color import deltaE_ciede2000


    return deltaE_ciede2000(np.broadcast_to(lab_ref, pred_linear.shape), linear_to_lab(pred_linear))


def fit_ciede2000(X: np.ndarray, R: np.ndarray, start: np.ndarray | None = None, *, max_nfev: int = 200,
                  ftol: float = 1e-3
                  ) -> tuple[np.ndarray, dict]:
    """The matrix minimising the mean CIEDE2000 over the patches, from the least-squares one.

    SciPy's trust-region least squares on the residuals ``sqrt(dE_i)`` (their sum of squares is
    the summed CIEDE2000), with a forward-difference Jacobian computed for every entry at once.

    Parameters
    ----------
    X : ndarray, shape (n, T)
        Terms of the measured patches.
    R : ndarray, shape (n, 3)
        Linear reference values.
    start : ndarray, shape (3, T), optional
        Starting matrix (default least squares, :func:`fit_least_squares`).
    max_nfev : int
        Iteration cap of the solver.

    Returns
    -------
    C : ndarray, shape (3, T)
    info : dict
        ``mean_delta_e00`` at the start and the end, ``nfev``, ``time_s``.

    Examples
    --------
    >>> from microcal.colour import table5
    >>> m, r = table5()
    >>> C, info = fit_ciede2000(m, r)
    >>> bool(info["mean_delta_e00"] <= info["start_mean_delta_e00"])
    True
    """
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    X, R = np.asarray(X, float), np.asarray(R, float)

    lab = linear_to_lab(R)
    C0 = fit_least_squares(X, R) if start is None else np.asarray(start, float)
    shape = C0.shape
    step = 1e-6

    def resid(c):
        return np.sqrt(_delta_e_lab(lab, X @ c.reshape(shape).T) + 1e-12)

    def jac(c):
        base = X @ c.reshape(shape).T                                   # (n, 3)
        f0 = resid(c)
        # entry (i, t) moves output channel i of every patch by step * X[:, t]
        pert = np.broadcast_to(base, (shape[0], shape[1], *base.shape)).copy()
        for i in range(shape[0]):
            pert[i, :, :, i] += step * X.T
        f = np.sqrt(_delta_e_lab(lab, pert) + 1e-12)                    # (3, T, n)
        return ((f - f0) / step).reshape(-1, X.shape[0]).T

    start_de = float(np.mean(resid(C0.ravel()) ** 2))
    res = least_squares(resid, C0.ravel(), jac=jac, method="trf", max_nfev=max_nfev, x_scale="jac", ftol=ftol,
                        xtol=1e-8, gtol=1e-8)
    C = res.x.reshape(shape)
    end_de = float(np.mean(resid(res.x) ** 2))
    if end_de > start_de:                                             # never worse than its start
        C, end_de = C0, start_de
    return C, {"start_mean_delta_e00": start_de, "mean_delta_e00": end_de, "nfev": int(res.nfev),
               "time_s": time.perf_counter() - t0}


def loo_predictions(X: np.ndarray, R: np.ndarray, objective: str = "least-squares") -> np.ndarray:
    """Each patch's corrected colour from the matrix fitted to the other patches.

    Parameters
    ----------
    X : ndarray, shape (n, T)
        Terms of the measured patches.
    R : ndarray, shape (n, 3)
        Linear reference values.
    objective : {"least-squares", "ciede2000"}
        Least squares (closed form through the leverages) or :func:`fit_ciede2000` refitted
        without each patch, started from that patch's least-squares fit.

    Returns
    -------
    ndarray, shape (n, 3)
        ``inf`` rows where the others do not determine the matrix (a leverage of 1).

    Examples
    --------
    >>> from microcal.colour import table5
    >>> m, r = table5()
    >>> p = loo_predictions(m, r)
    >>> C = fit_least_squares(np.delete(m, 4, 0), np.delete(r, 4, 0))
    >>> bool(np.allclose(p[4], C @ m[4]))
    True
    """
    X, R = np.asarray(X, float), np.asarray(R, float)
    n = X.shape[0]
    P = np.linalg.pinv(X)
    h = np.einsum("it,ti->i", X, P)
    E = R - X @ (P @ R)
    with np.errstate(divide="ignore", invalid="ignore"):
        pred = np.where((h < 1 - 1e-9)[:, None], R - E / (1 - h)[:, None], np.inf)
    if objective == "least-squares":
        return pred
    out = np.full_like(pred, np.inf)
    for i in range(n):
        if not np.all(np.isfinite(pred[i])):
            continue
        keep = np.arange(n) != i
        C, _ = fit_ciede2000(X[keep], R[keep], fit_least_squares(X[keep], R[keep]))
        out[i] = C @ X[i]
    return out


def loo_delta_e(M: np.ndarray, R: np.ndarray, model: str = "3x3", objective: str = "least-squares") -> float:
    """Leave-one-patch-out mean CIEDE2000 of a model and objective.

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values.
    model : str
        One of :data:`MODELS`.
    objective : {"least-squares", "ciede2000"}

    Returns
    -------
    float
        ``inf`` when a patch's left-out fit is not determined.

    Examples
    --------
    >>> from microcal.colour import table5
    >>> m, r = table5()
    >>> bool(loo_delta_e(m, r, "3x3") > 0)
    True
    """

    pred = loo_predictions(terms(M, model), R, objective)
    if not np.all(np.isfinite(pred)):
        return float("inf")
    return float(np.mean(delta_e00(np.asarray(R, float), pred)))


def choose_model(M: np.ndarray, R: np.ndarray, objective: str = "least-squares",
                 models: tuple[str, ...] | None = None, where: str = "patches") -> tuple[str, list[dict]]:
    """The model with the lowest leave-one-patch-out mean CIEDE2000 (``--model auto``).

    A model is a candidate when every left-out fit has at least two more patches than it has
    terms.

    Parameters
    ----------
    M, R : ndarray, shape (n, 3)
        Linear measured and reference values (the patches kept).
    objective : {"least-squares", "ciede2000"}
    models : tuple of str, optional
        Candidates (default every model of :data:`MODELS`).
    where : str
        The measured file, for messages.

    Returns
    -------
    model : str
    table : list of dict
        ``model``, ``terms``, ``loo_delta_e00`` per candidate, in the order tried.

    Raises
    ------
    UserInputError
        Too few patches for any candidate.

    Examples
    --------
    >>> from microcal.colour import table5
    >>> m, r = table5()
    >>> best, table = choose_model(m, r)
    >>> best in MODELS, len(table) == len(MODELS)
    (True, True)
    """
    n = np.asarray(M).shape[0]
    table = [{"model": name, "terms": len(TERM_NAMES[name]), "loo_delta_e00": loo_delta_e(M, R, name, objective)}
             for name in (models or tuple(MODELS)) if len(TERM_NAMES[name]) <= n - 3]
    finite = [row for row in table if np.isfinite(row["loo_delta_e00"])]
    if not finite:
        raise UserInputError(f"{where}: {n} patches are too few to compare models by leaving one out")
    return min(finite, key=lambda row: row["loo_delta_e00"])["model"], table
