"""SciPy's optimisers: ``"scipy:<name>"``, and the golf paper's ``"gradient"`` and ``"nelder-mead"``.

Names
-----
``scipy:<method>``
    Every :func:`scipy.optimize.minimize` method that takes bounds: ``L-BFGS-B``,
    ``TNC``, ``SLSQP``, ``trust-constr``, ``Powell``, ``Nelder-Mead``, ``COBYLA``,
    ``COBYQA`` (case-insensitive). Gradient-based ones (L-BFGS-B, TNC, SLSQP,
    trust-constr) get ``(f, grad)`` from :meth:`Evaluator.value_and_grad`: the analytic
    gradient if the problem has one, else forward differences evaluated as one batch
    of ``d + 1`` points, all counted. ``options`` are the method's SciPy options
    (checked against the SciPy signature; a typo is an error, not SciPy's warning), and
    SciPy's own defaults apply, including its iteration caps (``stop_reason="max_iter"``).
    Names are case-insensitive, except that the lower-case ``"nelder-mead"`` (and
    ``"scipy:nelder-mead"``) is the golf paper's tuned downhill simplex below, while
    ``"scipy:Nelder-Mead"`` is SciPy's method with SciPy's defaults.
``scipy:differential_evolution``
    Vectorised (``vectorized=True``, ``updating="deferred"``): each generation is one
    batch through the evaluator. Seeded from the run's generator. Its final polish is
    L-BFGS-B with the evaluator's batched gradient.
``scipy:dual_annealing``, ``scipy:shgo``, ``scipy:direct``
    SciPy's global methods, options passed through (checked).
``scipy:least_squares``
    :func:`scipy.optimize.least_squares` (``method="trf"``, bounds) on the problem's
    residuals and Jacobian (``Problem.from_residuals``); forward differences of the
    residuals when there is no Jacobian (each residual vector counts as one evaluation).
    A problem without residuals is a clear error.
``scipy:least_squares-multistart``
    ``least_squares`` from ``n_starts`` Latin-hypercube starts (``x0`` first when given),
    keeping the best; runs until the starts or the budget are used up.
``"gradient"``
    The golf paper's "Gradient Descent Interior-Point" (section 6.1, the first of the
    five methods; MATLAB's ``fmincon`` interior-point there). Here SciPy's
    ``trust-constr``, with the bounds as ``Bounds(lo, hi, keep_feasible=True)``. SciPy
    turns bounds into inequality constraints, and with any inequality constraint
    ``trust-constr`` runs ``tr_interior_point``: the barrier (interior-point) method of
    Byrd, Hribar & Nocedal (1999) with trust-region SQP sub-problems; ``keep_feasible``
    keeps every iterate inside the box. ``Result.info["scipy_method"]`` reports
    ``"tr_interior_point"``. The Hessian is SciPy's BFGS update, the gradient the
    evaluator's (analytic or batched forward differences).
``"nelder-mead"``
    The golf paper's "Downhill Simplex" (section 6.1; Nelder & Mead 1965): SciPy's
    bounded Nelder-Mead with the dimension-adaptive coefficients of Gao & Han (2012)
    (``adaptive=True``), an initial simplex of ``initial_step`` (default 10 %) of each
    range around the start (stepping inward at a wall), tight tolerances and no
    iteration cap of its own, so the run's budget or time limit is what stops it.

Feasibility and exceptions
--------------------------
Every point is clipped into the box before it is evaluated (SciPy's trust-constr moves
its bounds out by one ulp, and its finite differences may step outside). SciPy does
always let exceptions from the objective through: ``differential_evolution`` turns a
``ValueError`` (which :class:`~swarmfit.errors.ObjectiveError` is) into a
``RuntimeError``. So every exception from the evaluator (``StopSearch``,
``ObjectiveError``, ``KeyboardInterrupt``) is stored, SciPy is stopped with a private
exception, and the stored one is re-raised with its own type; the best point is kept
by the evaluator.

References
----------
P. Virtanen et al. (2020), SciPy 1.0, Nature Methods 17, 261-272; the
``scipy.optimize`` reference (https://docs.scipy.org/doc/scipy/reference/optimize.html).
R. H. Byrd, M. E. Hribar, J. Nocedal (1999), An interior point algorithm for
large-scale nonlinear programming, SIAM J. Optim. 9(4), 877-900.
J. A. Nelder, R. Mead (1965), A simplex method for function minimization, Comput. J. 7.
F. Gao, L. Han (2012), Implementing the Nelder-Mead simplex algorithm with adaptive
parameters, Comput. Optim. Appl. 51, 259-277.
R. Storn, K. Price (1997), Differential evolution, J. Global Optim. 11, 341-359.
Golf paper (golf-putting-detection-estimation), section 6.1: "Gradient Descent
Interior-Point Basic", "Downhill Simplex".
"""
from __future__ import annotations

