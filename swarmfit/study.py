"""Repeated seeded runs of many methods on many problems, as pandas DataFrames.

:func:`repeat` runs every method on every problem ``runs`` times and returns a
:class:`StudyResult`: one table row per run and, optionally, every run's best-so-far
trace, with helpers for median convergence curves on a common evaluation grid and
per-method summaries.

Seeds (common random numbers)
    Problem ``i`` (in the order given) owns ``spawn_seeds(seed, n_problems)[i]``; its
    runs use ``spawn_seeds(that, runs)``. Every method gets the SAME seed for a given
    ``(problem, run)``, so methods are compared on common random numbers, and raising
    ``runs`` keeps the seeds of the first runs.

Executors
    ``"serial"`` (default), ``"processes"`` (a :class:`multiprocessing.pool.Pool`
    with the ``forkserver`` start method, or ``spawn`` where there is none; runs are sent
    in chunks, problem specs built once per worker), or Dask distributed: a
    ``distributed.Client``, a scheduler address such as ``"tcp://10.0.0.1:8786"``, or
    ``"dask"`` for a local cluster of ``workers`` processes, all given as ``execution=``
    (:class:`swarmfit.execution.Execution`). The table is the same on
    every executor (rows sorted by method, problem, run; only ``time_s`` differs), as long
    as the runs are not cut by ``max_time``. The runs are units of
    :func:`swarmfit.runner.run_units`; with a ``checkpoint`` each is saved as it finishes
    and a rerun loads the saved ones.

Picklable problems
    The processes executor pickles the problems with the standard :mod:`pickle`, so their
    objectives must be module-level functions (or instances of module-level classes):
    everything in :mod:`swarmfit.benchmarks` qualifies. Alternatively pass a spec
    ``(name, factory, kwargs)`` with a module-level ``factory(**kwargs) -> Problem``; the
    problem is then built inside each worker. An unpicklable problem is refused before
    any work starts, with a message naming it. Dask pickles with cloudpickle and a
    ``Client(processes=False)`` pickles nothing.

Threads
    A Dask client with threaded workers runs several searches in one process at once.
    swarmfit's own methods keep all randomness in their ``Generator`` and are safe; a
    method wrapping a library with a *global* random seed (nlopt's ``srand``) is not
    reproducible under threads: use processes for such methods.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from .errors import UserInputError
from .execution import Execution, execution_from_legacy
from .io import atomic_path
from .optimisers import resolve
from .problem import Problem
from .rng import make_rng, spawn_seeds
from .runner import Checkpoint, Unit, blas_one_thread, run_units, safe_key
from .study_csv import table_for_csv, table_from_csv, x_column  # noqa: F401 (re-exported)
from .study_payload import Payload, check_picklable, run_task

__all__ = ["repeat", "plan_repeat", "RepeatPlan", "combine", "normalise_methods", "StudyResult", "ProblemSpec",
           "table_for_csv", "table_from_csv", "x_column", "TABLE_COLUMNS", "TRACE_COLUMNS", "blas_one_thread"]

#: Columns of :attr:`StudyResult.table`, in order.
TABLE_COLUMNS = ["method", "problem", "run", "seed", "fun", "nfev", "nit", "time_s",
                 "stop_reason", "message", "x"]
#: Columns of :attr:`StudyResult.traces`, in order.
TRACE_COLUMNS = ["method", "problem", "run", "nfev", "time_s", "best"]


# --------------------------------------------------------------------------- problems
@dataclass(frozen=True)
class ProblemSpec:
    """A problem to be built where it runs: ``factory(**kwargs)`` returns a :class:`Problem`.

    ``factory`` must be a module-level callable for the processes executor.

    Examples
    --------
    >>> from swarmfit.benchmarks import rastrigin
    >>> ProblemSpec("ras", rastrigin, {"dim": 3}).build().dim
    3

    Attributes
    ----------
    name : str
        The problem's label in the study's tables.
    factory : callable
        ``factory(**kwargs)`` returns the :class:`Problem`.
    kwargs : mapping
        Keyword arguments of ``factory``.
    """

    name: str
    factory: Callable[..., Problem]
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def build(self) -> Problem:
        """Build.

        Returns
        -------
        Problem
        """
        problem = self.factory(**dict(self.kwargs))
        if not isinstance(problem, Problem):
            raise UserInputError(f"problems: {self.name!r}: factory returned "
                                 f"{type(problem).__name__}, not a swarmfit Problem")
        return problem


def _as_spec_or_problem(item: Any, where: str) -> Problem | ProblemSpec:
    if isinstance(item, (Problem, ProblemSpec)):
        return item
    if isinstance(item, tuple) and len(item) in (2, 3) and isinstance(item[0], str) and callable(item[1]):
        kwargs = item[2] if len(item) == 3 else {}
        if not isinstance(kwargs, Mapping):
            raise UserInputError(f"{where}: the third element of a (name, factory, kwargs) spec "
                                 f"must be a dict, got {type(kwargs).__name__}")
        return ProblemSpec(item[0], item[1], dict(kwargs))
    raise UserInputError(f"{where}: expected a swarmfit Problem or a (name, factory, kwargs) spec, "
                         f"got {type(item).__name__}")


def _normalise_problems(problems: Any) -> tuple[list[str], list[Problem | ProblemSpec]]:
    if isinstance(problems, Mapping):
        pairs = [(str(k), _as_spec_or_problem(v, f"problems[{k!r}]")) for k, v in problems.items()]
    else:
        if isinstance(problems, (Problem, ProblemSpec)) or (
                isinstance(problems, tuple) and problems and isinstance(problems[0], str)):
            problems = [problems]
        try:
            items = list(problems)
        except TypeError:
            raise UserInputError(f"problems: expected a Problem, a spec or a list of them, "
                                 f"got {type(problems).__name__}") from None
        pairs = []
        for i, item in enumerate(items):
            p = _as_spec_or_problem(item, f"problems[{i}]")
            pairs.append((p.name, p))
    if not pairs:
        raise UserInputError("problems: none given")
    names = [n for n, _ in pairs]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise UserInputError(f"problems: names must be unique, repeated: {', '.join(dupes)} "
                             f"(give each Problem a distinct name, or pass a dict name -> problem)")
    return names, [p for _, p in pairs]


# ---------------------------------------------------------------------------- methods
def normalise_methods(methods: Any) -> list[tuple[str, str]]:
    """``[(label, method name)]`` of a study's methods, each checked (unknown names, methods
    whose module or algorithm is not available: a one-line :class:`UserInputError`).

    Parameters
    ----------
    methods : str, list of str or dict label -> method name

    Returns
    -------
    list of (str, str)

    Examples
    --------
    >>> normalise_methods(["random", "pso"])
    [('random', 'random'), ('pso', 'pso')]
    """
    if isinstance(methods, str):
        pairs = [(methods, methods)]
    elif isinstance(methods, Mapping):
        pairs = [(str(k), v) for k, v in methods.items()]
    else:
        try:
            pairs = [(m, m) for m in methods]
        except TypeError:
            raise UserInputError(f"methods: expected a method name, a list of names or a dict "
                                 f"label -> name, got {type(methods).__name__}") from None
    if not pairs:
        raise UserInputError("methods: none given")
    labels = [label for label, _ in pairs]
    dupes = sorted({str(x) for x in labels if labels.count(x) > 1})
    if dupes:
        raise UserInputError(f"methods: repeated {', '.join(dupes)} (use a dict label -> method "
                             f"to run one method under several settings)")
    for label, name in pairs:
        spec = resolve(name)  # unknown names raise a clear UserInputError
        try:
            module = spec.load()
        except ModuleNotFoundError as exc:
            raise UserInputError(f"methods: {name!r} is registered but its module is not available "
                                 f"({exc})") from None
        check = getattr(module, "check_algorithm", None)
        if check is not None:
            check(spec.algorithm)
    return [(str(label), name) for label, name in pairs]


def _runs_per_method(runs: Any, labels: list[str]) -> list[int]:
    def check(value: Any, where: str) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise UserInputError(f"{where}: expected a positive integer, got {value!r}")
        return int(value)

    if isinstance(runs, Mapping):
        unknown = sorted(set(map(str, runs)) - set(labels))
        if unknown:
            raise UserInputError(f"runs: not a method of this study: {', '.join(unknown)}")
        missing = [m for m in labels if m not in runs]
        if missing:
            raise UserInputError(f"runs: no number of runs for method(s) {', '.join(missing)}")
        return [check(runs[m], f"runs[{m!r}]") for m in labels]
    return [check(runs, "runs")] * len(labels)


def _per_method_options(options: Any, labels: list[str]) -> list[dict | None]:
    if options is None:
        return [None] * len(labels)
    if not isinstance(options, Mapping):
        raise UserInputError(f"options: expected a dict, got {type(options).__name__}")
    per_method = bool(options) and set(options) <= set(labels) and all(
        v is None or isinstance(v, Mapping) for v in options.values())
    if per_method:
        return [None if options.get(label) is None else dict(options[label]) for label in labels]
    return [dict(options) for _ in labels]


def _per_problem_limit(value: Any, what: str, names: list[str], built: list[Problem]) -> list[Any]:
    if value is None or isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        return [value] * len(names)
    if isinstance(value, Mapping):
        missing = [n for n in names if n not in value]
        if missing:
            raise UserInputError(f"{what}: no value for problem(s) {', '.join(missing)}")
        return [value[n] for n in names]
    if callable(value):
        return [value(p) for p in built]
    raise UserInputError(f"{what}: expected a number, a dict problem -> number, or a function of "
                         f"the problem, got {type(value).__name__}")


# ----------------------------------------------------------------------------- result
@dataclass
class StudyResult:
    """The outcome of :func:`repeat`.

    Attributes
    ----------
    table : DataFrame
        One row per run, columns :data:`TABLE_COLUMNS` (``x`` holds a list of floats),
        sorted by method (in the order given), problem (in the order given) and run.
    traces : DataFrame
        Long best-so-far traces, columns :data:`TRACE_COLUMNS` (empty without
        ``keep_traces``).
    seed : int
        The study seed the run seeds were derived from.
    methods, problems : list of str
        Method labels and problem names in the order given.
    param_names : dict
        Problem name -> its parameter names (:attr:`swarmfit.Problem.names`): the ``x_<name>``
        columns of :func:`table_for_csv`.
    """

    table: pd.DataFrame
    traces: pd.DataFrame
    seed: int
    methods: list[str]
    problems: list[str]
    runs: int
    executor: str
    param_names: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- helpers
    def _groups(self):
        if self.traces.empty:
            raise UserInputError("traces: this study was run with keep_traces=False")
        return self.traces.groupby(["method", "problem", "run"], sort=False)

    def best_at(self, nfev: int | Sequence[int]) -> pd.DataFrame:
        """Each run's best-so-far after ``nfev`` evaluations (one row per run and budget).

        A run that stopped earlier (target, convergence) keeps its final best; a run
        with no evaluation by then has NaN.

        Parameters
        ----------
        nfev : int | Sequence[int]

        Returns
        -------
        pd.DataFrame

        Examples
        --------
        >>> import swarmfit
        >>> from swarmfit.benchmarks import sphere
        >>> s = swarmfit.repeat("random", sphere(2), runs=2, max_evals=300)
        >>> s.best_at(100)[["method", "run", "at_nfev"]].values.tolist()
        [['random', 0, 100], ['random', 1, 100]]
        """
        budgets = np.atleast_1d(np.asarray(nfev, dtype=np.int64))
        rows = []
        for (m, p, r), g in self._groups():
            best = _step_values(g["nfev"].to_numpy(), g["best"].to_numpy(), budgets)
            for b, v in zip(budgets, best):
                rows.append((m, p, r, int(b), v))
        out = pd.DataFrame(rows, columns=["method", "problem", "run", "at_nfev", "best"])
        return self._sort(out, extra=["at_nfev"])

    def first_reach(self, threshold: float | Mapping[str, float]) -> pd.DataFrame:
        """Evaluations and time at which each run's best-so-far first reached ``threshold``.

        Parameters
        ----------
        threshold : float or dict problem name -> float
            A run reaches it at its first trace point with ``best <= threshold``.

        Returns
        -------
        DataFrame
            One row per row of :attr:`table` (same order): ``method, problem, run,
            reached`` (bool), ``nfev`` and ``time_s`` (NaN for a run that never reached it).

        Examples
        --------
        >>> import swarmfit
        >>> from swarmfit.benchmarks import sphere
        >>> s = swarmfit.repeat("random", sphere(2), runs=3, seed=2, max_evals=400)
        >>> r = s.first_reach(0.5)
        >>> r["reached"].tolist(), bool((r["nfev"] <= 400).all())
        ([True, True, True], True)
        """
        self._groups()                                  # refuses a study without traces
        traces = self.traces
        if isinstance(threshold, Mapping):
            missing = sorted(set(self.problems) - set(threshold))
            if missing:
                raise UserInputError(f"threshold: no value for problem(s) {', '.join(missing)}")
            limit = traces["problem"].map(threshold).to_numpy(float)
        else:
            limit = float(threshold)
        hits = traces[traces["best"].to_numpy(float) <= limit]
        first = hits.drop_duplicates(subset=["method", "problem", "run"], keep="first") \
            .set_index(["method", "problem", "run"])[["nfev", "time_s"]]
        keys = self.table[["method", "problem", "run"]]
        at = first.reindex(pd.MultiIndex.from_frame(keys))
        nfev = at["nfev"].to_numpy(float)
        return keys.assign(reached=np.isfinite(nfev), nfev=nfev,
                           time_s=at["time_s"].to_numpy(float)).reset_index(drop=True)

    def curves(self, grid: Sequence[int] | None = None, *, points: int = 100, log: bool = True,
               quantiles: tuple[float, float] = (0.25, 0.75)) -> pd.DataFrame:
        """Median (and quantile band) best-so-far against evaluations, per method and problem.

        Parameters
        ----------
        grid : sequence of int, optional
            Evaluation counts (default: ``points`` values from 1 to the largest ``nfev``,
            log-spaced when ``log``).

        Returns
        -------
        DataFrame
            Columns ``method, problem, nfev, median, lo, hi, n`` where ``lo``/``hi`` are the
            ``quantiles`` and ``n`` counts runs that had evaluated anything by ``nfev``.

        Examples
        --------
        >>> import swarmfit
        >>> from swarmfit.benchmarks import sphere
        >>> c = swarmfit.repeat("random", sphere(2), runs=3, max_evals=200).curves([10, 200])
        >>> c["nfev"].tolist(), bool((c["median"].diff().dropna() <= 0).all())
        ([10, 200], True)
        """
        if grid is None:
            top = max(1, int(self.table["nfev"].max()))
            grid = np.unique(np.geomspace(1, top, points).round().astype(np.int64)) if log \
                else np.unique(np.linspace(1, top, points).round().astype(np.int64))
        grid = np.asarray(grid, dtype=np.int64)
        values: dict[tuple[str, str], list[np.ndarray]] = {}
        for (m, p, _r), g in self._groups():
            values.setdefault((m, p), []).append(_step_values(g["nfev"].to_numpy(), g["best"].to_numpy(), grid))
        rows = []
        for (m, p), arrays in values.items():
            V = np.vstack(arrays)
            n = np.isfinite(V).sum(axis=0)
            with np.errstate(all="ignore"):
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    med = np.nanmedian(V, axis=0)
                    lo = np.nanquantile(V, quantiles[0], axis=0)
                    hi = np.nanquantile(V, quantiles[1], axis=0)
            rows.append(pd.DataFrame({"method": m, "problem": p, "nfev": grid, "median": med,
                                      "lo": lo, "hi": hi, "n": n}))
        out = pd.concat(rows, ignore_index=True)
        return self._sort(out, extra=["nfev"])

    def summary(self, threshold: float | None = None, at: int | None = None) -> pd.DataFrame:
        """Per method and problem: median, quartiles, IQR, success rate, evaluations, time.

        Parameters
        ----------
        threshold : float, optional
            A run succeeds when its best is ``<= threshold`` (column ``success_rate``).
        at : int, optional
            Summarise the best-so-far after ``at`` evaluations instead of the final best.

        Returns
        -------
        pd.DataFrame

        Examples
        --------
        >>> import swarmfit
        >>> from swarmfit.benchmarks import sphere
        >>> s = swarmfit.repeat("random", sphere(2), runs=4, max_evals=500)
        >>> row = s.summary(threshold=1.0).iloc[0]
        >>> int(row["runs"]), float(row["success_rate"])
        (4, 1.0)
        """
        t = self.table
        if at is not None:
            b = self.best_at(at)
            values = b["best"].to_numpy()
            keys = b[["method", "problem"]]
        else:
            values = t["fun"].to_numpy()
            keys = t[["method", "problem"]]
        frame = keys.assign(value=values, nfev=t["nfev"].to_numpy(), time_s=t["time_s"].to_numpy(),
                            error=(t["stop_reason"] == "error").to_numpy())
        rows = []
        for (m, p), g in frame.groupby(["method", "problem"], sort=False):
            v = g["value"].to_numpy(float)
            q25, q50, q75 = np.nanquantile(v, [0.25, 0.5, 0.75]) if np.isfinite(v).any() else (np.nan,) * 3
            row = {"method": m, "problem": p, "runs": len(g), "median": q50, "q25": q25, "q75": q75,
                   "iqr": q75 - q25, "mean": float(np.nanmean(v)) if np.isfinite(v).any() else np.nan,
                   "min": float(np.nanmin(v)) if np.isfinite(v).any() else np.nan,
                   "max": float(np.nanmax(v)) if np.isfinite(v).any() else np.nan,
                   "median_nfev": float(g["nfev"].median()), "median_time_s": float(g["time_s"].median()),
                   "errors": int(g["error"].sum())}
            if threshold is not None:
                row["success_rate"] = float(np.mean(v <= threshold))
            rows.append(row)
        return self._sort(pd.DataFrame(rows))

    def to_csv(self, path) -> None:
        """Write :attr:`table` atomically (``x`` as one column per parameter, :func:`table_for_csv`).

        Parameters
        ----------
        path : str or os.PathLike
            File path.
        """

        with atomic_path(path) as tmp:
            table_for_csv(self.table, self.param_names).to_csv(tmp, index=False)

    def _sort(self, frame: pd.DataFrame, extra: list[str] | None = None) -> pd.DataFrame:
        m_order = {m: i for i, m in enumerate(self.methods)}
        p_order = {p: i for i, p in enumerate(self.problems)}
        keys = frame.assign(_m=frame["method"].map(m_order), _p=frame["problem"].map(p_order))
        by = ["_m", "_p"] + (["run"] if "run" in frame else []) + (extra or [])
        return keys.sort_values(by, kind="stable").drop(columns=["_m", "_p"]).reset_index(drop=True)


def combine(studies: Sequence[StudyResult]) -> StudyResult:
    """Join studies of different methods on the same problems and seed into one.

    Run seeds depend only on the study seed, the problem order and the run index, so
    studies run separately (for instance with fewer runs for a slow method) still share
    common random numbers and combine into one table.

    Parameters
    ----------
    studies : Sequence[StudyResult]

    Returns
    -------
    StudyResult

    Examples
    --------
    >>> import swarmfit
    >>> from swarmfit.benchmarks import sphere
    >>> a = swarmfit.repeat("random", sphere(2), runs=3, max_evals=50)
    >>> b = swarmfit.repeat({"random-10": "random"}, sphere(2), runs=2, max_evals=50,
    ...                     options={"batch": 10})
    >>> c = combine([a, b])
    >>> c.methods, len(c.table), c.table["seed"].tolist()[3:] == a.table["seed"].tolist()[:2]
    (['random', 'random-10'], 5, True)
    """
    studies = list(studies)
    if not studies:
        raise UserInputError("studies: none to combine")
    first = studies[0]
    for s in studies[1:]:
        if s.problems != first.problems or s.seed != first.seed:
            raise UserInputError("studies: can only combine studies of the same problems and seed")
    methods: list[str] = []
    for s in studies:
        for m in s.methods:
            if m in methods:
                raise UserInputError(f"studies: method {m!r} appears in more than one study")
            methods.append(m)
    kinds = sorted({s.executor for s in studies})
    return StudyResult(table=pd.concat([s.table for s in studies], ignore_index=True),
                       traces=pd.concat([s.traces for s in studies], ignore_index=True),
                       seed=first.seed, methods=methods, problems=list(first.problems),
                       runs=max(s.runs for s in studies), executor="+".join(kinds),
                       param_names={k: v for s in studies for k, v in s.param_names.items()})


def _step_values(trace_nfev: np.ndarray, trace_best: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Best-so-far (a right-continuous step function of evaluations) at ``at``."""
    idx = np.searchsorted(trace_nfev, at, side="right") - 1
    out = np.full(len(at), np.nan)
    ok = idx >= 0
    out[ok] = trace_best[idx[ok]]
    return out


