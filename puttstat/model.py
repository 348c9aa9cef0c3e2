"""The stroke model of the golf paper: a sum of K sinusoids of the frame number.

``x(t) = sum_k a_k sin(b_k t + c_k)`` (cm; ``t`` in frames from address; golf paper Sect. 6,
Fig. 5), K = 3 by default. :func:`bounds`: the paper's box (Sect. 6.1: ``a_k in [0, 35]``,
``b_1 in [0, 0.03]``, ``b_2, b_3 in [0, 0.05]``, ``c_k in [-pi, pi]``, per frame at 210 fps
and scaled for other frame rates); :func:`canonical`: one representative of each curve
(positive amplitudes, wrapped phases, components 2..K sorted by frequency);
:func:`stroke_problem`: the MSE problem with its analytic Jacobian and linear part
(``beta = (a_k cos c_k, a_k sin c_k)`` for fixed frequencies). The rules in full, and how
batches are evaluated fast: ``docs/puttstat.md`` (The stroke model).

Examples
--------
>>> import numpy as np
>>> x = np.array([10.0, 0.02, 0.0, 2.0, 0.04, 1.0, 1.0, 0.03, -1.0])
>>> curve(x, np.array([0.0, 50.0])).round(3).tolist()
[0.841, 9.176]
>>> canonical(np.array([-1.0, 0.02, 0.5])).round(4).tolist()
[1.0, 0.02, -2.6416]
"""
from __future__ import annotations

import math

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.problem import LinearPart, Problem

__all__ = [
    "positive_number",
    "DEFAULT_FPS",
    "FPS_RANGE",
    "check_fps",
    "MAX_COMPONENTS",
    "check_components",
    "A_MAX",
    "bounds",
    "param_names",
    "as_params",
    "curve",
    "curve_derivative",
    "jacobian",
    "canonical",
    "frequency_scale",
    "rescale_frame_rate",
    "to_linear",
    "from_linear",
    "stroke_problem",
]

#: the golf paper's camera (Sect. 3.2) records 210 frames per second; the model's bounds
#: are defined at this rate (the one definition in puttstat)
DEFAULT_FPS = 210.0
#: frame rates accepted (frames per second): a stroke lasts about a second, so below 1 fps it
#: is not sampled at all, and no camera filming a putt records a million frames a second;
#: outside, the frequency bounds (which scale with the rate) and the times ``frame / fps``
#: overflow or vanish (a typo such as 2e10 for 210 is named, not computed with)
FPS_RANGE = (1.0, 1e6)
#: the largest number of sinusoids supported
MAX_COMPONENTS = 4
#: the paper's amplitude bound (cm)
A_MAX = 35.0
_B1_MAX = 0.03
_B_MAX = 0.05


def check_components(components: int) -> int:
    """The number of sinusoids per stroke, checked: an integer 1..:data:`MAX_COMPONENTS`.

    Parameters
    ----------
    components : int

    Returns
    -------
    int

    Raises
    ------
    UserInputError
        For anything else (``2.5``, ``"3"``, ``0``, ``5``).

    Examples
    --------
    >>> check_components(3)
    3
    """
    try:
        k = int(components)
    except (TypeError, ValueError):
        raise UserInputError(f"components: expected an integer 1..{MAX_COMPONENTS}, got {components!r}",
                             parameter="components") from None
    if k != components or not 1 <= k <= MAX_COMPONENTS:
        raise UserInputError(f"components: expected an integer 1..{MAX_COMPONENTS}, got {components!r}",
                             parameter="components")
    return k