import contextlib
import inspect
import math
import re
import warnings
from typing import Any, Callable

import numpy as np

from ..errors import UserInputError
from . import merge_options
from .pattern import latin_hypercube

__all__ = ["run", "check_algorithm", "algorithm_names", "infinite_bounds"]

#: minimize methods that accept bounds -> (SciPy's private solver function, uses a gradient)
_MINIMIZE: dict[str, tuple[str, bool]] = {
    "L-BFGS-B": ("_minimize_lbfgsb", True),
    "TNC": ("_minimize_tnc", True),
    "SLSQP": ("_minimize_slsqp", True),
    "trust-constr": ("_minimize_trustregion_constr", True),
    "Powell": ("_minimize_powell", False),
    "Nelder-Mead": ("_minimize_neldermead", False),
    "COBYLA": ("_minimize_cobyla", False),
    "COBYQA": ("_minimize_cobyqa", False),
}
_GLOBAL = ("differential_evolution", "dual_annealing", "shgo", "direct")
_LSQ = ("least_squares", "least_squares-multistart")
_PAPER = ("gradient", "nelder-mead")
#: arguments of SciPy's functions that this module sets itself (not user options)
_RESERVED = {"fun", "func", "x0", "args", "jac", "grad", "hess", "hessp", "bounds", "constraints",
             "callback", "unknown_options", "workers", "kwargs", "disp", "verbose", "iprint",
             "rng", "seed", "vectorized", "return_all", "bounds", "integrality"}

#: "gradient" (golf paper 6.1, interior point): trust-constr options
GRADIENT_DEFAULTS: dict[str, Any] = {
    "gtol": 1e-10, "xtol": 1e-12, "barrier_tol": 1e-10, "maxiter": 1_000_000,
    "initial_tr_radius": 1.0, "initial_barrier_parameter": 0.1,
    "initial_barrier_tolerance": 0.1, "fd_step": 1e-7,
}
#: "nelder-mead" (golf paper 6.1, downhill simplex): Nelder-Mead options
NELDER_MEAD_DEFAULTS: dict[str, Any] = {
    "initial_step": 0.1, "adaptive": True, "xatol": 1e-10, "fatol": 1e-14,
    "maxiter": None, "maxfev": None,
}
MULTISTART_DEFAULTS: dict[str, Any] = {"n_starts": 10}


def algorithm_names() -> list[str]:
    """Every name accepted after ``scipy:``.

    Returns
    -------
    list[str]

    Examples
    --------
    >>> "L-BFGS-B" in algorithm_names() and "least_squares-multistart" in algorithm_names()
    True
    """
    return list(_MINIMIZE) + list(_GLOBAL) + list(_LSQ)


def _canonical(algorithm: str | None) -> str:
    if not algorithm:
        raise UserInputError("method: scipy needs a method name, e.g. 'scipy:L-BFGS-B'")
    if algorithm in _PAPER:
        return algorithm
    lower = {name.lower(): name for name in algorithm_names()}
    name = lower.get(algorithm.lower())
    if name is None:
        raise UserInputError(f"method: unknown scipy method {algorithm!r}; known: "
                             f"{', '.join(algorithm_names())}")
    return name