# ------------------------------------------------------------------------------ repeat
def repeat(
    methods: str | Sequence[str] | Mapping[str, str],
    problems: Any,
    runs: int = 10,
    *,
    seed: int | np.random.Generator | None = 0,
    max_evals: int | Mapping[str, int] | Callable[[Problem], int] | None = None,
    max_time: float | Mapping[str, float] | Callable[[Problem], float] | None = None,
    target: float | Mapping[str, float] | Callable[[Problem], float] | None = None,
    options: Mapping[str, Any] | None = None,
    keep_traces: bool = True,
    execution: Execution | Mapping[str, Any] | None = None,
    checkpoint: Checkpoint | None = None,
    signature: dict | None = None,
    desc: str = "runs",
    executor: Any = None,
    n_workers: int | None = None,
    progress: bool | Callable[[int, int], None] | None = None,
) -> StudyResult:
    """Run every method on every problem ``runs`` times with derived seeds.

    Parameters
    ----------
    methods : str, list of str, or dict label -> method name
        Method names as for :func:`swarmfit.minimize`; a dict runs one method under
        several labels (with different ``options``).
    problems : Problem, spec, or a list / dict of them
        :class:`~swarmfit.problem.Problem` objects (distinct ``name``\\ s) or
        ``(name, factory, kwargs)`` specs built where they run.
    runs : int or dict label -> int
        Runs per (method, problem); a dict gives each method its own number (run ``k``
        still uses the same seed for every method).
    seed : int
        Study seed; see the module docstring for how run seeds derive from it.
    max_evals, max_time, target : number, dict problem name -> number, or function of the problem
        Per-run limits (see :func:`swarmfit.minimize`).
    options : dict, optional
        Method options for all methods, or per method: a dict whose keys are all method
        labels and whose values are dicts (or None).
    keep_traces : bool
        Keep every run's best-so-far trace (needed for :meth:`StudyResult.curves`).
    execution : swarmfit.execution.Execution, mapping or None
        Where the runs go (executor ``"serial"``, ``"processes"`` or ``"dask"``, ``workers``,
        a Dask ``scheduler`` address or Client) and ``progress``: ``progress(done, total)``
        after each finished run, True for a tqdm bar on stderr, None or False: nothing.
        With ``execution.checkpoint`` and a ``signature``, the runs are saved in that folder.
    checkpoint : swarmfit.runner.Checkpoint, optional
        An open checkpoint instead: each finished run saved at once; runs already saved there
        are loaded, not rerun (the caller's signature must hold everything above that changes
        the results).
    signature : dict, optional
        What changes the results, for the checkpoint at ``execution.checkpoint``.
    desc : str
        The progress bar's label.
    executor, n_workers, progress
        Deprecated (one release): ``execution=Execution(executor=..., workers=..., progress=...)``
        (an old ``executor`` may be a Dask Client or scheduler address, as before).

    Returns
    -------
    StudyResult

    Raises
    ------
    UserInputError
        Unknown method, ``runs < 1``, duplicate names, an unpicklable problem for the
        processes executor, a bad executor.

    Examples
    --------
    >>> import swarmfit
    >>> from swarmfit.benchmarks import rastrigin, sphere
    >>> s = swarmfit.repeat(["random"], [sphere(2), rastrigin(2)], runs=3, seed=1, max_evals=200)
    >>> s.table.shape[0], list(s.table["problem"].unique())
    (6, ['sphere-2', 'rastrigin-2'])
    """
    execution = execution_from_legacy("swarmfit.repeat", execution, executor=executor, n_workers=n_workers,
                                      progress=progress)
    plan = plan_repeat(methods, problems, runs, seed=seed, max_evals=max_evals, max_time=max_time, target=target,
                       options=options, keep_traces=keep_traces, picklable=execution.executor == "processes")
    results = run_units(run_task, plan.units, execution=execution.replace(progress=execution.progress or False),
                        checkpoint=checkpoint, signature=signature, desc=desc)
    return plan.assemble(results, execution.executor)


