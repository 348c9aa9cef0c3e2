"""The evaluator every optimiser calls: exact counting, budgets, stops, best-so-far.

Optimisers never call the objective directly. They call an :class:`Evaluator` with a
batch of points; it

* evaluates at most the remaining budget (a batch is cut short, never overrun),
* validates the objective's output (shape, NaN) with a clear error,
* keeps the best point and a best-so-far trace,
* raises :class:`~swarmfit.errors.StopSearch` when ``max_evals``, ``max_time``,
  ``target`` or ``stagnation`` fires.

Because the best point lives here, it survives an exception or Ctrl-C in the objective.
"""
from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from .errors import ObjectiveError, StopSearch, UserInputError
from .problem import Problem
from .result import LazyPopulation, LazyTrace

__all__ = ["Evaluator"]


class _LazyPoints:
    """Rows ``0..n-1`` of points built on demand by ``build(i)``; ``freeze(i)`` returns a
    callable that builds row ``i`` later, whatever happens to the method's arrays in
    between (see :meth:`Evaluator.record`)."""

    def __init__(self, build, n: int, freeze=None):
        self.build, self.shape, self._freeze = build, (n,), freeze

    def __getitem__(self, key):
        if isinstance(key, slice):
            return _LazyPoints(self.build, len(range(*key.indices(self.shape[0]))), self._freeze)
        return np.asarray(self.build(int(key)), dtype=float)

    def freeze(self, i: int):
        if self._freeze is None:
            x = self[i]
            return lambda: x
        return self._freeze(int(i))


def _wants_intermediate_result(callback) -> bool:
    """SciPy's rule: a callback whose only parameter is ``intermediate_result`` gets the result object."""
    if callback is None:
        return False
    if not callable(callback):
        raise UserInputError(f"callback: expected a callable, got {type(callback).__name__}")
    import inspect

    try:
        params = list(inspect.signature(callback).parameters)
    except (TypeError, ValueError):  # a builtin without a signature: called with x
        return False
    return params == ["intermediate_result"]


