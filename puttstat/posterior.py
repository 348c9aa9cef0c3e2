"""Posterior of one stroke's K-sinusoid model: credible intervals for the parameters and
the Table 2 phases (golf paper, Sect. 6 and 6.2), seeded from the fit.

:func:`stroke_posterior` runs :func:`swarmfit.posterior.sample_posterior` in its
``"marginal"`` mode (the walkers move in the sorted frequencies, :func:`sorted_frequencies`;
noise and linear part are drawn exactly from their conditionals), labels each draw by a
pivot on the fit's ``b1`` (:func:`relabel`) and pushes it through
:func:`puttstat.phases.phases_batch`. Priors: support ``prior_bounds="wide"`` (default:
amplitudes unbounded above, frequencies up to 1.5 times their paper bound) or ``"paper"``
(the paper's box); frequencies flat, components 2..K ordered; linear coefficients
``N(0, s^2)`` at the fitted noise level (``linear_prior``, ``s = 35`` cm);
``p(sigma) ~ 1/sigma``. Why, and what they mean for the intervals: ``docs/puttstat.md``
(Posteriors of a stroke).

Examples
--------
>>> import numpy as np
>>> from puttstat.model import curve
>>> from types import SimpleNamespace
>>> t = np.arange(0.0, 150.0)
>>> truth = np.array([10.0, np.pi / 100, -np.pi])
>>> y = curve(truth, t) + 0.5 * np.random.default_rng(0).standard_normal(t.size)
>>> fit = SimpleNamespace(x=truth, frames=t, x_cm=y, fps=210.0, result=None, file="s.csv")
>>> post = stroke_posterior(fit, seed=1)
>>> post.converged, sorted(post.summary.loc["neg_amplitude"].index.tolist())[:3]
(True, ['ess_bulk', 'ess_tail', 'hi'])
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from swarmfit.errors import UserInputError
from swarmfit.posterior import DEFAULT_PROB, Derived, Posterior, Schedule, sample_posterior
from swarmfit.rng import make_rng

from .model import A_MAX, DEFAULT_FPS, as_params, canonical, param_names, stroke_problem
from .phases import PHASE_NAMES, phases_batch

#: the default support of the prior (``prior_bounds`` of :func:`stroke_posterior`)
DEFAULT_PRIOR_BOUNDS = "wide"

__all__ = ["StrokePosterior", "stroke_posterior", "posterior_json_fields", "ordered_frequencies",
           "amplitudes_inside", "sorted_frequencies", "relabel", "sort_components",
           "wide_problem", "WIDE_FREQUENCY_FACTOR", "PRIOR_SUPPORTS", "DEFAULT_PRIOR_BOUNDS"]


def amplitudes_inside(theta: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """Whether every amplitude ``a_k = |(beta_2k, beta_2k+1)|`` is within the paper's bound
    (frequencies are inside their bounds already; phases are free): ``bool[n, N]`` for
    ``beta[n, N, 2K]``.

    Parameters
    ----------
    theta : ndarray or None
        Frequencies (unused: they are inside their bounds by construction).
    beta : ndarray, shape (n, N, 2K)
        Linear coefficients of ``N`` draws for each of ``n`` frequency sets.

    Returns
    -------
    ndarray of bool, shape (n, N)

    Examples
    --------
    >>> amplitudes_inside(None, np.array([[[3.0, 4.0], [30.0, 30.0]]])).tolist()
    [[True, False]]
    """
    beta = np.asarray(beta, dtype=float)
    a2 = beta[..., 0::2] ** 2 + beta[..., 1::2] ** 2
    return np.all(a2 <= A_MAX ** 2, axis=-1)


def ordered_frequencies(theta: np.ndarray) -> np.ndarray:
    """Log-prior of the frequency ordering: 0 when ``b_2 <= b_3 <= ... <= b_K``, else ``-inf``.

    Component 1 has its own bound for K >= 2 (:func:`puttstat.model.bounds`) and is not
    ordered, matching :func:`puttstat.model.canonical`.

    Parameters
    ----------
    theta : ndarray, shape (n, K)
        Frequencies.

    Returns
    -------
    ndarray, shape (n,)
        0 or ``-inf`` per row.

    Examples
    --------
    >>> ordered_frequencies(np.array([[0.02, 0.03, 0.04], [0.02, 0.04, 0.03]])).tolist()
    [0.0, -inf]
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if theta.shape[1] < 3:
        return np.zeros(theta.shape[0])
    ok = np.all(np.diff(theta[:, 1:], axis=1) >= 0, axis=1)
    return np.where(ok, 0.0, -np.inf)


