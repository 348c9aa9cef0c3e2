"""Optimiser comparison on stroke fits: the golf paper's Table 1, with repeated seeded runs.

The golf paper (Sect. 6.1, Table 1) fits the 3-sinusoid model to three strokes with five
optimisers, "all run under the same conditions ... with random initialization", stop rule
"Threshold MSE = 0.75 or Maximum Running Time = 1,000 s", and reports iterations, running
time and MSE per stroke and method, one run each. :func:`compare_optimisers` runs the
paper's five methods with their settings and five more (:data:`METHODS`), each ``runs``
times with derived seeds (:func:`swarmfit.repeat`, common random numbers), under two
protocols:

**The paper's stop rule** (``target``, default 0.75, and ``max_time``): every run stops as
soon as its MSE is at most the target. What this measures is *reaching the target*:
``table1`` (the paper's columns from the median run) and ``summary`` with the share of
runs that reach the target (``target_rate``) and the median evaluations and time to the
target over the runs that reach it (from the best-so-far traces). The final MSE of a
run stopped at the target says nothing about the optimum, so no success against the
best optimum is reported here.

**The fair comparison** (``fair=True``, the default): no target, the same evaluation
budget (``max_evals``, default :data:`FAIR_MAX_EVALS`) and time limit for every method
(a method that converges earlier stops there). ``fair_summary`` gives the final MSE's
median and spread, the success rate against ``best_mse`` (the best optimum any run of
either protocol found on that stroke, within the relative ``tol``) and the median
evaluations and time to reach it over the successful runs.

Iterations (``nit``) are each method's own unit, listed in :data:`ITERATIONS`; they are
comparable within a method, not across methods (evaluations are).

Outputs (:class:`OptimiserComparison`): ``runs`` and ``fair_runs`` (one row per run:
``stroke, method, run, seed, mse, nfev, nit, time_s, stop_reason, target_reached,
nfev_to_target, time_to_target, success, nfev_to_best, time_to_best``), ``table1``,
``summary``, ``fair_summary``; both protocols in :meth:`~OptimiserComparison.to_json_dict`.
Strokes are labelled by their file names.

Examples
--------
>>> import numpy as np
>>> from puttstat.synth.players import player_params, synth_stroke
>>> cloud, _ = synth_stroke(player_params("P5"), np.random.default_rng(0))
>>> cmp = compare_optimisers([cloud], methods=["varpro", "random"], runs=2, seed=0,
...                          target=0.75, max_time=2.0, max_evals={"random": 300})
>>> sorted(cmp.table1.columns)[:3], cmp.summary["target_rate"].tolist()
(['iterations', 'method', 'mse'], [1.0, 0.0])
>>> cmp.fair_summary["success_rate"].tolist()
[1.0, 0.0]
"""
from __future__ import annotations

import contextlib
import hashlib
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from swarmfit.errors import Interrupted, UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.io import check_writable, json_document, with_time_key, write_json_atomic
from swarmfit.optimisers import resolve
from swarmfit.outputs import record_entries
from swarmfit.runner import Checkpoint, Unit, dask_client, run_units
from swarmfit.study import combine, plan_repeat
from swarmfit.study_payload import run_task

from . import model
from .fit import DEFAULT_FALLBACK_EVALS, cloud_arrays, prepare_cloud

__all__ = ["METHODS", "PAPER_METHODS", "ITERATIONS", "DEFAULT_TOL", "FAIR_MAX_EVALS", "RESULT_FILE", "RUNS_DIR",
           "OptimiserComparison", "compare_optimisers", "stroke_problems", "comparison_signature",
           "runs_table"]

#: what ``compare_optimisers(save=DIR)`` writes (the JSON of ``--json``; ``puttstat report`` reads it
#: beside a study) and the folder of its saved runs (one checkpoint per protocol)
RESULT_FILE = "compare_optimisers.json"
RUNS_DIR = "compare_optimisers.runs"