def check_algorithm(algorithm: str | None) -> None:
    """Raise :class:`UserInputError` for a name SciPy has no bounded method for.

    Parameters
    ----------
    algorithm : str | None
        The algorithm after the family prefix, if any.

    Examples
    --------
    >>> check_algorithm("l-bfgs-b")
    >>> check_algorithm("BFGS")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: method: unknown scipy method 'BFGS'; known: L-BFGS-B, ...
    """
    _canonical(algorithm)


def infinite_bounds(algorithm: str | None) -> bool:
    """Whether the method accepts infinite bounds: SciPy's bounded local methods, least squares
    and the golf paper's two (not the global ones or the multistart, which sample the box).

    Parameters
    ----------
    algorithm : str | None
        The algorithm after the family prefix.

    Returns
    -------
    bool

    Examples
    --------
    >>> infinite_bounds("L-BFGS-B"), infinite_bounds("differential_evolution")
    (True, False)
    """
    name = _canonical(algorithm)
    return name in _MINIMIZE or name in _PAPER or name == "least_squares"


# ------------------------------------------------------------------ option checking
def _solver_options(func: Callable) -> set[str]:
    params = inspect.signature(func).parameters
    return {p for p, v in params.items() if v.kind is not inspect.Parameter.VAR_KEYWORD} - _RESERVED


def _check_keys(options: dict[str, Any] | None, valid: set[str], method: str) -> dict[str, Any]:
    opts = dict(options or {})
    unknown = sorted(set(opts) - valid)
    if unknown:
        raise UserInputError(f"options: {method} does not take {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(sorted(valid))}")
    return opts


def _minimize_option_names(name: str) -> set[str]:
    import scipy.optimize._minimize as sm

    return _solver_options(getattr(sm, _MINIMIZE[name][0]))


# ------------------------------------------------------------------ objective wrappers
class _Abort(Exception):
    """Carries an exception out of SciPy.

    SciPy catches some exception types inside its solvers: ``differential_evolution``
    turns any ``TypeError``/``ValueError`` from the objective into a ``RuntimeError``,
    and :class:`~swarmfit.errors.ObjectiveError` is a ``ValueError``. So every exception
    from the evaluator is stored, SciPy is left with this private one, and :func:`run`
    re-raises the stored exception with its own type.
    """


class _NonFiniteGradient(Exception):
    """The gradient at a point is not finite (the objective is infinite there or beside it):
    a gradient method can do nothing with it (trust-constr loops for ever on one), so the run
    ends ``"failed"``."""


def _guarded(method: Callable) -> property:
    """A property of :class:`_Objective`: ``method`` bound to it and wrapped by its ``guard``."""
    return property(lambda self: self.guard(method.__get__(self)))


