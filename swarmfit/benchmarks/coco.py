"""Run any swarmfit method over the COCO/BBOB suite and report runtime distributions.

For every BBOB problem (function, dimension, instance) and every method, :func:`run_coco`
runs :func:`swarmfit.minimize` (through :func:`swarmfit.repeat`, so any executor works)
with a budget of ``budget_multiplier * dimension`` evaluations. For each (problem, run,
target) triple it records the first evaluation at which the best-so-far reached the
target precision ``f - f_opt <= 10**k`` (by default COCO's 51 targets ``10**2 ... 10**-8``),
read from the run's ``Result.trace``. The ECDF of these runtimes -- the fraction of
(function, target) pairs reached against evaluations, COCO's runtime-distribution plot
(Hansen et al., "COCO: a platform for comparing continuous optimizers in a black-box
setting", Optim. Methods Softw. 36, 2021) -- is returned as a DataFrame.

The runtime of a target is resolved to the evaluation batch in which it was reached
(``Result.trace`` records the count after each batch: a population method's hit is
counted at the end of its generation, as COCO's own batch-evaluating solvers are).

Nothing is written to disk: no cocoex observer is attached. The objective and the optimal
value come from ``cocoex.BareProblem`` (``best_value()``): in coco-experiment 2.8 the
``Problem._f0`` / ``final_target_fvalue1`` route to ``f_opt`` is broken. Only the noiseless
single-objective ``"bbob"`` suite has bare problems. The search domain is ``[-5, 5]^D``
(COCO's region of interest; BBOB optima lie inside it).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from ..errors import UserInputError
from ..execution import Execution, execution_from_legacy
from ..extras import import_optional
from ..problem import Problem
from ..study import repeat

__all__ = ["CocoFunction", "coco_problem", "coco_problems", "coco_targets", "run_coco", "CocoResult", "plot_ecdf"]

#: BBOB dimensions COCO defines instances for
BBOB_DIMENSIONS = (2, 3, 5, 10, 20, 40)


def coco_targets(n: int = 51, high: float = 2.0, low: float = -8.0) -> np.ndarray:
    """Target precisions ``10**k`` for ``n`` exponents evenly spaced from ``high`` to ``low``.

    The default is COCO's 51 targets ``10**2, 10**1.8, ..., 10**-8``.

    Parameters
    ----------
    n : int
        Number of points.
    high : float
    low : float

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> t = coco_targets()
    >>> len(t), float(t[0]), float(t[-1])
    (51, 100.0, 1e-08)
    """
    if n < 1 or not high >= low:
        raise UserInputError(f"targets: need n >= 1 and high >= low, got n={n}, high={high}, low={low}")
    return 10.0 ** np.linspace(high, low, int(n))


class CocoFunction:
    """A picklable vectorised BBOB objective (the cocoex object is built lazily per process).

    Parameters
    ----------
    function : int
        BBOB function number, 1..24.
    dimension : int
        Search-space dimension.
    instance : int
        BBOB instance (shifts and rotations of the function).
    suite : str
        The cocoex suite name (``"bbob"``).

    Examples
    --------
    >>> import numpy as np
    >>> f = CocoFunction(1, 2, 1)
    >>> f(np.zeros((3, 2))).shape
    (3,)
    """

    def __init__(self, function: int, dimension: int, instance: int, suite: str = "bbob"):
        self.function, self.dimension, self.instance, self.suite = int(function), int(dimension), int(instance), suite
        self._bare = None

    def _problem(self):
        if self._bare is None:
            cocoex = import_optional("cocoex", "a COCO/BBOB problem")

            self._bare = cocoex.BareProblem(self.suite, self.function, self.dimension, self.instance)
        return self._bare

    @property
    def f_opt(self) -> float:
        """The problem's optimal value (benchmark metadata; never shown to the optimiser)."""
        return float(self._problem().best_value())

    def __call__(self, X: np.ndarray) -> np.ndarray:
        bare = self._problem()
        X = np.asarray(X, dtype=float)
        return np.fromiter((bare(x) for x in X), dtype=float, count=len(X))

    def __getstate__(self):
        return {"function": self.function, "dimension": self.dimension, "instance": self.instance,
                "suite": self.suite}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._bare = None


def _check_ids(function: int, dimension: int, instance: int, suite: str) -> None:
    if suite != "bbob":
        raise UserInputError(f"suite: only the noiseless 'bbob' suite is supported, got {suite!r}")
    if not 1 <= int(function) <= 24:
        raise UserInputError(f"functions: BBOB functions are 1..24, got {function}")
    if int(dimension) not in BBOB_DIMENSIONS:
        raise UserInputError(f"dimensions: BBOB dimensions are {BBOB_DIMENSIONS}, got {dimension}")
    if int(instance) < 1:
        raise UserInputError(f"instances: BBOB instances start at 1, got {instance}")