@dataclass
class RepeatPlan:
    """The runs of a :func:`repeat`, not yet run (:func:`plan_repeat`).

    ``units`` go to :func:`swarmfit.runner.run_units` with :func:`~swarmfit.study_payload.run_task`,
    in any order and beside other plans' units (one pool for several studies); :meth:`assemble`
    turns their results, in the order of ``units``, into the :class:`StudyResult` of :func:`repeat`.

    Attributes
    ----------
    units : list of swarmfit.runner.Unit
        One per run, keyed ``METHOD.PROBLEM.runNNNN``.
    tasks : list of (int, int, int)
        ``(method, problem, run)`` per unit.
    seed : int
    labels, names : list of str
        Method labels and problem names.
    runs : int
    param_names : dict
        Problem name -> parameter names.
    """

    units: list
    tasks: list
    seed: int
    labels: list
    names: list
    runs: int
    param_names: dict

    def assemble(self, results: Sequence, executor: str = "serial") -> StudyResult:
        """The study of ``results`` (one ``run_task`` result per unit, in order).

        Parameters
        ----------
        results : sequence
        executor : str
            Recorded in :attr:`StudyResult.executor`.

        Returns
        -------
        StudyResult
        """
        out = [(task, row, trace) for task, (row, trace) in zip(self.tasks, results)]
        study = _assemble(out, self.seed, self.labels, self.names, self.runs, executor)
        study.param_names = dict(self.param_names)
        return study