class Evaluator:
    """Counting, budget-keeping wrapper around a :class:`Problem`.

    Parameters
    ----------
    problem : Problem
    max_evals : int, optional
        Hard budget of objective evaluations.
    max_time : float, optional
        Wall-time limit in seconds (checked after every batch).
    target : float, optional
        Stop as soon as the best value is ``<= target``.
    stagnation : int, optional
        Stop when the best has not improved (by more than ``stagnation_tol``, relative)
        within this many evaluations.
    stagnation_tol : float
        Relative improvement that counts for ``stagnation``.
    callback : callable, optional
        Called after each iteration of the method (each time :attr:`nit` grows) once a
        point has been evaluated, as SciPy >= 1.11 does: ``callback(intermediate_result)``
        (an ``OptimizeResult`` with the best ``x``, ``fun``, ``nfev``, ``nit``) when its one
        parameter is named ``intermediate_result``, else ``callback(x)``. Raising
        ``StopIteration`` stops the run (``stop_reason="callback"``).

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.problem import Problem
    >>> ev = Evaluator(Problem(lambda X: (X**2).sum(1), [(-1, 1)]), max_evals=3)
    >>> ev(np.array([[0.5], [0.1]])).tolist()
    [0.25, 0.010000000000000002]
    >>> ev.nfev, float(ev.best_f)
    (2, 0.010000000000000002)
    """

    def __init__(self, problem: Problem, *, max_evals: int | None = None, max_time: float | None = None,
                 target: float | None = None, stagnation: int | None = None,
                 stagnation_tol: float = 0.0, callback=None) -> None:
        self.problem = problem
        self._nit = 0
        self.callback, self._wants_result = callback, _wants_intermediate_result(callback)
        self.max_evals = None if max_evals is None else int(max_evals)
        self.max_time = None if max_time is None else float(max_time)
        self.target = None if target is None else float(target)
        self.stagnation = None if stagnation is None else int(stagnation)
        self.stagnation_tol = float(stagnation_tol)
        self.nfev = 0
        self.njev = 0
        self.nit = 0
        self._best_x: np.ndarray | None = None
        self._best_later = None           # builds the best point when it is first read
        self.best_f = math.inf
        self.population: np.ndarray | None = None
        self.population_fun: np.ndarray | None = None
        self.info: dict[str, Any] = {}
        self._last_improvement = 0
        self._trace_nfev: list[int] = []
        self._trace_time: list[float] = []
        self._trace_best: list[float] = []
        self.t0 = time.perf_counter()

    # ------------------------------------------------------------------ state
    @property
    def nit(self) -> int:
        """Iterations of the method so far; growing it calls the ``callback``."""
        return self._nit

    @nit.setter
    def nit(self, value: int) -> None:
        grew = value > self._nit
        self._nit = int(value)
        if grew and self.callback is not None and self.best_x is not None:
            self._call_back()

    def _call_back(self) -> None:
        x = np.array(self.best_x, dtype=float)
        try:
            if self._wants_result:
                from scipy.optimize import OptimizeResult

                self.callback(OptimizeResult(x=x, fun=float(self.best_f), nfev=self.nfev, nit=self._nit))
            else:
                self.callback(x)
        except StopIteration:
            self.info["message"] = f"the callback raised StopIteration at iteration {self._nit}"
            raise StopSearch("callback") from None

    @property
    def best_x(self) -> np.ndarray | None:
        """Best x.

        Parameters
        ----------
        x : ndarray, shape (d,)
            One point.
        """
        if self._best_later is not None:
            self._best_x, self._best_later = np.array(self._best_later(), dtype=float), None
        return self._best_x

    @best_x.setter
    def best_x(self, x) -> None:
        """Best x.

        Parameters
        ----------
        x : ndarray, shape (d,)
            One point.
        """
        self._best_x, self._best_later = x, None

    @property
    def dim(self) -> int:
        return self.problem.dim

    @property
    def bounds(self) -> np.ndarray:
        return self.problem.bounds

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    @property
    def remaining(self) -> float:
        """Evaluations left (``inf`` without a budget)."""
        return math.inf if self.max_evals is None else self.max_evals - self.nfev

    def time_left(self) -> float:
        """Seconds left (``inf`` without a time limit).

        Returns
        -------
        float
        """
        return math.inf if self.max_time is None else self.max_time - self.elapsed

    def set_population(self, X, F: np.ndarray | None = None) -> None:
        """Record the method's current population (kept if the run stops now). ``X`` may
        be a callable returning it: it is then built only when the result's
        ``population`` is read (:class:`~swarmfit.result.LazyPopulation`).

        Parameters
        ----------
        X : ndarray, shape (n, d)
            Points, one per row.
        F : np.ndarray | None
        """
        if callable(X):

            X = LazyPopulation(X)
        self.population = X
        self.population_fun = F

    # ------------------------------------------------------------- evaluation
    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Evaluate a batch ``X`` of shape ``(n, d)``; return ``(n,)`` values.

        Raises :class:`StopSearch` after evaluating what the budget allows when a stop
        rule fires.
        """
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None, :]
        n = X.shape[0]
        if n == 0:
            return np.empty(0)
        k = self._affordable(n)
        return self._accept(X[:k], self._evaluate(X[:k]), cut=k < n)

    def record(self, X, F: np.ndarray, *, freeze=None) -> np.ndarray:
        """Account objective values ``F`` that the method computed itself for the points
        ``X`` (e.g. variable projection, whose residuals ``A beta - y`` are the problem's
        residuals at ``X`` to rounding): each counts as one evaluation, the best is kept
        and the stop rules apply exactly as for :meth:`__call__` (a batch is cut at the
        budget). ``X`` may be a callable ``i -> point`` instead of an array: only a point
        that becomes the best is then built; with ``freeze`` (``i -> callable()``, a
        snapshot of what row ``i`` needs) not even that, until :attr:`best_x` is read.
        Returns the values accounted.

        Parameters
        ----------
        X : ndarray, shape (n, d)
            Points, one per row.
        F : np.ndarray
        freeze : callable, optional

        Returns
        -------
        np.ndarray

        Examples
        --------
        >>> import numpy as np
        >>> from swarmfit.problem import Problem
        >>> ev = Evaluator(Problem(lambda X: (X**2).sum(1), [(-1, 1)]), max_evals=5)
        >>> ev.record(np.array([[0.5]]), np.array([0.25])).tolist(), ev.nfev
        ([0.25], 1)
        """
        F = np.asarray(F, dtype=float).reshape(-1)
        X = _LazyPoints(X, len(F), freeze) if callable(X) else np.atleast_2d(np.asarray(X, dtype=float))
        if F.shape[0] != X.shape[0]:
            raise ValueError(f"record: {X.shape[0]} points but {F.shape[0]} values")
        if np.isnan(F).any():
            i = int(np.flatnonzero(np.isnan(F))[0])
            raise ObjectiveError(f"objective returned NaN at x={np.asarray(X[i]).tolist()}")
        n = X.shape[0]
        if n == 0:
            return F
        k = self._affordable(n)
        return self._accept(X[:k], F[:k], cut=k < n)

    def _affordable(self, n: int) -> int:
        """How many of ``n`` points the budget allows (raises when none)."""
        if self.remaining <= 0:
            raise StopSearch("max_evals")
        return n if self.remaining >= n else int(self.remaining)

    def _accept(self, X: np.ndarray, F: np.ndarray, cut: bool) -> np.ndarray:
        self._account(X, F)
        if cut:
            raise StopSearch("max_evals")
        self._check_stops()
        return F

    def f(self, x: np.ndarray) -> float:
        """Evaluate one point (counts one evaluation).

        Parameters
        ----------
        x : np.ndarray
            One point.

        Returns
        -------
        float
        """
        return float(self(np.asarray(x, dtype=float)[None, :])[0])

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Residual vector at ``x`` (counts one evaluation and tracks the best).

        Parameters
        ----------
        x : np.ndarray
            One point.

        Returns
        -------
        np.ndarray
        """
        if self.problem.residuals is None:
            raise TypeError("this problem has no residuals; use a scalar method")
        if self.remaining <= 0:
            raise StopSearch("max_evals")
        x = np.asarray(x, dtype=float)
        try:
            r = np.asarray(self.problem.residuals(x), dtype=float)
        except (StopSearch, KeyboardInterrupt):
            raise
        except Exception as exc:
            raise ObjectiveError(f"residuals raised {type(exc).__name__}: {exc}") from exc
        f = self.problem.scale * float(r @ r)
        if not math.isfinite(f) and not np.all(np.isfinite(r)):   # (checked only when the sum is not finite)
            raise ObjectiveError(f"residuals returned NaN or inf at x={x.tolist()}")
        self._account_one(x, f)
        self._check_stops()
        return r

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Residual Jacobian at ``x`` (counted in ``njev``).

        Parameters
        ----------
        x : np.ndarray
            One point.

        Returns
        -------
        np.ndarray
        """
        if self.problem.jacobian is None:
            raise TypeError("this problem has no Jacobian")
        self.njev += 1
        return np.asarray(self.problem.jacobian(np.asarray(x, dtype=float)), dtype=float)

    def value_and_grad(self, x: np.ndarray, fd_step: float = 1e-7) -> tuple[float, np.ndarray]:
        """Objective and gradient at ``x``.

        Uses the problem's analytic gradient (one evaluation plus one ``njev``), or
        forward differences in one batch of ``d + 1`` evaluations, all counted.

        Parameters
        ----------
        x : np.ndarray
            One point.
        fd_step : float

        Returns
        -------
        tuple[float, np.ndarray]
        """
        x = np.asarray(x, dtype=float)
        if self.problem.grad is not None:
            fx = self.f(x)
            self.njev += 1
            return fx, np.asarray(self.problem.grad(x), dtype=float)
        hi = self.bounds[:, 1]
        h = fd_step * np.maximum(1.0, np.abs(x))
        h = np.where(x + h > hi, -h, h)  # step inward at the upper wall
        X = np.vstack([x, x + np.diag(h)])
        F = self(X)
        return float(F[0]), (F[1:] - F[0]) / h

    # -------------------------------------------------------------- internals
    def _evaluate(self, X: np.ndarray) -> np.ndarray:
        try:
            F = self.problem.fun(X)
        except (StopSearch, KeyboardInterrupt):
            raise
        except Exception as exc:
            raise ObjectiveError(f"objective raised {type(exc).__name__}: {exc}") from exc
        F = np.asarray(F, dtype=float)
        if F.shape != (X.shape[0],):
            if F.size == X.shape[0]:
                F = F.reshape(X.shape[0])
            else:
                raise ObjectiveError(
                    f"objective returned shape {F.shape} for {X.shape[0]} points; a vectorised "
                    f"objective maps (n, d) to (n,) (pass vectorized=False for one point at a time)")
        if np.isnan(F).any():
            i = int(np.flatnonzero(np.isnan(F))[0])
            raise ObjectiveError(f"objective returned NaN at x={X[i].tolist()}")
        return F

    def _account(self, X: np.ndarray, F: np.ndarray) -> None:
        i = int(np.argmin(F))
        self._account_one(X, float(F[i]), len(F), i)

    def _account_one(self, X: np.ndarray, fi: float, n: int = 1, i: int | None = None) -> None:
        """Count ``n`` evaluations whose best is ``fi`` at ``X[i]`` (``X`` itself when ``i``
        is None); the point is only read when it is a new best."""
        self.nfev += n
        if fi < self.best_f:
            improved_enough = (self.best_f - fi) > self.stagnation_tol * max(abs(self.best_f), 1e-300) \
                if math.isfinite(self.best_f) else True
            self.best_f = fi
            if isinstance(X, _LazyPoints):
                self._best_x, self._best_later = None, X.freeze(i)
            else:
                self.best_x = np.array(X if i is None else X[i], dtype=float)
            if improved_enough:
                self._last_improvement = self.nfev
            self._record()

    def _record(self) -> None:
        self._trace_nfev.append(self.nfev)
        self._trace_time.append(self.elapsed)
        self._trace_best.append(self.best_f)

    def _check_stops(self) -> None:
        if self.target is not None and self.best_f <= self.target:
            raise StopSearch("target")
        if self.max_evals is not None and self.nfev >= self.max_evals:
            raise StopSearch("max_evals")
        if self.max_time is not None and self.elapsed >= self.max_time:
            raise StopSearch("max_time")
        if self.stagnation is not None and self.nfev - self._last_improvement >= self.stagnation:
            raise StopSearch("stagnation")

    def trace_lazy(self):
        """The best-so-far trace (final state appended) as a :class:`~swarmfit.result.LazyTrace`.

        Returns
        -------
        object
        """

        if not self._trace_nfev or self._trace_nfev[-1] != self.nfev:
            self._record()
        return LazyTrace(self._trace_nfev, self._trace_time, self._trace_best)