@dataclass
class StrokePosterior:
    """A stroke's posterior: canonical parameter draws, phases per draw, summaries.

    Attributes
    ----------
    samples : ndarray, shape (n_draws, 3K)
        Canonical parameter draws ``a1, b1, c1, ...``.
    sigma_samples : ndarray, shape (n_draws,)
    phases : DataFrame
        One row per draw, the :data:`puttstat.phases.PHASE_NAMES` columns plus ``status``.
    summary : DataFrame
        Index: every parameter, ``sigma`` and every phase name; columns ``median``, ``lo``,
        ``hi`` (the central ``prob`` interval), ``mean``, ``sd`` and ArviZ's ``ess_bulk``,
        ``ess_tail`` and ``r_hat`` (the walkers as chains).
    sigma : float
        Posterior median of the noise (cm).
    tau : float
        Largest integrated autocorrelation time of the sampled frequencies (steps).
    converged : bool
        Whether the chain is longer than 50 tau.
    acceptance : float
    ess : float
        Smallest ``ess_bulk`` (ArviZ) over parameters and phases.
    message : str
    prob : float
    posterior : swarmfit.posterior.Posterior
        The engine's object (chains, pointwise log-likelihood, diagnostics).
    """

    samples: np.ndarray
    sigma_samples: np.ndarray
    phases: pd.DataFrame
    summary: pd.DataFrame
    sigma: float
    tau: float
    converged: bool
    acceptance: float
    ess: float
    message: str
    prob: float
    names: list[str]
    posterior: Posterior
    file: str = ""
    info: dict = field(default_factory=dict)
    prior_bounds: str = DEFAULT_PRIOR_BOUNDS
    search_box: np.ndarray | None = None

    def outside_search_box(self) -> list[str]:
        """The parameters whose interval ``[lo, hi]`` leaves the fit's search box (the
        paper's bounds at the stroke's frame rate, ``search_box``); always empty with
        ``prior_bounds="paper"``.

        Returns
        -------
        list of str
        """
        if self.search_box is None:
            return []
        box = np.asarray(self.search_box, dtype=float)
        out = []
        for name, (lower, upper) in zip(self.names, box):
            lo, hi = self.summary.loc[name, "lo"], self.summary.loc[name, "hi"]
            slack = 1e-9 * max(1.0, abs(upper))
            if lo < lower - slack or hi > upper + slack:
                out.append(name)
        return out

    def prior_support(self) -> dict[str, Any]:
        """``{"name", "description"}`` of the prior's support (see ``prior_bounds``).

        Returns
        -------
        dict
        """
        return {"name": self.prior_bounds, "description": PRIOR_SUPPORTS[self.prior_bounds]}

    def to_inference_data(self):
        """ArviZ InferenceData (parameters, ``sigma``, phases; pointwise log-likelihood).

        Returns
        -------
        arviz.InferenceData
        """
        return self.posterior.to_inference_data()

    def interval(self, name: str) -> dict[str, float]:
        """``{"median", "lo", "hi"}`` of one parameter, ``sigma`` or phase.

        Parameters
        ----------
        name : str
            A parameter (``a1``, ...), ``sigma`` or a phase name.

        Returns
        -------
        dict of str to float
            ``median``, ``lo`` and ``hi`` of the credible interval.

        Raises
        ------
        KeyError
            An unknown name.
        """
        if name not in self.summary.index:
            raise KeyError(f"{name!r}: not a parameter, 'sigma' or phase")
        row = self.summary.loc[name]
        return {"median": float(row["median"]), "lo": float(row["lo"]), "hi": float(row["hi"])}

    def diagnostics(self, name: str) -> dict[str, float | None]:
        """ArviZ's ``r_hat``, ``ess_bulk`` and ``ess_tail`` of one parameter, ``sigma`` or phase
        (None where ArviZ has no number, e.g. a phase with undefined draws).

        Parameters
        ----------
        name : str
            A parameter (``a1``, ...), ``sigma`` or a phase name.

        Returns
        -------
        dict of str to float or None
        """
        self.interval(name)  # the same KeyError for an unknown name
        row = self.summary.loc[name]
        return {k: (float(row[k]) if np.isfinite(row[k]) else None) for k in ("r_hat", "ess_bulk", "ess_tail")}

    def to_json_dict(self) -> dict[str, Any]:
        """The ``fit --posterior --json`` fields: ``sigma``, ``tau``, ``converged``,
        ``posterior``, ``prior_support`` (:meth:`prior_support`), ``search_box`` (each
        parameter's ``[lower, upper]`` in the fit) and ``outside_search_box``
        (:meth:`outside_search_box`).

        Returns
        -------
        dict
        """
        names = list(self.names) + list(PHASE_NAMES)
        box = {} if self.search_box is None else {
            n: [float(lo), float(hi)] for n, (lo, hi) in zip(self.names, np.asarray(self.search_box))}
        return {"sigma": float(self.sigma), "tau": float(self.tau), "converged": bool(self.converged),
                "posterior": {n: {**self.interval(n), **self.diagnostics(n)} for n in names},
                "prior_support": self.prior_support(), "search_box": box,
                "outside_search_box": self.outside_search_box()}