def plan_repeat(methods, problems, runs=10, *, seed=0, max_evals=None, max_time=None, target=None,
                options=None, keep_traces: bool = True, picklable: bool = False) -> RepeatPlan:
    """The runs :func:`repeat` would compute, as units (its parameters, same seeds and keys).

    Parameters
    ----------
    methods, problems, runs, seed, max_evals, max_time, target, options, keep_traces
        As for :func:`repeat`.
    picklable : bool
        Refuse problems that cannot be sent to worker processes.

    Returns
    -------
    RepeatPlan

    Examples
    --------
    >>> from swarmfit.benchmarks import sphere
    >>> from swarmfit.runner import run_units
    >>> plan = plan_repeat(["random"], [sphere(2)], runs=2, seed=1, max_evals=100)
    >>> [u.key for u in plan.units]
    ['random.sphere-2.run0000', 'random.sphere-2.run0001']
    >>> study = plan.assemble(run_units(run_task, plan.units))
    >>> study.table["fun"].equals(repeat(["random"], [sphere(2)], runs=2, seed=1, max_evals=100).table["fun"])
    True
    """
    seed_int, _ = make_rng(seed)
    method_pairs = normalise_methods(methods)
    labels = [label for label, _ in method_pairs]
    runs_of = _runs_per_method(runs, labels)
    runs = max(runs_of)
    names, items = _normalise_problems(problems)
    built = [item if isinstance(item, Problem) else item.build() for item in items]
    problem_seeds = spawn_seeds(seed_int, len(items))
    payload = Payload(
        methods=method_pairs, options=_per_method_options(options, labels), problem_names=names,
        problems=items,
        max_evals=_per_problem_limit(max_evals, "max_evals", names, built),
        max_time=_per_problem_limit(max_time, "max_time", names, built),
        target=_per_problem_limit(target, "target", names, built),
        seeds=[spawn_seeds(s, runs) for s in problem_seeds], keep_traces=bool(keep_traces),
        _built={i: p for i, (p, item) in enumerate(zip(built, items)) if isinstance(item, ProblemSpec)},
    )
    # executed interleaved (run-major) so that every chunk mixes methods and slow methods do
    # not all queue at the end; the table is sorted by (method, problem, run) afterwards
    tasks = [(mi, pi, r) for r in range(runs) for pi in range(len(items)) for mi in range(len(method_pairs))
             if r < runs_of[mi]]
    if picklable:
        check_picklable(payload)
    units = [Unit(k, (payload, t)) for k, t in zip(_run_units_of(tasks, labels, names), tasks)]
    return RepeatPlan(units, tasks, seed_int, labels, names, runs,
                      {n: list(p.names) for n, p in zip(names, built)})


