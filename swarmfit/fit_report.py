"""Plain-text reports of a fit or a posterior, the way lmfit's ``fit_report`` prints one.

:func:`fit_report` takes a :class:`~swarmfit.result.Result` (with the least-squares
:class:`~swarmfit.problem.Problem` it solved, for standard errors and correlations from the
Jacobian at the optimum) or a :class:`~swarmfit.posterior.Posterior` (medians, standard
deviations, credible intervals, correlations of the draws and ArviZ's diagnostics) and
returns the text: ``[[Fit]]`` or ``[[Posterior]]`` (how it ended), ``[[Variables]]`` and
``[[Correlations]]`` (the pairs above ``min_correl``, largest first). A fit that is no
``Result`` (a calibration's closed-form or Gauss-Newton estimate) is reported the same way as an
:class:`Estimate`: its named values, standard errors and covariance.

Examples
--------
>>> import numpy as np, swarmfit
>>> t = np.linspace(0, 1, 30)
>>> y = 2.0 * t + 0.5 + 0.05 * np.random.default_rng(0).standard_normal(30)
>>> p = swarmfit.Problem.from_residuals(lambda x: x[0] * t + x[1] - y, [(0, 5), (-1, 1)],
...                                     names=["slope", "offset"])
>>> r = swarmfit.minimize(p, method="scipy:least_squares", seed=0)
>>> print(fit_report(r, p))  # doctest: +ELLIPSIS
[[Fit]]
    method        = scipy:least_squares
    status        = converged (converged)
    success       = True
    objective     = 0.00163489
    evaluations   = 21
    iterations    = 6
    seed          = 0
    time_s        = ...
    message       = `gtol` termination condition is satisfied.
    data points   = 30
    variables     = 2
    chi-square    = 0.0490467
[[Variables]]
    slope:   1.9952 +/- 0.0256 (1.28%)  90% [1.95308, 2.03731]
    offset:  0.496328 +/- 0.01491 (3.00%)  90% [0.471806, 0.52085]
[[Correlations]] (|r| > 0.1)
    C(slope, offset)  = -0.8587
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any, Sequence

import numpy as np

from .errors import UserInputError

__all__ = ["fit_report", "standard_errors", "Estimate"]


@dataclass
class Estimate:
    """A fit to report that is no :class:`~swarmfit.result.Result`: named values with their
    standard errors and covariance, and the lines that say how the fit ended.

    Attributes
    ----------
    names : sequence of str
    values : sequence of float
    stderr : sequence of float, optional
        NaN (or None) where a value has none; None: the values alone.
    cov : array_like, optional
        The covariance of the values (the correlations); None: no correlations.
    info : sequence of (str, object)
        The ``[[Fit]]`` lines (method, residuals, counts, ...), in order.

    Examples
    --------
    >>> e = Estimate(["a", "b"], [1.0, 2.0], [0.1, 0.2], [[0.01, 0.01], [0.01, 0.04]], [("method", "lsq")])
    >>> print(fit_report(e).splitlines()[-1])
        C(a, b)  = 0.5000
    """

    names: Sequence[str]
    values: Sequence[float]
    stderr: Sequence[float | None] | None = None
    cov: Any = None
    info: Sequence[tuple[str, Any]] = ()


def standard_errors(problem, x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors and covariance of a least-squares optimum: ``s^2 (J^T J)^-1`` with
    ``s^2 = sum(r^2) / (m - d)`` and ``J`` the problem's Jacobian at ``x`` (central
    differences of the residuals when it has none).

    Parameters
    ----------
    problem : Problem
        With residuals (:meth:`Problem.from_residuals`).
    x : sequence of float
        The optimum.

    Returns
    -------
    stderr : ndarray, shape (d,)
        NaN where the Jacobian leaves a direction undetermined.
    cov : ndarray, shape (d, d)

    Examples
    --------
    >>> import numpy as np, swarmfit
    >>> t = np.arange(4.0)
    >>> p = swarmfit.Problem.from_residuals(lambda x: x[0] * t - np.array([0.1, 1.0, 2.1, 2.9]), [(0, 3)])
    >>> se, cov = standard_errors(p, [0.98])
    >>> bool(0.02 < se[0] < 0.05)
    True
    """
    if problem.residuals is None:
        raise UserInputError("problem: standard errors need residuals (swarmfit.Problem.from_residuals)")
    x = np.asarray(x, dtype=float)
    r = np.asarray(problem.residuals(x), dtype=float)
    J = _jacobian(problem, x, r)
    m, d = J.shape
    dof = max(m - d, 1)
    s2 = float(r @ r) / dof
    cov = s2 * np.linalg.pinv(J.T @ J)
    rank = np.linalg.matrix_rank(J)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    if rank < d:  # undetermined directions: no finite error
        se = np.full(d, np.nan)
    return se, cov


