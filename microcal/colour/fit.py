"""Colour correction: a 3x3 matrix from measured to reference linear RGB.

After the microscope paper (Ryan et al. 2022, *Appl. Sci.* 12:7827, section 5, Tables
5-8): patches of a colour chart are measured by the camera, both the measured and the
reference values are linearised, and a colour-correction matrix ``CCM`` with
``corrected = CCM @ rgb`` is fitted.

Encodings and CIEDE2000 are :mod:`microcal.colour.space`'s, patch tables
:mod:`microcal.colour.patches`', the models beside the 3x3 :mod:`microcal.colour.models`'.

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
    100 cycles; per particle the ``k`` worst patches are dropped from the loss), then polished
    by least squares on the patches it kept and compared with the closed form.
``"ciede2000"``
    The mean CIEDE2000 minimised from the least-squares matrix.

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
from dataclasses import dataclass, field
from itertools import combinations
from typing import Any

import numpy as np

from swarmfit import Problem, minimize
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.rng import spawn_seeds

from ..choices import choose
from ..repeats import repeat_options
from .models import choose_model, fit_ciede2000, loo_delta_e, terms
from .patches import RANK_RTOL, check_colour_rank, table5  # noqa: F401  (table5: the examples' data)
from .space import GAMMA, delta_e00, encode, srgb_decode

__all__ = ["METHODS", "MAX_SUBSETS", "CCMFit", "fit_colour", "repeat_colour", "predict", "polish",
           "check_against_closed_form", "colour_metrics", "mean_delta_e", "ccm_problem", "apply_ccm"]

MAX_SUBSETS = 2_000_000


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
        The model (:data:`microcal.colour.models.MODELS`); ``ccm`` is ``3 x T`` for its ``T`` terms.
    """

    ccm: np.ndarray
    dropped: list[int]
    loss: float
    method: str
    info: dict = field(default_factory=dict)
    model: str = "3x3"

    def estimate(self):
        """The fit for :func:`swarmfit.fit_report.fit_report` (``microcal colour --report``): the
        matrix entries ``c<row><term>`` and how the fit ended. No standard errors (the patches'
        errors are no independent noise); the intervals are the posterior's (``--posterior``).

        Returns
        -------
        swarmfit.fit_report.Estimate

        Examples
        --------
        >>> from swarmfit.fit_report import fit_report
        >>> fit = CCMFit(np.eye(3), [], 0.0, "pinv")
        >>> fit_report(fit.estimate()).splitlines()[-1]
        '    c22:  1'
        """
        from swarmfit.fit_report import Estimate

        C = np.asarray(self.ccm, dtype=float)
        info = [("method", self.method), ("model", self.model), ("loss", f"{self.loss:.6g}"),
                ("dropped patches", ", ".join(str(i + 1) for i in self.dropped) or "none")]
        if "loo_delta_e00" in self.info:
            info.append(("leave-one-out CIEDE2000", f"{self.info['loo_delta_e00']:.4g}"))
        info.append(("intervals", "the posterior's (--posterior)"))
        names = [f"c{i}{j}" for i in range(C.shape[0]) for j in range(C.shape[1])]
        return Estimate(names, C.ravel(), None, None, info)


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
        raise UserInputError(f"outliers {k}: {count} subsets of {n} patches are too many for the exact "
                             f"trimmed fit; use --method pso", parameter="outliers")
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
        from least squares on them (:func:`microcal.colour.models.fit_ciede2000`).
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
    from ..choices import COLOUR_MODELS, check_choice

    M = np.asarray(M, float)
    R = np.asarray(R, float)
    k = int(outliers)
    fitter = choose(METHODS, method)
    check_choice(model, COLOUR_MODELS, "model")
    if not 0 <= k <= M.shape[0] - 4:
        raise UserInputError(f"outliers: {k} of {M.shape[0]} patches leaves fewer than 4", parameter="outliers")
    if method == "pinv" and k:
        raise UserInputError("outliers: the pseudo-inverse drops no patches (use --method trimmed or pso)",
                             parameter="outliers")
    if method == "pso" and model != "3x3":
        raise UserInputError(f"model {model}: pso searches the 3x3 matrix only (use --method trimmed or ciede2000)",
                             parameter="model")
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

    execution = execution_from_legacy("microcal.colour.repeat_colour", execution)
    choose(METHODS, method)
    seeds = spawn_seeds(seed, runs)
    if method != "pso":
        fits = [fit_colour(M, R, method, outliers, model=model, where=where) for _ in seeds]
        for f, s in zip(fits, seeds):
            f.info["seed"] = int(s)
        return fits
    if model != "3x3":
        raise UserInputError(f"model {model}: pso searches the 3x3 matrix only (use --method trimmed or ciede2000)",
                             parameter="model")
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
        The model ``ccm`` belongs to (:data:`microcal.colour.models.MODELS`).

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
        The model ``ccm`` belongs to (:data:`microcal.colour.models.MODELS`).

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