def coco_problem(function: int, dimension: int, instance: int = 1, suite: str = "bbob") -> Problem:
    """One BBOB problem as a :class:`~swarmfit.problem.Problem` named like COCO's ids.

    ``extra`` holds ``f_opt`` and the ids.

    Parameters
    ----------
    function : int
    dimension : int
    instance : int
    suite : str

    Returns
    -------
    Problem

    Examples
    --------
    >>> p = coco_problem(1, 2, 1)
    >>> p.name, p.dim, p.bounds[0].tolist(), round(p.extra["f_opt"], 2)
    ('bbob_f001_i01_d02', 2, [-5.0, 5.0], 79.48)
    """
    _check_ids(function, dimension, instance, suite)
    fun = CocoFunction(function, dimension, instance, suite)
    return Problem(fun=fun, bounds=[(-5.0, 5.0)] * int(dimension),
                   name=f"{suite}_f{int(function):03d}_i{int(instance):02d}_d{int(dimension):02d}",
                   extra={"f_opt": fun.f_opt, "function": int(function), "dimension": int(dimension),
                          "instance": int(instance), "suite": suite})


def coco_problems(functions: Iterable[int] = range(1, 25), dimensions: Iterable[int] = (2, 3, 5, 10),
                  instances: Iterable[int] = (1,), suite: str = "bbob") -> list[Problem]:
    """BBOB problems for every (function, dimension, instance) combination, dimension-major.

    Parameters
    ----------
    functions : Iterable[int]
    dimensions : Iterable[int]
    instances : Iterable[int]
    suite : str

    Returns
    -------
    list[Problem]

    Examples
    --------
    >>> [p.name for p in coco_problems([1, 2], [2], [1])]
    ['bbob_f001_i01_d02', 'bbob_f002_i01_d02']
    """
    return [coco_problem(f, d, i, suite) for d in dimensions for f in functions for i in instances]


@dataclass
class CocoResult:
    """The outcome of :func:`run_coco`.

    Attributes
    ----------
    study : StudyResult
        The underlying runs (one row per method, problem, run).
    hits : DataFrame
        One row per (method, problem, run, target): ``function, dimension, instance, run,
        target`` (precision) and ``evals`` (first evaluation reaching it; NaN if never).
    ecdf : DataFrame
        ``method, dimension, nfev, evals_per_dim, fraction``: the fraction of
        (function, instance, run, target) tuples reached within ``nfev`` evaluations.
    """

    study: Any
    hits: pd.DataFrame
    ecdf: pd.DataFrame

    def final_fraction(self) -> pd.DataFrame:
        """The ECDF at the full budget, per method and dimension.

        Returns
        -------
        pd.DataFrame
        """
        order = {m: i for i, m in enumerate(self.study.methods)}
        last = self.ecdf.sort_values("nfev").groupby(["method", "dimension"], sort=False).tail(1)
        last = last.assign(_m=last["method"].map(order)).sort_values(["dimension", "_m"])
        return last[["method", "dimension", "nfev", "fraction"]].reset_index(drop=True)


