"""``"cma"``, ``"cma:ipop"``, ``"cma:bipop"``: CMA-ES through pycma's ask/tell interface.

* **Vectorised.** Every generation's ``ask()`` population is evaluated in one batch
  through the evaluator (cut exactly at the budget).
* **Scaled coordinates and bounds.** The search runs in the unit box
  ``u = (x - low) / (high - low)``, so ``sigma0`` (default 0.3) is a fraction of every
  range (Hansen's advice: about a third to a fifth of the search interval). The box is
  handled by pycma's ``BoundTransform`` map (``BoxConstraintsLinQuadTransformation``: a
  smooth, periodic, piecewise linear-quadratic map of the genotype into the bounds, the
  identity on the inner 90 %), so the objective is never called outside the box.
  pycma applies that map one solution at a time, which dominated the run time at large
  populations; this module runs pycma on the unbounded genotype and applies the same
  map to the whole population in one numpy pass (:func:`linquad_into_unit_box`, tested
  against pycma's), with pycma's bounded-case ``maxstd`` of a third of the range.
  pycma's other handler, ``BoundPenalty``, samples outside the bounds and needs the
  objective there (or a repair), so it is not offered.
* **Seeding contained.** pycma seeds and draws from numpy's *global* generator
  (option ``seed``). Each run passes a seed drawn from the run's own generator and
  runs entirely inside :func:`swarmfit.rng.preserve_global_random_state`, so a run is
  reproducible from its seed and the caller's global state is restored afterwards.
  (Other threads that draw from numpy's global generator during a CMA-ES run see its
  draws: run CMA-ES in processes when that matters.)
* **BLAS threads.** pycma's eigendecomposition of a small covariance matrix is much
  slower with a multi-threaded BLAS on a busy machine (``docs/swarmfit.md``), so pycma's
  ``ask`` and ``tell`` run under ``threadpoolctl`` limited to ``blas_threads`` (1)
  threads. The objective is evaluated outside that limit.
* **Quiet.** ``verbose=-9``, ``verb_log=0``, ``verb_disp=0``: no output, no files.

Restart strategies (``algorithm``):

``"ipop"``
    IPOP-CMA-ES (Auger & Hansen 2005): whenever a run stops on its own criteria, restart
    from a new uniform start with the population multiplied by ``incpopsize`` (2).
``"bipop"``
    BIPOP-CMA-ES (Hansen 2009): after the first default run, each restart uses the regime
    that has spent fewer evaluations so far: a *large* population (the IPOP sequence
    ``lambda_def * incpopsize**i``, ``sigma0``) or a *small* one
    (``floor(lambda_def * (lambda_large / (2 lambda_def)) ** (U**2))`` with
    ``sigma0 * 10**(-2 U)``, ``U`` uniform in [0, 1]) where ``lambda_large`` is the
    current large population.

Restarts continue until ``restarts`` (default 9) large-population restarts have been
made (for BIPOP, and the small regime has caught up with the large one's evaluations)
or the run's budget, time or target stops it.

References
----------
N. Hansen, A. Ostermeier (2001), Completely derandomized self-adaptation in evolution
strategies, Evol. Comput. 9(2), 159-195. N. Hansen (2016), The CMA Evolution Strategy:
A Tutorial, arXiv:1604.00772. A. Auger, N. Hansen (2005), A restart CMA evolution
strategy with increasing population size, CEC 2005. N. Hansen (2009), Benchmarking a
BI-population CMA-ES on the BBOB-2009 function testbed, GECCO workshop. pycma:
https://github.com/CMA-ES/pycma (``CMAEvolutionStrategy``, ``BoundTransform``).
"""
from __future__ import annotations

import contextlib
import math
import warnings
from typing import Any

import numpy as np

from ..errors import UserInputError
from ..rng import preserve_global_random_state
from . import merge_options

__all__ = ["run", "check_algorithm", "DEFAULTS", "default_popsize", "linquad_into_unit_box",
           "linquad_inverse"]

