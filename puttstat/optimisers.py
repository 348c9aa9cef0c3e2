"""Optimiser comparison on stroke fits: the golf paper's Table 1, with repeated seeded runs.

The golf paper (Sect. 6.1, Table 1) fits the 3-sinusoid model to three strokes with five
optimisers, "all run under the same conditions ... with random initialization", stop rule
"Threshold MSE = 0.75 or Maximum Running Time = 1,000 s", and reports iterations, running
time and MSE per stroke and method, one run each. :func:`compare_optimisers` runs the
paper's five methods with their settings and five more (:data:`METHODS`), each ``runs``
times with derived seeds (:func:`swarmfit.repeat`), under the same stop rule (target and
time limit both settable; ``target=None`` runs to the time limit or the method's end).

Outputs (:class:`OptimiserComparison`):

``runs``
    one row per run: ``stroke, method, run, seed, mse, nfev, nit, time_s, stop_reason,
    success, target_reached, nfev_to_best, time_to_best``;
``table1``
    the Table 1 columns per stroke and method: ``iterations``, ``running_time_s`` and
    ``mse`` of the median run (by final MSE);
``summary``
    per stroke and method: ``median_mse``, ``q25``, ``q75``, ``iqr``, ``min_mse``,
    ``success_rate`` (final MSE within ``+tol`` of ``best_mse``, the best optimum any
    run of any method found on that stroke), ``target_rate``, ``median_nfev_to_best``
    and ``median_time_to_best`` (over the successful runs, from the best-so-far traces).

With the paper's target 0.75 a run stops as soon as it is below 0.75, so "success"
against the best optimum is only meaningful with ``target=None`` or a target below the
optimum; both columns are reported.

Examples
--------
>>> import numpy as np
>>> from puttstat.synth.players import player_params, synth_stroke
>>> cloud, _ = synth_stroke(player_params("P5"), np.random.default_rng(0))
>>> cmp = compare_optimisers([cloud], methods=["varpro", "random"], runs=2, seed=0,
...                          target=None, max_time=2.0, max_evals={"random": 300})
>>> sorted(cmp.table1.columns)[:3], cmp.summary["success_rate"].tolist()
(['iterations', 'method', 'mse'], [1.0, 0.0])
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from swarmfit.errors import UserInputError

from . import model

__all__ = ["METHODS", "PAPER_METHODS", "DEFAULT_TOL", "OptimiserComparison", "compare_optimisers",
           "stroke_problems"]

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
#: relative MSE tolerance of "reached the best optimum"
DEFAULT_TOL = 1e-3


@dataclass
class OptimiserComparison:
    """The outcome of :func:`compare_optimisers` (see the module docstring)."""

    runs: pd.DataFrame
    table1: pd.DataFrame
    summary: pd.DataFrame
    best_mse: dict
    target: float | None
    max_time: float | None
    seed: int

    def to_json_dict(self) -> dict[str, Any]:
        def records(df):
            out = []
            for row in df.to_dict(orient="records"):
                out.append({k: (None if isinstance(v, float) and not math.isfinite(v) else
                                (v.item() if hasattr(v, "item") else v)) for k, v in row.items()})
            return out

        return {"target": self.target, "max_time": self.max_time, "seed": int(self.seed),
                "best_mse": {k: float(v) for k, v in self.best_mse.items()},
                "table1": records(self.table1), "summary": records(self.summary),
                "runs": records(self.runs)}


def _cloud_arrays(cloud, i):
    from .fit import _load

    frames, x_cm, _, label = _load(cloud, None)
    return frames, x_cm, label or f"stroke{i + 1}"


def stroke_problems(clouds: Sequence, components: int = 3) -> dict[str, Any]:
    """``{label: Problem}`` for the clouds (labels are file names, made unique)."""
    out: dict[str, Any] = {}
    for i, c in enumerate(clouds):
        frames, x_cm, label = _cloud_arrays(c, i)
        name = label
        j = 2
        while name in out:
            name = f"{label}#{j}"
            j += 1
        out[name] = model.stroke_problem(frames, x_cm, components, name=name)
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
            from swarmfit.optimizers import resolve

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


def compare_optimisers(clouds: Sequence, methods: Sequence[str] | str | None = None, runs: int = 3, *,
                       target: float | None = 0.75, max_time: float | None = 10.0,
                       max_evals: int | Mapping[str, int] | None = None, seed: int = 0,
                       components: int = 3, tol: float = DEFAULT_TOL,
                       executor: str = "serial", n_workers: int | None = None) -> OptimiserComparison:
    """Repeated seeded runs of several optimisers on stroke fits (Table 1 and more).

    Parameters
    ----------
    clouds : sequence
        Clouds (:class:`puttstat.cloud.Cloud`), CSV paths or ``(frames, x_cm)`` pairs.
    methods : list of str or comma-separated str, optional
        Labels of :data:`METHODS` or any swarmfit method name (default: all of METHODS).
    runs : int
        Seeded runs per method and stroke.
    target : float or None
        Stop when the MSE reaches it (the paper's 0.75); None: no target.
    max_time : float or None
        Time limit per run in seconds (the paper's 1000 s; default 10).
    max_evals : int or dict label -> int, optional
        Evaluation budget per run (all methods, or per label).
    seed : int
        Study seed (run seeds derive from it as in :func:`swarmfit.repeat`).
    components : int
        Sinusoids of the stroke model.
    tol : float
        Relative MSE tolerance of success against the best optimum found.
    executor : str
        Executor of :func:`swarmfit.repeat` (``"serial"``, ``"processes"``, ``"dask"``...).
    n_workers : int, optional
        Worker processes for a parallel executor.

    Returns
    -------
    OptimiserComparison
    """
    _check_arguments(runs, target, max_time)
    labels, options = _resolve_methods(methods)
    max_evals = _limit(max_evals, labels, "max_evals")
    problems = stroke_problems(clouds, components)
    study_seed = int(seed)
    study = _run_studies(labels, options, list(problems.values()), runs, seed=study_seed,
                         max_evals=max_evals, max_time=max_time, target=target,
                         executor=executor, n_workers=n_workers)
    best = study.table.groupby("problem")["fun"].min().to_dict()
    runs_df = _runs_table(study, best, target, tol)
    table1, summary = _per_stroke_tables(runs_df, best)
    return OptimiserComparison(runs=runs_df, table1=table1, summary=summary,
                               best_mse=best, target=target, max_time=max_time, seed=study_seed)


def _check_arguments(runs, target, max_time) -> None:
    """Refuse a bad ``runs``, ``target`` or ``max_time`` with a one-line error."""
    if not isinstance(runs, (int, np.integer)) or runs < 1:
        raise UserInputError(f"runs: expected a positive integer, got {runs!r}")
    if target is not None and not math.isfinite(float(target)):
        raise UserInputError(f"target: expected a number or None, got {target!r}")
    if max_time is not None and not (math.isfinite(float(max_time)) and max_time > 0):
        raise UserInputError(f"max_time: expected a positive number of seconds, got {max_time!r}")


def _run_studies(labels, options, problems, runs, *, seed, max_evals, max_time, target,
                 executor, n_workers):
    """One :func:`swarmfit.repeat` per method (each its own budget), joined by ``combine``.

    Every study has the same problems and seed, so the runs share common random numbers.
    Without any limit, methods other than varpro get 20,000 evaluations.
    """
    import swarmfit
    from swarmfit.study import combine

    studies = []
    for label, method in labels.items():
        me = max_evals.get(label) if isinstance(max_evals, dict) else max_evals
        if me is None and max_time is None and target is None and method != "varpro":
            me = 20_000
        studies.append(swarmfit.repeat({label: method}, problems, runs=runs, seed=seed,
                                       max_evals=me, max_time=max_time, target=target,
                                       options={label: options[label]}, executor=executor,
                                       n_workers=n_workers, keep_traces=True))
    return combine(studies)


def _runs_table(study, best: dict, target: float | None, tol: float) -> pd.DataFrame:
    """The ``runs`` output: the study table with success, target and time-to-best columns."""
    table = study.table.rename(columns={"problem": "stroke", "fun": "mse"})
    table["best_mse"] = table["stroke"].map(best)
    table["success"] = table["mse"] <= table["best_mse"] * (1 + tol)
    table["target_reached"] = (table["mse"] <= target) if target is not None else False
    to_best = _first_hits(study.traces, best, tol).reindex(
        pd.MultiIndex.from_frame(table[["method", "stroke", "run"]]))
    table["nfev_to_best"] = to_best["nfev"].to_numpy(float)
    table["time_to_best"] = to_best["time_s"].to_numpy(float)
    return table[["stroke", "method", "run", "seed", "mse", "nfev", "nit", "time_s", "stop_reason",
                  "success", "target_reached", "nfev_to_best", "time_to_best"]].copy()


def _first_hits(traces: pd.DataFrame, best: dict, tol: float) -> pd.DataFrame:
    """``nfev`` and ``time_s`` of each run's first trace point within ``+tol`` of its stroke's best.

    Indexed by ``(method, problem, run)``; runs that never got there are absent.
    """
    threshold = traces["problem"].map(best) * (1 + tol)
    hits = traces[traces["best"] <= threshold]
    first = hits.drop_duplicates(subset=["method", "problem", "run"], keep="first")
    return first.set_index(["method", "problem", "run"])[["nfev", "time_s"]]


def _per_stroke_tables(runs_df: pd.DataFrame, best: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The ``table1`` and ``summary`` outputs, one row per stroke and method."""
    t1_rows, sum_rows = [], []
    for (stroke, method), g in runs_df.groupby(["stroke", "method"], sort=False):
        g = g.sort_values("mse", kind="stable")
        t1_rows.append(_table1_row(stroke, method, g))
        sum_rows.append(_summary_row(stroke, method, g, float(best[stroke])))
    return pd.DataFrame(t1_rows), pd.DataFrame(sum_rows)


def _table1_row(stroke, method, g: pd.DataFrame) -> dict:
    """Table 1's columns from the median run (``g`` sorted by MSE; the lower middle one)."""
    med = g.iloc[(len(g) - 1) // 2]
    return {"stroke": stroke, "method": method, "iterations": int(med["nit"]),
            "running_time_s": float(med["time_s"]), "mse": float(med["mse"])}


def _summary_row(stroke, method, g: pd.DataFrame, best_mse: float) -> dict:
    """MSE quartiles, success and target rates, medians to the best over successful runs."""
    v = g["mse"].to_numpy(float)
    q25, q50, q75 = np.quantile(v, [0.25, 0.5, 0.75])
    ok = g[g["success"]]
    return {"stroke": stroke, "method": method, "runs": len(g), "median_mse": q50,
            "q25": q25, "q75": q75, "iqr": q75 - q25, "min_mse": float(v.min()),
            "best_mse": best_mse, "success_rate": float(g["success"].mean()),
            "target_rate": float(g["target_reached"].mean()),
            "median_nfev_to_best": float(ok["nfev_to_best"].median()) if len(ok) else math.nan,
            "median_time_to_best": float(ok["time_to_best"].median()) if len(ok) else math.nan,
            "median_time_s": float(g["time_s"].median())}
