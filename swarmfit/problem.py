"""A minimisation problem: bounds, names and a vectorised objective.

Optionally a problem carries residuals and their Jacobian (least-squares methods use
them, and an objective ``scale * sum(r**2)`` is derived from them), an analytic
gradient, and a *linear part* (``linear``) that marks the problem as separable so that
profiling / variable projection or analytic marginalisation can use it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .errors import UserInputError

__all__ = ["Problem", "LinearPart", "as_problem", "check_bounds"]

ArrayFun = Callable[[np.ndarray], np.ndarray]


def check_bounds(bounds: Any, allow_infinite: bool = False) -> np.ndarray:
    """Validate ``bounds``; return a ``(d, 2)`` array of ``(low, high)`` rows.

    Parameters
    ----------
    bounds : array_like, shape (d, 2), or scipy.optimize.Bounds
        ``(low, high)`` pairs, or an object with array ``lb`` and ``ub`` (SciPy's ``Bounds``;
        its ``keep_feasible`` is implied: every method keeps to the box).
    allow_infinite : bool
        Accept ``-inf`` lows and ``+inf`` highs (for local methods; see :func:`swarmfit.minimize`).

    Returns
    -------
    ndarray, shape (d, 2)

    Examples
    --------
    >>> check_bounds([(-1, 1), (0, 2)]).shape
    (2, 2)
    >>> from scipy.optimize import Bounds
    >>> check_bounds(Bounds([0, -np.inf], [1, np.inf]), allow_infinite=True).tolist()
    [[0.0, 1.0], [-inf, inf]]
    >>> check_bounds([(1, -1)])
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: bounds[0]: low 1.0 is not below high -1.0
    """
    if bounds is None:
        raise UserInputError("bounds: required, a sequence of (low, high) pairs")
    b = _bounds_array(bounds)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
        raise UserInputError(f"bounds: expected a sequence of (low, high) pairs, got shape {b.shape}")
    for i, (lo, hi) in enumerate(b):
        finite = np.isfinite(lo) and np.isfinite(hi)
        if not finite and not (allow_infinite and lo < np.inf and hi > -np.inf):
            raise UserInputError(f"bounds[{i}]: ({lo}, {hi}) must be finite numbers")
        if not lo < hi:
            raise UserInputError(f"bounds[{i}]: low {lo} is not below high {hi}")
    return b


def _bounds_array(bounds: Any) -> np.ndarray:
    """``(d, 2)`` floats from pairs or from a ``Bounds``-like object (``lb``, ``ub``)."""
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lb, ub = np.asarray(bounds.lb, dtype=float), np.asarray(bounds.ub, dtype=float)
        if lb.ndim != 1 or lb.shape != ub.shape:
            raise UserInputError(f"bounds: a Bounds object needs lb and ub arrays of one length "
                                 f"(the dimension), got shapes {lb.shape} and {ub.shape}")
        return np.column_stack([lb, ub])
    try:
        return np.asarray(bounds, dtype=float)
    except (TypeError, ValueError) as exc:
        raise UserInputError(f"bounds: not a sequence of (low, high) number pairs ({exc})") from None


@dataclass
class LinearPart:
    """The separable structure of a least-squares model ``y ~ A(theta) @ beta``.

    For fixed nonlinear parameters ``theta`` the model is linear in ``beta``, so
    ``beta`` can be solved exactly (variable projection) or marginalised analytically
    (Bretthorst) and only ``theta`` needs searching or sampling.

    Parameters
    ----------
    y : ndarray, shape (m,)
        The data the residuals ``y - A(theta) @ beta`` are taken against.
    design : callable
        ``design(theta) -> A`` of shape ``(m, p)``; ``design`` of a batch
        ``theta[n, k]`` may return ``(n, m, p)`` when ``batched`` is true.
    theta_bounds : array_like, shape (k, 2)
        Bounds of the nonlinear parameters.
    to_full : callable
        ``to_full(theta, beta) -> x``: the problem's full parameter vector.
    from_full : callable
        ``from_full(x) -> (theta, beta)``.
    batched : bool
        Whether ``design`` accepts a batch of ``theta``.
    norm_bounds : sequence of (indices, radius), optional
        Pairs of ``beta`` whose Euclidean norm is bounded: ``|beta[(i, j)]| <= radius``.
        A sinusoid ``a sin(bt + c) = a cos c sin bt + a sin c cos bt`` with ``0 <= a <= R``
        is the group ``(a cos c, a sin c)`` with radius ``R``: the full problem's box on
        ``a`` is then exactly this ball, and variable projection solves the constrained
        linear problem (:func:`swarmfit.optimisers.varpro.project`). Pairs are disjoint.
    design_derivative : callable, optional
        ``design_derivative(theta, A) -> dA`` of shape ``(n, k, m, p)``: the derivative of
        the design of a batch ``theta[n, k]`` (``A`` is its design, passed to save work)
        with respect to each nonlinear parameter. Variable projection then polishes
        ``theta`` with the exact Jacobian of the projected residuals (Golub & Pereyra);
        without it, forward differences are used.
    column_derivative : callable, optional
        With ``column_owner``: ``column_derivative(theta, A) -> D`` of shape ``(n, m, p)``,
        each design column's derivative with respect to its owner,
        ``D[:, :, j] = dA[:, :, j] / d theta[owner[j]]`` (zero for columns that own none).
        The compact form of ``design_derivative`` (whose other entries are zero), preferred
        when both are given.
    column_owner : sequence of int, optional
        For each design column, the one nonlinear parameter it depends on (``-1``: none),
        e.g. ``[0, 0, 1, 1]`` for ``sin(b_1 t), cos(b_1 t), sin(b_2 t), cos(b_2 t)``. Then a
        grid of ``theta`` can be screened from inner products of columns alone
        (:func:`swarmfit.optimisers.varpro` ``search="grid"``).
    in_box : bool
        Whether ``to_full(theta, beta)`` lies in the problem's box (to rounding) whenever
        ``theta`` is within ``theta_bounds`` and every norm bound holds -- true for
        amplitude-phase pairs whose amplitude bound is their norm bound. Variable
        projection then accounts projected points without building each one.
    inside_bounds : callable, optional
        For posteriors (:func:`swarmfit.posterior.sample_posterior`, ``mode="marginal"``):
        a fast ``inside_bounds(theta[n, k], beta[n, N, p]) -> bool[n, N]``, whether the full
        parameters of ``(theta, beta)`` are inside the problem's bounds (default:
        ``to_full`` and the bounds).
    bounded : bool
        For posteriors: whether the prior of the linear part is truncated to the problem's
        bounds (default True). False treats those bounds as the optimiser's search box
        only: draws of the full parameters may then leave it (the bounds of ``theta``
        always hold).
    truncation_draws : int
        For posteriors: 0 (default) samples the untruncated ``theta`` marginal and rejects
        conditional draws outside the bounds (exact, wasteful when much of the mass lies
        outside). ``N > 0`` multiplies the ``theta`` marginal by the probability that the
        conditional draw is inside the bounds, estimated with ``N`` common random draws
        per evaluation (Monte Carlo error ``~ sqrt(P (1 - P) / N)`` of that factor), and
        draws each kept ``theta``'s linear part from the truncated conditional: far better
        conditioned when the optimum sits on a bound of the full parameters.

    Examples
    --------
    >>> lin = LinearPart(y=[1.0, 2.0], design=lambda th: np.ones((2, 2)), theta_bounds=[(0, 1)],
    ...                  to_full=None, from_full=None, norm_bounds=[([0, 1], 35.0)])
    >>> lin.group_index[0].tolist(), lin.group_radius.tolist()
    ([0, 1], [35.0])
    """

    y: np.ndarray
    design: Callable[[np.ndarray], np.ndarray]
    theta_bounds: Any
    to_full: Callable[[np.ndarray, np.ndarray], np.ndarray]
    from_full: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
    batched: bool = False
    norm_bounds: Any = None
    design_derivative: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    column_derivative: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    column_owner: Any = None
    in_box: bool = False
    inside_bounds: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    bounded: bool = True
    truncation_draws: int = 0
    owner_matrix: np.ndarray | None = field(default=None, init=False, repr=False)
    group_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int), init=False, repr=False)
    group_radius: np.ndarray = field(default_factory=lambda: np.empty(0), init=False, repr=False)

    def __post_init__(self) -> None:
        self.y = np.asarray(self.y, dtype=float)
        self.theta_bounds = check_bounds(self.theta_bounds)
        self.group_index, self.group_radius = _check_norm_bounds(self.norm_bounds)
        if self.column_owner is not None:
            owner = np.asarray(self.column_owner, dtype=int).ravel()
            k = self.theta_bounds.shape[0]
            if owner.size == 0 or owner.min() < -1 or owner.max() >= k:
                raise UserInputError(f"column_owner: expected one index in -1..{k - 1} per design column")
            self.column_owner = owner
            self.owner_matrix = (owner[:, None] == np.arange(k)).astype(float)   # (p, k) one-hot
        elif self.column_derivative is not None:
            raise UserInputError("column_derivative: needs column_owner (which parameter owns each column)")
        if isinstance(self.truncation_draws, bool) or not isinstance(self.truncation_draws, (int, np.integer)) \
                or self.truncation_draws < 0:
            raise UserInputError(f"truncation_draws: expected an integer >= 0, got {self.truncation_draws!r}")


def _check_norm_bounds(norm_bounds: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(J, 2)`` pair indices and ``(J,)`` radii."""
    if norm_bounds is None:
        return np.zeros((0, 2), dtype=int), np.empty(0)
    index, radius, seen = [], [], set()
    for j, group in enumerate(norm_bounds):
        try:
            idx, r = group
            idx = np.asarray(idx, dtype=int).ravel()
            r = float(r)
        except (TypeError, ValueError):
            raise UserInputError(f"norm_bounds[{j}]: expected (indices, radius)") from None
        if idx.size != 2 or not (np.isfinite(r) and r > 0):
            raise UserInputError(f"norm_bounds[{j}]: needs two indices (a pair a cos c, a sin c) "
                                 f"and a positive finite radius")
        if seen & set(idx.tolist()):
            raise UserInputError(f"norm_bounds[{j}]: groups must be disjoint")
        seen |= set(idx.tolist())
        index.append(idx)
        radius.append(r)
    return np.array(index, dtype=int).reshape(-1, 2), np.array(radius)


