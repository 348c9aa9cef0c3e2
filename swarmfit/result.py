"""One :class:`Result` for every method."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pandas costs ~0.3 s to import: only the trace annotation needs it
    import pandas as pd

__all__ = ["Result", "STOP_REASONS", "LazyTrace"]

#: Every value ``Result.stop_reason`` can take.
STOP_REASONS = (
    "max_evals",     # the evaluation budget is spent (never exceeded)
    "max_time",      # the wall-time limit passed
    "target",        # the best value reached ``target``
    "stagnation",    # no improvement within ``stagnation`` evaluations
    "max_iter",      # the method's own iteration limit
    "converged",     # the method's own convergence test
    "interrupted",   # Ctrl-C inside the objective or the method
    "callback",      # the callback raised StopIteration
    "error",         # the objective raised; the best point so far is kept
    "failed",        # the method reported a failure of its own; the best point so far is kept
)


class LazyTrace:
    """A run's best-so-far trace as plain arrays; :attr:`Result.trace` turns it into a
    DataFrame on first access, so pandas (~0.3 s to import) is only loaded by those who
    look at the trace (fast command-line start-up). Picklable.

    Parameters
    ----------
    nfev : array_like of int
        Evaluations at each improvement.
    time_s : array_like
        Seconds since the start at each improvement.
    best : array_like
        Best value so far at each improvement.
    """

    __slots__ = ("nfev", "time_s", "best")

    def __init__(self, nfev, time_s, best):
        self.nfev = np.asarray(nfev, dtype=np.int64)
        self.time_s = np.asarray(time_s, dtype=float)
        self.best = np.asarray(best, dtype=float)

    def __getstate__(self):
        return (self.nfev, self.time_s, self.best)

    def __setstate__(self, state):
        self.nfev, self.time_s, self.best = state

    def frame(self):
        """Frame.

        Returns
        -------
        object
        """
        import pandas as pd

        return pd.DataFrame({"nfev": self.nfev, "time_s": self.time_s, "best": self.best})


class LazyPopulation:
    """A population built on first access of :attr:`Result.population` (a method that
    screens thousands of candidates need not build every full point when nobody looks).
    Pickles as the built array.

    Parameters
    ----------
    build : callable
        ``build()`` returns the population array, shape ``(n, d)``.
    """

    __slots__ = ("build",)

    def __init__(self, build):
        self.build = build

    def array(self) -> np.ndarray:
        """Array.

        Returns
        -------
        np.ndarray
        """
        return np.asarray(self.build(), dtype=float)

    def __reduce__(self):
        return (np.asarray, (self.array(),))


@dataclass
class Result:
    """The outcome of :func:`swarmfit.minimize`.

    Attributes
    ----------
    x : ndarray
        Best point found (inside the bounds).
    fun : float
        Objective at ``x``.
    nfev : int
        Objective evaluations used (exact; a residual vector counts as one).
    nit : int
        Iterations of the method (its own notion: swarm steps, simplex steps...).
    time_s : float
        Wall time of the run.
    stop_reason : str
        One of :data:`STOP_REASONS`.
    method : str
        Method name as given to :func:`swarmfit.minimize`.
    seed : int or None
        The integer seed the run's generator was built from (drawn from OS entropy and
        recorded when none was given): ``minimize(..., seed=r.seed)`` repeats the run.
        ``None`` when a :class:`numpy.random.Generator` was passed: the run drew from that
        generator, so only the same generator state repeats it, and no integer can.
    trace : DataFrame
        Best-so-far curve: columns ``nfev``, ``time_s``, ``best`` (one row per improvement,
        plus the final state).
    population : ndarray or None
        Final positions of a population method, shape ``(n, d)``.
    population_fun : ndarray or None
        Objective values of ``population``.
    njev : int
        Jacobian / gradient evaluations (counted apart from ``nfev``).
    message : str
        Free text from the method.
    info : dict
        Method-specific extras (e.g. DPSO swarm counts).

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: (X**2).sum(1), [(-1, 1)] * 2, method="random",
    ...                       seed=1, max_evals=100)
    >>> r.nfev, r.stop_reason
    (100, 'max_evals')
    """

    x: np.ndarray
    fun: float
    nfev: int
    nit: int
    time_s: float
    stop_reason: str
    method: str
    seed: int | None
    trace: pd.DataFrame
    population: np.ndarray | None = None
    population_fun: np.ndarray | None = None
    njev: int = 0
    message: str = ""
    info: dict[str, Any] = field(default_factory=dict)
    names: list[str] | None = None

    def __getattribute__(self, name):
        value = object.__getattribute__(self, name)
        if name == "trace" and isinstance(value, LazyTrace):
            value = value.frame()
            object.__setattr__(self, "trace", value)
        elif name == "population" and isinstance(value, LazyPopulation):
            value = value.array()
            object.__setattr__(self, "population", value)
        return value

    def trace_arrays(self) -> dict[str, np.ndarray]:
        """The trace as ``{"nfev", "time_s", "best"}`` arrays, without building the
        DataFrame (cheap for many runs, e.g. :func:`swarmfit.repeat`).

        Returns
        -------
        dict[str, np.ndarray]
        """
        t = object.__getattribute__(self, "trace")
        if not isinstance(t, LazyTrace):
            t = LazyTrace(t["nfev"], t["time_s"], t["best"])
        return {"nfev": t.nfev, "time_s": t.time_s, "best": t.best}

    @property
    def status(self) -> str:
        """How the run ended, in four words: ``"converged"`` (the method's own convergence test, or
        ``target`` reached), ``"limit"`` (a budget or limit stopped it: ``max_evals``, ``max_time``,
        ``max_iter``, ``stagnation``), ``"failed"`` (the objective raised, the method reported a
        failure, or no evaluated point had a finite value: the best point so far is kept, but it
        is no answer) or ``"interrupted"`` (Ctrl-C, or the callback raised ``StopIteration``).

        Examples
        --------
        >>> import swarmfit
        >>> swarmfit.minimize(lambda X: (X**2).sum(1), [(-1, 1)] * 2, method="random", seed=1,
        ...                   max_evals=50).status
        'limit'
        """
        if self.stop_reason in ("converged", "target"):
            return "converged"
        if self.stop_reason in ("error", "failed"):
            return "failed"
        return "interrupted" if self.stop_reason in ("interrupted", "callback") else "limit"

    @property
    def success(self) -> bool:
        """True when :attr:`status` is ``"converged"``, as SciPy's ``OptimizeResult.success``: the
        method's own convergence test held or ``target`` was reached. A run that a budget or a
        limit stopped (``status="limit"``, the usual end of a swarm method) is not a success:
        its best point may still be good, but nothing says it is the optimum."""
        return self.status == "converged"

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python summary (JSON-friendly, no trace or population).

        Returns
        -------
        dict[str, Any]
        """
        return {
            "method": self.method,
            "seed": None if self.seed is None else int(self.seed),
            "x": [float(v) for v in self.x],
            "fun": float(self.fun),
            "nfev": int(self.nfev),
            "njev": int(self.njev),
            "nit": int(self.nit),
            "time_s": float(self.time_s),
            "stop_reason": self.stop_reason,
            "status": self.status,
            "success": self.success,
        }

    def __repr__(self) -> str:
        return (f"Result(method={self.method!r}, fun={self.fun:.6g}, nfev={self.nfev}, "
                f"nit={self.nit}, stop_reason={self.stop_reason!r}, time_s={self.time_s:.3g})")