#: label -> (swarmfit method, options). The first five are Table 1's, with its settings.
METHODS: dict[str, tuple[str, dict | None]] = {
    # golf paper Sect. 6.1: "Gradient Descent Interior-Point Basic"
    "gradient": ("gradient", None),
    # "Pattern Search Latin Hypercube"
    "pattern": ("pattern", None),
    # "Downhill Simplex"
    "nelder-mead": ("nelder-mead", None),
    # "PSO with 500 particles" (w = 0.85, rho1 = rho2 = 1, rho3 = 0, |v| <= 0.5)
    "pso": ("pso", {"preset": "golf"}),
    # "DPSO with 10 initial swarms and 20 initial particles" (the dpso default = golf preset)
    "dpso": ("dpso", {"preset": "golf"}),
    # further anchors
    "mlsl-lbfgs": ("nlopt:G_MLSL_LDS+LD_LBFGS", None),
    "crs2": ("nlopt:GN_CRS2_LM", None),
    "cma": ("cma", None),
    "lsq-multistart": ("scipy:least_squares-multistart", None),
    "varpro": ("varpro", None),
}
PAPER_METHODS = ("gradient", "pattern", "nelder-mead", "pso", "dpso")
#: what one iteration (``nit``) is, per label of :data:`METHODS`
ITERATIONS: dict[str, str] = {
    "gradient": "an interior-point (SciPy trust-constr) step",
    "pattern": "a poll: the 2d compass points around the incumbent (all Latin-hypercube starts)",
    "nelder-mead": "a simplex step (reflection, expansion, contraction or shrink)",
    "pso": "a generation: every particle of the swarm moves once",
    "dpso": "a generation: every particle of every swarm moves once",
    "mlsl-lbfgs": "an objective call (NLopt exposes no iteration count)",
    "crs2": "an objective call (one trial point, CRS2's own iteration)",
    "cma": "a generation: one sampled population",
    "lsq-multistart": "a trust-region step of SciPy least_squares (summed over the starts)",
    "varpro": "a stage: the frequency-grid screening, a batched Levenberg-Marquardt step of "
              "the frequency polish, or the final polish",
}
#: relative MSE tolerance of "reached the best optimum"
DEFAULT_TOL = 1e-3
#: the fair comparison's evaluation budget per run (every method the same)
FAIR_MAX_EVALS = DEFAULT_FALLBACK_EVALS


@dataclass
class OptimiserComparison:
    """The outcome of :func:`compare_optimisers` (see the module docstring).

    ``runs``, ``table1`` and ``summary`` are the paper's stop rule (None without a
    target); ``fair_runs`` and ``fair_summary`` the fair comparison (None with
    ``fair=False``).

    Attributes
    ----------
    runs, table1, summary : pandas.DataFrame or None
        The paper's stop rule: one row per run, Table 1's columns, the reach-the-target summary.
    fair_runs, fair_summary : pandas.DataFrame or None
        The fair comparison: one row per run and its summary.
    best_mse : dict of str to float
        Per stroke, the best MSE any run found.
    target : float or None
        The paper's target MSE.
    max_time : float or None
        Time limit per run, seconds.
    fair_max_evals : int or dict
        The fair comparison's evaluation budget.
    seed : int
        The study seed.
    iterations : dict of str to str
        What one iteration is, per method.
    """

    runs: pd.DataFrame | None
    table1: pd.DataFrame | None
    summary: pd.DataFrame | None
    fair_runs: pd.DataFrame | None
    fair_summary: pd.DataFrame | None
    best_mse: dict
    target: float | None
    max_time: float | None
    fair_max_evals: Any
    seed: int
    iterations: dict
    paper_max_evals: Any = None

    def to_json_dict(self) -> dict[str, Any]:
        """``{"seed", "max_time", "tol", "best_mse", "iterations", "paper": {"target",
        "max_evals", "table1", "summary", "runs"} or None, "fair": {"max_evals", "max_time", "summary",
        "runs"} or None}`` (NaN as null; the runs' compute time is ``fit_time_s``, the
        tables' ``time_s``).

        Returns
        -------
        dict
        """
        paper = None if self.runs is None else {
            "target": self.target, "max_time": self.max_time, "max_evals": self.paper_max_evals,
            "table1": _records(self.table1),
            "summary": _records(self.summary), "runs": _records(with_time_key(self.runs))}
        fair = None if self.fair_runs is None else {
            "target": None, "max_evals": self.fair_max_evals, "max_time": self.max_time,
            "summary": _records(self.fair_summary), "runs": _records(with_time_key(self.fair_runs))}
        return {"seed": int(self.seed), "max_time": self.max_time,
                "best_mse": {k: float(v) for k, v in self.best_mse.items()},
                "iterations": dict(self.iterations), "paper": paper, "fair": fair}