@dataclass
class Problem:
    """A box-bounded minimisation problem.

    Parameters
    ----------
    fun : callable
        Vectorised objective ``fun(X) -> F`` with ``X`` of shape ``(n, d)`` and ``F`` of
        shape ``(n,)``.
    bounds : array_like, shape (d, 2)
        ``(low, high)`` per dimension.
    names : list of str, optional
        Parameter names (default ``x0, x1, ...``).
    residuals : callable, optional
        ``residuals(x) -> r`` for one point, shape ``(m,)``; the objective is
        ``scale * sum(r**2)``.
    jacobian : callable, optional
        ``jacobian(x) -> J`` of the residuals, shape ``(m, d)``.
    grad : callable, optional
        Gradient of ``fun`` at one point, shape ``(d,)``.
    scale : float
        Factor between ``sum(r**2)`` and ``fun`` (``1/m`` for a mean squared error).
    linear : LinearPart, optional
        The separable structure of a least-squares model (used by variable projection
        and by posteriors that marginalise the linear coefficients).
    name : str
        A label for tables and traces.
    canonical : callable, optional
        ``canonical(X[n, d]) -> X'``: a map onto an equivalent point inside the bounds with
        identical residuals (a symmetry of the model, e.g. a sinusoid's sign and phase
        wrap). Variable projection's final polish then runs in ``polish_bounds``.
    polish_bounds : array_like, shape (d, 2), optional
        With ``canonical``: a wider box where the residual and Jacobian formulas stay
        valid and ``canonical`` maps back inside ``bounds``, so a polish can cross a phase
        wrap or an amplitude's sign without stopping at an artificial wall.
    theta_exchangeable : list of list of int
        Groups of the linear part's nonlinear parameters whose order does not matter
        (e.g. the frequencies of components that share their bounds): variable projection
        searches each group in increasing order only.
    extra : dict
        Anything else a caller wants to carry (benchmarks record ``"f_opt"``,
        ``"x_opt"``).
    allow_infinite : bool
        Accept infinite bounds (``-inf`` lows, ``+inf`` highs): only local methods of
        :func:`swarmfit.minimize` take such a problem, from an ``x0``; posteriors, studies and
        the swarm methods need a finite box.

    Examples
    --------
    >>> import numpy as np
    >>> p = Problem(lambda X: (X ** 2).sum(axis=1), [(-1, 1)] * 3, name="sphere")
    >>> p.dim, p.fun(np.zeros((2, 3))).tolist()
    (3, [0.0, 0.0])
    """

    fun: ArrayFun
    bounds: Any
    names: list[str] | None = None
    residuals: Callable[[np.ndarray], np.ndarray] | None = None
    jacobian: Callable[[np.ndarray], np.ndarray] | None = None
    grad: Callable[[np.ndarray], np.ndarray] | None = None
    scale: float = 1.0
    linear: LinearPart | None = None
    name: str = "problem"
    extra: dict = field(default_factory=dict)
    canonical: Callable[[np.ndarray], np.ndarray] | None = None
    polish_bounds: Any = None
    theta_exchangeable: list[list[int]] = field(default_factory=list)
    allow_infinite: bool = False

    def __post_init__(self) -> None:
        self.bounds = check_bounds(self.bounds, allow_infinite=self.allow_infinite)
        if self.polish_bounds is not None:
            self.polish_bounds = check_bounds(self.polish_bounds)
            if self.polish_bounds.shape != self.bounds.shape:
                raise UserInputError(f"polish_bounds: shape {self.polish_bounds.shape}, expected {self.bounds.shape}")
        self.theta_exchangeable = [[int(i) for i in group] for group in self.theta_exchangeable]
        if self.names is None:
            self.names = [f"x{i}" for i in range(self.dim)]
        if len(self.names) != self.dim:
            raise UserInputError(f"names: {len(self.names)} names for {self.dim} parameters")

    @property
    def dim(self) -> int:
        """Number of parameters."""
        return int(self.bounds.shape[0])

    @property
    def lower(self) -> np.ndarray:
        return self.bounds[:, 0]

    @property
    def upper(self) -> np.ndarray:
        return self.bounds[:, 1]

    @property
    def has_residuals(self) -> bool:
        return self.residuals is not None

    @classmethod
    def from_residuals(
        cls,
        residuals: Callable[[np.ndarray], np.ndarray],
        bounds: Any,
        *,
        jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
        batch_residuals: Callable[[np.ndarray], np.ndarray] | None = None,
        scale: float | str = "mean",
        **kwargs: Any,
    ) -> "Problem":
        """Build a least-squares problem ``f(x) = scale * sum(residuals(x)**2)``.

        ``scale="mean"`` divides by the number of residuals (a mean squared error).
        ``batch_residuals(X) -> R`` of shape ``(n, m)`` makes the objective fast.

        Parameters
        ----------
        residuals : callable
            ``residuals(x) -> r``, shape ``(m,)``.
        bounds : array_like, shape (d, 2)
        jacobian : callable, optional
            ``jacobian(x) -> J``, shape ``(m, d)``; gives ``grad`` too.
        batch_residuals : callable, optional
            ``batch_residuals(X[n, d]) -> (n, m)``.
        scale : "mean" or float
            Factor between ``sum(r**2)`` and the objective.
        **kwargs
            Other :class:`Problem` fields (``names``, ``linear``, ``name``, ``canonical``, ...).

        Returns
        -------
        Problem

        Examples
        --------
        >>> import numpy as np
        >>> t = np.arange(5.0)
        >>> p = Problem.from_residuals(lambda x: x[0] * t - 2 * t, [(0, 4)],
        ...                            jacobian=lambda x: t[:, None])
        >>> float(p.fun(np.array([[2.0]]))[0]), p.grad(np.array([3.0])).tolist()
        (0.0, [12.0])
        """
        b = check_bounds(bounds, allow_infinite=bool(kwargs.get("allow_infinite", False)))
        finite = np.isfinite(b).all(axis=1)
        mid = np.clip(0.0, b[:, 0], b[:, 1])  # a point to size the residuals at
        mid[finite] = b[finite].mean(axis=1)
        m = np.asarray(residuals(mid)).size
        factor = 1.0 / m if scale == "mean" else float(scale)

        if batch_residuals is not None:
            def fun(X: np.ndarray) -> np.ndarray:
                R = batch_residuals(X)
                return factor * np.einsum("ij,ij->i", R, R)
        else:
            def fun(X: np.ndarray) -> np.ndarray:
                out = np.empty(len(X))
                for i, x in enumerate(X):
                    r = residuals(x)
                    out[i] = factor * float(r @ r)
                return out

        grad = None
        if jacobian is not None:
            def grad(x: np.ndarray) -> np.ndarray:
                return 2.0 * factor * (jacobian(x).T @ residuals(x))

        return cls(fun=fun, bounds=b, residuals=residuals, jacobian=jacobian, grad=grad,
                   scale=factor, **kwargs)