DEFAULTS: dict[str, Any] = {
    "sigma0": 0.3,        # initial step size, fraction of every range
    "popsize": None,      # None: pycma's default 4 + floor(3 ln d)
    "restarts": 9,        # ipop / bipop: large-population restarts at most
    "incpopsize": 2.0,    # ipop / bipop: population factor per large restart
    "cma_options": None,  # any other pycma option, e.g. {"tolfun": 1e-12, "CMA_diagonal": True}
    "blas_threads": 1,    # BLAS threads inside pycma's ask/tell (None: leave as configured)
}

_ALGORITHMS = (None, "ipop", "bipop")
#: pycma options this module sets itself (not accepted in ``cma_options``)
_OWNED = {"bounds", "BoundaryHandler", "seed", "verbose", "verb_log", "verb_disp", "popsize"}


def check_algorithm(algorithm: str | None) -> None:
    """Raise :class:`UserInputError` unless ``algorithm`` is None, ``"ipop"`` or ``"bipop"``.

    Parameters
    ----------
    algorithm : str | None
        The algorithm after the family prefix, if any.

    Examples
    --------
    >>> check_algorithm("ipop")
    >>> check_algorithm("lmm")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: method: unknown CMA-ES variant 'cma:lmm'; known: cma, cma:ipop, cma:bipop
    """
    if algorithm not in _ALGORITHMS:
        raise UserInputError(f"method: unknown CMA-ES variant 'cma:{algorithm}'; known: cma, cma:ipop, cma:bipop")


def _check(opts: dict[str, Any]) -> dict[str, Any]:
    import cma

    if not (isinstance(opts["sigma0"], (int, float)) and 0 < opts["sigma0"] <= 1):
        raise UserInputError(f"options.sigma0: expected a fraction of the range in (0, 1], got {opts['sigma0']!r}")
    if opts["popsize"] is not None and not (isinstance(opts["popsize"], (int, np.integer)) and opts["popsize"] >= 2):
        raise UserInputError(f"options.popsize: expected an integer >= 2, got {opts['popsize']!r}")
    if not (isinstance(opts["restarts"], (int, np.integer)) and opts["restarts"] >= 0):
        raise UserInputError(f"options.restarts: expected a non-negative integer, got {opts['restarts']!r}")
    if opts["blas_threads"] is not None and not (isinstance(opts["blas_threads"], (int, np.integer))
                                                 and opts["blas_threads"] >= 1):
        raise UserInputError(f"options.blas_threads: expected a positive integer or None, "
                             f"got {opts['blas_threads']!r}")
    if not opts["incpopsize"] >= 1:
        raise UserInputError(f"options.incpopsize: expected a factor >= 1, got {opts['incpopsize']!r}")
    extra = dict(opts["cma_options"] or {})
    known = set(cma.CMAOptions())
    bad = sorted(set(extra) - known)
    if bad:
        raise UserInputError(f"options.cma_options: pycma has no option {', '.join(map(repr, bad))}")
    owned = sorted(set(extra) & _OWNED)
    if owned:
        raise UserInputError(f"options.cma_options: {', '.join(map(repr, owned))} set by swarmfit; "
                             f"use options sigma0/popsize, the bounds and seed instead")
    opts["cma_options"] = extra
    return opts


def default_popsize(d: int) -> int:
    """pycma's (and Hansen's) default population ``4 + floor(3 ln d)``.

    Parameters
    ----------
    d : int
        Dimension.

    Returns
    -------
    int

    Examples
    --------
    >>> default_popsize(10)
    10
    """
    return 4 + int(3 * math.log(d))


def _one_run(ev, rng: np.random.Generator, u0: np.ndarray, lo, span, sigma0: float, popsize: int,
             extra: dict[str, Any], regime: str, limit) -> str:
    """One CMA-ES run from ``u0`` (unit-box coordinates); returns pycma's stop criteria.

    The evaluations it used are added to ``ev.info["cma_evals_<regime>"]`` even when a
    stop rule ends it midway.
    """
    start_nfev = ev.nfev
    try:
        return _generations(ev, rng, u0, lo, span, sigma0, popsize, extra, limit)
    finally:
        ev.info[f"cma_evals_{regime}"] += ev.nfev - start_nfev


#: pycma's lin-quad margin for the bounds 0 and 1: ``min(0.5, 0.05 * max(|b|, 1))``
_MARGIN = 0.05