def _records(df: pd.DataFrame) -> list[dict]:
    out = []
    for row in df.to_dict(orient="records"):
        out.append({k: (None if isinstance(v, float) and not math.isfinite(v) else
                        (v.item() if hasattr(v, "item") else v)) for k, v in row.items()})
    return out


def _stroke_label(label: str, i: int) -> str:
    return os.path.basename(label) if label else f"stroke{i + 1}"


def stroke_problems(clouds: Sequence, components: int = 3, start: str = "error") -> dict[str, Any]:
    """``{label: Problem}`` for the clouds: labels are the file names (made unique), the
    clouds pass :func:`puttstat.fit.prepare_cloud` (unit, start, direction) and the
    frequency bounds follow each cloud's frame rate.

    Parameters
    ----------
    clouds : sequence
        Clouds, CSV paths or ``(frames, x_cm)`` pairs.
    components : int
        Sinusoids of the model.
    start : {"error", "auto"}
        A cloud that does not start at frame 0 (:func:`puttstat.fit.prepare_cloud`).

    Returns
    -------
    dict of str to swarmfit.Problem
    """
    out: dict[str, Any] = {}
    for i, c in enumerate(clouds):
        frames, x_cm, fps, label = cloud_arrays(c)
        prepared = prepare_cloud(frames, x_cm, fps=fps, start=start, label=label or f"stroke{i + 1}")
        base = name = _stroke_label(label, i)
        j = 2
        while name in out:
            name = f"{base}#{j}"
            j += 1
        out[name] = model.stroke_problem(prepared.frames, prepared.x_cm, components, name=name, fps=fps)
    if not out:
        raise UserInputError("clouds: no stroke given")
    return out


def _resolve_methods(methods):
    if methods is None:
        methods = list(METHODS)
    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    labels: dict[str, str] = {}
    options: dict[str, Any] = {}
    for m in methods:
        if m in METHODS:
            labels[m], options[m] = METHODS[m][0], METHODS[m][1]
        else:
            resolve(m)  # raises a clear error for unknown names
            labels[m], options[m] = m, None
    if not labels:
        raise UserInputError("methods: no method given")
    return labels, options


def _limit(value, labels, name):
    if value is None or isinstance(value, (int, float)):
        return value
    if isinstance(value, Mapping):
        bad = sorted(set(value) - set(labels))
        if bad:
            raise UserInputError(f"{name}: unknown method label(s) {', '.join(bad)}")
        return dict(value)
    raise UserInputError(f"{name}: expected a number or a dict label -> number, got {value!r}")


def comparison_signature(problems: Sequence, labels: Mapping[str, str], options: Mapping[str, Any], runs: int, *,
                         seed: int, target, max_time, max_evals) -> dict:
    """What changes the runs of a comparison: the strokes' data (SHA-256 of the fitted points
    and the search box), the methods with their options, the runs, seed and limits.

    Parameters
    ----------
    problems : sequence of swarmfit Problem
        The strokes (:func:`stroke_problems`).
    labels, options : dict
        Label -> method name and label -> options.
    runs, seed : int
    target, max_time, max_evals
        The protocol's limits.

    Returns
    -------
    dict
        JSON-able, for :class:`swarmfit.runner.Checkpoint`.
    """
    def digest(p) -> str:
        h = hashlib.sha256()
        for a in (p.extra["frames"], p.extra["x_cm"], np.asarray(p.bounds, dtype=float)):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        return h.hexdigest()

    return {"command": "puttstat compare-optimisers", "strokes": {p.name: digest(p) for p in problems},
            "methods": {k: [labels[k], options.get(k)] for k in labels}, "runs": int(runs), "seed": int(seed),
            "target": target, "max_time": max_time, "max_evals": max_evals}