def positive_number(value, name: str, unit: str = "", *, within: tuple[float, float] | None = None) -> float:
    """A user's value as a positive finite float (an option, a config field, an argument).

    Parameters
    ----------
    value : float or str
        The value as given.
    name : str
        The parameter or field named by the error; a parameter's name (an identifier: ``"fps"``,
        or identifiers joined by `` / ``, then perhaps a parenthesis: ``"reference_px / reference_mm
        (117 px per 585 mm)"``) is the error's ``parameter``, which a command line names by its flag.
    unit : str, optional
        Said in the error (``"seconds"``: "a positive number of seconds").
    within : (float, float), optional
        The range of values that make sense (both ends included): a value outside it is
        refused too (a typo of the exponent, a value that would overflow the computation).

    Returns
    -------
    float

    Raises
    ------
    UserInputError
        ``NAME must be a positive number[ of UNIT], got VALUE`` for anything else, or
        ``NAME must be between LO and HI[ UNIT], got VALUE`` outside ``within``.

    Examples
    --------
    >>> positive_number("2.5", "px_per_cm")
    2.5
    >>> positive_number(2e10, "fps", within=(1, 1e6))
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: fps must be between 1 and 1e+06, got 20000000000.0
    """
    try:
        f = math.nan if isinstance(value, bool) else float(value)   # JSON's true is no number
    except (TypeError, ValueError):
        f = math.nan
    head = name.split(" (")[0]
    parameter = head if all(part.isidentifier() for part in head.split(" / ")) else None
    if within is not None and f > 0 and not within[0] <= f <= within[1]:  # +inf included
        raise UserInputError(f"{name} must be between {within[0]:g} and {within[1]:g}{' ' + unit if unit else ''}, "
                             f"got {value!r}", parameter=parameter)
    if not (math.isfinite(f) and f > 0):
        raise UserInputError(f"{name} must be a positive number{' of ' + unit if unit else ''}, got {value!r}",
                             parameter=parameter)
    return f


def check_fps(fps, name: str = "fps") -> float:
    """A frame rate: a positive number within :data:`FPS_RANGE`.

    Parameters
    ----------
    fps : float or str
        The value as given.
    name : str
        The parameter or field named by the error (``"fps"``, ``"config.json: fps"``).

    Returns
    -------
    float

    Raises
    ------
    UserInputError
        Not a number, not positive, or outside :data:`FPS_RANGE`.

    Examples
    --------
    >>> check_fps("120")
    120.0
    """
    return positive_number(fps, name, "frames per second", within=FPS_RANGE)


def frequency_scale(fps: float = DEFAULT_FPS) -> float:
    """The factor ``210 / fps`` that turns a per-frame frequency at the paper's 210 fps into
    the same physical frequency per frame at ``fps``.

    Parameters
    ----------
    fps : float
        Frame rate.

    Returns
    -------
    float

    Raises
    ------
    UserInputError
        A frame rate that is not a positive number.

    Examples
    --------
    >>> frequency_scale(120.0), frequency_scale(210.0)
    (1.75, 1.0)
    """
    return DEFAULT_FPS / check_fps(fps)


def bounds(components: int = 3, fps: float = DEFAULT_FPS) -> np.ndarray:
    """Bounds ``(3K, 2)`` in the order ``a1, b1, c1, a2, ...`` (see the module docstring).

    Parameters
    ----------
    components : int
        Number of sinusoids ``K``.
    fps : float
        Frame rate of the cloud: the frequency bounds (per frame) are the paper's times
        ``210 / fps`` (the same bounds in rad/s).

    Returns
    -------
    ndarray, shape (3K, 2)

    Examples
    --------
    >>> bounds(3)[:, 1].round(2).tolist()
    [35.0, 0.03, 3.14, 35.0, 0.05, 3.14, 35.0, 0.05, 3.14]
    >>> bounds(3, fps=120.0)[1::3, 1].round(4).tolist()
    [0.0525, 0.0875, 0.0875]
    """
    k = check_components(components)
    scale = frequency_scale(fps)
    rows = []
    for i in range(k):
        bmax = _B1_MAX if (i == 0 and k >= 2) else _B_MAX
        rows += [(0.0, A_MAX), (0.0, bmax * scale), (-math.pi, math.pi)]
    return np.array(rows, dtype=float)


def theta_bounds(components: int = 3, fps: float = DEFAULT_FPS) -> np.ndarray:
    """Bounds ``(K, 2)`` of the frequencies only (per frame at ``fps``).

    Parameters
    ----------
    components : int
        K, 1..4.
    fps : float
        Frame rate.

    Returns
    -------
    ndarray, shape (K, 2)
    """
    return bounds(components, fps)[1::3]