def linquad_into_unit_box(Y: np.ndarray) -> np.ndarray:
    """pycma's ``BoundTransform`` into ``[0, 1]``, applied to a whole population at once.

    The same map as pycma's ``transformations.BoxConstraintsLinQuadTransformation`` with
    bounds ``[0, 1]`` (margin ``a = 0.05``): periodic with period ``2 (1 + 2 a)``,
    mirrored at ``-a`` and ``1 + a``, quadratic on ``[-a, a]`` and ``[1 - a, 1 + a]``,
    the identity in between. pycma applies it one solution at a time, which took about
    three quarters of the run time at population 112 in 30-D; here it is one numpy pass
    over the ``(popsize, d)`` array.

    Parameters
    ----------
    Y : np.ndarray

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> linquad_into_unit_box(np.array([[-0.05, 0.0, 0.5, 1.05, 2.0]])).round(6).tolist()
    [[0.0, 0.0125, 0.5, 1.0, 0.1]]
    """
    a = _MARGIN
    y = np.array(Y, dtype=float, copy=True)
    far = (y < -2 * a - 0.5) | (y > 1 + 2 * a + 0.5)
    if far.any():
        period, start = 2 * (1 + 2 * a), -2 * a - 0.5
        y[far] -= period * np.floor((y[far] - start) / period)
    high = y > 1 + a
    y[high] -= 2 * (y[high] - 1 - a)
    low = y < -a
    y[low] += 2 * (-a - y[low])
    low = y < a
    y[low] = (y[low] + a) ** 2 / (4 * a)
    high = y > 1 - a
    y[high] = 1 - (y[high] - (1 + a)) ** 2 / (4 * a)
    return y


def linquad_inverse(X: np.ndarray) -> np.ndarray:
    """The genotype of a point of ``[0, 1]^d`` under :func:`linquad_into_unit_box`.

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> x = np.array([0.0, 0.01, 0.5, 0.99, 1.0])
    >>> np.allclose(linquad_into_unit_box(linquad_inverse(x)), x)
    True
    """
    a = _MARGIN
    x = np.asarray(X, dtype=float)
    low = -a + 2 * np.sqrt(a * np.clip(x, 0.0, None))
    high = (1 + a) - 2 * np.sqrt(a * np.clip(1 - x, 0.0, None))
    return np.where(x < a, low, np.where(x < 1 - a, x, high))


def _blas_limit(threads: int | None):
    """A factory of contexts limiting BLAS threads (a no-op without threadpoolctl)."""
    if threads is None:
        return contextlib.nullcontext
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        return contextlib.nullcontext
    controller = ThreadpoolController()
    return lambda: controller.limit(limits=int(threads), user_api="blas")


def _population_from_weights(opts: dict[str, Any], algorithm: str | None) -> None:
    """pycma sizes the population from ``CMA_recombination_weights`` (one weight per
    offspring): take ``popsize`` from them, refuse a different one, and refuse them with
    restarts, which must change the population."""
    weights = opts["cma_options"].get("CMA_recombination_weights")
    if weights is None:
        return
    if algorithm is not None:
        raise UserInputError(f"options.cma_options: 'CMA_recombination_weights' fixes the population "
                             f"size, which cma:{algorithm} changes between restarts; use it with cma")
    n = len(np.atleast_1d(weights))
    if opts["popsize"] is not None and opts["popsize"] != n:
        raise UserInputError(f"options.popsize: {opts['popsize']} but CMA_recombination_weights "
                             f"has {n} weights (one per offspring)")
    opts["popsize"] = n