def _checkpoints(save, protocols: dict, force: bool) -> dict:
    """One :class:`~swarmfit.runner.Checkpoint` per protocol under ``save/RUNS_DIR``."""
    if save is None:
        return {name: None for name in protocols}
    root = check_writable(save, folder=True)   # its parent must exist; the rest is made at the first save
    return {name: Checkpoint(root / RUNS_DIR / name, sig, force=force, root=root) for name, sig in protocols.items()}


def compare_optimisers(clouds: Sequence, methods: Sequence[str] | str | None = None, runs: int = 3, *,
                       target: float | None = 0.75, max_time: float | None = 10.0,
                       max_evals: int | Mapping[str, int] | None = None, fair: bool = True,
                       seed: int = 0, components: int = 3, tol: float = DEFAULT_TOL,
                       start: str = "error", execution: Execution | Mapping[str, Any] | None = None, save=None,
                       paper_max_evals: int | Mapping[str, int] | None = None, executor: str | None = None,
                       n_workers: int | None = None, scheduler: str | None = None, force: bool | None = None,
                       progress: bool | None = None) -> OptimiserComparison:
    """Repeated seeded runs of several optimisers on stroke fits (Table 1 and more).

    Parameters
    ----------
    clouds : sequence
        Clouds (:class:`puttstat.cloud.Cloud`), CSV paths or ``(frames, x_cm)`` pairs.
    methods : list of str or comma-separated str, optional
        Labels of :data:`METHODS` or any swarmfit method name (default: all of METHODS).
    runs : int
        Seeded runs per method, stroke and protocol.
    target : float or None
        The paper's stop rule: stop when the MSE reaches it (0.75); None: no paper-rule
        table (the fair comparison only).
    max_time : float or None
        Time limit per run in seconds, both protocols (the paper's 1000 s; default 10).
    max_evals : int or dict label -> int, optional
        The fair comparison's evaluation budget per run (default :data:`FAIR_MAX_EVALS`
        for every method; a dict overrides labels); the paper's rule has none.
    fair : bool
        Also run the fair comparison (no target, equal budget and time limit).
    seed : int
        Study seed (run seeds derive from it as in :func:`swarmfit.repeat`).
    components : int
        Sinusoids of the stroke model.
    tol : float
        Relative MSE tolerance of success against the best optimum found.
    start : {"error", "auto"}
        Clouds that do not start at frame 0 (:func:`puttstat.fit.prepare_cloud`).
    execution : swarmfit.execution.Execution, mapping or None
        Where the runs run (executor, workers, a Dask scheduler address, default a LocalCluster;
        :func:`swarmfit.runner.run_units`): the runs are seeded, so the tables are the same
        whatever the executor (as long as ``max_time`` cuts no run). ``force`` discards runs
        saved in ``save`` by another comparison; ``progress`` shows bars on stderr (None: only
        when stderr is a terminal). Default: serial, no bars. The runs are saved under
        ``save``, so ``execution.checkpoint`` must be None.
    save : path, optional
        A folder: every run is saved in ``save/compare_optimisers.runs/`` as it finishes
        (a rerun with the same strokes and settings computes only the missing ones; others
        are refused unless ``force``) and the result in ``save/compare_optimisers.json``
        (what ``--json`` prints, read by ``puttstat report`` in a study folder). A resumed
        comparison has the numbers of an uninterrupted one wherever no run is cut by
        ``max_time`` (the paper's stop rule without a budget is cut by it on a slow machine).
    paper_max_evals : int or dict label -> int, optional
        An evaluation cap under the paper's stop rule too (the paper has none): every run
        then ends on the target, its evaluations or convergence rather than on the clock,
        so that the same seed gives the same table on any machine (``puttstat demo``).
    executor, n_workers, scheduler, force, progress
        Deprecated (one release): the fields of ``execution`` (``n_workers`` is ``workers``).

    Returns
    -------
    OptimiserComparison
    """
    execution = execution_from_legacy("compare_optimisers", execution, default=Execution(progress=False),
                                      executor=executor, n_workers=n_workers, scheduler=scheduler, force=force,
                                      progress=progress)
    if execution.checkpoint is not None:
        raise UserInputError("execution: compare_optimisers saves its runs under save=, not in execution.checkpoint")
    _check_arguments(runs, target, max_time)
    if target is None and not fair:
        raise UserInputError("target: without a target the fair comparison is the only table (fair=True)")
    labels, options = _resolve_methods(methods)
    max_evals = _limit(max_evals, labels, "max_evals")
    paper_max_evals = _limit(paper_max_evals, labels, "paper_max_evals")
    problems = list(stroke_problems(clouds, components, start).values())
    budget = max_evals if max_evals is not None else FAIR_MAX_EVALS
    limits = {"paper": (paper_max_evals, target)} if target is not None else {}
    if fair:
        limits["fair"] = (budget, None)
    sigs = {name: comparison_signature(problems, labels, options, runs, seed=seed, target=t, max_time=max_time,
                                       max_evals=me) for name, (me, t) in limits.items()}
    checkpoints = _checkpoints(save, sigs, execution.force)
    show = execution.progress
    show = sys.stderr.isatty() if show is None else (show if callable(show) else bool(show))
    with _executor(execution.replace(progress=show)) as where:
        run = dict(labels=labels, options=options, problems=problems, runs=runs, seed=int(seed),
                   max_time=max_time, execution=where)
        try:
            studies = _run_studies(**run, limits=limits, checkpoints=checkpoints)
        except Interrupted:
            raise _interrupted(checkpoints, len(limits) * len(labels) * len(problems) * runs, save) from None
    paper, fair_study = studies.get("paper"), studies.get("fair")
    tables = [s.table for s in (paper, fair_study) if s is not None]
    best = pd.concat(tables).groupby("problem")["fun"].min().to_dict()
    runs_df = table1 = summary = fair_runs = fair_summary = None
    if paper is not None:
        runs_df = runs_table(paper, best, target, tol)
        table1, summary = _paper_tables(runs_df)
    if fair_study is not None:
        fair_runs = runs_table(fair_study, best, None, tol)
        fair_summary = _fair_table(fair_runs)
    result = OptimiserComparison(runs=runs_df, table1=table1, summary=summary, fair_runs=fair_runs,
                                 fair_summary=fair_summary, best_mse=best, target=target,
                                 max_time=max_time, fair_max_evals=budget if fair else None,
                                 seed=int(seed), iterations={m: ITERATIONS.get(m, "the method's own "
                                                             "iteration (see swarmfit methods)")
                                                             for m in labels},
                                 paper_max_evals=paper_max_evals if target is not None else None)
    if save is not None:
        Path(save).mkdir(exist_ok=True)
        record_entries(save, [RESULT_FILE])
        write_json_atomic(Path(save) / RESULT_FILE, json_document(result.to_json_dict()))  # as --json prints it
    return result


