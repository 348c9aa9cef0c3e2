"""The golf paper's Rastrigin experiment, compared at equal evaluation budgets.

Couceiro et al., *A methodology for detection and estimation in the analysis of golf
putting* (the golf paper), section 6.1 and Fig. 10:
Rastrigin in D = 30 (standard form; the paper's equation (4) has a typo, see
:mod:`swarmfit.benchmarks.functions`), 100 trials of 500 iterations, PSO (500 particles,
w = 0.85, rho1 = rho2 = 1, rho3 = 0, |v| <= 0.5: preset ``"golf"``) against DPSO
(section 6.1 defaults), reported as the median best over the trials.

Here the runs are compared against *evaluations*, not iterations: DPSO's swarms grow
(from 200 to as many as 10,000 particles in this setting), so 500 DPSO iterations cost
well over 10^6 evaluations while 500 PSO iterations cost 500 x 500 = 2.5e5. Every method
gets the same budget (default 3e5 evaluations) and is read off at the paper's PSO budget
(2.5e5, "paper") and at the full budget ("final"). CMA-ES and an nlopt global method run
alongside at the same budgets, and ``clpso`` as the strong swarm variant.

:func:`run_experiment` returns the study and its summary; :func:`write_outputs` writes
``rastrigin_runs.csv``, ``rastrigin_summary.csv``, ``rastrigin_curves.csv`` and
``rastrigin.png``; the ``swarmfit bench rastrigin`` command and
``benchmarks/bench_rastrigin.py`` both use them.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence, TextIO

import numpy as np
import pandas as pd

from ..errors import UserInputError
from ..execution import Execution, execution_from_legacy
from ..io import write_files_atomic
from ..optimisers import resolve
from ..study import repeat, table_for_csv
from .functions import rastrigin

__all__ = ["CANDIDATES", "METHOD_OPTIONS", "SLOW_PREFIXES", "usable", "default_methods",
           "run_experiment", "summarise", "format_summary", "curve_table", "plot_curves",
           "write_outputs", "check_output_dir", "RastriginExperiment", "experiment_signature", "RUNS_DIR"]

#: the folder of the saved runs inside the output folder (``swarmfit bench rastrigin``)
RUNS_DIR = "rastrigin.runs"

#: Method families tried in order; the first usable name of each family runs.
CANDIDATES: list[list[str]] = [
    ["pso"],
    ["dpso"],
    ["clpso"],
    ["cma:ipop", "cma"],
    ["nlopt:GN_CRS2_LM"],
]
#: Options per method (the paper's settings; DPSO's defaults are the paper's).
METHOD_OPTIONS: dict[str, dict[str, Any]] = {"pso": {"preset": "golf"}}
#: Methods far slower per evaluation run ``slow_trials`` trials. Measured CPU time of one
#: 3e5-evaluation run in D = 30 (one BLAS thread): pso 0.4 s, dpso 0.7 s, clpso 1.7 s, but
#: nlopt:GN_CRS2_LM 8.5 s (one point at a time through the library) and IPOP-CMA-ES 26 s
#: (pycma's ask/tell costs about 1.6 ms per generation; ~3,600 generations). With the
#: defaults (100 trials, 10 for these) the whole experiment is about 700 CPU seconds.
SLOW_PREFIXES = ("nlopt:", "scipy:", "cma", "pattern", "nelder-mead", "gradient")


def usable(method: str) -> bool:
    """Whether ``method`` is registered and its module (and algorithm) loads.

    Parameters
    ----------
    method : str
        Method name.

    Returns
    -------
    bool

    Examples
    --------
    >>> usable("random"), usable("no-such-method")
    (True, False)
    """

    try:
        spec = resolve(method)
        module = spec.load()
        check = getattr(module, "check_algorithm", None)
        if check is not None:
            check(spec.algorithm)
    except (UserInputError, ImportError):
        return False
    return True


def default_methods() -> list[str]:
    """The first usable method of each family in :data:`CANDIDATES`.

    Returns
    -------
    list[str]
    """
    out = []
    for family in CANDIDATES:
        for name in family:
            if usable(name):
                out.append(name)
                break
    return out


@dataclass
class RastriginExperiment:
    """Outcome of :func:`run_experiment`.

    Attributes
    ----------
    study : swarmfit.study.StudyResult
        Every run, with its trace.
    summary : pandas.DataFrame
        Per method: the median best and spread at ``paper_budget`` and ``final_budget``
        (:func:`summarise`).
    dim : int
        Dimension of the Rastrigin function.
    paper_budget : int
        The paper's PSO budget in evaluations (iterations x particles).
    final_budget : int
        Evaluations per run.
    trials : dict of str to int
        Runs per method (slow methods may have fewer).
    settings : dict
        Seed, iterations, particles and method options, as run.
    """

    study: Any
    summary: pd.DataFrame
    dim: int
    paper_budget: int
    final_budget: int
    trials: dict[str, int]
    settings: dict[str, Any] = field(default_factory=dict)


def _is_slow(method: str) -> bool:
    return method.startswith(SLOW_PREFIXES)


def run_experiment(
    methods: Sequence[str] | None = None,
    *,
    trials: int = 100,
    slow_trials: int | None = 10,
    dim: int = 30,
    iterations: int = 500,
    particles: int = 500,
    max_evals: int | None = None,
    seed: int = 0,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    execution: Execution | Mapping[str, Any] | None = None,
    checkpoint=None,
    executor: Any = None,
    n_workers: int | None = None,
    progress: bool | Callable[[int, int], None] | None = None,
) -> RastriginExperiment:
    """Run the methods on Rastrigin-``dim`` with common seeds and summarise them.

    Parameters
    ----------
    methods : list of str, optional
        Default :func:`default_methods` (pso, dpso, clpso, CMA-ES, an nlopt global method,
        whichever are installed).
    trials : int
        Runs per method (the paper: 100).
    slow_trials : int, optional
        Runs for slow methods (see :data:`SLOW_PREFIXES`), at most ``trials``; ``None``
        runs ``trials`` for every method.
    iterations, particles : int
        The paper's PSO run length; ``iterations * particles`` is the "paper" budget.
    max_evals : int, optional
        Evaluations per run (default ``max(3e5, iterations * particles)``).
    seed : int
        Study seed; trial ``k`` of every method uses the same run seed.
    options : dict method -> options, optional
        Overrides :data:`METHOD_OPTIONS`.
    execution : swarmfit.execution.Execution, mapping or None
        As for :func:`swarmfit.repeat` (default: worker processes, no progress bar;
        ``progress(done, total)`` counts runs finished, True shows a bar on stderr). With
        ``execution.checkpoint``, each finished run is saved in that folder under
        :func:`experiment_signature`, and runs saved by an earlier call are loaded.
    checkpoint : swarmfit.runner.Checkpoint, optional
        An open checkpoint instead (see :func:`experiment_signature`).
    executor, n_workers, progress
        Deprecated (one release): the fields of ``execution`` (``n_workers`` is ``workers``).

    Returns
    -------
    RastriginExperiment

    Examples
    --------
    >>> e = run_experiment(["random"], trials=2, dim=2, iterations=5, particles=10,
    ...                    max_evals=100, execution=Execution(executor="serial"))
    >>> e.summary[["method", "trials"]].values.tolist(), e.paper_budget
    ([['random', 2]], 50)
    """

    execution = execution_from_legacy("run_experiment", execution, default=Execution(executor="processes"),
                                      executor=executor, n_workers=n_workers, progress=progress)
    for name, value in (("trials", trials), ("dim", dim), ("iterations", iterations), ("particles", particles)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise UserInputError(f"{name}: expected a positive integer, got {value!r}")
    if slow_trials is not None and (not isinstance(slow_trials, (int, np.integer)) or slow_trials < 1):
        raise UserInputError(f"slow_trials: expected a positive integer, got {slow_trials!r}")
    paper_budget = int(iterations) * int(particles)
    final_budget = int(max_evals) if max_evals is not None else max(300_000, paper_budget)
    if final_budget < 1:
        raise UserInputError(f"max_evals: expected a positive integer, got {max_evals!r}")
    methods = list(default_methods() if methods is None else methods)
    if not methods:
        raise UserInputError("methods: none given")
    opts = {**METHOD_OPTIONS, **{k: dict(v) for k, v in (options or {}).items()}}
    problem = rastrigin(int(dim))
    trials_of = {m: min(int(trials), int(slow_trials)) if (slow_trials is not None and _is_slow(m)) else int(trials)
                 for m in methods}
    study = repeat({m: m for m in methods}, problem, trials_of, seed=seed, max_evals=final_budget,
                   options={m: opts.get(m) for m in methods}, execution=execution, checkpoint=checkpoint,
                   signature=None if checkpoint is not None else experiment_signature(
                       methods, trials=trials, slow_trials=slow_trials, dim=dim, iterations=iterations,
                       particles=particles, max_evals=max_evals, seed=seed))
    summary = summarise(study, paper_budget, final_budget)
    return RastriginExperiment(study=study, summary=summary, dim=int(dim), paper_budget=paper_budget,
                               final_budget=final_budget, trials=trials_of,
                               settings={"seed": seed, "iterations": iterations, "particles": particles,
                                         "options": {m: opts.get(m) for m in methods}})


def experiment_signature(methods: Sequence[str] | None, *, trials: int, slow_trials: int | None, dim: int,
                         iterations: int, particles: int, max_evals: int | None, seed: int) -> dict:
    """What changes the runs of :func:`run_experiment` (for a :class:`swarmfit.runner.Checkpoint`).

    Parameters
    ----------
    methods : list of str or None
        As given (None: :func:`default_methods`, resolved here).
    trials, slow_trials, dim, iterations, particles, max_evals, seed
        As for :func:`run_experiment`.

    Returns
    -------
    dict

    Examples
    --------
    >>> experiment_signature(["pso"], trials=3, slow_trials=1, dim=5, iterations=10, particles=20,
    ...                      max_evals=None, seed=0)["max_evals"]
    300000
    """
    methods = list(default_methods() if methods is None else methods)
    final = int(max_evals) if max_evals is not None else max(300_000, int(iterations) * int(particles))
    return {"command": "swarmfit bench rastrigin", "methods": methods,
            "options": {m: METHOD_OPTIONS.get(m) for m in methods}, "trials": int(trials),
            "slow_trials": slow_trials, "dim": int(dim), "paper_budget": int(iterations) * int(particles),
            "max_evals": final, "seed": int(seed)}


def summarise(study, paper_budget: int, final_budget: int) -> pd.DataFrame:
    """Per method: median and IQR of the best at the paper's budget and at the final budget.

    Columns: ``method, trials, paper_budget, median_paper, q25_paper, q75_paper, iqr_paper,
    final_budget, median_final, q25_final, q75_final, iqr_final, median_nfev, median_nit,
    median_time_s``.

    Parameters
    ----------
    study : object
    paper_budget : int
    final_budget : int

    Returns
    -------
    pd.DataFrame
    """
    at = study.best_at([paper_budget, final_budget])
    rows = []
    for m in study.methods:
        t = study.table[study.table["method"] == m]
        row: dict[str, Any] = {"method": m, "trials": len(t)}
        for label, budget in (("paper", paper_budget), ("final", final_budget)):
            v = at[(at["method"] == m) & (at["at_nfev"] == budget)]["best"].to_numpy(float)
            q25, q50, q75 = np.quantile(v, [0.25, 0.5, 0.75]) if v.size and np.isfinite(v).all() else (np.nan,) * 3
            row.update({f"{label}_budget": budget, f"median_{label}": q50, f"q25_{label}": q25,
                        f"q75_{label}": q75, f"iqr_{label}": q75 - q25})
        row.update({"median_nfev": float(t["nfev"].median()), "median_nit": float(t["nit"].median()),
                    "median_time_s": float(t["time_s"].median())})
        rows.append(row)
    return pd.DataFrame(rows)


def format_summary(summary: pd.DataFrame) -> str:
    """The summary as an aligned text table.

    Parameters
    ----------
    summary : pd.DataFrame

    Returns
    -------
    str

    Examples
    --------
    >>> s = pd.DataFrame([{"method": "pso", "trials": 3, "paper_budget": 10, "median_paper": 1.5,
    ...                    "iqr_paper": 0.5, "final_budget": 20, "median_final": 1.0,
    ...                    "iqr_final": 0.25, "median_nfev": 20.0, "median_time_s": 0.1}])
    >>> print(format_summary(s).splitlines()[0].split())
    ['method', 'trials', 'median@10', 'IQR@10', 'median@20', 'IQR@20', 'median', 'nfev', 'time/run', 's']
    """
    if summary.empty:
        return "(no runs)"
    pb, fb = int(summary["paper_budget"].iloc[0]), int(summary["final_budget"].iloc[0])
    head = ["method", "trials", f"median@{pb:g}", f"IQR@{pb:g}", f"median@{fb:g}", f"IQR@{fb:g}",
            "median nfev", "time/run s"]
    lines = []
    for _, r in summary.iterrows():
        lines.append([str(r["method"]), f"{int(r['trials'])}", f"{r['median_paper']:.4g}",
                      f"{r['iqr_paper']:.3g}", f"{r['median_final']:.4g}", f"{r['iqr_final']:.3g}",
                      f"{r['median_nfev']:.4g}", f"{r['median_time_s']:.3g}"])
    widths = [max(len(h), *(len(line[i]) for line in lines)) for i, h in enumerate(head)]
    def fmt(cells):
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([fmt(head)] + [fmt(line) for line in lines])


def curve_table(experiment: RastriginExperiment, points: int = 200) -> pd.DataFrame:
    """Median and IQR of the best-so-far on ``points`` evaluation counts up to the budget
    (columns of :meth:`swarmfit.study.StudyResult.curves`).

    Parameters
    ----------
    experiment : RastriginExperiment
    points : int

    Returns
    -------
    pd.DataFrame
    """
    grid = np.unique(np.linspace(1, experiment.final_budget, points).round().astype(np.int64))
    return experiment.study.curves(grid)


def plot_curves(experiment: RastriginExperiment, path: str | os.PathLike, points: int = 200) -> None:
    """Median best-so-far against evaluations with the IQR band; saved to ``path``.

    Left: log y over the whole range. Right: the same curves with y from 1 up (where the
    methods that stall in local optima differ; the paper's Fig. 10 range).

    Parameters
    ----------
    experiment : RastriginExperiment
    path : str | os.PathLike
        File path.
    points : int
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    curves = curve_table(experiment, points)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    floor = 1e-12  # Rastrigin's optimum is 0: keep exact zeros on a log axis
    top = 1.0
    try:
        for ax in axes:
            for m in experiment.study.methods:
                c = curves[curves["method"] == m]
                med, lo, hi = (np.maximum(c[k].to_numpy(), floor) for k in ("median", "lo", "hi"))
                top = max(top, float(np.nanmax(hi, initial=1.0)))
                (line,) = ax.plot(c["nfev"], med, label=f"{m} (n={experiment.trials.get(m, '?')})")
                ax.fill_between(c["nfev"], lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
            paper = (f"paper: {experiment.settings.get('iterations')} it. x "
                     f"{experiment.settings.get('particles')} particles")
            for b, style, text in ((experiment.paper_budget, ":", paper),
                                   (experiment.final_budget, "--", "final budget")):
                ax.axvline(b, color="grey", linestyle=style, linewidth=0.8)
                ax.annotate(text, (b, 0.02), xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                            ha="right", va="bottom", color="grey")
            ax.set_yscale("log")
            ax.set_xlabel("objective evaluations")
        axes[0].set_ylabel("best so far (median, IQR band)")
        axes[0].set_title(f"Rastrigin D={experiment.dim}, golf paper section 6.1 / Fig. 10, by evaluations",
                          fontsize=9)
        axes[1].set_ylim(1.0, top * 1.2)
        axes[1].set_title("the same, best >= 1", fontsize=9)
        axes[0].legend(fontsize=8, loc="lower left")
        fig.tight_layout()
        fig.savefig(path, format="png", dpi=100)
    finally:
        plt.close(fig)


def check_output_dir(outdir: str | os.PathLike) -> Path:
    """Fail early (before any run) when ``outdir`` cannot hold the outputs.

    Parameters
    ----------
    outdir : str | os.PathLike

    Returns
    -------
    Path
    """
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise UserInputError(f"{out}: cannot write outputs: exists and is not a folder")
    parent = out if out.is_dir() else out.parent
    if not parent.is_dir():
        raise UserInputError(f"{out}: cannot write outputs: folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UserInputError(f"{out}: cannot write outputs: folder {parent} is not writable")
    return out


def write_outputs(experiment: RastriginExperiment, outdir: str | os.PathLike) -> list[Path]:
    """Write ``rastrigin_runs.csv``, ``rastrigin_summary.csv``, ``rastrigin_curves.csv``
    (median/IQR best-so-far against evaluations) and ``rastrigin.png`` into ``outdir``: all
    of them or none (see :func:`swarmfit.io.write_files_atomic`).

    Parameters
    ----------
    experiment : RastriginExperiment
    outdir : str | os.PathLike

    Returns
    -------
    list[Path]
    """

    return write_files_atomic(outdir, {
        "rastrigin_runs.csv": lambda p: table_for_csv(experiment.study.table,
                                                      experiment.study.param_names).to_csv(p, index=False),
        "rastrigin_summary.csv": lambda p: experiment.summary.to_csv(p, index=False),
        "rastrigin_curves.csv": lambda p: curve_table(experiment).to_csv(p, index=False),
        "rastrigin.png": lambda p: plot_curves(experiment, p),
    })


def print_progress(done: int, total: int, stream: TextIO | None = None) -> None:
    """A progress callback: ``done/total runs`` on one updating line on a terminal, else one line at the end.

    When ``stream`` (default ``sys.stderr``) is not a terminal (a log file, a pipe) nothing is
    written until the last run, then one line: no ``\\r`` sequences in logs (issue 23 item 7).

    Parameters
    ----------
    done : int
        Runs finished so far.
    total : int
        Runs in all.
    stream : text stream, optional
        Where the line goes (default ``sys.stderr``).

    Examples
    --------
    >>> import io
    >>> log = io.StringIO()
    >>> for done in (1, 2, 3):
    ...     print_progress(done, 3, stream=log)
    >>> log.getvalue()
    '  3/3 runs\\n'
    """
    stream = sys.stderr if stream is None else stream
    tty = getattr(stream, "isatty", lambda: False)()
    if done == total:
        print(f"  {done}/{total} runs", file=stream, flush=True)
    elif tty:
        print(f"  {done}/{total} runs", end="\r", file=stream, flush=True)