class _Objective:
    """Clip into the box, evaluate through the evaluator, store exceptions for :func:`run`."""

    def __init__(self, ev, fd_step: float = 1e-7):
        self.ev = ev
        self.lo, self.hi = ev.bounds[:, 0], ev.bounds[:, 1]
        self.fd_step = fd_step
        self.raised: list[BaseException] = []

    def guard(self, fn: Callable) -> Callable:
        def guarded(*args):
            if self.raised:  # already stopping: refuse further work
                raise _Abort()
            try:
                return fn(*args)
            except BaseException as exc:  # StopSearch, ObjectiveError, KeyboardInterrupt, ...
                self.raised.append(exc)
                raise _Abort() from None

        return guarded

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(x, dtype=float), self.lo, self.hi)

    def _f(self, x: np.ndarray) -> float:
        return self.ev.f(self.clip(x))

    def _f_and_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        fx, g = self.ev.value_and_grad(self.clip(x), fd_step=self.fd_step)
        if not np.all(np.isfinite(g)):
            raise _NonFiniteGradient(f"the gradient is not finite at x = {np.round(self.clip(x), 6).tolist()} "
                                     f"(objective {fx}): the objective is infinite there or beside it")
        return fx, g

    def _batch_columns(self, x: np.ndarray) -> np.ndarray:
        """differential_evolution's vectorised call: ``x`` is ``(d, S)``, or ``(d,)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return np.asarray(self._f(x))
        return self.ev(np.clip(x.T, self.lo, self.hi))

    def _residuals(self, x: np.ndarray) -> np.ndarray:
        return self.ev.residuals(self.clip(x))

    def _jacobian(self, x: np.ndarray) -> np.ndarray:
        return self.ev.jacobian(self.clip(x))

    f = _guarded(_f)
    f_and_grad = _guarded(_f_and_grad)
    batch_columns = _guarded(_batch_columns)
    residuals = _guarded(_residuals)
    jacobian = _guarded(_jacobian)

    def iteration(self, intermediate_result=None) -> None:
        self.ev.nit += 1


def _start(ev, rng: np.random.Generator, x0) -> np.ndarray:
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    return np.asarray(x0, dtype=float).copy() if x0 is not None else lo + (hi - lo) * rng.random(ev.dim)


def _child_rng(rng: np.random.Generator) -> np.random.Generator:
    return np.random.default_rng(int(rng.integers(0, 2**63 - 1)))


def _finish(ev, res, method_label: str) -> str:
    """Stop reason and message from a SciPy ``OptimizeResult``."""
    message = str(getattr(res, "message", ""))
    ev.info["message"] = message
    if hasattr(res, "nit") and ev.nit == 0:
        ev.nit = int(res.nit)
    if getattr(res, "success", True):
        return "converged"
    if re.search(r"max|limit|exceed", message, flags=re.IGNORECASE):
        return "max_iter"
    ev.info["message"] = f"{method_label}: {message}"
    return "failed"    # e.g. L-BFGS-B's ABNORMAL line search: SciPy says success=False


@contextlib.contextmanager
def _quiet():
    """Silence SciPy's chatter that says nothing about the result (the result does)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.filterwarnings("ignore", message="delta_grad == 0.0")  # trust-constr's BFGS at rest
        yield


def _bounds(ev, keep_feasible: bool = False):
    from scipy.optimize import Bounds

    return Bounds(ev.bounds[:, 0].copy(), ev.bounds[:, 1].copy(), keep_feasible=keep_feasible)


# ------------------------------------------------------------------ minimize methods
def _run_minimize(ev, obj, rng, x0, options, name: str) -> str:
    from scipy.optimize import minimize

    opts = _check_keys(options, _minimize_option_names(name) | {"fd_step"}, f"scipy:{name}")
    obj.fd_step = float(opts.pop("fd_step", 1e-7))
    start = _start(ev, rng, x0)
    uses_grad = _MINIMIZE[name][1]
    fun, jac = (obj.f_and_grad, True) if uses_grad else (obj.f, None)
    with _quiet():
        res = minimize(fun, start, method=name, jac=jac, bounds=_bounds(ev), options=opts,
                       callback=obj.iteration)
    return _finish(ev, res, f"scipy:{name}")


def _run_gradient(ev, obj, rng, x0, options) -> str:
    """Golf paper 6.1 "Gradient Descent Interior-Point": trust-constr's tr_interior_point."""
    from scipy.optimize import minimize

    valid = _minimize_option_names("trust-constr") | set(GRADIENT_DEFAULTS)
    opts = merge_options({k: GRADIENT_DEFAULTS.get(k) for k in valid}, options, "gradient")
    opts = {k: v for k, v in opts.items() if v is not None or k in GRADIENT_DEFAULTS}
    obj.fd_step = float(opts.pop("fd_step"))
    with _quiet():
        res = minimize(obj.f_and_grad, _start(ev, rng, x0), method="trust-constr", jac=True,
                       bounds=_bounds(ev, keep_feasible=True), options=opts, callback=obj.iteration)
    ev.info["scipy_method"] = str(getattr(res, "method", ""))
    return _finish(ev, res, "gradient")


def _initial_simplex(ev, start: np.ndarray, step: float) -> np.ndarray:
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    with np.errstate(invalid="ignore"):  # an infinite range: a step relative to the start instead
        h = np.where(np.isfinite(hi - lo), step * (hi - lo), step * np.maximum(1.0, np.abs(start)))
    h = np.where(start + h > hi, -h, h)  # step inward at the upper wall
    return np.vstack([start, start + np.diag(h)])