@contextlib.contextmanager
def _executor(execution: Execution):
    """What each :func:`swarmfit.repeat` gets: ``execution``, with one Dask client for them all."""
    if execution.executor == "dask":
        with dask_client(execution.scheduler, execution.workers) as client:
            yield execution.replace(scheduler=client)
    else:
        yield execution


def _interrupted(checkpoints: dict, total: int, save) -> Interrupted:
    saved = sum(len(c.keys()) for c in checkpoints.values() if c is not None)
    if save is None:
        return Interrupted("interrupted (nothing saved: use -o DIR to keep the finished runs)", saved=0,
                           total=total)
    return Interrupted(f"interrupted: {saved} of {total} runs saved in {Path(save) / RUNS_DIR}; run the same "
                       f"command again to resume", saved=saved, total=total)


def _check_arguments(runs, target, max_time) -> None:
    """Refuse a bad ``runs``, ``target`` or ``max_time`` with a one-line error."""
    if not isinstance(runs, (int, np.integer)) or runs < 1:
        raise UserInputError(f"runs: expected a positive integer, got {runs!r}")
    if target is not None and not math.isfinite(float(target)):
        raise UserInputError(f"target: expected a number or None, got {target!r}")
    if max_time is not None and not (math.isfinite(float(max_time)) and max_time > 0):
        raise UserInputError(f"max_time: expected a positive number of seconds, got {max_time!r}")


#: rough seconds of one run at :data:`FAIR_MAX_EVALS` evaluations (the demo's strokes, one core):
#: only the order in which the runs are handed out depends on it (longest first), not their results
EXPECTED_SECONDS = {"gradient": 10.0, "lsq-multistart": 1.3, "nelder-mead": 1.3, "pso": 0.4, "dpso": 0.2,
                    "pattern": 0.2, "varpro": 0.05}