def _fit_data(fit) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, Any]:
    try:
        x = np.asarray(fit.x, dtype=float)
        frames = np.asarray(fit.frames, dtype=float)
        x_cm = np.asarray(fit.x_cm, dtype=float)
    except AttributeError as exc:
        raise UserInputError(f"stroke_posterior: expected a StrokeFit ({exc})") from None
    fps = float(getattr(fit, "fps", DEFAULT_FPS) or DEFAULT_FPS)
    return x, frames, x_cm, fps, getattr(fit, "result", None)


def stroke_posterior(fit, seed: int | np.random.Generator | None = None, *, n_walkers: int | None = None,
                     max_steps: int = 20000, max_time: float | None = None, max_draws: int = 2000,
                     prob: float = DEFAULT_PROB, linear_prior: float = A_MAX,
                     phase_step: float = 0.5, truncation_draws: int = 128,
                     prior_bounds: str | None = None) -> StrokePosterior:
    """Posterior of a fitted stroke (:class:`puttstat.fit.StrokeFit`), seeded from the fit.

    Parameters
    ----------
    fit : StrokeFit
        Needs ``x`` (canonical parameters), ``frames``, ``x_cm``, ``fps`` and optionally
        ``result`` (the swarmfit Result whose ``population`` seeds walkers).
    seed : int or Generator, optional
    n_walkers : int, optional
        Default 24 (see :func:`swarmfit.posterior.sample_posterior`).
    max_steps, max_time : int, float
        Budget of the chain: ``max_steps`` ensemble steps and, only when given, a
        wall-clock limit of ``max_time`` seconds (default None: none, so a seed gives the
        same draws on every machine and under any load); beyond it ``converged`` is False
        and ``message`` says why.
    max_draws : int
        Kept draws (phases are computed for each).
    prob : float
        Credible level of ``lo``/``hi`` (90 %).
    linear_prior : float
        Prior standard deviation (cm) of the linear coefficients (see the module docstring).
    phase_step : float
        Grid step (frames) of :func:`~puttstat.phases.phases_batch` before its Newton
        refinement.
    prior_bounds : {"wide", "paper"}
        Support of the prior. ``"wide"`` (default): the paper's bounds are the
        optimiser's *search box*, not a physical constraint; the posterior leaves the
        amplitudes unbounded above and allows every frequency up to
        :data:`WIDE_FREQUENCY_FACTOR` times its paper bound (``b_k >= 0`` stays: it is a
        symmetry of the model, not a truncation). ``"paper"``: flat priors truncated to
        the paper's box (amplitudes ``<= 35``, ``b_1 <= 0.03``, ``b_k <= 0.05``). Default
        :data:`DEFAULT_PRIOR_BOUNDS` (``"wide"``). Chosen first because the old synthetic
        players' truths sat on those bounds; re-decided on the re-solved players (no
        truth on an amplitude bound, but b3 on 0.05 and noisy fits often on the bounds):
        48 fresh strokes (8 per player, seed 777), coverage of the 90 % intervals of
        neg_amplitude / pos_amplitude / impact_frame 85 / 88 / 92 % with ``"wide"`` and
        85 / 88 / 94 % with ``"paper"`` (chains converged 96 % / 100 %): equal within
        their Monte Carlo error (sd ~4 %), so the support that does not truncate at the
        search box stays the default. ``fit --posterior`` states the support used
        (``--prior-support``) and marks intervals that leave the search box.
    truncation_draws : int
        With ``prior_bounds="paper"``: common random draws estimating, per frequency vector, the probability that the
        amplitudes respect the bound ``a_k <= 35`` (see
        :func:`swarmfit.posterior.sample_posterior`); 0 samples the untruncated
        frequencies and rejects (exact but slow when amplitudes sit on the bound, as
        for most Table 2 players).

    Returns
    -------
    StrokePosterior
    """
    x, frames, x_cm, fps, result = _fit_data(fit)
    if x.size % 3 or x.size == 0:
        raise UserInputError(f"stroke_posterior: {x.size} parameters is not 3 per sinusoid")
    k = x.size // 3
    name = str(getattr(fit, "file", "") or "")
    if prior_bounds is None:
        prior_bounds = DEFAULT_PRIOR_BOUNDS
    if prior_bounds not in PRIOR_SUPPORTS:
        raise UserInputError(f"prior_bounds: expected 'wide' or 'paper', got {prior_bounds!r}")
    problem = stroke_problem(frames, x_cm, k, name=name, fps=fps)
    search_box = np.array(problem.bounds, dtype=float)
    if prior_bounds == "wide":
        problem = wide_problem(problem)
    t_max = float(frames[-1])
    if result is not None and getattr(result, "x", None) is not None and \
            np.asarray(result.x).shape != (problem.dim,):
        result = None                                   # a Result in other coordinates
    x0 = np.clip(canonical(x), problem.lower, problem.upper)
    b1_max = float(problem.linear.theta_bounds[0, 1])
    seed_int, rng = make_rng(seed)
    sorted_problem = _sorted_problem(problem) if k >= 2 else problem
    x0s = sort_components(x0) if k >= 2 else x0
    if result is not None:
        result = _with_x(result, x0s, sort=k >= 2)

    def transform(X: np.ndarray) -> np.ndarray:
        return canonical(relabel(X, b1_max, pivot=float(x0[1])) if k >= 2 else X)

    def derived(X: np.ndarray) -> dict[str, np.ndarray]:
        ph = phases_batch(X, fps=fps, t_max=t_max, step=phase_step)
        out = {n: ph[n] for n in PHASE_NAMES}
        out["phase_status"] = ph["status"].astype(float)  # a per-draw statistic: Derived's stats below
        return out

    log_prior = (lambda T: sorted_frequencies(T, b1_max)) if k >= 2 else ordered_frequencies
    lin = dataclasses.replace(sorted_problem.linear, inside_bounds=amplitudes_inside,
                              bounded=prior_bounds == "paper", truncation_draws=truncation_draws)
    sorted_problem = dataclasses.replace(sorted_problem, names=list(sorted_problem.names), linear=lin)
    post = sample_posterior(sorted_problem, result, x0=None if result is not None else x0s, seed=rng,
                            mode="marginal", linear_prior=linear_prior,
                            log_prior=log_prior, transform=transform,
                            derived=Derived(derived, stats=("phase_status",)),
                            max_draws=max_draws, schedule=Schedule(max_steps=max_steps, max_time=max_time,
                                                                  n_walkers=n_walkers))
    post.seed = None if isinstance(seed, np.random.Generator) else seed_int  # repeatable only from an int
    summary = post.summary(prob)
    status = post.values("phase_status").astype(int)
    phases = pd.DataFrame({n: post.values(n) for n in PHASE_NAMES})
    phases["status"] = status
    ess_min = float(summary["ess_bulk"].min())
    info = dict(post.info)
    info["valid_phase_fraction"] = float(np.mean((status == 0) | (status == 3)))
    info.pop("kept_log_prob", None)
    return StrokePosterior(
        samples=post.draws(), sigma_samples=post.values("sigma"), phases=phases, summary=summary,
        sigma=float(summary.loc["sigma", "median"]), tau=float(np.max(post.tau)),
        converged=bool(post.converged), acceptance=float(post.acceptance), ess=ess_min,
        message=post.message, prob=float(prob), names=param_names(k), posterior=post, file=name,
        info=info, prior_bounds=prior_bounds, search_box=search_box)