def _generations(ev, rng, u0, lo, span, sigma0, popsize, extra, limit) -> str:
    import cma

    inopts = dict(extra)
    inopts.setdefault("maxstd", inopts.get("maxstd_boundrange", 1 / 3))  # as pycma does with bounds
    inopts.update({"seed": int(rng.integers(1, 2**31 - 1)), "popsize": int(popsize),
                   "verbose": -9, "verb_log": 0, "verb_disp": 0})
    with limit():
        try:
            es = cma.CMAEvolutionStrategy(linquad_inverse(u0), sigma0, inopts)
        except (AssertionError, ValueError, TypeError) as exc:     # pycma's own option checks
            if not extra:           # nothing of the user's: not a user error
                raise
            raise UserInputError(f"options.cma_options: pycma rejected the options "
                                 f"({type(exc).__name__}: {exc or 'failed assertion'})") from None
    while not es.stop():
        with limit():
            G = np.asarray(es.ask())  # genotypes (unbounded)
        X = lo + linquad_into_unit_box(G) * span
        F = ev(X)
        with limit():
            es.tell(G, F.tolist())
        ev.set_population(X, F)
        ev.nit += 1
    return ", ".join(sorted(es.stop()))


def _runs(ev, rng, lo, span, opts, algorithm):
    """Yield (sigma0, popsize, regime) for each run of the chosen restart strategy.

    ``restarts`` bounds the large-population restarts (IPOP's only kind). BIPOP's
    small-population runs are interleaved whenever the small regime has spent fewer
    evaluations than the large one, and they end when it has caught up after the last
    large run (Hansen 2009).
    """
    lam_def = opts["popsize"] or default_popsize(ev.dim)
    sigma0 = float(opts["sigma0"])
    yield sigma0, lam_def, "large"
    if algorithm is None:
        return
    i_large = 0
    while True:
        large_left = i_large < int(opts["restarts"])
        small_turn = algorithm == "bipop" and ev.info["cma_evals_small"] < ev.info["cma_evals_large"]
        if small_turn:
            lam_large = lam_def * opts["incpopsize"] ** i_large
            U = float(rng.random())
            lam_small = max(int(math.floor(lam_def * (lam_large / (2 * lam_def)) ** (U ** 2))), 2)
            yield sigma0 * 10.0 ** (-2.0 * U), lam_small, "small"
        elif large_left:
            i_large += 1
            yield sigma0, int(round(lam_def * opts["incpopsize"] ** i_large)), "large"
        else:
            return


def run(ev, *, rng: np.random.Generator, x0, options, algorithm=None) -> str:
    """CMA-ES (pycma ask/tell), optionally with IPOP or BIPOP restarts.

    Parameters
    ----------
    ev : Evaluator
    rng : numpy.random.Generator
        Draws starts, pycma's seeds and BIPOP's regime sizes.
    x0 : ndarray or None
        Start of the first run (later restarts start uniformly in the box).
    options : dict or None
        See :data:`DEFAULTS`; ``cma_options`` passes any other pycma option.
    algorithm : None, "ipop" or "bipop"

    Returns
    -------
    str
        ``"converged"`` when the last run stopped on pycma's criteria (its criteria
        are in ``Result.message``; ``Result.info["cma_runs"]`` counts the runs); budget,
        time and target stops propagate as ``StopSearch``.

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: ((X - 0.3) ** 2).sum(1), [(-1, 1)] * 4,
    ...                       method="cma", seed=0, max_evals=3000)
    >>> bool(r.fun < 1e-10), r.stop_reason
    (True, 'converged')
    """
    check_algorithm(algorithm)
    opts = _check(merge_options(DEFAULTS, options, "cma" if algorithm is None else f"cma:{algorithm}"))
    _population_from_weights(opts, algorithm)
    lo, span = ev.bounds[:, 0], ev.bounds[:, 1] - ev.bounds[:, 0]
    ev.info.update({"cma_runs": 0, "cma_evals_large": 0, "cma_evals_small": 0})
    first_start = None if x0 is None else (np.asarray(x0, dtype=float) - lo) / span
    stop = ""
    limit = _blas_limit(opts["blas_threads"])
    with preserve_global_random_state(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycma warns on flat fitness etc.; the result says enough
        for sigma0, popsize, regime in _runs(ev, rng, lo, span, opts, algorithm):
            ev.info["cma_runs"] += 1
            ev.info["cma_last_popsize"] = popsize
            u0 = rng.random(ev.dim) if first_start is None else first_start
            first_start = None
            stop = _one_run(ev, rng, u0, lo, span, sigma0, popsize, opts["cma_options"], regime, limit)
    ev.info["message"] = f"pycma stop: {stop}"
    return "max_iter" if stop in ("maxiter", "maxfevals") else "converged"