def _run_nelder_mead(ev, obj, rng, x0, options) -> str:
    """Golf paper 6.1 "Downhill Simplex": adaptive bounded Nelder-Mead."""
    from scipy.optimize import minimize

    valid = _minimize_option_names("Nelder-Mead") | set(NELDER_MEAD_DEFAULTS)
    opts = merge_options({k: NELDER_MEAD_DEFAULTS.get(k) for k in valid}, options, "nelder-mead")
    step = float(opts.pop("initial_step"))
    if not 0 < step <= 1:
        raise UserInputError(f"options.initial_step: expected a fraction of the range in (0, 1], got {step!r}")
    start = _start(ev, rng, x0)
    if opts.get("initial_simplex") is None:
        opts["initial_simplex"] = _initial_simplex(ev, start, step)
    for key in ("maxiter", "maxfev"):  # no cap of its own: the run's budget stops it
        if opts.get(key) is None:
            opts[key] = np.iinfo(np.int64).max
    opts = {k: v for k, v in opts.items() if v is not None}
    res = minimize(obj.f, start, method="Nelder-Mead", bounds=_bounds(ev), options=opts,
                   callback=obj.iteration)
    return _finish(ev, res, "nelder-mead")


# ------------------------------------------------------------------ global methods
def _polish_with(obj: _Objective):
    def polish(func, x0, **kwargs):
        from scipy.optimize import minimize

        return minimize(obj.f_and_grad, obj.clip(x0), jac=True, method="L-BFGS-B",
                        bounds=kwargs.get("bounds"))

    return polish


def _run_global(ev, obj, rng, x0, options, name: str) -> str:
    import scipy.optimize as so

    func = getattr(so, name)
    opts = _check_keys(options, _solver_options(func), f"scipy:{name}")
    bounds = _bounds(ev)
    if name == "differential_evolution":
        if opts.get("polish", True) is True:
            opts["polish"] = _polish_with(obj)
        opts.setdefault("updating", "deferred")
        res = func(obj.batch_columns, bounds, vectorized=True, rng=_child_rng(rng), x0=x0,
                   callback=obj.iteration, **opts)
    elif name == "dual_annealing":
        if math.isfinite(ev.remaining):
            opts.setdefault("maxfun", int(ev.remaining))
        res = func(obj.f, bounds, rng=_child_rng(rng), x0=x0, **opts)
    elif name == "direct":
        if math.isfinite(ev.remaining):
            opts.setdefault("maxfun", int(ev.remaining))
        res = func(obj.f, bounds, **opts)
    else:  # shgo: deterministic sampling (simplicial by default)
        res = func(obj.f, bounds, **opts)
    return _finish(ev, res, f"scipy:{name}")


# ------------------------------------------------------------------ least squares
def _lsq_options(options, extra: dict[str, Any], method: str) -> tuple[dict[str, Any], dict[str, Any]]:
    from scipy.optimize import least_squares

    valid = _solver_options(least_squares) | {"method"}
    opts = _check_keys(options, valid | set(extra), method)
    own = {k: opts.pop(k, v) for k, v in extra.items()}
    opts.setdefault("method", "trf")
    if opts["method"] == "lm":
        raise UserInputError(f"options.method: {method} works inside bounds; use 'trf' or 'dogbox', not 'lm'")
    return opts, own


def _least_squares_once(ev, obj, start: np.ndarray, opts: dict[str, Any]):
    from scipy.optimize import least_squares

    jac = obj.jacobian if ev.problem.jacobian is not None else "2-point"
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    return least_squares(obj.residuals, np.clip(start, lo, hi), jac=jac,
                         bounds=(lo, hi), callback=obj.iteration, **opts)


def _require_residuals(ev, method: str) -> None:
    if ev.problem.residuals is None:
        raise UserInputError(f"method: {method} needs a problem with residuals "
                             f"(swarmfit.Problem.from_residuals); this one has only an objective")


