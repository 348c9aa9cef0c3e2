"""The single entry point :func:`minimize`."""
from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from .errors import ObjectiveError, StopSearch, UserInputError
from .evaluation import Evaluator
from .optimisers import resolve
from .problem import Problem, as_problem
from .result import Result
from .rng import RandomSource, integer_repeats, make_rng, seed_or_rng

__all__ = ["minimize"]


def _check_limits(max_evals, max_time, target, stagnation) -> None:
    if max_evals is not None and (not float(max_evals).is_integer() or max_evals < 1):
        raise UserInputError(f"max_evals: expected a positive integer, got {max_evals!r}")
    if max_time is not None and not (np.isfinite(max_time) and max_time > 0):
        raise UserInputError(f"max_time: expected a positive number of seconds, got {max_time!r}")
    if target is not None and np.isnan(target):
        raise UserInputError("target: NaN is not a target")
    if stagnation is not None and stagnation < 1:
        raise UserInputError(f"stagnation: expected a positive number of evaluations, got {stagnation!r}")


#: the methods named in the refusal of infinite bounds
_LOCAL_METHODS = ("gradient, nelder-mead, scipy:<bounded minimize method>, scipy:least_squares, "
                  "nlopt:LN_*, nlopt:LD_*")


def _check_infinite(problem: Problem, spec, x0) -> None:
    """Infinite bounds: only for a method that allows them, and from an ``x0``."""
    infinite = np.flatnonzero(~np.isfinite(problem.bounds).all(axis=1))
    if infinite.size == 0:
        return
    if not spec.infinite_bounds():
        raise UserInputError(f"bounds[{infinite[0]}]: {spec.name} searches a finite box and takes no "
                             f"infinite bound; local methods do ({_LOCAL_METHODS})")
    if x0 is None:
        raise UserInputError(f"x0: required when a bound is infinite (bounds[{infinite[0]}])")


