"""The fits of the microscope paper's 15-parameter distortion model (:mod:`microcal.distortion.model`):
:func:`fit_distortion` (one fit) and :func:`repeat_distortion` (seeded runs through the runner).

Fits minimise the paper's loss (Ryan, Kuhn, Colreavy-Donnelly & Caraffini 2022, Appl. Sci. 12,
7827, section 6, equation (21)): the sum over points of the squared distance between corrected
detected points and reference points.

Methods (:data:`METHODS`)
-------------------------
``"lm"`` (default)
    Levenberg-Marquardt (SciPy ``least_squares``, MINPACK's ``lm``) with the analytic Jacobian
    (:func:`model_jacobian`), ``h33`` held at 1, from the closed-form start
    (:func:`~microcal.distortion.model.homography_start`: the DLT homography, no radial terms).
    Unbounded: none of the 14 parameters has a physical bound, and a box (as until issue 20) held
    k2-k4 and the perspective terms of real views on its faces, so ``at_bounds`` is empty.
``"lm-fd"``
    The same with a finite-difference Jacobian.
``"pso"``
    The paper's PSO, Table 9: 50 particles, c1 = 2.0, c2 = 0.2, w = 0.9, velocity clamped
    at 20 % of Table 10's ranges, 25,000 cycles (``swarmfit`` preset ``"microscope-table9"``).
``"cma"``
    CMA-ES (pycma through swarmfit) in Table 10's box, as the paper's comparison (Table 12).

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid
>>> g = synthetic_grid(rows=7, cols=7, pitch=120.0, seed=1)
>>> fit = fit_distortion(g.detected, g.reference, g.size)
>>> bool(fit.max_px_error < 0.3), fit.n_points
(True, 49)
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

import swarmfit
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.study import ProblemSpec, blas_one_thread

from ..aliases import renamed
from ..choices import choose
from ..repeats import repeat_options, run_seeded
from .model import (
    LSQ_BOUNDS,
    PARAM_NAMES,
    TABLE10_BOUNDS,
    check_points,
    distortion_problem,
    fold_over,
    homography_start,
    identity_params,  # noqa: F401 (the examples use it)
    point_errors,
)

__all__ = ["METHODS", "DistortionFit", "fit_distortion", "repeat_distortion"]

__getattr__ = renamed(__name__, {"repeat_fits": "repeat_distortion"})


@dataclass
class DistortionFit:
    """One fitted model.

    Attributes
    ----------
    params : ndarray, shape (15,)
        In :data:`PARAM_NAMES` order.
    size : (int, int)
    rho : float
    method : str
    loss : float
        The paper's loss: sum of squared point errors.
    max_px_error, mean_px_error : float
        Largest and mean distance between corrected detections and the reference.
    n_points : int
    nfev : int
    time_s : float
    seed : int or None
    result : swarmfit.Result
    """

    params: np.ndarray
    size: tuple[int, int]
    rho: float
    method: str
    loss: float
    max_px_error: float
    mean_px_error: float
    n_points: int
    nfev: int
    time_s: float
    seed: int | None = None
    result: Any = field(default=None, repr=False)

    def params_dict(self) -> dict[str, float]:
        """The parameters by name.

        Returns
        -------
        dict of str to float
            :data:`PARAM_NAMES` -> value.
        """
        return {n: float(v) for n, v in zip(PARAM_NAMES, self.params)}

    def estimate(self):
        """The fit for :func:`swarmfit.fit_report.fit_report` (``microcal distortion --report``): the
        15 parameters and how the fit ended. No standard errors: the homography, the radial
        terms and the optical centre trade off so strongly that a Jacobian's errors would mislead;
        the intervals are the posterior's (``--posterior``).

        Returns
        -------
        swarmfit.fit_report.Estimate

        Examples
        --------
        >>> from swarmfit.fit_report import fit_report
        >>> from microcal.synth.distortion import synthetic_grid
        >>> g = synthetic_grid(rows=7, cols=7, pitch=120.0, seed=1)
        >>> fit_report(fit_distortion(g.detected, g.reference, g.size).estimate()).splitlines()[1]
        '    method        = lm'
        """
        from swarmfit.fit_report import Estimate

        info = [("method", self.method), ("seed", self.seed), ("evaluations", self.nfev),
                ("points", self.n_points), ("loss", f"{self.loss:.6g} px^2"),
                ("max error", f"{self.max_px_error:.6g} px (mean {self.mean_px_error:.6g})"),
                ("intervals", "the posterior's (--posterior)")]
        return Estimate(list(PARAM_NAMES), np.asarray(self.params, dtype=float), None, None, info)

    def warnings(self) -> list[str]:
        """One line per problem of the fitted model: a radial correction that folds over inside the
        image (:func:`~microcal.distortion.model.fold_over`).

        Returns
        -------
        list of str

        Examples
        --------
        >>> DistortionFit(identity_params(), (1920, 1080), 1100.1, "lm", 0, 0, 0, 10, 1, 0.0).warnings()
        []
        """
        message = fold_over(self.params, self.size, self.rho)
        return [] if message is None else [message]

    def at_bounds(self) -> list[str]:
        """Parameters that ended on a bound of the method's box: PSO and CMA-ES search Table 10's
        box (the paper's methods); the least-squares fits are unbounded (none).

        Returns
        -------
        list of str
            Names (:data:`PARAM_NAMES`, ``h33`` excepted) of the parameters on a bound.

        Examples
        --------
        >>> f = DistortionFit(identity_params(), (1920, 1080), 1100.1, "pso", 0, 0, 0, 10, 1, 0.0)
        >>> f.params[11] = TABLE10_BOUNDS[11, 1]
        >>> f.at_bounds()
        ['k3']
        """
        if self.method.startswith("lm"):
            return []
        box = TABLE10_BOUNDS
        tol = 1e-9 * (box[:, 1] - box[:, 0])
        hit = (self.params <= box[:, 0] + tol) | (self.params >= box[:, 1] - tol)
        return [n for n, h in zip(PARAM_NAMES, hit) if h and n != "h33"]


_LSQ_OPTIONS = {"x_scale": "jac", "ftol": 1e-12, "xtol": 1e-12, "gtol": 1e-12}


def _lm(max_iter: int | None) -> tuple[str, dict, bool, bool]:
    """``lm``: SciPy's trust-region least squares with the analytic Jacobian, ``h33`` held at 1."""
    return "scipy:least_squares", dict(_LSQ_OPTIONS), True, True


def _lm_fd(max_iter: int | None) -> tuple[str, dict, bool, bool]:
    """``lm-fd``: the same with a finite-difference Jacobian."""
    return "scipy:least_squares", dict(_LSQ_OPTIONS), True, False


def _pso(max_iter: int | None) -> tuple[str, dict, bool, bool]:
    """``pso``: the paper's PSO, Table 9 (preset ``microscope-table9``), all 15 parameters."""
    opts: dict[str, Any] = {"preset": "microscope-table9"}
    if max_iter is not None:
        opts["max_iter"] = int(max_iter)
    return "pso", opts, False, False


def _cma(max_iter: int | None) -> tuple[str, dict, bool, bool]:
    """``cma``: CMA-ES in Table 10's box, the paper's comparison (Table 12)."""
    return "cma", {}, False, False


#: the fits (module docstring), name -> ``fn(max_iter) -> (swarmfit method, options, fix_h33, analytic
#: jacobian)``; the names are :data:`microcal.choices.DISTORTION_METHODS`
METHODS = {"lm": _lm, "lm-fd": _lm_fd, "pso": _pso, "cma": _cma}


def _method_call(method: str, max_iter: int | None) -> tuple[str, dict, bool, bool]:
    """``(swarmfit method, options, fix_h33, analytic jacobian)`` for one of :data:`METHODS`."""
    return choose(METHODS, method)(max_iter)


def _least_squares(problem, start: np.ndarray, analytic: bool) -> "_LsqResult":
    """Unbounded Levenberg-Marquardt (MINPACK through SciPy) on the problem's residuals from ``start``
    (its free parameters); the problem's box is not used."""
    from scipy.optimize import least_squares

    jac = problem.jacobian if analytic else "2-point"
    res = least_squares(problem.residuals, start, jac=jac, method="lm", **_LSQ_OPTIONS)
    # MINPACK's nfev counts the finite-difference evaluations too (SciPy's least_squares docs)
    return _LsqResult(x=res.x, nfev=int(res.nfev), status=int(res.status), message=str(res.message))


def _lsq_start(det, ref, size, x0, free, rng_seed) -> np.ndarray:
    """The free parameters of the least-squares start: ``x0``, the closed-form start
    (:func:`homography_start`, ``x0=None``) or, with ``x0="random"``, its homography with radial
    terms and centre drawn uniformly (the seed) in :data:`LSQ_BOUNDS`."""
    if isinstance(x0, str) and x0 == "random":
        full = homography_start(det, ref, size)
        rng = np.random.default_rng(rng_seed)
        full[9:] = rng.uniform(LSQ_BOUNDS[9:, 0], LSQ_BOUNDS[9:, 1])
    elif x0 is None:
        full = homography_start(det, ref, size)
    else:
        full = np.asarray(x0, dtype=float)
        full = full.copy()
        full[:9] /= full[8]
    return full[free]


def _summarise(params, det, ref, size, rho, method, result, seed, elapsed) -> DistortionFit:
    err = point_errors(params, det, ref, size)
    return DistortionFit(params=params, size=size, rho=rho, method=method, loss=float(np.sum(err ** 2)),
                         max_px_error=float(err.max()), mean_px_error=float(err.mean()),
                         n_points=len(det), nfev=int(result.nfev), time_s=elapsed, seed=seed,
                         result=result)


def fit_distortion(detected: np.ndarray, reference: np.ndarray, size: Sequence[int], *,
                   method: str = "lm", seed: int | np.random.Generator | None = None,
                   max_iter: int | None = None, max_evals: int | None = None,
                   x0: np.ndarray | None = None) -> DistortionFit:
    """Fit the 15-parameter model mapping ``detected`` onto ``reference``.

    Parameters
    ----------
    detected, reference : ndarray, shape (m, 2)
        Distorted detections and reference positions (pixels), in the same order.
    size : (int, int)
        Image ``(width, height)``.
    method : str
        One of :data:`METHODS` (module docstring).
    seed : int or Generator, optional
        For PSO and CMA-ES (and the LM's start when ``x0="random"``).
    max_iter : int, optional
        PSO generations (default Table 9's 25,000).
    max_evals : int, optional
        Evaluation budget.
    x0 : ndarray of 15 or "random", optional
        Start of the least-squares fits (default the identity model).

    Returns
    -------
    DistortionFit

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> g = synthetic_grid(rows=6, cols=6, pitch=120.0, seed=2)
    >>> fit = fit_distortion(g.detected, g.reference, g.size, method="lm-fd")
    >>> fit.method, bool(fit.max_px_error < 0.3)
    ('lm-fd', True)
    """
    det, ref = check_points(detected, reference)
    size = (int(size[0]), int(size[1]))
    name, options, fix_h33, analytic = _method_call(method, max_iter)
    problem = distortion_problem(det, ref, size, fix_h33=fix_h33, jacobian=analytic,
                                 bounds=LSQ_BOUNDS if fix_h33 else None)
    t0 = time.perf_counter()
    with blas_one_thread():  # small dense algebra: threads only contend
        if fix_h33:
            run_seed = seed if seed is None or isinstance(seed, (int, np.integer)) else int(seed.integers(2 ** 63))
            start = _lsq_start(det, ref, size, x0, problem.extra["free"], run_seed)
            result = _least_squares(problem, start, analytic)
            result.seed = None if run_seed is None else int(run_seed)
        else:
            result = swarmfit.minimize(problem, method=name, seed=seed, options=options, max_evals=max_evals)
    elapsed = time.perf_counter() - t0
    params = problem.extra["to_full"](result.x)[0]
    return _summarise(params, det, ref, size, problem.extra["rho"], method, result, result.seed, elapsed)


def repeat_distortion(detected: np.ndarray, reference: np.ndarray, size: Sequence[int], *, method: str = "lm",
                      runs: int = 10, seed: int = 0, max_iter: int | None = None, max_evals: int | None = None,
                      execution: Execution | None = None, checkpoint: Any = None, executor: Any = None,
                      n_workers: int | None = None,
                      progress: bool | None = None) -> tuple[list[DistortionFit], Any]:
    """Repeated seeded fits (the paper's Tables 11, 12 and 14): PSO and CMA-ES through
    :func:`swarmfit.repeat`, the unbounded least-squares fits through the runner
    (:func:`microcal.repeats.run_seeded`).

    The least-squares methods start each run from the closed-form homography with radial terms and
    centre drawn uniformly in :data:`LSQ_BOUNDS` (run ``k``'s seed :func:`swarmfit.rng.spawn_seeds`
    ``(seed, runs)[k]``).

    Parameters
    ----------
    detected, reference, size, method, max_iter, max_evals
        As :func:`fit_distortion`.
    runs : int
    seed : int
        Study seed.
    execution : swarmfit.execution.Execution, optional
        Where the runs go (:func:`swarmfit.repeat`; the problem is sent as a
        :class:`swarmfit.study.ProblemSpec`, built there): executor, workers, progress bar.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Saves each finished run.
    executor, n_workers, progress
        Deprecated (one release): pass ``execution=``.

    Returns
    -------
    fits : list of DistortionFit
        One per run, in run order.
    study : swarmfit.study.StudyResult
        Its ``table`` has a row per run (``run``, ``seed``, ``nfev``, ``time_s``, ``x``; for the
        least-squares fits a small object with that ``table`` alone).

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> g = synthetic_grid(rows=5, cols=5, pitch=150.0, seed=3)
    >>> fits, study = repeat_distortion(g.detected, g.reference, g.size, runs=2, seed=1)
    >>> len(fits), bool(all(f.max_px_error < 0.3 for f in fits))
    (2, True)
    """
    execution = execution_from_legacy("microcal.distortion.repeat_distortion", execution, executor=executor,
                                      n_workers=n_workers, progress=progress)
    det, ref = check_points(detected, reference)
    size = (int(size[0]), int(size[1]))
    name, options, fix_h33, analytic = _method_call(method, max_iter)
    if fix_h33:
        return _repeat_least_squares(det, ref, size, method, int(runs), int(seed), execution, checkpoint)
    kwargs = {"detected": det, "reference": ref, "size": size, "fix_h33": fix_h33, "jacobian": analytic,
              "bounds": None}
    problem = distortion_problem(**kwargs)
    study = swarmfit.repeat([name], ProblemSpec(problem.name, distortion_problem, kwargs), runs=runs, seed=seed,
                            max_evals=max_evals, options=options, keep_traces=False, checkpoint=checkpoint,
                            **repeat_options(execution))
    fits = []
    for _, row in study.table.sort_values("run").iterrows():
        params = problem.extra["to_full"](np.asarray(row["x"]))[0]
        fits.append(_summarise(params, det, ref, size, problem.extra["rho"], method,
                               _RowResult(int(row["nfev"])), int(row["seed"]), float(row["time_s"])))
    return fits, study


def _lsq_run(det, ref, size, method: str, seed: int) -> DistortionFit:
    """One seeded run of an unbounded least-squares fit (module-level: sent to worker processes)."""
    return fit_distortion(det, ref, size, method=method, seed=seed, x0="random")


def _repeat_least_squares(det, ref, size, method, runs, seed, execution, checkpoint):
    import pandas as pd

    from swarmfit.rng import spawn_seeds

    seeds = spawn_seeds(seed, runs)
    per_run = [(det, ref, size, method, int(s)) for s in seeds]
    fits = run_seeded(_lsq_run, per_run, repeat_options(execution)["execution"], checkpoint=checkpoint,
                      desc="distortion runs")
    table = pd.DataFrame({"run": range(runs), "seed": [f.seed for f in fits], "nfev": [f.nfev for f in fits],
                          "time_s": [f.time_s for f in fits], "x": [f.params for f in fits]})
    return fits, _RunTable(table)


@dataclass
class _RunTable:
    """The runs of the least-squares repeats, as ``study.table``."""

    table: Any


@dataclass
class _RowResult:
    nfev: int


@dataclass
class _LsqResult:
    """What the unbounded least-squares fit returns (``x``: the free parameters)."""

    x: np.ndarray
    nfev: int
    status: int
    message: str
    seed: int | None = None