#: the share of that a run stopped at the paper's target takes
_TARGET_SHARE = 0.2


def _budget(label, method, max_evals, max_time, target):
    """A method's evaluation budget: ``max_evals`` (its entry when a dict, else
    :data:`FAIR_MAX_EVALS`); without any limit, methods other than varpro get FAIR_MAX_EVALS."""
    me = max_evals.get(label, FAIR_MAX_EVALS) if isinstance(max_evals, dict) else max_evals
    if me is None and max_time is None and target is None and method != "varpro":
        me = FAIR_MAX_EVALS
    return me


def _expected(label, budget, target) -> float:
    """The expected length of one run, for scheduling (:data:`EXPECTED_SECONDS`)."""
    share = (budget or FAIR_MAX_EVALS) / FAIR_MAX_EVALS * (_TARGET_SHARE if target is not None else 1.0)
    return EXPECTED_SECONDS.get(label, 1.0) * share


class _Routed:
    """The checkpoint of one :func:`~swarmfit.runner.run_units` over several protocols: each
    unit key is saved under its own key in its protocol's :class:`~swarmfit.runner.Checkpoint`."""

    def __init__(self, where: dict, folder):
        self.where, self.folder = where, folder

    def done(self, key: str) -> bool:
        ck, inner = self.where[key]
        return ck is not None and ck.done(inner)

    def load(self, key: str):
        ck, inner = self.where[key]
        return ck.load(inner)

    def save(self, key: str, result) -> None:
        ck, inner = self.where[key]
        if ck is not None:
            ck.save(inner, result)


def _run_studies(labels, options, problems, runs, *, seed, limits, max_time, execution: Execution,
                 checkpoints: dict) -> dict:
    """Every run of every protocol and method through one :func:`~swarmfit.runner.run_units`
    (one pool, no barrier between methods), longest expected first; per protocol, one
    :func:`swarmfit.study.plan_repeat` per method (each its own budget) joined by ``combine``.

    Every plan has the same problems and seed, so the runs share common random numbers and
    each run has the seed, hence the result, it has in a :func:`swarmfit.repeat` of its own.
    """
    if execution.executor == "processes":  # built in each worker: the stroke objectives are closures
        problems = [_as_spec(p) for p in problems]
    plans, units, where, cost = {}, [], {}, []
    for name, (max_evals, target) in limits.items():
        for label, method in labels.items():
            me = _budget(label, method, max_evals, max_time, target)
            plan = plans[name, label] = plan_repeat(
                {label: method}, problems, runs=runs, seed=seed, max_evals=me, max_time=max_time, target=target,
                options={label: options[label]}, keep_traces=True, picklable=execution.executor == "processes")
            for u in plan.units:
                units.append(Unit(f"{name}@{u.key}", u.args))
                where[units[-1].key] = (checkpoints[name], u.key)
                cost.append(_expected(label, me, target))
    order = sorted(range(len(units)), key=lambda i: -cost[i])   # stable: ties keep the plans' order
    routed = None if all(c is None for c in checkpoints.values()) else _Routed(where, RUNS_DIR)
    done = run_units(run_task, [units[i] for i in order], execution=execution, checkpoint=routed,
                     desc="optimiser runs")
    results = dict(zip((units[i].key for i in order), done))
    out = {}
    for name in limits:
        out[name] = combine([plans[name, label].assemble([results[f"{name}@{u.key}"] for u in plans[name, label].units],
                                                         execution.executor) for label in labels])
    return out


def _as_spec(problem):
    """A stroke problem as a ``(name, factory, kwargs)`` spec of :func:`swarmfit.repeat`."""
    e = problem.extra
    return (problem.name, model.stroke_problem, {"frames": e["frames"], "x_cm": e["x_cm"],
                                                 "components": e["components"], "name": problem.name,
                                                 "fps": e["fps"]})