def _jacobian(problem, x: np.ndarray, r: np.ndarray) -> np.ndarray:
    if problem.jacobian is not None:
        return np.asarray(problem.jacobian(x), dtype=float).reshape(r.size, x.size)
    cols = []
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        up, down = x.copy(), x.copy()
        up[j], down[j] = x[j] + h, x[j] - h
        cols.append((np.asarray(problem.residuals(up)) - np.asarray(problem.residuals(down))) / (2 * h))
    return np.column_stack(cols)


def fit_report(obj: Any, problem=None, *, prob: float = 0.9, min_correl: float = 0.1) -> str:
    """The text report of a fit (a :class:`~swarmfit.result.Result`) or a posterior.

    Parameters
    ----------
    obj : Result, Posterior or Estimate
        What to report.
    problem : Problem, optional
        The least-squares problem a ``Result`` solved: standard errors, normal intervals and
        correlations from its Jacobian at the optimum. Without one (or without residuals) the
        report gives the values alone.
    prob : float
        Level of the intervals (normal ``value +/- z se`` for a fit, central credible ones
        for a posterior).
    min_correl : float
        Correlations of smaller magnitude are left out.

    Returns
    -------
    str

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: (X ** 2).sum(1), [(-1, 1)], method="random", seed=0, max_evals=20)
    >>> print(fit_report(r).splitlines()[2])
        status        = limit (max_evals)
    """
    if not 0 < prob < 1:
        raise UserInputError(f"prob: expected a probability in (0, 1), got {prob!r}")
    if hasattr(obj, "samples") and hasattr(obj, "summary"):
        return _posterior_report(obj, prob, min_correl)
    if hasattr(obj, "stop_reason") and hasattr(obj, "x"):
        return _result_report(obj, problem, prob, min_correl)
    if isinstance(obj, Estimate):
        return _estimate_report(obj, prob, min_correl)
    raise UserInputError(f"obj: expected a swarmfit Result, Posterior or Estimate, got {type(obj).__name__}")


def _lines(title: str, pairs: list[tuple[str, Any]]) -> list[str]:
    width = max(len(k) for k, _ in pairs)
    return [f"[[{title}]]"] + [f"    {k:<{max(width, 13)}} = {v}" for k, v in pairs]


def _result_report(r, problem, prob: float, min_correl: float) -> str:
    names = list(r.names or [f"x{i}" for i in range(len(r.x))])
    pairs = [("method", r.method), ("status", f"{r.status} ({r.stop_reason})"), ("success", r.success),
             ("objective", f"{r.fun:.6g}"), ("evaluations", r.nfev), ("iterations", r.nit),
             ("seed", r.seed), ("time_s", f"{r.time_s:.3g}")]
    if r.message:
        pairs.append(("message", r.message))
    se = cov = None
    if problem is not None and problem.residuals is not None and np.all(np.isfinite(r.x)):
        se, cov = standard_errors(problem, r.x)
        m = np.asarray(problem.residuals(np.asarray(r.x, dtype=float))).size
        pairs += [("data points", m), ("variables", len(names)), ("chi-square", f"{r.fun / problem.scale:.6g}")]
    out = _lines("Fit", pairs) + _variables(names, r.x, se, cov, prob, min_correl)
    if problem is None or problem.residuals is None:
        out.append("    (standard errors need the least-squares problem: fit_report(result, problem))")
    return "\n".join(out)