#: the prior supports of :func:`stroke_posterior` (``prior_bounds``), as output states them
PRIOR_SUPPORTS = {
    "wide": "the paper's bounds are the fit's search box only: amplitudes unbounded above, "
            "frequencies up to 1.5 times their paper bound",
    "paper": "truncated to the paper's bounds (the fit's search box): amplitudes <= 35 cm, "
             "b1 <= 0.03, b2..bK <= 0.05 rad/frame (at 210 fps)",
}

#: with ``prior_bounds="wide"``, each frequency may reach this multiple of its paper bound
WIDE_FREQUENCY_FACTOR = 1.5
#: with ``prior_bounds="wide"``, the nominal amplitude bound (never binding in practice:
#: the linear part is not truncated; it only labels the box)
WIDE_AMPLITUDE = 10 * A_MAX


def wide_problem(problem):
    """The stroke problem with the posterior's wide box (``prior_bounds="wide"`` of
    :func:`stroke_posterior`): every frequency bound times :data:`WIDE_FREQUENCY_FACTOR`,
    the nominal amplitude bound :data:`WIDE_AMPLITUDE`.

    Parameters
    ----------
    problem : swarmfit.problem.Problem
        A stroke problem (:func:`puttstat.model.stroke_problem`).

    Returns
    -------
    swarmfit.problem.Problem
        A copy with the wide box, its linear part reduced to the design.

    Examples
    --------
    >>> from puttstat.model import stroke_problem
    >>> t = np.arange(100.0)
    >>> paper = stroke_problem(t, np.sin(t / 20), 1)
    >>> float(wide_problem(paper).linear.theta_bounds[0][1]) == WIDE_FREQUENCY_FACTOR * float(
    ...     paper.linear.theta_bounds[0][1])
    True
    """
    tb = np.array(problem.linear.theta_bounds, dtype=float)
    tb[:, 1] *= WIDE_FREQUENCY_FACTOR
    return _with_frequency_box(problem, tb, amplitude_max=WIDE_AMPLITUDE)