def runs_table(study, best: dict, target: float | None, tol: float) -> pd.DataFrame:
    """One row per run: the study table with the target and best-optimum columns
    (first reach of each from the best-so-far traces, :meth:`swarmfit.study.StudyResult.first_reach`).

    Parameters
    ----------
    study : swarmfit.study.StudyResult
        The runs, with their best-so-far traces.
    best : dict
        Stroke -> best MSE any run found.
    target : float or None
        The paper's stop target (None: no target; ``target_reached`` False).
    tol : float
        A run succeeds when its MSE is within ``1 + tol`` times the best.

    Returns
    -------
    pandas.DataFrame
        ``stroke, method, run, seed, mse, best_mse, nfev, nit, time_s, stop_reason,
        target_reached, nfev_to_target, time_to_target, success, nfev_to_best, time_to_best``.
    """
    table = study.table.rename(columns={"problem": "stroke", "fun": "mse"})
    table["best_mse"] = table["stroke"].map(best)
    if target is not None:
        hit = study.first_reach(float(target))
        table["target_reached"] = hit["reached"].to_numpy()
        table["nfev_to_target"] = hit["nfev"].to_numpy()
        table["time_to_target"] = hit["time_s"].to_numpy()
    else:
        table["target_reached"] = False
        table["nfev_to_target"] = table["time_to_target"] = math.nan
    to_best = study.first_reach({p: v * (1 + tol) for p, v in best.items()})
    table["success"] = table["mse"] <= table["best_mse"] * (1 + tol)
    table["nfev_to_best"] = to_best["nfev"].to_numpy()
    table["time_to_best"] = to_best["time_s"].to_numpy()
    return table[["stroke", "method", "run", "seed", "mse", "best_mse", "nfev", "nit", "time_s", "stop_reason",
                  "target_reached", "nfev_to_target", "time_to_target", "success", "nfev_to_best",
                  "time_to_best"]].copy()


def _groups(runs_df: pd.DataFrame):
    for (stroke, method), g in runs_df.groupby(["stroke", "method"], sort=False):
        yield stroke, method, g.sort_values("mse", kind="stable")


def _paper_tables(runs_df: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``table1`` (the paper's columns from the median run) and ``summary`` (reaching the
    target: share of runs, median evaluations and time over the runs that reach it)."""
    t1_rows, sum_rows = [], []
    for stroke, method, g in _groups(runs_df):
        med = g.iloc[(len(g) - 1) // 2]             # the median run (lower middle one)
        t1_rows.append({"stroke": stroke, "method": method, "iterations": int(med["nit"]),
                        "running_time_s": float(med["time_s"]), "mse": float(med["mse"])})
        ok = g[g["target_reached"]]
        sum_rows.append({"stroke": stroke, "method": method, "runs": len(g),
                         "target_rate": float(g["target_reached"].mean()),
                         "median_nfev_to_target": _median(ok["nfev_to_target"]),
                         "median_time_to_target": _median(ok["time_to_target"]),
                         "median_iterations": float(g["nit"].median()),
                         "median_mse": float(g["mse"].median()),
                         "median_time_s": float(g["time_s"].median())})
    return pd.DataFrame(t1_rows), pd.DataFrame(sum_rows)


def _fair_table(runs_df: pd.DataFrame) -> pd.DataFrame:
    """``fair_summary``: final MSE quartiles, success against the best optimum, medians to it."""
    rows = []
    for stroke, method, g in _groups(runs_df):
        v = g["mse"].to_numpy(float)
        q25, q50, q75 = np.quantile(v, [0.25, 0.5, 0.75])
        ok = g[g["success"]]
        rows.append({"stroke": stroke, "method": method, "runs": len(g), "median_mse": q50,
                     "q25": q25, "q75": q75, "iqr": q75 - q25, "min_mse": float(v.min()),
                     "best_mse": float(g["best_mse"].iloc[0]),
                     "success_rate": float(g["success"].mean()),
                     "median_nfev_to_best": _median(ok["nfev_to_best"]),
                     "median_time_to_best": _median(ok["time_to_best"]),
                     "median_iterations": float(g["nit"].median()),
                     "median_nfev": float(g["nfev"].median()),
                     "median_time_s": float(g["time_s"].median())})
    return pd.DataFrame(rows)


def _median(values: pd.Series) -> float:
    return float(values.median()) if len(values) else math.nan