def _estimate_report(e: Estimate, prob: float, min_correl: float) -> str:
    names = [str(n) for n in e.names]
    if len(e.values) != len(names) or (e.stderr is not None and len(e.stderr) != len(names)):
        raise UserInputError(f"Estimate: {len(names)} names, {len(e.values)} values"
                             + ("" if e.stderr is None else f", {len(e.stderr)} standard errors"))
    se = None if e.stderr is None else np.array([np.nan if v is None else float(v) for v in e.stderr])
    cov = None if e.cov is None else np.asarray(e.cov, dtype=float)
    out = _lines("Fit", list(e.info)) if e.info else ["[[Fit]]"]
    return "\n".join(out + _variables(names, e.values, se, cov, prob, min_correl))


def _variables(names: list[str], values, se, cov, prob: float, min_correl: float) -> list[str]:
    """``[[Variables]]`` (value +/- se (relative), normal interval) and, from ``cov``, the
    ``[[Correlations]]`` of the values with a finite positive standard error."""
    out = ["[[Variables]]"]
    z = NormalDist().inv_cdf(0.5 + prob / 2)
    width = max(len(n) for n in names) + 1
    for i, name in enumerate(names):
        value = float(values[i])
        text = f"    {name + ':':<{width}}  {value:.6g}"
        if se is not None and np.isfinite(se[i]):
            rel = f" ({100 * se[i] / abs(value):.2f}%)" if value != 0 else ""
            text += f" +/- {se[i]:.4g}{rel}  {prob:.0%} [{value - z * se[i]:.6g}, {value + z * se[i]:.6g}]"
        elif se is not None:
            text += " +/- (undetermined)"
        out.append(text)
    keep = np.flatnonzero(np.isfinite(se) & (se > 0)) if se is not None else np.array([], int)
    if cov is not None and keep.size >= 2:
        sub = cov[np.ix_(keep, keep)] / np.outer(se[keep], se[keep])
        out += _correlations([names[i] for i in keep], sub, min_correl)
    return out


def _posterior_report(post, prob: float, min_correl: float) -> str:
    d = post.diagnostics()
    pairs = [("mode", d["mode"]), ("converged", d["converged"]), ("message", d["message"]),
             ("draws", f"{d['n_draws']} ({d['n_walkers']} walkers, {d['n_steps']} steps, burn-in "
                       f"{d['burn']}, thin {d['thin']})"),
             ("acceptance", f"{d['acceptance']:.3f}"), ("tau max", f"{d['tau_max']:.1f}"),
             ("r_hat max", _fmt(d["r_hat_max"], ".3f")), ("ess_bulk min", _fmt(d["ess_min"], ".0f")),
             ("ess_tail min", _fmt(d["ess_tail_min"], ".0f")), ("prior", post.prior), ("seed", d["seed"])]
    table = post.summary(prob)
    out = _lines("Posterior", pairs) + [f"[[Variables]] (median +/- sd, central {prob:.0%} interval)"]
    width = max(len(n) for n in table.index) + 1
    for name, row in table.iterrows():
        out.append(f"    {name + ':':<{width}}  {row['median']:.6g} +/- {row['sd']:.4g}  "
                   f"[{row['lo']:.6g}, {row['hi']:.6g}]  r_hat {_fmt(row['r_hat'], '.3f')}  "
                   f"ess_bulk {_fmt(row['ess_bulk'], '.0f')}  ess_tail {_fmt(row['ess_tail'], '.0f')}")
    names = list(post.names) + ["sigma"]
    draws = np.column_stack([post.draws(), post.values("sigma")])
    keep = np.all(np.isfinite(draws), axis=1)
    if keep.sum() > 2 and np.all(draws[keep].std(axis=0) > 0):
        out += _correlations(names, np.corrcoef(draws[keep].T), min_correl)
    return "\n".join(out)


def _fmt(value: float | None, spec: str) -> str:
    return "nan" if value is None or not math.isfinite(value) else format(value, spec)


def _correlations(names: list[str], corr: np.ndarray, min_correl: float) -> list[str]:
    pairs = [(abs(corr[i, j]), names[i], names[j], corr[i, j])
             for i in range(len(names)) for j in range(i + 1, len(names)) if abs(corr[i, j]) > min_correl]
    out = [f"[[Correlations]] (|r| > {min_correl:g})"]
    if not pairs:
        return out + ["    (none)"]
    width = max(len(f"C({a}, {b})") for _, a, b, _ in pairs)
    return out + [f"    {f'C({a}, {b})':<{width}}  = {c:+.4f}".replace("= +", "= ")
                  for _, a, b, c in sorted(pairs, key=lambda p: -p[0])]
