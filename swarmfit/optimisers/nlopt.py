"""Every NLopt algorithm by its name: ``"nlopt:<ALGORITHM>"``.

``"nlopt:LN_NELDERMEAD"``, ``"nlopt:GN_CRS2_LM"``, ``"nlopt:LD_LBFGS"``,
``"nlopt:GN_ISRES"``, ... and, for the algorithms that run a subsidiary local
optimiser, ``"<GLOBAL>+<LOCAL>"``: ``"nlopt:G_MLSL_LDS+LD_LBFGS"``,
``"nlopt:AUGLAG+LN_BOBYQA"``. The names are NLopt's own without the ``NLOPT_`` prefix
(see the NLopt algorithm reference, https://nlopt.readthedocs.io/en/latest/NLopt_Algorithms/).

NLopt's traps, and how this module handles them
-----------------------------------------------
* **Gradients are written in place.** NLopt passes a preallocated ``grad`` array;
  the callback fills it with ``grad[:] = g`` (rebinding the name would silently give
  NLopt zeros). Derivative-based algorithms (``LD_*``, ``GD_*``, or a global method
  whose local optimiser is ``LD_*``) get their gradient from
  :meth:`Evaluator.value_and_grad`: the problem's analytic gradient when it has one,
  otherwise forward differences, evaluated as one batch of ``d + 1`` points, **all
  counted** as evaluations.
* **The random seed is process-global.** NLopt's stochastic algorithms (CRS, ISRES,
  ESCH, MLSL, StoGO-rand, DIRECT-L-rand) draw from one generator shared by the whole
  process. Each run calls ``nlopt.srand`` with a seed drawn from the run's own
  generator, so a run is reproducible from its seed *when runs do not overlap in
  time*. Concurrent NLopt runs in several threads of one process share that state and
  are **not** reproducible; use processes (``swarmfit.repeat(..., execution=Execution(executor="processes"))``).
* **Some global methods ignore tolerances** (CRS, ISRES, ESCH, MLSL, DIRECT) and only
  stop on an evaluation or time limit. NLopt always gets ``maxeval`` = the remaining
  budget (or, when the user gave neither ``max_evals`` nor ``max_time``, a default
  budget of ``options["maxeval"]`` or ``10_000 * d`` calls, reported as
  ``stop_reason="max_iter"``) and ``maxtime`` = the time left. The
  :class:`~swarmfit.evaluation.Evaluator` enforces the budget exactly in any case
  (NLopt's CRS and ORIG_DIRECT overshoot their own ``maxeval`` by a few calls).
* **Exceptions inside the objective.** Anything raised inside the callback (our
  :class:`~swarmfit.errors.StopSearch`, :class:`~swarmfit.errors.ObjectiveError`,
  ``KeyboardInterrupt``, ...) is stored, NLopt is told to stop (``opt.force_stop()``,
  NLopt's ``ForcedStop``), the callback returns ``inf`` without evaluating anything
  from then on, and the stored exception is re-raised after ``opt.optimize`` returns,
  with its type intact. No exception is raised *through* NLopt: StoGO ignores the
  stop flag and keeps calling, and a Python exception pending in NLopt's SWIG layer
  while it calls again ends in a ``SystemError`` that can take the interpreter down.
  The best point lives in the evaluator, so it survives. (StoGO then spends its
  remaining ``maxeval`` calls on cheap ``inf`` returns before ``optimize`` returns.)
* NLopt keeps to the bounds for all algorithms, but the callback clips ``x`` into the
  box anyway (PRAXIS and the AUGLAG sub-problems are known to step a rounding error
  outside).

``Result.nit`` counts NLopt's objective calls (NLopt exposes no iteration count);
with finite-difference gradients one call costs ``2 d + 1`` (central) or ``d + 1``
(forward) evaluations.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import UserInputError
from ..extras import import_optional
from . import merge_options

__all__ = ["run", "check_algorithm", "algorithm_names", "DEFAULTS", "infinite_bounds"]

#: Options (``options=`` of :func:`swarmfit.minimize`); NLopt's stopping criteria and
#: settings under their NLopt names. ``0`` or ``None`` leaves a criterion off.
DEFAULTS: dict[str, Any] = {
    "xtol_rel": 1e-10,        # relative tolerance on x (set_xtol_rel)
    "xtol_abs": 0.0,          # absolute tolerance on x, per dimension (set_xtol_abs)
    "ftol_rel": 0.0,          # relative tolerance on f (set_ftol_rel)
    "ftol_abs": 0.0,          # absolute tolerance on f (set_ftol_abs)
    "initial_step": None,     # initial step as a fraction of each range (set_initial_step)
    "population": None,       # population size of CRS/ISRES/ESCH/MLSL (set_population)
    "vector_storage": None,   # memory of L-BFGS / VAR / TNEWTON (set_vector_storage)
    "maxeval": None,          # NLopt's own call limit when no max_evals/max_time was given
    "params": None,           # algorithm-specific parameters, dict for set_param
    "local_xtol_rel": 1e-10,  # the subsidiary optimiser of MLSL / AUGLAG
    "local_ftol_rel": 0.0,
    "local_ftol_abs": 0.0,
    "local_maxeval": None,
    "local_initial_step": None,
    "fd": "central",          # finite differences without an analytic gradient: "central" or "forward"
    "fd_step": None,          # relative step (None: 6e-6 central, 1e-7 forward)
}

#: Calls per dimension NLopt may make when the user set no limit at all.
DEFAULT_CALLS_PER_DIM = 10_000

_NEEDS_LOCAL = {"G_MLSL", "G_MLSL_LDS", "AUGLAG", "AUGLAG_EQ"}
_TAKES_LOCAL = _NEEDS_LOCAL | {"GN_MLSL", "GN_MLSL_LDS", "GD_MLSL", "GD_MLSL_LDS",
                               "LN_AUGLAG", "LN_AUGLAG_EQ", "LD_AUGLAG", "LD_AUGLAG_EQ"}
_PREFIXES = ("GN_", "GD_", "LN_", "LD_", "G_", "AUGLAG")


def _nlopt():
    return import_optional("nlopt", "method: nlopt:<ALGORITHM>", parameter="method")


def algorithm_names() -> list[str]:
    """Every NLopt algorithm compiled into the installed NLopt, by name.

    Returns
    -------
    list[str]

    Examples
    --------
    >>> "GN_CRS2_LM" in algorithm_names() and "LD_LBFGS" in algorithm_names()
    True
    """
    nlopt = _nlopt()
    names = []
    for name in dir(nlopt):
        if name.startswith(_PREFIXES) and isinstance(getattr(nlopt, name), int):
            if "NOT COMPILED" not in nlopt.algorithm_name(getattr(nlopt, name)):
                names.append(name)
    return sorted(names)


def _split(algorithm: str | None) -> tuple[str, str | None]:
    if not algorithm:
        raise UserInputError("method: nlopt needs an algorithm, e.g. 'nlopt:LN_BOBYQA'")
    main, plus, local = algorithm.partition("+")
    return main.upper(), (local.upper() if plus else None)


def check_algorithm(algorithm: str | None) -> None:
    """Raise :class:`UserInputError` for an unknown or ill-formed NLopt algorithm name.

    Parameters
    ----------
    algorithm : str | None
        The algorithm after the family prefix, if any.

    Examples
    --------
    >>> check_algorithm("G_MLSL_LDS+LD_LBFGS")
    >>> check_algorithm("LN_FOO")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: method: unknown nlopt algorithm 'LN_FOO'; known: AUGLAG, ...
    """
    main, local = _split(algorithm)
    known = algorithm_names()
    if main not in known:
        shown = ", ".join(known)
        raise UserInputError(f"method: unknown nlopt algorithm {main!r}; known: {shown} "
                             f"(and GLOBAL+LOCAL for {', '.join(sorted(_TAKES_LOCAL))})")
    if local is None and main in _NEEDS_LOCAL:
        raise UserInputError(f"method: nlopt:{main} needs its local optimiser after '+', "
                             f"e.g. 'nlopt:{main}+LN_BOBYQA' or 'nlopt:{main}+LD_LBFGS'")
    if local is not None:
        if main not in _TAKES_LOCAL:
            raise UserInputError(f"method: nlopt:{main} takes no local optimiser; '+LOCAL' is "
                                 f"for {', '.join(sorted(_TAKES_LOCAL))}")
        if local not in known or not local.startswith(("LN_", "LD_")) or "AUGLAG" in local:
            local_known = ", ".join(n for n in known if n.startswith(("LN_", "LD_")) and "AUGLAG" not in n)
            raise UserInputError(f"method: {local!r} is not an nlopt local algorithm; "
                                 f"known: {local_known}")


def infinite_bounds(algorithm: str | None) -> bool:
    """Whether the algorithm accepts infinite bounds: NLopt's local ones (``LN_*``, ``LD_*``).

    Parameters
    ----------
    algorithm : str | None
        The algorithm after ``nlopt:``.

    Returns
    -------
    bool

    Examples
    --------
    >>> infinite_bounds("LN_BOBYQA"), infinite_bounds("GN_CRS2_LM")
    (True, False)
    """
    return str(algorithm or "").startswith(("LN_", "LD_"))


def _configure(opt, opts: dict[str, Any], prefix: str, span: np.ndarray) -> None:
    """Apply tolerances, initial step and call limit (``prefix`` is '' or 'local_')."""
    opt.set_xtol_rel(float(opts[prefix + "xtol_rel"] or 0.0))
    opt.set_ftol_rel(float(opts[prefix + "ftol_rel"] or 0.0))
    opt.set_ftol_abs(float(opts[prefix + "ftol_abs"] or 0.0))
    step = opts[prefix + "initial_step"]
    if step is not None:
        step = float(step)
        if not step > 0:
            raise UserInputError(f"options.{prefix}initial_step: expected a positive fraction "
                                 f"of the range, got {step!r}")
        opt.set_initial_step(step * span)


def _build(nlopt, main: str, local: str | None, d: int, lo, hi, opts) -> Any:
    opt = nlopt.opt(getattr(nlopt, main), d)
    opt.set_lower_bounds(lo)
    opt.set_upper_bounds(hi)
    span = hi - lo
    span = np.where(np.isfinite(span), span, 1.0)  # initial_step of an unbounded coordinate: of 1
    _configure(opt, opts, "", span)
    if opts["xtol_abs"]:
        opt.set_xtol_abs(float(opts["xtol_abs"]))
    if opts["population"] is not None:
        opt.set_population(int(opts["population"]))
    if opts["vector_storage"] is not None:
        opt.set_vector_storage(int(opts["vector_storage"]))
    for key, value in dict(opts["params"] or {}).items():
        opt.set_param(str(key), float(value))
    if local is not None:
        lopt = nlopt.opt(getattr(nlopt, local), d)
        lopt.set_lower_bounds(lo)
        lopt.set_upper_bounds(hi)
        _configure(lopt, opts, "local_", span)
        if opts["local_maxeval"] is not None:
            lopt.set_maxeval(int(opts["local_maxeval"]))
        opt.set_local_optimizer(lopt)
    return opt


def central_value_and_grad(ev, x: np.ndarray, rel_step: float = 6e-6) -> tuple[float, np.ndarray]:
    """Objective and central-difference gradient at ``x``, one batch of ``2 d + 1`` points.

    Steps are cut at the walls (one-sided there), so every point is inside the box.

    Parameters
    ----------
    ev : Evaluator
        The run's evaluator (every evaluation goes through it).
    x : np.ndarray
        One point.
    rel_step : float

    Returns
    -------
    tuple[float, np.ndarray]

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.evaluation import Evaluator
    >>> from swarmfit.problem import Problem
    >>> ev = Evaluator(Problem(lambda X: (X ** 2).sum(1), [(-1, 1)] * 2))
    >>> f, g = central_value_and_grad(ev, np.array([0.5, 1.0]))
    >>> f, np.round(g, 4).tolist(), ev.nfev  # one-sided at the wall x1 = 1
    (1.25, [1.0, 2.0], 5)
    """
    lo, hi = ev.bounds[:, 0], ev.bounds[:, 1]
    h = rel_step * np.maximum(1.0, np.abs(x))
    plus = np.minimum(x + h, hi)
    minus = np.maximum(x - h, lo)
    eye = np.eye(x.size, dtype=bool)
    Xp = np.where(eye, plus[None, :], x[None, :])
    Xm = np.where(eye, minus[None, :], x[None, :])
    F = ev(np.vstack([x[None, :], Xp, Xm]))
    d = x.size
    with np.errstate(invalid="ignore"):  # inf - inf beside an infinite value: a NaN gradient, seen by NLopt
        return float(F[0]), (F[1:d + 1] - F[d + 1:]) / (plus - minus)


def _call_limit(ev, opts) -> tuple[int, bool]:
    """NLopt's ``maxeval`` and whether it is our own default (not the user's budget)."""
    if opts["maxeval"] is not None:
        return int(opts["maxeval"]), True
    if math.isfinite(ev.remaining):
        return max(int(ev.remaining), 1), False
    if math.isfinite(ev.time_left()):
        return 0, False  # 0 = no NLopt call limit; the time limit stops it
    return DEFAULT_CALLS_PER_DIM * ev.dim, True


def _stop_reason(nlopt, code: int, own_limit: bool) -> str:
    if code == nlopt.MAXEVAL_REACHED:
        return "max_iter" if own_limit else "max_evals"
    if code == nlopt.MAXTIME_REACHED:
        return "max_time"
    if code == nlopt.STOPVAL_REACHED:
        return "target"
    if code is None or code < 0:  # a failure code NLopt returned instead of raising
        return "failed"
    return "converged"  # SUCCESS, FTOL_REACHED, XTOL_REACHED


def run(ev, *, rng: np.random.Generator, x0, options, algorithm) -> str:
    """Minimise with the NLopt algorithm ``algorithm`` (``"GLOBAL+LOCAL"`` allowed).

    Parameters
    ----------
    ev : Evaluator
        Counts and limits every evaluation.
    rng : numpy.random.Generator
        The run's generator: draws the start (when ``x0`` is None) and the NLopt seed.
    x0 : ndarray or None
        Start point; default uniform in the bounds.
    options : dict or None
        See :data:`DEFAULTS` (NLopt's ``xtol_rel``, ``ftol_rel``, ``ftol_abs``,
        ``population``, ``initial_step`` as a fraction of the range, ``local_*`` for the
        subsidiary optimiser, ``params`` for ``set_param``).
    algorithm : str
        NLopt algorithm name without ``NLOPT_``.

    Returns
    -------
    str
        ``"converged"`` (a tolerance, or NLopt's roundoff limit), ``"max_iter"`` (NLopt's
        own default call limit), ``"max_time"``, ``"failed"`` (NLopt reported a failure:
        ``Result.success`` is False, the message says which); budget and target stops
        propagate as ``StopSearch``.

    References
    ----------
    S. G. Johnson, The NLopt nonlinear-optimization package,
    https://github.com/stevengj/nlopt; algorithm list and the Python reference at
    https://nlopt.readthedocs.io/en/latest/NLopt_Algorithms/ and
    https://nlopt.readthedocs.io/en/latest/NLopt_Python_Reference/ (in-place gradient,
    ``nlopt.srand``, ``ForcedStop``).

    Examples
    --------
    >>> import swarmfit
    >>> r = swarmfit.minimize(lambda X: ((X - 0.3) ** 2).sum(1), [(-1, 1)] * 3,
    ...                       method="nlopt:LN_BOBYQA", seed=0, max_evals=500)
    >>> bool(r.fun < 1e-12), r.stop_reason
    (True, 'converged')
    >>> r = swarmfit.minimize(lambda X: ((X - 0.3) ** 2).sum(1), [(-1, 1)] * 3,
    ...                       method="nlopt:G_MLSL_LDS+LD_LBFGS", seed=0, max_evals=300)
    >>> bool(r.fun < 1e-12), r.nfev
    (True, 300)
    """
    check_algorithm(algorithm)
    nlopt = _nlopt()
    opts = merge_options(DEFAULTS, options, f"nlopt:{algorithm}")
    if opts["fd"] not in ("central", "forward"):
        raise UserInputError(f"options.fd: expected 'central' or 'forward', got {opts['fd']!r}")
    main, local = _split(algorithm)
    lo, hi = ev.bounds[:, 0].copy(), ev.bounds[:, 1].copy()
    start = np.asarray(x0, dtype=float) if x0 is not None else lo + (hi - lo) * rng.random(ev.dim)
    nlopt.srand(int(rng.integers(0, 2**31 - 1)))  # process-global: see the module docstring

    opt = _build(nlopt, main, local, ev.dim, lo, hi, opts)
    maxeval, own_limit = _call_limit(ev, opts)
    opt.set_maxeval(maxeval)
    if math.isfinite(ev.time_left()):
        opt.set_maxtime(max(ev.time_left(), 1e-3))
    central = opts["fd"] == "central" and ev.problem.grad is None
    fd_step = float(opts["fd_step"] or (6e-6 if central else 1e-7))
    raised: list[BaseException] = []

    def objective(x: np.ndarray, grad: np.ndarray) -> float:
        if raised:  # stopping already: StoGO and CRS keep calling after force_stop()
            return math.inf
        try:
            x = np.clip(x, lo, hi)
            ev.nit += 1
            if grad.size > 0:
                if central:
                    fx, g = central_value_and_grad(ev, x, fd_step)
                else:
                    fx, g = ev.value_and_grad(x, fd_step=fd_step)
                grad[:] = g  # in place: NLopt owns this array
                return fx
            return ev.f(x)
        except BaseException as exc:  # StopSearch, ObjectiveError, KeyboardInterrupt, ...
            # No exception crosses NLopt's SWIG layer: an algorithm that calls again
            # after a raised exception (StoGO does) can crash the interpreter there.
            raised.append(exc)
            opt.force_stop()
            return math.inf

    opt.set_min_objective(objective)
    code = None
    try:
        opt.optimize(start)
        code = opt.last_optimize_result()
    except Exception as exc:  # NLopt reports some stops as exceptions (SWIG classes)
        if raised:  # ours, stored in the callback: re-raised below with its own type
            pass
        elif isinstance(exc, nlopt.RoundoffLimited):
            ev.info["message"] = "nlopt: roundoff limited (the best point is as good as it gets)"
            return "converged"
        elif isinstance(exc, (getattr(nlopt, "invalid_argument", ValueError), ValueError)):
            # nlopt.invalid_argument exists from NLopt 2.9; older ones raise ValueError
            raise UserInputError(f"options: nlopt:{algorithm} rejected its settings ({exc})") from None
        else:  # NLOPT_FAILURE (a bare RuntimeError), out of memory, ...
            detail = str(exc).strip() or "generic failure"
            ev.info["message"] = (f"nlopt: {detail} ({type(exc).__name__}); an inconsistent "
                                  f"gradient or an unsuitable setting is the usual cause")
            return "failed"
    if raised:
        raise raised[0]
    ev.info["nlopt_result"] = int(code) if code is not None else None
    return _stop_reason(nlopt, code, own_limit)