def rescale_frame_rate(x, from_fps: float, to_fps: float) -> np.ndarray:
    """The same physical curve per frame at ``to_fps``: frequencies times ``from_fps / to_fps``.

    ``curve(rescale_frame_rate(x, f0, f1), t * f1 / f0) == curve(x, t)``; amplitudes and
    phases are unchanged. One ``(3K,)`` vector or a batch ``(n, 3K)``.

    Parameters
    ----------
    x : array_like, shape (3K,) or (n, 3K)
        Parameters per frame at ``from_fps``.
    from_fps, to_fps : float
        Frame rates.

    Returns
    -------
    ndarray
        A copy with the frequencies rescaled.

    Examples
    --------
    >>> rescale_frame_rate(np.array([10.0, 0.02, 0.5]), 210.0, 120.0).round(4).tolist()
    [10.0, 0.035, 0.5]
    """
    x = np.array(x, dtype=float)
    as_params(x)[..., 1] *= frequency_scale(to_fps) / frequency_scale(from_fps)
    return x


def param_names(components: int = 3) -> list[str]:
    """``["a1", "b1", "c1", "a2", ...]``.

    Parameters
    ----------
    components : int
        K, 1..4.

    Returns
    -------
    list of str

    Examples
    --------
    >>> param_names(2)
    ['a1', 'b1', 'c1', 'a2', 'b2', 'c2']
    """
    k = check_components(components)
    return [f"{p}{i + 1}" for i in range(k) for p in "abc"]