def _run_least_squares(ev, obj, rng, x0, options) -> str:
    _require_residuals(ev, "scipy:least_squares")
    opts, _ = _lsq_options(options, {}, "scipy:least_squares")
    res = _least_squares_once(ev, obj, _start(ev, rng, x0), opts)
    return _finish(ev, res, "scipy:least_squares")


def _run_least_squares_multistart(ev, obj, rng, x0, options) -> str:
    method = "scipy:least_squares-multistart"
    _require_residuals(ev, method)
    opts, own = _lsq_options(options, MULTISTART_DEFAULTS, method)
    n_starts = own["n_starts"]
    if not (isinstance(n_starts, (int, np.integer)) and n_starts >= 1):
        raise UserInputError(f"options.n_starts: expected a positive integer, got {n_starts!r}")
    starts = latin_hypercube(rng, int(n_starts), ev.bounds)
    if x0 is not None:
        starts[0] = x0
    ev.info["n_starts"] = int(n_starts)
    for i, start in enumerate(starts):
        ev.info["starts_run"] = i + 1
        res = _least_squares_once(ev, obj, start, opts)
    ev.info["message"] = f"{len(starts)} starts, last: {res.message}"
    return "converged"


def run(ev, *, rng: np.random.Generator, x0, options, algorithm) -> str:
    """Minimise with a SciPy method (see the module docstring for the names).

    Parameters
    ----------
    ev : Evaluator
    rng : numpy.random.Generator
        Draws the start (when ``x0`` is None) and seeds SciPy's stochastic methods.
    x0 : ndarray or None
    options : dict or None
        The SciPy method's own options (unknown keys are an error); for ``"gradient"``,
        ``"nelder-mead"`` and the multistart see the ``*_DEFAULTS`` dicts.
    algorithm : str
        The SciPy method name, or ``"gradient"`` / ``"nelder-mead"``.

    Returns
    -------
    str
        ``"converged"`` or ``"max_iter"`` (SciPy's own limit); budget, time and target
        stops propagate as ``StopSearch``.

    Examples
    --------
    >>> import swarmfit
    >>> f = lambda X: ((X - 0.3) ** 2).sum(1)
    >>> r = swarmfit.minimize(f, [(-1, 1)] * 3, method="gradient", seed=0, max_evals=2000)
    >>> bool(r.fun < 1e-10), r.info["scipy_method"]
    (True, 'tr_interior_point')
    >>> swarmfit.minimize(f, [(-1, 1)] * 3, method="scipy:L-BFGS-B", seed=0).stop_reason
    'converged'
    """
    name = _canonical(algorithm)
    obj = _Objective(ev)
    try:
        reason = _dispatch(name, ev, obj, rng, x0, options)
    except _Abort:
        reason = None
    except UserInputError:
        raise
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        if obj.raised:  # SciPy wrapped ours (differential_evolution does): ours is raised below
            reason = None
        else:  # SciPy's own arithmetic gave up (Powell on an objective infinite everywhere)
            ev.info["message"] = f"{algorithm}: SciPy raised {type(exc).__name__}: {exc}"
            return "failed"
    if obj.raised and isinstance(obj.raised[0], _NonFiniteGradient):
        ev.info["message"] = f"{algorithm}: {obj.raised[0]}"
        return "failed"
    if obj.raised:  # whatever SciPy did with it, the evaluator's exception wins
        raise obj.raised[0]
    return reason


def _dispatch(name: str, ev, obj: _Objective, rng, x0, options) -> str:
    if name == "gradient":
        return _run_gradient(ev, obj, rng, x0, options)
    if name == "nelder-mead":
        return _run_nelder_mead(ev, obj, rng, x0, options)
    if name in _MINIMIZE:
        return _run_minimize(ev, obj, rng, x0, options, name)
    if name == "least_squares":
        return _run_least_squares(ev, obj, rng, x0, options)
    if name == "least_squares-multistart":
        return _run_least_squares_multistart(ev, obj, rng, x0, options)
    return _run_global(ev, obj, rng, x0, options, name)