def _run_units_of(tasks: list[tuple[int, int, int]], labels: list[str], names: list[str]) -> list[str]:
    """A unit key per run, ``METHOD.PROBLEM.runNNNN`` (made filesystem-safe; indices are added
    when two labels or names become the same)."""
    keys = [f"{safe_key(labels[mi])}.{safe_key(names[pi])}.run{r:04d}" for mi, pi, r in tasks]
    if len(set(keys)) < len(keys):
        keys = [f"m{mi}-{safe_key(labels[mi])}.p{pi}-{safe_key(names[pi])}.run{r:04d}" for mi, pi, r in tasks]
    return keys


def _assemble(out: list, seed: int, labels: list[str], names: list[str], runs: int, kind: str) -> StudyResult:
    out = sorted(out, key=lambda item: item[0])
    table = pd.DataFrame([row for _, row, _ in out], columns=TABLE_COLUMNS)
    table["run"] = table["run"].astype(np.int64)
    table["seed"] = table["seed"].astype(np.int64)
    table["nfev"] = table["nfev"].astype(np.int64)
    table["nit"] = table["nit"].astype(np.int64)
    parts = []
    for (_task, row, trace) in out:
        if trace is None:
            continue
        parts.append(pd.DataFrame({"method": row["method"], "problem": row["problem"], "run": row["run"],
                                   "nfev": trace["nfev"], "time_s": trace["time_s"], "best": trace["best"]}))
    traces = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(
        {c: pd.Series(dtype=d) for c, d in zip(TRACE_COLUMNS, [object, object, np.int64, np.int64, float, float])})
    traces["run"] = traces["run"].astype(np.int64)
    return StudyResult(table=table, traces=traces[TRACE_COLUMNS], seed=seed, methods=labels,
                       problems=names, runs=runs, executor=kind)