def as_params(x) -> np.ndarray:
    """View a flat ``(..., 3K)`` parameter array as ``(..., K, 3)`` (columns a, b, c).

    Parameters
    ----------
    x : array_like, shape (..., 3K)
        Flat parameters ``a1, b1, c1, a2, ...``.

    Returns
    -------
    ndarray, shape (..., K, 3)

    Raises
    ------
    UserInputError
        The last axis is not a positive multiple of 3.
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1] % 3 or x.shape[-1] == 0:
        raise UserInputError(f"parameters: expected 3K values (a, b, c per sinusoid), got {x.shape[-1]}")
    return x.reshape(x.shape[:-1] + (x.shape[-1] // 3, 3))


def _split(x):
    p = as_params(x)
    return p[..., 0], p[..., 1], p[..., 2]


def curve(x, t) -> np.ndarray:
    """Evaluate the model at times ``t`` (frames) for one ``(3K,)`` or a batch ``(n, 3K)``.

    Returns shape ``t.shape`` for one parameter vector and ``(n, len(t))`` for a batch.

    Parameters
    ----------
    x : array_like, shape (3K,) or (n, 3K)
        Parameters.
    t : array_like
        Frames.

    Returns
    -------
    ndarray
        Position in cm.

    Examples
    --------
    >>> curve(np.array([[1.0, 0.0, np.pi / 2], [2.0, 0.0, np.pi / 2]]), np.arange(2.0)).tolist()
    [[1.0, 1.0], [2.0, 2.0]]
    """
    a, b, c = _split(x)
    t = np.asarray(t, dtype=float)
    arg = b[..., :, None] * t + c[..., :, None]
    if t.ndim != 1:
        return np.einsum("...k,...km->...m", a, np.sin(arg))
    return (a[..., None, :] @ np.sin(arg))[..., 0, :]


def curve_derivative(x, t, order: int = 1) -> np.ndarray:
    """``d^order x / dt^order`` (cm per frame^order), shapes as :func:`curve`.

    Parameters
    ----------
    x : array_like, shape (3K,) or (n, 3K)
        Parameters.
    t : array_like
        Frames.
    order : int
        Order of the derivative.

    Returns
    -------
    ndarray
        The derivative, shaped as :func:`curve`'s result.
    """
    a, b, c = _split(x)
    t = np.asarray(t, dtype=float)
    arg = b[..., :, None] * t + c[..., :, None] + order * (math.pi / 2)
    return np.einsum("...k,...km->...m", a * b ** order, np.sin(arg))


def jacobian(x, t) -> np.ndarray:
    """Analytic Jacobian ``d x(t) / d params`` of one parameter vector: shape ``(m, 3K)``.

    Columns per sinusoid: ``sin(bt + c)``, ``a t cos(bt + c)``, ``a cos(bt + c)``.

    Parameters
    ----------
    x : array_like, shape (3K,)
        Parameters.
    t : array_like, shape (m,)
        Frames.

    Returns
    -------
    ndarray, shape (m, 3K)

    Examples
    --------
    >>> jacobian(np.array([2.0, 0.1, 0.0]), np.array([0.0, 1.0])).round(4).tolist()
    [[0.0, 0.0, 2.0], [0.0998, 1.99, 1.99]]
    """
    a, b, c = _split(np.asarray(x, dtype=float))
    t = np.asarray(t, dtype=float)
    arg = b[:, None] * t + c[:, None]           # (K, m)
    s, co = np.sin(arg), np.cos(arg)
    J = np.empty((t.size, 3 * a.size))
    J[:, 0::3] = s.T
    J[:, 1::3] = (a[:, None] * t * co).T
    J[:, 2::3] = (a[:, None] * co).T
    return J


def _wrap(c):
    return np.mod(c + math.pi, 2 * math.pi) - math.pi


def canonical(x) -> np.ndarray:
    """The canonical representative of one ``(3K,)`` or a batch ``(n, 3K)`` of parameters.

    See the module docstring for the rules. The result draws the same curve, is inside
    :func:`bounds` whenever ``|a_k| <= 35`` and the frequencies are, and
    ``canonical(canonical(x)) == canonical(x)``.

    Parameters
    ----------
    x : array_like, shape (3K,) or (n, 3K)
        Parameters in any representation.

    Returns
    -------
    ndarray
        The canonical parameters, same shape.

    Examples
    --------
    >>> canonical(np.array([1.0, 0.01, 0.0, 1.0, 0.04, 0.0, -2.0, 0.02, 3.5])).round(4).tolist()
    [1.0, 0.01, 0.0, 2.0, 0.02, 0.3584, 1.0, 0.04, 0.0]
    """
    x = np.array(x, dtype=float)
    one = x.ndim == 1
    p = as_params(np.atleast_2d(x)).copy()
    a, b, c = p[..., 0], p[..., 1], p[..., 2]
    neg = a < 0
    a[neg] = -a[neg]
    c[neg] += math.pi
    c[:] = _wrap(c)
    # a constant component (b == 0) is a_k sin c_k: keep its value, phase +-pi/2
    const = b == 0
    if const.any():
        value = a[const] * np.sin(c[const])
        a[const] = np.abs(value)
        c[const] = np.where(value < 0, -math.pi / 2, math.pi / 2)
    zero = a == 0
    c[zero] = 0.0
    c[:] = _wrap(c)
    k = p.shape[-2]
    if k >= 3:
        first = 1  # component 1 has its own frequency bound
        sub = p[:, first:, :]
        b_sub = sub[..., 1]
        unsorted = ~np.all(b_sub[:, 1:] > b_sub[:, :-1], axis=-1)   # (ties need the full key)
        if unsorted.any():
            s = sub[unsorted]
            order = np.lexsort((s[..., 2], s[..., 0], s[..., 1]), axis=-1)
            sub[unsorted] = np.take_along_axis(s, order[..., None], axis=1)
    out = p.reshape(p.shape[0], -1)
    return out[0] if one else out


def to_linear(x) -> tuple[np.ndarray, np.ndarray]:
    """Split full parameters into ``theta = (b_k)`` and ``beta = (a_k cos c_k, a_k sin c_k)_k``.

    Works on one vector or a batch.

    Parameters
    ----------
    x : array_like, shape (..., 3K)
        Parameters.

    Returns
    -------
    theta : ndarray, shape (..., K)
        The frequencies.
    beta : ndarray, shape (..., 2K)
        The linear coefficients.
    """
    a, b, c = _split(x)
    beta = np.stack([a * np.cos(c), a * np.sin(c)], axis=-1)
    return b.copy(), beta.reshape(beta.shape[:-2] + (-1,))


def from_linear(theta, beta) -> np.ndarray:
    """Full canonical parameters from frequencies and linear coefficients (one or a batch).

    Parameters
    ----------
    theta : array_like, shape (..., K)
        Frequencies.
    beta : array_like, shape (..., 2K)
        Linear coefficients ``(a_k cos c_k, a_k sin c_k)`` per sinusoid.

    Returns
    -------
    ndarray, shape (..., 3K)
        Canonical parameters.
    """
    theta = np.asarray(theta, dtype=float)
    beta = np.asarray(beta, dtype=float)
    al = beta[..., 0::2]
    be = beta[..., 1::2]
    x = np.empty(theta.shape[:-1] + (3 * theta.shape[-1],))
    x[..., 0::3] = np.hypot(al, be)
    x[..., 1::3] = theta
    x[..., 2::3] = np.arctan2(be, al)
    return canonical(x)


class _IntegerTimes:
    """exp(i b t) at non-negative integer times ``t`` by blocks: ``t = B * hi + lo`` and
    ``exp(i b t) = exp(i b B hi) * exp(i b lo)``, so a frequency costs ``~2 sqrt(T)``
    sines instead of ``len(t)`` (exact to rounding)."""

    def __init__(self, t: np.ndarray):
        idx = t.astype(np.int64)
        self.block = max(1, int(math.ceil(math.sqrt(idx.max() + 1))))
        self.lo = idx % self.block
        self.hi = idx // self.block
        self.j_lo = np.arange(self.block, dtype=float)
        self.j_hi = np.arange(int(self.hi.max()) + 1, dtype=float) * self.block

    @staticmethod
    def usable(t: np.ndarray) -> bool:
        return t.size > 0 and bool(np.all(t >= 0) and np.all(t == np.round(t))) and t.max() < 2**31

    def expi(self, b: np.ndarray) -> np.ndarray:
        """``exp(i b t)``: shape ``b.shape + (len(t),)``."""
        e_lo = np.exp(1j * (b[..., None] * self.j_lo))
        e_hi = np.exp(1j * (b[..., None] * self.j_hi))
        return e_hi[..., self.hi] * e_lo[..., self.lo]

    def sin_cos(self, b: np.ndarray) -> np.ndarray:
        """The design ``[sin(b_1 t), cos(b_1 t), sin(b_2 t), ...]``: shape ``b.shape[:-1] +
        (len(t), 2K)`` for frequencies ``b[..., K]``, the same numbers as :meth:`expi`'s
        imaginary and real parts. ``sin + i cos = i conj(exp(i b t))`` is laid out in memory
        as the interleaved real pair ``(sin, cos)``, so the complex product of the blocks
        *is* the design (a view: no stacking or transposing copies)."""
        e_lo = 1j * np.conj(np.exp(1j * (b[..., None, :] * self.j_lo[:, None])))   # (..., block, K)
        e_hi = np.conj(np.exp(1j * (b[..., None, :] * self.j_hi[:, None])))
        prod = np.take(e_hi, self.hi, axis=-2) * np.take(e_lo, self.lo, axis=-2)    # (..., m, K)
        return prod.view(np.float64)


def _design(t: np.ndarray):
    fast = _IntegerTimes(t) if _IntegerTimes.usable(t) else None

    def design(theta):
        if fast is not None:
            return fast.sin_cos(np.asarray(theta, dtype=float))   # (..., m, 2K): sin, cos
        theta = np.asarray(theta, dtype=float)
        arg = theta[..., None, :] * t[:, None]                  # (..., m, K)
        A = np.stack([np.sin(arg), np.cos(arg)], axis=-1)       # (..., m, K, 2)
        return A.reshape(arg.shape[:-1] + (2 * theta.shape[-1],))
    return design


def _column_derivative(t: np.ndarray, components: int):
    """Each design column's derivative in its own frequency, from the design itself:
    ``d sin(b_k t) / db_k = t cos(b_k t)``, ``d cos(b_k t) / db_k = -t sin(b_k t)``, shape
    ``(n, m, 2K)`` (``LinearPart.column_derivative``)."""
    swap = np.arange(2 * components) ^ 1                         # sin <-> cos of each pair
    signed_t = t[:, None] * np.tile([1.0, -1.0], components)

    def derivative(theta, A):
        return np.asarray(A, dtype=float)[..., swap] * signed_t
    return derivative


def _check_data(frames, x_cm, components: int, name: str):
    t = np.asarray(frames, dtype=float)
    y = np.asarray(x_cm, dtype=float)
    where = f"{name}: " if name else ""
    if t.ndim != 1 or t.shape != y.shape:
        raise UserInputError(f"{where}frames and x_cm must be 1-D arrays of equal length")
    bad = ~(np.isfinite(t) & np.isfinite(y))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise UserInputError(f"{where}point {i + 1}: frame or x_cm is NaN or infinite")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise UserInputError(f"{where}point {i + 1}: frames must be strictly increasing "
                             f"(frame {t[i]:g} after {t[i - 1]:g})")
    d = 3 * components
    if t.size < d + 1:
        raise UserInputError(f"{where}{t.size} detected points, but a {components}-sinusoid model "
                             f"has {d} parameters: need at least {d + 1} points")
    return t, y


def stroke_problem(frames, x_cm, components: int = 3, *, name: str = "",
                   fps: float = DEFAULT_FPS) -> Problem:
    """The least-squares problem of one stroke: MSE of the K-sinusoid model.

    Parameters
    ----------
    frames : array_like
        Frame numbers of the detected points (frame 0 = address).
    x_cm : array_like
        Putter position (cm) at those frames.
    components : int
        Number of sinusoids ``K`` (1..4).
    name : str
        Label for errors and traces (e.g. the file name).
    fps : float
        The cloud's frame rate: the frequency bounds scale with it (:func:`bounds`).

    Returns
    -------
    swarmfit.problem.Problem
        Vectorised ``fun`` (MSE of a batch), ``residuals`` (``model - x_cm``), analytic
        ``jacobian``, ``linear`` (the separable structure; ``design``, ``to_full`` and
        ``from_full`` accept batches), ``canonical``, ``polish_bounds``,
        ``theta_exchangeable`` and ``extra`` with ``"frames"``, ``"x_cm"``,
        ``"components"``, ``"fps"``.

    Examples
    --------
    >>> t = np.arange(0.0, 200.0)
    >>> truth = np.array([20.0, 0.02, -0.3, 3.0, 0.04, 1.0, 1.0, 0.045, 0.0])
    >>> p = stroke_problem(t, curve(truth, t))
    >>> float(p.fun(truth[None, :])[0]), p.dim
    (0.0, 9)
    """
    k = check_components(components)
    t, y = _check_data(frames, x_cm, k, name)
    m = t.size
    plain_design = _design(t)
    # The last batched design is kept: a batch of full points whose frequencies are exactly
    # those rows (as variable projection evaluates them) is computed as A @ beta, the same
    # numbers as sum a sin(bt + c) without a second round of sines.
    cache: dict = {}

    def design(theta):
        A = plain_design(theta)
        if np.ndim(theta) == 2:
            cache["theta"], cache["A"] = np.array(theta, dtype=float), A
        return A

    fast = _IntegerTimes(t) if _IntegerTimes.usable(t) else None

    def batch_model(X):
        th = cache.get("theta")
        if th is not None and th.shape == (X.shape[0], k) and np.array_equal(X[:, 1::3], th):
            _, beta = to_linear(X)
            return (cache["A"] @ beta[:, :, None])[:, :, 0]
        if fast is not None and X.shape[0] > 1:
            P = as_params(X)
            amp = P[..., 0] * np.exp(1j * P[..., 2])               # a e^{ic}
            return (amp[:, None, :] @ fast.expi(P[..., 1]))[:, 0, :].imag
        return curve(X, t)

    def batch_residuals(X):
        return batch_model(X) - y

    def fun(X):
        R = batch_residuals(np.atleast_2d(np.asarray(X, dtype=float)))
        return np.einsum("ij,ij->i", R, R) / m

    def residuals(x):
        return curve(x, t) - y

    def jac(x):
        return jacobian(x, t)

    def grad(x):
        return (2.0 / m) * (jac(x).T @ residuals(x))

    # the box a_k in [0, 35] is the ball |(a_k cos c_k, a_k sin c_k)| <= 35 of the linear part
    norm_bounds = [((2 * i, 2 * i + 1), A_MAX) for i in range(k)]
    linear = LinearPart(y=y, design=design, theta_bounds=theta_bounds(k, fps), to_full=from_linear,
                        from_full=to_linear, batched=True, norm_bounds=norm_bounds,
                        column_derivative=_column_derivative(t, k),
                        column_owner=np.repeat(np.arange(k), 2), in_box=True)
    b = bounds(k, fps)
    polish = b.copy()
    polish[0::3] = (-A_MAX, A_MAX)
    polish[2::3] = (-2 * math.pi, 2 * math.pi)
    extra = {"frames": t, "x_cm": y, "components": k, "fps": float(fps)}
    return Problem(fun=fun, bounds=b, names=param_names(k), residuals=residuals, jacobian=jac,
                   grad=grad, scale=1.0 / m, linear=linear, name=name or f"stroke-K{k}",
                   extra=extra, canonical=canonical, polish_bounds=polish,
                   theta_exchangeable=[list(range(1, k))] if k >= 3 else [])