def _with_frequency_box(problem, theta_bounds: np.ndarray, amplitude_max: float | None = None):
    """A copy of a stroke problem with new frequency bounds (and amplitude bound), its
    linear part reduced to the design: the sampler needs no optimiser extras."""
    import dataclasses

    b = np.array(problem.bounds, dtype=float)
    b[1::3] = theta_bounds
    if amplitude_max is not None:
        b[0::3, 1] = amplitude_max
    lin = dataclasses.replace(problem.linear, theta_bounds=theta_bounds, norm_bounds=None,
                              design_derivative=None, column_derivative=None, column_owner=None,
                              in_box=False)
    return dataclasses.replace(problem, bounds=b, names=list(problem.names), linear=lin,
                               extra=dict(problem.extra))


def _with_x(result, x0: np.ndarray, sort: bool = False):
    """The fit's Result with its optimum replaced by ``x0`` (a shallow copy); ``sort``:
    the population's components sorted by frequency too (the sampler's coordinates)."""
    import copy

    r = copy.copy(result)
    r.x = x0
    pop = getattr(r, "population", None)
    if sort and pop is not None and np.ndim(pop) == 2 and np.shape(pop)[1] == x0.size:
        r.population = sort_components(np.asarray(pop, dtype=float))
    return r


def sort_components(X: np.ndarray) -> np.ndarray:
    """Components of ``(3K,)`` or ``(n, 3K)`` parameters sorted by frequency (same curve).

    Parameters
    ----------
    X : array_like, shape (3K,) or (n, 3K)
        Parameters.

    Returns
    -------
    ndarray
        Same shape, components in increasing frequency.

    Examples
    --------
    >>> sort_components(np.array([1.0, 0.04, 0.5, 2.0, 0.01, 0.2])).tolist()
    [2.0, 0.01, 0.2, 1.0, 0.04, 0.5]
    """
    X = np.asarray(X, dtype=float)
    one = X.ndim == 1
    P = as_params(np.atleast_2d(X))
    order = np.argsort(P[..., 1], axis=1, kind="stable")
    out = np.take_along_axis(P, order[..., None], axis=1).reshape(P.shape[0], -1)
    return out[0] if one else out