def _first_hits(trace_nfev: np.ndarray, trace_best: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """First trace evaluation with ``best <= level`` for each level (NaN if never)."""
    # trace_best is non-increasing; find the first index where it drops below each level
    idx = np.searchsorted(-trace_best, -levels, side="left")
    out = np.full(len(levels), np.nan)
    ok = idx < len(trace_best)
    out[ok] = trace_nfev[idx[ok]]
    return out


def run_coco(
    methods: str | Sequence[str] | Mapping[str, str],
    *,
    functions: Iterable[int] = (1, 2, 3),
    dimensions: Iterable[int] = (2,),
    instances: Iterable[int] = (1,),
    budget_multiplier: float = 1000,
    runs: int = 1,
    targets: Sequence[float] | None = None,
    seed: int = 0,
    options: Mapping[str, Any] | None = None,
    execution: Execution | Mapping[str, Any] | None = None,
    grid_points: int = 60,
    stop_at_final_target: bool = True,
    executor: Any = None,
    n_workers: int | None = None,
) -> CocoResult:
    """Run methods over BBOB problems and compute COCO's runtime ECDF from the traces.

    Parameters
    ----------
    methods : method name(s) or dict label -> name
    functions, dimensions, instances : iterables of int
        The BBOB subset (functions 1..24, dimensions 2, 3, 5, 10, 20, 40, instances >= 1).
    budget_multiplier : float
        Each run gets ``budget_multiplier * dimension`` evaluations.
    runs : int
        Seeded runs per method and problem (COCO's convention is one run per instance).
    targets : sequence of float, optional
        Target precisions ``f - f_opt`` (default :func:`coco_targets`).
    stop_at_final_target : bool
        Stop a run once it reaches ``f_opt`` plus the smallest target.
    seed, options, execution
        As for :func:`swarmfit.repeat`.
    executor, n_workers
        Deprecated (one release): ``execution=Execution(executor=..., workers=...)``.

    Returns
    -------
    CocoResult

    Examples
    --------
    >>> r = run_coco("random", functions=[1], dimensions=[2], budget_multiplier=50)
    >>> f = r.ecdf["fraction"]
    >>> bool(f.between(0, 1).all() and (f.diff().dropna() >= 0).all())
    True
    """

    execution = execution_from_legacy("run_coco", execution, executor=executor, n_workers=n_workers)
    levels = np.sort(np.asarray(coco_targets() if targets is None else targets, dtype=float))[::-1]
    if levels.size == 0 or not np.all(np.isfinite(levels)) or np.any(levels <= 0):
        raise UserInputError("targets: expected positive finite precisions")
    if not budget_multiplier > 0:
        raise UserInputError(f"budget_multiplier: expected a positive number, got {budget_multiplier!r}")
    problems = coco_problems(functions, dimensions, instances)
    if not problems:
        raise UserInputError("functions/dimensions/instances: the subset is empty")
    f_opt = {p.name: p.extra["f_opt"] for p in problems}
    study = repeat(
        methods, problems, runs, seed=seed, options=options, execution=execution,
        max_evals={p.name: max(1, int(round(budget_multiplier * p.dim))) for p in problems},
        target={p.name: f_opt[p.name] + levels[-1] for p in problems} if stop_at_final_target else None,
    )
    meta = {p.name: (p.extra["function"], p.extra["dimension"], p.extra["instance"]) for p in problems}
    rows = []
    for (m, name, run), g in study.traces.groupby(["method", "problem", "run"], sort=False):
        evals = _first_hits(g["nfev"].to_numpy(), g["best"].to_numpy() - f_opt[name], levels)
        fn, dim, inst = meta[name]
        rows.append(pd.DataFrame({"method": m, "problem": name, "function": fn, "dimension": dim,
                                  "instance": inst, "run": run, "target": levels, "evals": evals}))
    hits = pd.concat(rows, ignore_index=True)
    return CocoResult(study=study, hits=hits, ecdf=_ecdf(hits, budget_multiplier, grid_points))


def _ecdf(hits: pd.DataFrame, budget_multiplier: float, points: int) -> pd.DataFrame:
    per_dim = np.unique(np.concatenate([[1.0], np.geomspace(1.0, budget_multiplier, points)]))
    parts = []
    for (m, dim), g in hits.groupby(["method", "dimension"], sort=False):
        grid = np.unique(np.ceil(per_dim * dim).astype(np.int64))
        e = g["evals"].to_numpy()
        reached = np.sort(e[np.isfinite(e)])
        fraction = np.searchsorted(reached, grid, side="right") / len(e)
        parts.append(pd.DataFrame({"method": m, "dimension": dim, "nfev": grid,
                                   "evals_per_dim": grid / dim, "fraction": fraction}))
    return pd.concat(parts, ignore_index=True)


def plot_ecdf(result: CocoResult, path) -> None:
    """COCO-style runtime ECDFs (fraction of pairs reached against evaluations / dimension),
    one panel per dimension; saved as PNG to ``path``.

    Parameters
    ----------
    result : CocoResult
    path : str or os.PathLike
        File path.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    dims = sorted(result.ecdf["dimension"].unique())
    fig, axes = plt.subplots(1, len(dims), figsize=(4.6 * len(dims), 3.8), squeeze=False, sharey=True)
    try:
        n_functions = result.hits["function"].nunique()
        n_targets = result.hits["target"].nunique()
        for ax, d in zip(axes[0], dims):
            e = result.ecdf[result.ecdf["dimension"] == d]
            for m, g in e.groupby("method", sort=False):
                ax.step(g["evals_per_dim"], g["fraction"], where="post", label=m)
            ax.set_xscale("log")
            ax.set_ylim(-0.02, 1.02)
            ax.set_xlabel("evaluations / dimension")
            ax.set_title(f"BBOB {n_functions} functions, {n_targets} targets, D={d}", fontsize=9)
        axes[0][0].set_ylabel("fraction of (function, target) pairs")
        axes[0][0].legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        fig.savefig(path, format="png", dpi=100)
    finally:
        plt.close(fig)