def _loop_objective(fun: Callable[[np.ndarray], float]) -> ArrayFun:
    def vectorised(X: np.ndarray) -> np.ndarray:
        return np.array([fun(x) for x in X], dtype=float)

    vectorised.__wrapped__ = fun  # type: ignore[attr-defined]
    return vectorised


def as_problem(fun: Any, bounds: Any = None, vectorized: bool = True, name: str | None = None,
               allow_infinite: bool = False) -> Problem:
    """Turn ``fun`` (a :class:`Problem` or a callable) and ``bounds`` into a :class:`Problem`.

    Parameters
    ----------
    fun : Problem or callable
    bounds : array_like, optional
        Required with a callable; must agree with a Problem's.
    vectorized : bool
        Whether ``fun`` takes a batch ``X[n, d]``.
    name : str, optional
    allow_infinite : bool
        Accept infinite bounds (see :class:`Problem`).

    Returns
    -------
    Problem

    Examples
    --------
    >>> p = as_problem(lambda x: float(x @ x), [(-1, 1)] * 2, vectorized=False)
    >>> p.fun(np.ones((3, 2))).tolist()
    [2.0, 2.0, 2.0]
    """
    if isinstance(fun, Problem):
        if bounds is not None:
            b = check_bounds(bounds, allow_infinite=True)
            if b.shape != fun.bounds.shape or not np.array_equal(b, fun.bounds):
                raise UserInputError("bounds: given both with a Problem and as an argument, and they differ")
        return fun
    if not callable(fun):
        raise UserInputError(f"fun: expected a callable or a Problem, got {type(fun).__name__}")
    f = fun if vectorized else _loop_objective(fun)
    label = name or getattr(fun, "__name__", "problem")
    return Problem(fun=f, bounds=bounds, name=label if label != "<lambda>" else "problem",
                   allow_infinite=allow_infinite)
