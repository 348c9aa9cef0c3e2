"""Height-from-focus calibration: a polynomial from height (mm) to focus position (steps).

After the microscope paper (Ryan et al. 2022, *Appl. Sci.* 12:7827, section 3, Tables 1-3):
a table of ``height_mm, focus_steps`` (the in-focus motor position found at known
heights) is fitted by a polynomial of order 3, 4 or 5, which then gives the lookup table
at any resolution and, inverted, the height of an object from its focus position.

Methods (``method=``):

``"robust"`` (default)
    Soft-L1 M-estimate by IRLS with the scale re-estimated from the residuals (MAD), then
    every point more than 3.5 robust standard deviations off is flagged as an outlier and
    the final fit is least squares on the inliers: outliers are reported, never used.
``"huber"``
    The same with Huber's loss.
``"lts"``
    Least trimmed squares (75 % of the points kept), then the same flagging and refit.
``"lstsq"``
    Plain closed-form least squares on every point (the textbook answer; no outlier
    handling -- for comparison).
``"pso"``
    The paper's PSO (preset ``microscope-focus``: NP = 50, c1 = 1.5, c2 = 0.3, w = 0.92,
    velocity clamp, 5000 iterations) in the paper's coefficient bounds (section 3.1.2) on
    the soft-L1 objective (``loss="linear"`` gives the paper's MSE), outliers flagged from
    its residuals; its coefficients are the swarm's.
``"cma"``, ``"nlopt:<ALGORITHM>"``
    The same objective with CMA-ES or an nlopt algorithm, for comparison (the paper's
    Table 3 compares CMA-ES).

Uncertainty: the 90 % credible band of the curve and the 90 % prediction band of a new
measurement come from the fit's inliers: analytically (the flat-prior posterior of a
linear Gaussian model is Student-t: exactly the classical bands) or from an emcee
posterior (:func:`microcal.focus.posterior.focus_posterior`).

Examples
--------
>>> from microcal.synth.focus import calibration_table
>>> cal = calibration_table(260, seed=1, n_outliers=5)
>>> fit = fit_focus(cal.table, order=4)
>>> sorted(fit.outliers) == sorted(cal.outlier_rows.tolist()), fit.max_residual < 2.5
(True, True)
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from swarmfit import Problem, minimize
from swarmfit.csvio import numeric_columns, read_text_table
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.rng import spawn_seeds
from swarmfit.robust import irls, least_trimmed_squares, mad_scale, outlier_mask, robust_objective

from ..aliases import renamed
from ..choices import check_choice, choose
from ..repeats import repeat_options

__all__ = ["ORDERS", "METHODS", "OPEN_METHODS", "DETERMINISTIC", "PAPER_BOUNDS", "Calibration", "read_calibration",
           "check_calibration", "fit_focus", "select_order", "polynomial_problem",
           "coefficient_bounds", "repeat_focus", "design_matrix", "scaled_to_raw"]

__getattr__ = renamed(__name__, {"fit_calibration": "fit_focus", "fit_repeated": "repeat_focus"})

ORDERS = (3, 4, 5)
#: the methods without randomness (closed forms and robust fits): every run is the same fit
DETERMINISTIC = ("robust", "huber", "lts", "lstsq")
#: the paper's coefficient bounds (section 3.1.2, for a_0 .. a_5). The printed vectors
#: lost their minus signs; read as l = [-400, 0, -3, -3e-3, -3e-5, -1e-6] and
#: u = [400, 50, 3, 3e-3, 3e-5, 1e-6] (the printed u_0 = 0 would exclude a positive offset).
PAPER_BOUNDS = ((-400.0, 400.0), (0.0, 50.0), (-3.0, 3.0), (-3e-3, 3e-3), (-3e-5, 3e-5), (-1e-6, 1e-6))
OUTLIER_THRESHOLD = 3.5
PROB = 0.9
#: the largest height (mm) or focus position (steps) a calibration table may hold: the order-5
#: polynomial raises heights to the 5th power and its covariance to the 10th (1e9 ** 10 = 1e90 stays
#: finite), and it is far beyond any stage (a thousand km) or motor (a billion steps)
LARGEST_VALUE = 1e9
#: the smallest ratio of the scaled design matrix's singular values accepted: below it the normal
#: equations (condition squared, beyond 1e16 = 1 / machine epsilon) lose every digit of the covariance
RANK_RTOL = 1e-8


# ----------------------------------------------------------------------- input
def read_calibration(path: str | os.PathLike) -> pd.DataFrame:
    """Read a calibration table (CSV with columns ``height_mm, focus_steps``).

    Parameters
    ----------
    path : path

    Returns
    -------
    DataFrame
        The two columns as floats, in file order.

    Raises
    ------
    InputFileNotFound, UserInputError
        Missing file; missing column; a value that is not a finite number (row named,
        1-based, header not counted).
    """
    path = Path(path)
    raw = read_text_table(path, "calibration table")
    return check_calibration(raw, str(path))


def check_calibration(table: pd.DataFrame, where: str = "calibration") -> pd.DataFrame:
    """Validate a calibration table: the two columns, finite numbers, at least two heights.

    Parameters
    ----------
    table : DataFrame
    where : str
        The file name for messages.

    Returns
    -------
    DataFrame

    Examples
    --------
    >>> check_calibration(pd.DataFrame({"height_mm": ["1", "x"], "focus_steps": ["2", "3"]}), "c.csv")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: c.csv: row 2: height_mm 'x' is not a number
    """
    values = numeric_columns(table, ("height_mm", "focus_steps"), where, "calibration table",
                             largest=LARGEST_VALUE)
    out = {"height_mm": values[:, 0], "focus_steps": values[:, 1]}
    frame = pd.DataFrame(out)
    if len(frame) == 0:
        raise UserInputError(f"{where}: no data rows")
    if np.unique(frame["height_mm"]).size < 2:
        raise UserInputError(f"{where}: needs at least two distinct heights")
    if np.unique(frame["focus_steps"]).size < 2:
        raise UserInputError(f"{where}: focus_steps is {frame['focus_steps'].iloc[0]:g} in every row "
                             f"(no focus variation to calibrate)")
    return frame


# ----------------------------------------------------------------------- model
def _domain(h: np.ndarray) -> tuple[float, float]:
    lo, hi = float(np.min(h)), float(np.max(h))
    return lo, hi


def _scaled(h: np.ndarray, domain: tuple[float, float]) -> np.ndarray:
    lo, hi = domain
    return (2.0 * np.asarray(h, float) - (lo + hi)) / (hi - lo)


def design_matrix(h: np.ndarray, order: int, domain) -> np.ndarray:
    """Vandermonde matrix in the height scaled to [-1, 1] over ``domain`` (well conditioned).

    Parameters
    ----------
    h : ndarray, shape (m,)
        Heights in mm.
    order : int
        Polynomial order.
    domain : (float, float)
        Heights mapped to -1 and 1.

    Returns
    -------
    ndarray, shape (m, order + 1)
        Columns ``u**0 .. u**order`` of the scaled height ``u``.

    Examples
    --------
    >>> design_matrix(np.array([0.0, 10.0]), 2, (0.0, 10.0)).tolist()
    [[1.0, -1.0, 1.0], [1.0, 1.0, 1.0]]
    """
    return np.polynomial.polynomial.polyvander(_scaled(h, domain), order)


def scaled_to_raw(order: int, domain) -> np.ndarray:
    """``T`` with ``raw = T @ scaled``: coefficients in mm from those in the scaled height.

    Parameters
    ----------
    order : int
        Polynomial order.
    domain : (float, float)
        Heights mapped to -1 and 1 (see :func:`design_matrix`).

    Returns
    -------
    ndarray, shape (order + 1, order + 1)
        The linear map from scaled to raw coefficients.

    Examples
    --------
    >>> (scaled_to_raw(1, (0.0, 10.0)) @ [0.0, 1.0]).tolist()   # u = h / 5 - 1
    [-1.0, 0.2]
    """
    lo, hi = domain
    T = np.empty((order + 1, order + 1))
    for j in range(order + 1):
        unit = np.zeros(order + 1)
        unit[j] = 1.0
        poly = np.polynomial.Polynomial(unit, domain=[lo, hi], window=[-1, 1]).convert()
        T[:, j] = np.pad(poly.coef, (0, order + 1 - poly.coef.size))
    return T


def _raw_vander(h: np.ndarray, order: int) -> np.ndarray:
    return np.polynomial.polynomial.polyvander(np.asarray(h, float), order)


def coefficient_bounds(order: int, bounds: Any = "paper") -> np.ndarray:
    """Search bounds of the raw coefficients: the paper's (section 3.1.2) or given.

    Parameters
    ----------
    order : int
        Polynomial order.
    bounds : "paper" or array_like, shape (order + 1, 2)
        The paper's bounds or ``(low, high)`` per coefficient, constant term first.

    Returns
    -------
    ndarray, shape (order + 1, 2)

    Raises
    ------
    UserInputError
        Given bounds of the wrong shape.

    Examples
    --------
    >>> coefficient_bounds(3).shape
    (4, 2)
    """
    if isinstance(bounds, str) and bounds == "paper":
        return np.array(PAPER_BOUNDS[: order + 1], dtype=float)
    b = np.asarray(bounds, dtype=float)
    if b.shape != (order + 1, 2):
        raise UserInputError(f"bounds: expected {order + 1} (low, high) pairs for order {order}")
    return b


def polynomial_problem(h: np.ndarray, steps: np.ndarray, order: int, *, loss: str = "soft_l1",
                       f_scale: float = 1.0, bounds: Any = "paper") -> Problem:
    """The calibration as a swarmfit :class:`~swarmfit.Problem` in the raw coefficients.

    Residuals ``steps - V(h) a`` with their Jacobian; the objective is the mean of the
    robust ``loss`` (:func:`swarmfit.robust.robust_objective`; ``"linear"``: the paper's MSE).

    Parameters
    ----------
    h, steps : ndarray
        Heights (mm) and focus positions (steps).
    order : int
    loss : str
        ``"linear"``, ``"soft_l1"``, ``"huber"`` or ``"cauchy"``.
    f_scale : float
        Residual scale of the robust loss (steps).
    bounds : "paper" or array
        Coefficient bounds.

    Returns
    -------
    Problem

    Examples
    --------
    >>> h = np.linspace(0, 25, 30); p = polynomial_problem(h, 3.4 + 2.2 * h, 3, loss="linear")
    >>> float(p.fun(np.array([[3.4, 2.2, 0.0, 0.0]]))[0])
    0.0
    """
    V = _raw_vander(h, order)
    y = np.asarray(steps, dtype=float)

    def batch_residuals(X):
        return y[None, :] - X @ V.T

    names = [f"a{i}" for i in range(order + 1)]
    prob = Problem.from_residuals(lambda a: y - V @ a, coefficient_bounds(order, bounds),
                                  jacobian=lambda a: -V, batch_residuals=batch_residuals,
                                  names=names, name=f"focus-poly{order}")
    if loss != "linear":
        prob.fun = robust_objective(batch_residuals, loss, f_scale)
        prob.grad = None
    prob.extra["batch_residuals"] = batch_residuals
    return prob


# ----------------------------------------------------------------------- result
@dataclass
class Calibration:
    """A fitted height-to-focus calibration.

    Attributes
    ----------
    order : int
    method : str
    coefficients : ndarray
        Raw coefficients, lowest order first (height in mm to focus steps).
    height_range : (float, float)
        The calibrated heights (min, max).
    inliers : ndarray of bool
        Points used for the final fit and the bands.
    outliers : list of int
        1-based data rows flagged as outliers.
    sigma : float
        Residual standard deviation over the inliers.
    dof : int
        Inliers minus coefficients.
    cov : ndarray
        Covariance of the raw coefficients (analytic, from the inliers).
    rms_residual, max_residual : float
        Over the inliers (steps).
    order_selection : list of dict
        With ``order="auto"``: per order ``order, cv_rmse, aic, bic``.
    info : dict
        ``time_s``, ``nfev`` and the optimiser's result for swarm methods.
    """

    order: int
    method: str
    coefficients: np.ndarray
    height_range: tuple[float, float]
    inliers: np.ndarray
    outliers: list[int]
    sigma: float
    dof: int
    cov: np.ndarray
    rms_residual: float
    max_residual: float
    order_selection: list[dict] = field(default_factory=list)
    info: dict = field(default_factory=dict)

    def predict(self, h: np.ndarray) -> np.ndarray:
        """Focus steps at heights ``h`` (mm).

        Parameters
        ----------
        h : array_like
            Heights in mm.

        Returns
        -------
        ndarray
            Focus positions in motor steps, same shape.
        """
        return np.polynomial.polynomial.polyval(np.asarray(h, float), self.coefficients)

    def bands(self, h: np.ndarray, prob: float = PROB) -> dict[str, np.ndarray]:
        """Analytic ``prob`` credible band of the curve and prediction band at ``h``.

        Parameters
        ----------
        h : ndarray
            Heights in mm.
        prob : float
            Central probability of the bands.

        Returns
        -------
        dict
            ``focus_steps, lo, hi, pred_lo, pred_hi``.
        """
        V = _raw_vander(h, self.order)
        mean = V @ self.coefficients
        var = np.einsum("ij,jk,ik->i", V, self.cov, V)
        t = stats.t.ppf(0.5 + prob / 2.0, self.dof)
        half = t * np.sqrt(np.maximum(var, 0.0))
        half_pred = t * np.sqrt(np.maximum(var, 0.0) + self.sigma ** 2)
        return {"focus_steps": mean, "lo": mean - half, "hi": mean + half,
                "pred_lo": mean - half_pred, "pred_hi": mean + half_pred}

    def estimate(self):
        """The fit for :func:`swarmfit.fit_report.fit_report` (``microcal focus-fit --report``): the
        raw coefficients ``c0 .. c<order>`` (steps per mm to the power k) with their standard
        errors and covariance over the inliers.

        Returns
        -------
        swarmfit.fit_report.Estimate

        Examples
        --------
        >>> from swarmfit.fit_report import fit_report
        >>> from microcal.synth.focus import calibration_table
        >>> text = fit_report(fit_focus(calibration_table(60, seed=0).table, order=3).estimate())
        >>> text.splitlines()[1], "C(c0, c1)" in text
        ('    method        = robust', True)
        """
        from swarmfit.fit_report import Estimate

        info = [("method", self.method), ("order", self.order),
                ("points", f"{int(self.inliers.sum())} inliers of {self.inliers.size}"),
                ("outliers (rows)", ", ".join(map(str, self.outliers)) or "none"),
                ("sigma", f"{self.sigma:.6g} steps ({self.dof} dof)"),
                ("rms residual", f"{self.rms_residual:.6g} steps (max {self.max_residual:.6g})")]
        se = np.sqrt(np.clip(np.diag(self.cov), 0.0, None))
        return Estimate([f"c{k}" for k in range(self.order + 1)], self.coefficients, se, self.cov, info)

    def to_json(self) -> dict:
        """The calibration's JSON fields (without ``lookup`` and ``runs``).

        Returns
        -------
        dict
            ``order, method, coefficients, rms_residual, max_residual, outliers, height_range_mm,
            sigma, dof, n_points, n_inliers`` (and ``order_selection`` when the order was chosen).
        """
        out = {"order": int(self.order), "method": self.method,
               "coefficients": [float(c) for c in self.coefficients],
               "rms_residual": float(self.rms_residual), "max_residual": float(self.max_residual),
               "outliers": [int(r) for r in self.outliers],
               "height_range_mm": [float(v) for v in self.height_range],
               "sigma": float(self.sigma), "dof": int(self.dof),
               "n_points": int(self.inliers.size), "n_inliers": int(self.inliers.sum())}
        if self.order_selection:
            out["order_selection"] = self.order_selection
        return out


# ----------------------------------------------------------------------- fits
def _inlier_fit(h, y, keep, order, domain):
    """Least squares on ``keep``: raw coefficients, covariance, sigma, dof."""
    A = design_matrix(h[keep], order, domain)
    b, *_ = np.linalg.lstsq(A, y[keep], rcond=None)
    T = scaled_to_raw(order, domain)
    r = y[keep] - A @ b
    dof = int(keep.sum()) - (order + 1)
    sigma = float(np.sqrt(r @ r / dof)) if dof > 0 else float("nan")
    cov_scaled = sigma ** 2 * np.linalg.inv(A.T @ A)
    return T @ b, T @ cov_scaled @ T.T, sigma, dof


def _robust_start(h, y, order, domain, loss="soft_l1"):
    """IRLS fit in the scaled basis: raw coefficients and the robust noise scale."""
    A = design_matrix(h, order, domain)
    beta, _, _ = irls(A, y, loss)
    r = y - A @ beta
    return scaled_to_raw(order, domain) @ beta, mad_scale(r)


def _flag(h, y, coef, scale=None):
    r = y - np.polynomial.polynomial.polyval(h, coef)
    return outlier_mask(r, scale, OUTLIER_THRESHOLD)


def _check_size(n: int, order: int, where: str) -> None:
    p = order + 1
    if n <= p:
        raise UserInputError(f"{where}: {n} points, fewer than needed for the {p} coefficients of an "
                             f"order-{order} polynomial (need at least {p + 1})")


def _check_inliers(h, keep, order, domain, where) -> None:
    _check_size(int(keep.sum()), order, f"{where} (inliers)")
    _check_design(h[keep], order, domain, f"{where} (inliers)")


def _check_design(h: np.ndarray, order: int, domain, where: str) -> None:
    """Refuse heights that cannot determine an order-``order`` polynomial: too few distinct ones, or
    crowded into a small part of their range (a mistyped height far from the others)."""
    distinct = np.unique(h).size
    if distinct <= order:
        raise UserInputError(f"{where}: only {distinct} distinct heights; an order-{order} polynomial "
                             f"needs at least {order + 1}")
    s = np.linalg.svd(design_matrix(h, order, domain), compute_uv=False)
    if s[-1] < RANK_RTOL * s[0]:
        far = int(np.argmax(np.abs(h - np.median(h))))
        raise UserInputError(f"{where}: the heights crowd into a small part of their range "
                             f"{domain[0]:g} .. {domain[1]:g} mm (row {far + 1}: {h[far]:g} mm lies far from "
                             f"the others): an order-{order} polynomial is not determined")


def _keep_all(h, y, order, domain, seed, search):
    """``lstsq``: every point is kept (no outlier handling)."""
    return np.ones(h.size, dtype=bool), None


def _keep_lts(h, y, order, domain, seed, search):
    """``lts``: least trimmed squares (75 % kept), then points beyond 3.5 trimmed sd flagged."""
    A = design_matrix(h, order, domain)
    beta, kept = least_trimmed_squares(A, y, int(np.ceil(0.75 * h.size)), seed=seed)
    r = y - A @ beta
    # consistency of the trimmed scale: sd of the central 75 % of a normal sample
    scale = np.sqrt(np.mean(r[kept] ** 2) / 0.5564)
    return np.abs(r) <= OUTLIER_THRESHOLD * scale, None


def _keep_soft_l1(h, y, order, domain, seed, search):
    """``robust``: the soft-L1 M-estimate (IRLS, MAD scale), then outliers flagged."""
    coef, _ = _robust_start(h, y, order, domain, "soft_l1")
    return ~_flag(h, y, coef), None


def _keep_huber(h, y, order, domain, seed, search):
    """``huber``: the same with Huber's loss."""
    coef, _ = _robust_start(h, y, order, domain, "huber")
    return ~_flag(h, y, coef), None


def _fit_search(h, y, order, domain, seed, search):
    """A swarmfit search (``pso``, ``cma``, ``nlopt:<ALGORITHM>``) on the polynomial's objective:
    ``(inliers, Result)``; ``search`` holds ``method, loss, bounds, options, max_evals``."""
    method, loss = search["method"], search["loss"]
    _, scale = _robust_start(h, y, order, domain)
    problem = polynomial_problem(h, y, order, loss=loss, f_scale=1.5 * scale, bounds=search["bounds"])
    opts = dict(search["options"] or {})
    if method == "pso" and "preset" not in opts:
        opts["preset"] = "microscope-focus"
    res = minimize(problem, method=method, seed=seed, options=opts, max_evals=search["max_evals"])
    keep = ~_flag(h, y, res.x) if loss != "linear" else np.ones(h.size, dtype=bool)
    return keep, res


#: the methods (module docstring), name -> ``fn(h, y, order, domain, seed, search) -> (inliers, Result or None)``
#: (None for the deterministic fits, whose final fit is least squares on the inliers); the names are
#: :data:`microcal.choices.CALIBRATION_METHODS`
METHODS = {"robust": _keep_soft_l1, "huber": _keep_huber, "lts": _keep_lts, "lstsq": _keep_all,
           "pso": _fit_search, "cma": _fit_search}
#: open-ended method names: any nlopt algorithm
OPEN_METHODS = {"nlopt:<ALGORITHM>": _fit_search}


def fit_focus(table: pd.DataFrame, order: int | str = 4, method: str = "robust", *,
              seed=None, loss: str = "soft_l1", bounds: Any = "paper",
              options: dict | None = None, max_evals: int | None = None,
              where: str = "calibration", check_monotone: bool = True) -> Calibration:
    """Fit the calibration polynomial.

    Parameters
    ----------
    table : DataFrame
        Columns ``height_mm, focus_steps``.
    order : {3, 4, 5, "auto"}
        Polynomial order; ``"auto"`` picks it by cross-validated prediction error
        (:func:`select_order`).
    method : str
        One of :data:`METHODS` or ``"nlopt:<ALGORITHM>"`` (see the module docstring).
    seed : int or Generator, optional
        For ``lts`` and the search methods.
    loss : str
        Objective of the search methods (``"linear"`` is the paper's MSE).
    bounds : "paper" or array
        Coefficient bounds of the search methods.
    options : dict, optional
        Optimiser options (PSO defaults to the ``microscope-focus`` preset).
    max_evals : int, optional
        Evaluation budget of the search methods.
    where : str
        File name for messages.
    check_monotone : bool
        Refuse a fitted curve that turns inside the calibrated range.

    Returns
    -------
    Calibration
    """
    h = table["height_mm"].to_numpy(float)
    y = table["focus_steps"].to_numpy(float)
    fitter = choose(METHODS, method, also=OPEN_METHODS)
    selection: list[dict] = []
    if order == "auto":
        order, selection = select_order(table, where=where)
    order = _check_order(order)
    _check_size(h.size, order, where)
    domain = _domain(h)
    _check_design(h, order, domain, where)
    start = time.perf_counter()
    info: dict = {}
    search = {"method": method, "loss": loss, "bounds": bounds, "options": options, "max_evals": max_evals}
    keep, res = fitter(h, y, order, domain, seed, search)
    if res is None:
        _check_inliers(h, keep, order, domain, where)
        coef, cov, sigma, dof = _inlier_fit(h, y, keep, order, domain)
    else:
        coef, cov, sigma, dof = _search_summary(h, y, keep, order, domain, res.x, where)
        info.update(result=res, nfev=res.nfev, loss=float(res.fun))
    info["time_s"] = time.perf_counter() - start
    fit = _calibration(h, y, keep, order, domain, method, (coef, cov, sigma, dof), info, selection)
    if check_monotone:
        _check_monotone(fit, where)
    return fit


def _calibration(h, y, keep, order, domain, method, summary, info, selection=None) -> Calibration:
    """A :class:`Calibration` from the inliers ``keep`` and ``(coef, cov, sigma, dof)``."""
    coef, cov, sigma, dof = summary
    r = y[keep] - np.polynomial.polynomial.polyval(h[keep], coef)
    return Calibration(order=order, method=method, coefficients=coef, height_range=domain, inliers=keep,
                       outliers=(np.flatnonzero(~keep) + 1).tolist(), sigma=sigma, dof=dof, cov=cov,
                       rms_residual=float(np.sqrt(np.mean(r ** 2))), max_residual=float(np.max(np.abs(r))),
                       order_selection=list(selection or []), info=info)


def _search_summary(h, y, keep, order, domain, x, where):
    """A search result's coefficients, with the inliers' covariance, sigma and dof."""
    _check_inliers(h, keep, order, domain, where)
    _, cov, _, dof = _inlier_fit(h, y, keep, order, domain)
    coef = np.asarray(x, float)
    r = y[keep] - np.polynomial.polynomial.polyval(h[keep], coef)
    return coef, cov, float(np.sqrt(r @ r / dof)), dof


def repeat_focus(table: pd.DataFrame, order: int | str = 4, method: str = "pso", runs: int = 10, *,
                 seed: int = 0, loss: str = "soft_l1", bounds: Any = "paper", options: dict | None = None,
                 max_evals: int | None = None, execution: Execution | None = None, checkpoint: Any = None,
                 where: str = "calibration", executor: Any = None, n_workers: int | None = None,
                 progress: bool | None = None) -> tuple[Calibration, list[dict]]:
    """The fit repeated over ``runs`` derived seeds (search methods through :func:`swarmfit.repeat`).

    Parameters
    ----------
    table, order, method, loss, bounds, options, max_evals, where
        As for :func:`fit_focus`.
    runs : int
    seed : int
        Study seed (run seeds derive from it).
    execution : swarmfit.execution.Execution, optional
        Where the search runs go (:func:`swarmfit.repeat`; the problem is sent as a
        :class:`swarmfit.study.ProblemSpec`, built there): executor, workers, progress bar.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Saves each finished run (search methods only).
    executor, n_workers, progress
        Deprecated (one release): pass ``execution=``.

    Returns
    -------
    best : Calibration
        The run with the lowest loss.
    runs : list of dict
        Per run: ``seed, loss, max_deviation_steps`` (from the best run's curve over the
        calibrated range), ``fit_time_s``.

    Examples
    --------
    >>> from microcal.synth.focus import calibration_table
    >>> best, rows = repeat_focus(calibration_table(60, seed=0).table, 3, "lts", runs=2, seed=1)
    >>> len(rows), sorted(rows[0])
    (2, ['fit_time_s', 'loss', 'max_deviation_steps', 'seed'])
    """
    from swarmfit.study import ProblemSpec, repeat  # pandas-heavy study machinery, only for repeated runs

    execution = execution_from_legacy("microcal.focus.repeat_focus", execution, executor=executor, n_workers=n_workers,
                                      progress=progress)
    check_choice(method, METHODS, "method", also=OPEN_METHODS)
    if order == "auto":
        order, _ = select_order(table, where=where)
    order = _check_order(order)
    if method in DETERMINISTIC:
        fits = [fit_focus(table, order, method, seed=s, where=where) for s in spawn_seeds(seed, runs)]
        seeds = spawn_seeds(seed, runs)
        losses = [f.rms_residual ** 2 for f in fits]
    else:
        h = table["height_mm"].to_numpy(float)
        y = table["focus_steps"].to_numpy(float)
        _check_size(h.size, order, where)
        domain = _domain(h)
        _, scale = _robust_start(h, y, order, domain)
        spec = ProblemSpec("focus-calibration", polynomial_problem,
                           {"h": h, "steps": y, "order": order, "loss": loss, "f_scale": 1.5 * scale, "bounds": bounds})
        opts = dict(options or {})
        if method == "pso" and "preset" not in opts:
            opts["preset"] = "microscope-focus"
        study = repeat(method, spec, runs=runs, seed=seed, options=opts, max_evals=max_evals,
                       checkpoint=checkpoint, keep_traces=False, **repeat_options(execution))
        fits, seeds, losses = [], [], []
        for row in study.table.itertuples():
            x = np.asarray(row.x, float)
            keep = ~_flag(h, y, x) if loss != "linear" else np.ones(h.size, dtype=bool)
            summary = _search_summary(h, y, keep, order, domain, x, where)
            info = {"time_s": float(row.time_s), "nfev": int(row.nfev), "loss": float(row.fun)}
            fits.append(_calibration(h, y, keep, order, domain, method, summary, info))
            seeds.append(int(row.seed))
            losses.append(float(row.fun))
    best = int(np.argmin(losses))
    _check_monotone(fits[best], where)
    lo, hi = fits[best].height_range
    grid = np.linspace(lo, hi, 1001)
    ref = fits[best].predict(grid)
    rows = [{"seed": int(s), "loss": float(loss), "fit_time_s": float(f.info["time_s"]),
             "max_deviation_steps": float(np.max(np.abs(f.predict(grid) - ref)))}
            for s, loss, f in zip(seeds, losses, fits)]
    return fits[best], rows


def _check_order(order) -> int:
    try:
        k = int(order)
    except (TypeError, ValueError):
        raise UserInputError(f"order: expected 3, 4, 5 or auto, got {order!r}", parameter="order") from None
    if k not in ORDERS:
        raise UserInputError(f"order: expected 3, 4, 5 or auto, got {order!r}", parameter="order")
    return k


def _check_monotone(fit: Calibration, where: str) -> None:
    lo, hi = fit.height_range
    grid = np.linspace(lo, hi, 2001)
    slope = np.polynomial.polynomial.polyval(grid, np.polynomial.polynomial.polyder(fit.coefficients))
    sign = np.sign(np.median(slope))
    bad = np.flatnonzero(np.sign(slope) != sign)
    if sign == 0 or bad.size:
        at = grid[bad[0]] if bad.size else lo
        raise UserInputError(f"{where}: focus_steps is not monotone in height_mm (the fitted order-"
                             f"{fit.order} curve turns near {at:.3f} mm); the lookup cannot be inverted")


def select_order(table: pd.DataFrame, orders=ORDERS, folds: int = 10,
                 where: str = "calibration") -> tuple[int, list[dict]]:
    """Choose the polynomial order by cross-validated prediction error on the inliers.

    Outliers are flagged once with a robust fit of the highest order; each order's
    least-squares fit on the inliers is scored by ``folds``-fold cross-validation
    (interleaved folds over the sorted heights); AIC and BIC (Gaussian) are reported too.

    Parameters
    ----------
    table : DataFrame
    orders : sequence of int
    folds : int
    where : str

    Returns
    -------
    order : int
        The order with the smallest cross-validated RMSE.
    selection : list of dict
        ``order, cv_rmse, aic, bic`` per order.

    Examples
    --------
    >>> from microcal.synth.focus import calibration_table
    >>> k, sel = select_order(calibration_table(200, seed=0).table)
    >>> k in ORDERS, [s["order"] for s in sel]
    (True, [3, 4, 5])
    """
    h = table["height_mm"].to_numpy(float)
    y = table["focus_steps"].to_numpy(float)
    top = max(orders)
    _check_size(h.size, top, where)
    domain = _domain(h)
    _check_design(h, top, domain, where)
    coef, _ = _robust_start(h, y, top, domain)
    keep = ~_flag(h, y, coef)
    _check_inliers(h, keep, top, domain, where)
    hk, yk = h[keep], y[keep]
    fold = np.argsort(np.argsort(hk)) % folds
    rows = []
    for k in orders:
        A = design_matrix(hk, k, domain)
        err = np.empty(hk.size)
        for f in range(folds):
            test = fold == f
            b, *_ = np.linalg.lstsq(A[~test], yk[~test], rcond=None)
            err[test] = yk[test] - A[test] @ b
        b, *_ = np.linalg.lstsq(A, yk, rcond=None)
        rss = float(np.sum((yk - A @ b) ** 2))
        n, p = hk.size, k + 2   # coefficients and the noise
        loglik = -0.5 * n * (np.log(2 * np.pi * rss / n) + 1.0)
        rows.append({"order": k, "cv_rmse": float(np.sqrt(np.mean(err ** 2))),
                     "aic": float(2 * p - 2 * loglik), "bic": float(p * np.log(n) - 2 * loglik)})
    best = min(rows, key=lambda r: r["cv_rmse"])["order"]
    return int(best), rows