def _check_x0(x0, problem: Problem) -> np.ndarray | None:
    if x0 is None:
        return None
    x = np.asarray(x0, dtype=float)
    if x.shape != (problem.dim,):
        raise UserInputError(f"x0: expected {problem.dim} values, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise UserInputError("x0: must be finite")
    if np.any(x < problem.lower) or np.any(x > problem.upper):
        raise UserInputError("x0: outside the bounds")
    return x


def minimize(
    fun: Callable[[np.ndarray], Any] | Problem,
    bounds: Sequence[tuple[float, float]] | None = None,
    method: str = "dpso",
    *,
    seed: RandomSource = None,
    max_evals: int | None = None,
    max_time: float | None = None,
    target: float | None = None,
    options: dict[str, Any] | None = None,
    vectorized: bool = True,
    x0: Sequence[float] | None = None,
    stagnation: int | None = None,
    stagnation_tol: float = 0.0,
    callback: Callable[..., Any] | None = None,
    rng: RandomSource = None,
) -> Result:
    """Minimise ``fun`` inside a box with any registered method.

    Parameters
    ----------
    fun : callable or Problem
        Vectorised ``fun(X[n, d]) -> F[n]`` (or one point at a time with
        ``vectorized=False``), or a :class:`~swarmfit.problem.Problem` that may also carry
        residuals and a Jacobian.
    bounds : sequence of (low, high), or scipy.optimize.Bounds
        Box constraints; every method returns a point inside them. Local methods
        (``gradient``, ``nelder-mead``, SciPy's bounded ``minimize`` methods and
        ``least_squares``, NLopt's ``LN_*``/``LD_*``) take infinite bounds, from an ``x0``;
        the global and swarm methods refuse them.
    method : str
        ``"dpso"`` (default), ``"pso"``, ``"pattern"``, ``"gradient"``, ``"nelder-mead"``,
        ``"cma"``, ``"random"``, ``"nlopt:<ALGORITHM>"``, ``"scipy:<name>"``.
    seed : int, Generator or SeedSequence, optional
        The run's randomness; the same seed gives the same ``Result`` bit for bit. An
        integer (or the one drawn when none is given, or a ``SeedSequence(n)``) is recorded
        as ``Result.seed``; with a Generator or a spawned SeedSequence, ``Result.seed`` is
        None (their state, not an integer, repeats the run).
    max_evals : int, optional
        Evaluation budget, never exceeded (batches are cut short).
    max_time : float, optional
        Wall-time limit in seconds.
    target : float, optional
        Stop when the best value reaches it (the golf paper's MSE 0.75).
    options : dict, optional
        Method options (``{"preset": "golf"}`` picks a published setting).
    x0 : sequence of float, optional
        Start point for local methods (default: uniform in the bounds from ``seed``).
    stagnation : int, optional
        Stop after this many evaluations without improvement (``stagnation_tol``
        relative).
    stagnation_tol : float
        Relative improvement that counts for ``stagnation``.
    callback : callable, optional
        Called after each iteration, as in SciPy >= 1.11: ``callback(intermediate_result)``
        (an ``OptimizeResult`` with the best ``x``, ``fun``, ``nfev``, ``nit`` so far) when its
        parameter is named ``intermediate_result``, else ``callback(x)``. Raising
        ``StopIteration`` stops the run: ``stop_reason="callback"``, ``status="interrupted"``.
    rng : int, Generator or SeedSequence, optional
        The same as ``seed`` (SciPy's and scikit-image's name); give one of the two.

    Returns
    -------
    Result

    Raises
    ------
    UserInputError
        Bad bounds, unknown method or option, bad limits.
    ObjectiveError
        The objective raised, returned NaN or the wrong shape; ``exc.result`` holds the
        best point found before.

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: ((X - 0.3) ** 2).sum(1), [(-1, 1)] * 2,
    ...                       method="random", seed=3, max_evals=2000)
    >>> bool(r.fun < 1e-2), r.nfev
    (True, 2000)
    >>> import numpy as np
    >>> r = swarmfit.minimize(lambda X: ((X - 3.0) ** 2).sum(1), [(-np.inf, np.inf)] * 2,
    ...                       method="scipy:L-BFGS-B", x0=[0.0, 0.0], rng=1)
    >>> np.round(r.x, 6).tolist(), r.status, r.success
    ([3.0, 3.0], 'converged', True)
    """
    problem = as_problem(fun, bounds, vectorized, allow_infinite=True)
    spec = resolve(method)
    _check_limits(max_evals, max_time, target, stagnation)
    x_start = _check_x0(x0, problem)
    _check_infinite(problem, spec, x_start)
    seed = seed_or_rng(seed, rng)
    seed_int, rng = make_rng(seed)
    ev = Evaluator(problem, max_evals=max_evals, max_time=max_time, target=target,
                   stagnation=stagnation, stagnation_tol=stagnation_tol, callback=callback)
    error: BaseException | None = None
    try:
        stop_reason = spec.run(ev, rng=rng, x0=x_start, options=options) or "converged"
    except StopSearch as stop:
        stop_reason = stop.reason
    except KeyboardInterrupt:
        stop_reason = "interrupted"
    except ObjectiveError as exc:
        stop_reason, error = "error", exc
    # a Generator (or a spawned SeedSequence) drove the run: no integer repeats it
    recorded = seed_int if integer_repeats(seed) else None
    result = _build_result(ev, spec.name, recorded, stop_reason, problem)
    if error is not None:
        error.result = result  # type: ignore[attr-defined]
        raise error
    return result


def _build_result(ev: Evaluator, method: str, seed: int | None, stop_reason: str, problem: Problem) -> Result:
    if ev.nfev and not np.isfinite(ev.best_f) and stop_reason not in ("error", "interrupted", "callback"):
        # every value was +inf (an infeasible region everywhere it looked): no answer, whatever the method says
        ev.info["message"] = f"{method}: no finite objective value in {ev.nfev} evaluations ({stop_reason})"
        stop_reason = "failed"
    if ev.best_x is None:
        x = np.full(problem.dim, np.nan)
    else:
        x = np.clip(ev.best_x, problem.lower, problem.upper)
    return Result(
        x=x, fun=float(ev.best_f), nfev=ev.nfev, nit=ev.nit, time_s=ev.elapsed,
        stop_reason=stop_reason, method=method, seed=seed, trace=ev.trace_lazy(),
        population=ev.population, population_fun=ev.population_fun, njev=ev.njev,
        message=str(ev.info.pop("message", "")), info=dict(ev.info), names=list(problem.names),
    )
