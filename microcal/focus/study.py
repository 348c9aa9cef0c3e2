"""The microscope paper's height-from-focus experiments, repeated over seeds.

* :func:`sample_size_study` -- Table 1 (Ryan et al. 2022, section 3.1.1): calibration
  tables of ``S_Z`` = 25 ... 1000 points from the paper's generator, 10 runs each, the
  maximum step error of the fitted curve against the true one, averaged over the runs;
  PSO (the paper's settings) against the closed-form least-squares fit.
* :func:`outlier_study` -- the five-outlier experiment (section 3.1.2: "manually adding
  five outliers ... achieve the 0.24 steps error"): 260 points with five gross outliers,
  every method's maximum error against the truth and its flagged rows.

Both return one row per (method, size, run) -- distributions, not single numbers.

Examples
--------
>>> t = sample_size_study(sizes=(30,), runs=2, methods=("lstsq",), seed=0)
>>> t.columns.tolist()
['method', 'size', 'run', 'seed', 'max_step_error', 'time_s', 'n_flagged']
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from swarmfit.rng import spawn_seeds

from ..synth.focus import calibration_table, true_steps
from .fit import fit_focus

__all__ = ["TABLE1_SIZES", "TABLE1_PAPER", "sample_size_study", "outlier_study", "max_step_error",
           "summarise"]

#: Table 1's sample sizes and its averaged maximum step errors (PSO)
TABLE1_SIZES = (25, 50, 75, 100, 150, 200, 250, 500, 1000)
TABLE1_PAPER = (1.33, 0.48, 0.46, 0.43, 0.39, 0.33, 0.22, 0.22, 0.22)


def max_step_error(fit, coefficients, n_grid: int = 1001) -> float:
    """Largest ``|fitted - true|`` (steps) over the calibrated heights.

    Parameters
    ----------
    fit : Calibration
        A fitted calibration.
    coefficients : array_like
        The true raw coefficients, constant term first.
    n_grid : int
        Heights compared, evenly spaced over the calibrated range.

    Returns
    -------
    float
        The maximum absolute error in motor steps.

    Examples
    --------
    >>> cal = calibration_table(100, seed=0)
    >>> bool(max_step_error(fit_focus(cal.table, 3), cal.coefficients) < 1.5)
    True
    """
    g = np.linspace(*fit.height_range, n_grid)
    return float(np.max(np.abs(fit.predict(g) - true_steps(g, coefficients))))


def _one(method: str, size: int, run: int, seed: int, order: int, n_outliers: int,
         max_evals: int | None, loss: str) -> dict:
    cal = calibration_table(size, seed=seed, n_outliers=n_outliers)
    fit = fit_focus(cal.table, order, method, seed=seed, max_evals=max_evals, loss=loss)
    flagged = set(fit.outliers)
    return {"method": method, "size": size, "run": run, "seed": seed,
            "max_step_error": max_step_error(fit, cal.coefficients), "time_s": float(fit.info["time_s"]),
            "n_flagged": len(flagged), "outliers_found": len(flagged & set(cal.outlier_rows.tolist()))}


def sample_size_study(sizes: Sequence[int] = TABLE1_SIZES, runs: int = 10,
                      methods: Sequence[str] = ("pso", "lstsq"), *, order: int = 4, seed: int = 0,
                      max_evals: int | None = None, loss: str = "linear") -> pd.DataFrame:
    """Table 1: the maximum step error against the sample size, over seeded runs.

    Each run draws its own table (the paper's generator, noise +-2 steps) and fits it
    with every method; PSO minimises the paper's MSE (``loss="linear"``).

    Parameters
    ----------
    sizes : sequence of int
    runs : int
    methods : sequence of str
        Methods of :func:`microcal.focus.fit.fit_focus`.
    order : int
        Polynomial order (the paper's choice: 4).
    seed : int
    max_evals : int, optional
        Evaluation budget of search methods (default: the preset's 5000 iterations).
    loss : str
        Objective of the search methods.

    Returns
    -------
    DataFrame
        ``method, size, run, seed, max_step_error, time_s, n_flagged``.
    """
    rows = []
    for size, size_seed in zip(sizes, spawn_seeds(seed, len(sizes))):
        for run, s in enumerate(spawn_seeds(size_seed, runs)):
            for method in methods:
                rows.append(_one(method, int(size), run, s, order, 0, max_evals, loss))
    return pd.DataFrame(rows)[["method", "size", "run", "seed", "max_step_error", "time_s", "n_flagged"]]


def outlier_study(runs: int = 10, methods: Sequence[str] = ("robust", "lstsq", "pso", "cma"), *,
                  size: int = 260, n_outliers: int = 5, order: int = 4, seed: int = 0,
                  max_evals: int | None = None) -> pd.DataFrame:
    """The five-outlier experiment over seeded tables.

    Parameters
    ----------
    runs : int
    methods : sequence of str
    size, n_outliers, order : int
    seed : int
    max_evals : int, optional

    Returns
    -------
    DataFrame
        ``method, size, run, seed, max_step_error, time_s, n_flagged, outliers_found``.

    Examples
    --------
    >>> t = outlier_study(runs=1, methods=("robust",), seed=1)
    >>> int(t["outliers_found"].iloc[0])
    5
    """
    rows = []
    for run, s in enumerate(spawn_seeds(seed, runs)):
        for method in methods:
            rows.append(_one(method, size, run, s, order, n_outliers, max_evals, "soft_l1"))
    return pd.DataFrame(rows)


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    """Mean, median and 90th percentile of the maximum step error per method and size.

    Parameters
    ----------
    table : pandas.DataFrame
        Rows of :func:`sample_size_study` (``method, size, max_step_error, time_s``).

    Returns
    -------
    pandas.DataFrame
        ``method, size, mean, median, q90, time_s`` (``time_s`` the median).

    Examples
    --------
    >>> t = sample_size_study(sizes=(30,), runs=2, methods=("lstsq",), seed=0)
    >>> summarise(t).columns.tolist()
    ['method', 'size', 'mean', 'median', 'q90', 'time_s']
    """
    g = table.groupby(["method", "size"], sort=False)
    return g.agg(mean=("max_step_error", "mean"), median=("max_step_error", "median"),
                 q90=("max_step_error", lambda v: float(np.quantile(v, 0.9))),
                 time_s=("time_s", "median")).reset_index()