def sorted_frequencies(theta: np.ndarray, b1_max: float) -> np.ndarray:
    """Log-prior of the frequencies in the sampler's sorted coordinates ``z_1 <= ... <= z_K``:
    ``log #{i : z_i <= b1_max}`` (``-inf`` when none or unsorted).

    The model's labelled frequencies (component 1 below its bound ``b1_max``, components
    2..K ordered) map onto sorted ``z`` many-to-one: every ``z_i <= b1_max`` can be
    component 1, each such labelling a separate point of the labelled space with the same
    likelihood (the marginal likelihood and the priors are invariant under permuting
    components). So the labelled posterior's image in ``z`` has density
    ``L(z) #{i : z_i <= b1_max}``, and given ``z`` the labellings over those ``i`` are
    equally probable: :func:`relabel` reports one of them by a pivot rule. Sampling ``z`` instead of
    the labelled frequencies removes
    the label switching of components 1 and 2 (two modes, slow mixing) without changing
    the posterior of the labelled parameters.

    Parameters
    ----------
    theta : ndarray, shape (n, K)
        Sorted frequencies ``z``.
    b1_max : float
        Upper bound of component 1's frequency.

    Returns
    -------
    ndarray, shape (n,)
        The log-prior per row.

    Examples
    --------
    >>> np.exp(sorted_frequencies(np.array([[0.01, 0.02, 0.06], [0.05, 0.06, 0.07]]), 0.045))
    array([2., 0.])
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    ok = np.all(theta[:, 1:] >= theta[:, :-1], axis=1)
    count = np.count_nonzero(theta <= b1_max, axis=1)
    out = _LOG_COUNT[: theta.shape[1] + 1][count]        # log 0 = -inf: none can be component 1
    out[~ok] = -np.inf
    return out


#: ``log n`` of the counts of :func:`sorted_frequencies` (a table: no log per call)
_LOG_COUNT = np.log(np.maximum(np.arange(8), 1.0))
_LOG_COUNT[0] = -np.inf


def relabel(X: np.ndarray, b1_max: float, pivot: float) -> np.ndarray:
    """Labelled draws from sorted ones (see :func:`sorted_frequencies`): for each row of
    ``X[n, 3K]`` (components sorted by frequency), the component with ``b <= b1_max``
    nearest in frequency to ``pivot`` (the fit's ``b_1``) becomes component 1; the others
    keep their order.

    The labelled posterior is exchangeable in the components that may be component 1
    (same likelihood, same prior), so every labelling rule reports the same curves and
    phases; a pivot (Marin, Mengersen & Robert, *Handbook of Statistics* 25 (2005), sect. 4)
    keeps each parameter's interval on one component instead of mixing two peaks.

    Parameters
    ----------
    X : ndarray, shape (n, 3K)
        Draws with components sorted by frequency.
    b1_max : float
        Upper bound of component 1's frequency.
    pivot : float
        The fit's ``b_1``.

    Returns
    -------
    ndarray, shape (n, 3K)
        The labelled draws.

    Examples
    --------
    >>> X = np.array([[1.0, 0.01, 0.0, 2.0, 0.02, 0.0, 3.0, 0.06, 0.0]])
    >>> relabel(X, 0.045, pivot=0.018)[0, [1, 4, 7]].tolist()
    [0.02, 0.01, 0.06]
    """
    X = np.asarray(X, dtype=float)
    P = as_params(X)
    n, K = P.shape[:2]
    distance = np.where(P[..., 1] <= b1_max, np.abs(P[..., 1] - pivot), np.inf)
    first = np.argmin(distance, axis=1)             # (sorted: the first one when none is eligible)
    ar = np.arange(K - 1)[None, :]
    idx = np.column_stack([first, ar + (ar >= first[:, None])])   # first, then the rest in order
    return np.take_along_axis(P, idx[..., None], axis=1).reshape(n, -1)


def _sorted_problem(problem):
    """The (wide or paper) stroke problem in the sampler's sorted coordinates: every
    frequency on the union of the components' frequency bounds (the bound of component 1
    enters through :func:`sorted_frequencies`)."""
    tb = np.array(problem.linear.theta_bounds, dtype=float)
    tb[:, 0], tb[:, 1] = tb[:, 0].min(), tb[:, 1].max()
    return _with_frequency_box(problem, tb)


def posterior_json_fields(fit, seed: int | np.random.Generator | None = None, **kwargs: Any) -> dict[str, Any]:
    """The fields ``fit --posterior --json`` adds: ``sigma`` (posterior median, cm), ``tau``
    (largest autocorrelation time, steps), ``converged`` (bool), ``posterior``: every
    parameter (``a1``, ``b1``, ``c1``, ...) and phase name mapped to ``{"median", "lo",
    "hi"}`` (the 90 % interval) and ArviZ's ``r_hat``, ``ess_bulk``, ``ess_tail``,
    ``prior_support`` (``{"name", "description"}``),
    ``search_box`` (each parameter's bounds in the fit) and ``outside_search_box`` (the
    parameters whose interval leaves them). ``kwargs`` go to :func:`stroke_posterior`
    (e.g. ``prior_bounds``).

    Parameters
    ----------
    fit : StrokeFit
        The stroke's fit.
    seed : int or Generator, optional
        Seed of the sampler.
    **kwargs
        More options of :func:`stroke_posterior`.

    Returns
    -------
    dict

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> from puttstat.model import curve
    >>> t = np.arange(0.0, 150.0)
    >>> y = curve(np.array([10.0, np.pi / 100, -np.pi]), t) + 0.5 * np.sin(t)
    >>> fit = SimpleNamespace(x=np.array([10.0, np.pi / 100, -np.pi]), frames=t, x_cm=y, fps=210.0)
    >>> d = posterior_json_fields(fit, seed=0)
    >>> sorted(d)
    ['converged', 'outside_search_box', 'posterior', 'prior_support', 'search_box', 'sigma', 'tau']
    >>> sorted(d["posterior"]["a1"]), d["prior_support"]["name"]
    (['ess_bulk', 'ess_tail', 'hi', 'lo', 'median', 'r_hat'], 'wide')
    """
    return stroke_posterior(fit, seed=seed, **kwargs).to_json_dict()
