"""A fitted stroke's attribution features and their covariance (its own fit uncertainty),
see :mod:`puttstat.attribution`.

By default the six phase quantities of a fitted stroke (Table 2 columns that are not sums
of others, :data:`FEATURE_NAMES`); the canonical sinusoid parameters are available too
(:func:`feature_set` ``"params"``/``"both"``; angles unwrapped around the point fit).

Examples
--------
>>> feature_set("phases")[:2]
['backswing_frames', 'neg_amplitude']
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.rng import make_rng

from ..model import curve, jacobian, param_names
from ..phases import phases_batch
from .gaussians import sym, wrap_angle

__all__ = ["FEATURE_NAMES", "FEATURE_SETS", "features_from_phases", "laplace_param_cov", "feature_set",
           "feature_covariance_from_params", "feature_jacobian", "stroke_features", "robust_cov"]

#: the default features: phase quantities that are not sums of others (see :mod:`puttstat.attribution`)
FEATURE_NAMES = (
    "backswing_frames",
    "neg_amplitude",
    "downswing_frames",
    "follow_through_frames",
    "pos_amplitude",
    "impact_speed",
)
#: the named feature sets of :func:`feature_set`
FEATURE_SETS = ("phases", "params", "both")


def features_from_phases(phases: Mapping[str, float], names: Sequence[str] = FEATURE_NAMES) -> np.ndarray:
    """The feature vector of one stroke from its phase quantities.

    Parameters
    ----------
    phases : mapping
        Phase name -> value (:func:`puttstat.phases.stroke_phases`).
    names : sequence of str
        The features, in order.

    Returns
    -------
    ndarray (len(names),)

    Examples
    --------
    >>> features_from_phases({"a": 1.0, "b": 2.0}, names=("b", "a")).tolist()
    [2.0, 1.0]
    """
    try:
        return np.array([float(phases[n]) for n in names])
    except KeyError as exc:
        raise UserInputError(f"phases: missing {exc.args[0]!r}") from None


def laplace_param_cov(x, frames, x_cm) -> np.ndarray:
    """Laplace (Gauss-Newton) covariance of a least-squares stroke fit:
    ``s^2 (J^T J)^+`` with ``J`` the model Jacobian at ``x`` and ``s^2 = RSS / (m - p)``.

    Parameters
    ----------
    x : array (3K,)
        Fitted parameters.
    frames, x_cm : array (m,)
        The fitted points.

    Returns
    -------
    ndarray (3K, 3K)

    Examples
    --------
    >>> t = np.arange(100.0)
    >>> x = np.array([10.0, 0.03, -3.0])
    >>> y = curve(x, t) + np.random.default_rng(0).normal(0, 0.5, 100)
    >>> laplace_param_cov(x, t, y).shape
    (3, 3)
    """
    x = np.asarray(x, dtype=float)
    frames = np.asarray(frames, dtype=float)
    r = curve(x, frames) - np.asarray(x_cm, dtype=float)
    m, p = len(frames), len(x)
    s2 = float(r @ r) / max(m - p, 1)
    J = jacobian(x, frames)
    return s2 * np.linalg.pinv(J.T @ J, rcond=1e-12, hermitian=True)


def feature_set(name: str, components: int = 3) -> list[str]:
    """Feature names of a named set: ``"phases"`` (:data:`FEATURE_NAMES`), ``"params"``
    (the canonical sinusoid parameters ``a1, b1, c1, ...``) or ``"both"``.

    Parameters
    ----------
    name : {"phases", "params", "both"}
    components : int
        Sinusoids per stroke.

    Returns
    -------
    list of str

    Examples
    --------
    >>> feature_set("both", 1)
    ['backswing_frames', 'neg_amplitude', 'downswing_frames', 'follow_through_frames', 'pos_amplitude',
     'impact_speed', 'a1', 'b1', 'c1']
    """
    sets = {"phases": list(FEATURE_NAMES), "params": param_names(components),
            "both": list(FEATURE_NAMES) + param_names(components)}
    if name not in sets:
        raise UserInputError(f"features: expected one of {', '.join(sets)}, got {name!r}")
    return sets[name]


def _feature_columns(params, phases, names, ref) -> np.ndarray:
    """Feature matrix ``(n, d)`` from parameter rows ``(n, 3K)`` and phase columns; angles
    ``c_k`` are unwrapped around the reference parameters ``ref`` (the point fit)."""
    params = np.atleast_2d(np.asarray(params, dtype=float))
    pn = param_names(params.shape[1] // 3)
    cols = []
    for n in names:
        if n in pn:
            j = pn.index(n)
            v = params[:, j]
            if n.startswith("c"):
                v = ref[j] + wrap_angle(v - ref[j])
            cols.append(v)
        elif n in phases:
            cols.append(np.asarray(phases[n], dtype=float).reshape(-1))
        else:
            raise UserInputError(f"features: {n!r} is neither a phase nor a parameter of a {len(pn) // 3}-sinusoid fit")
    return np.column_stack(cols)


def feature_covariance_from_params(param_draws, *, fps: float, t_max: float,
                                   names: Sequence[str] = FEATURE_NAMES, ref=None) -> tuple[np.ndarray, int]:
    """Covariance of the features over parameter draws (their phases and, for parameter
    features, the draws themselves); draws whose phases are undefined are dropped.

    Parameters
    ----------
    param_draws : array (n, 3K)
    fps : float
    t_max : float
        Last frame of the stroke's window.
    names : sequence of str
        The features.
    ref : array (3K,), optional
        Parameters the angles are unwrapped around (default the draws' mean).

    Returns
    -------
    cov : ndarray (d, d)
        :func:`robust_cov` of the usable draws' features.
    n_used : int
        Draws used.
    """
    draws = np.asarray(param_draws, dtype=float)
    ph = phases_batch(draws, fps=fps, t_max=t_max)
    ok = ph["valid"]
    ref = draws.mean(axis=0) if ref is None else np.asarray(ref, dtype=float)
    F = _feature_columns(draws, ph, names, ref)[ok]
    if len(F) < len(names) + 2:
        raise UserInputError("stroke: its phases are undefined for most plausible curves (too uncertain a fit)")
    return robust_cov(F), int(len(F))


def feature_jacobian(x, *, fps: float, t_max: float, names: Sequence[str] = FEATURE_NAMES,
                     param_cov=None) -> np.ndarray:
    """``d features / d params`` at ``x`` by central differences.

    Steps are 1 % of each parameter's standard deviation (from ``param_cov``; else
    ``1e-6`` relative), small enough that the phases stay on the same extrema.

    Parameters
    ----------
    x : array (3K,)
    fps : float
    t_max : float
        Last frame of the stroke's window.
    names : sequence of str
        The features.
    param_cov : array (3K, 3K), optional
        Parameter covariance setting the steps.

    Returns
    -------
    ndarray (d, 3K)
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    p = x.size
    if param_cov is not None:
        h = 0.01 * np.sqrt(np.clip(np.diag(param_cov), 0.0, None))
    else:
        h = np.zeros(p)
    h = np.maximum(h, 1e-6 * np.maximum(np.abs(x), 1e-3))
    X = np.vstack([x + np.diag(h), x - np.diag(h)])
    ph = phases_batch(X, fps=fps, t_max=t_max, step=0.25)
    F = _feature_columns(X, ph, names, x)
    return ((F[:p] - F[p:]) / (2 * h[:, None])).T


def stroke_features(fit, *, posterior=None, laplace: str = "delta", n_draws: int = 256, seed=0,
                    names: Sequence[str] = FEATURE_NAMES) -> tuple[np.ndarray, np.ndarray]:
    """A fitted stroke's feature vector and its covariance (its own fit uncertainty).

    The vector comes from the point fit (its phases, and its canonical parameters for
    parameter features). The covariance comes from ``posterior`` when given (its draws
    and their phases, :class:`puttstat.posterior.StrokePosterior`; draws whose phases are
    undefined are left out), otherwise from the Laplace approximation
    ``Sigma = s^2 (J^T J)^-1`` (:func:`laplace_param_cov`) propagated to the features:
    ``laplace="delta"`` (default) linearly, ``G Sigma G^T`` with ``G`` the features'
    Jacobian (:func:`feature_jacobian`); ``laplace="draws"`` pushes ``n_draws`` parameter
    draws through the phases. The sinusoids of a stroke partly cancel, so ``Sigma`` is
    wide along directions that barely change the curve near the data; draws far along
    them change the curve nonlinearly and exaggerate the phase spread, which the linear
    propagation (consistent with the curve's own uncertainty) does not.
    Angles are unwrapped around the point fit; the covariance leaves out far-tail draws
    (:func:`robust_cov`).

    Parameters
    ----------
    fit : puttstat.fit.StrokeFit
        Needs ``x`` (flat canonical parameters), ``frames``, ``x_cm``, ``fps`` and ``phases``.
    posterior : puttstat.posterior.StrokePosterior, optional
    laplace : {"delta", "draws"}
        Propagation of the Laplace covariance (without a posterior).
    n_draws : int
        Parameter draws of ``laplace="draws"``.
    seed : int or Generator
        Seed of those draws.
    names : sequence of str
        The features.

    Returns
    -------
    x : ndarray (d,)
    cov : ndarray (d, d)
    """
    x_par = np.asarray(fit.x, dtype=float).reshape(-1)
    x = _feature_columns(x_par, {k: [v] for k, v in fit.phases.items()}, names, x_par)[0]
    frames = np.asarray(fit.frames, dtype=float)
    t_max = float(frames[-1])
    if posterior is not None:
        ph = posterior.phases  # one row per draw (puttstat.posterior.StrokePosterior)
        status = np.asarray(ph["status"], dtype=int)
        ok = (status == 0) | (status == 3)
        F = _feature_columns(np.asarray(posterior.samples, dtype=float), ph, names, x_par)[ok]
        if len(F) < len(names) + 2:
            raise UserInputError("stroke: its phases are undefined for most posterior draws (too uncertain a fit)")
        return x, robust_cov(F)
    cov = laplace_param_cov(x_par, frames, fit.x_cm)
    if laplace == "draws":
        _, rng = make_rng(seed)
        w, v = np.linalg.eigh(sym(cov))
        root = v * np.sqrt(np.clip(w, 0.0, None))
        draws = x_par + rng.standard_normal((int(n_draws), len(w))) @ root.T
        cov, _ = feature_covariance_from_params(draws, fps=float(fit.fps), t_max=t_max, names=names, ref=x_par)
        return x, cov
    if laplace != "delta":
        raise UserInputError(f"laplace: expected 'delta' or 'draws', got {laplace!r}")
    G = feature_jacobian(x_par, fps=float(fit.fps), t_max=t_max, names=names, param_cov=cov)
    cov = sym(G @ cov @ G.T)
    return x, cov


def robust_cov(F: np.ndarray) -> np.ndarray:
    """Covariance of draws without the far tails: draws more than 6 scaled MADs from the
    median in any feature are left out (phases can jump for a few draws when another
    extremum becomes the global one).

    Parameters
    ----------
    F : array (n, d)

    Returns
    -------
    ndarray (d, d)

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> F = rng.normal(size=(500, 2)); F[0] = 1e6
    >>> bool(np.all(np.diag(robust_cov(F)) < 2))
    True
    """
    F = np.asarray(F, dtype=float)
    med = np.median(F, axis=0)
    mad = 1.4826 * np.median(np.abs(F - med), axis=0)
    keep = np.all(np.abs(F - med) <= 6.0 * np.where(mad > 0, mad, np.inf), axis=1)
    if keep.sum() < F.shape[1] + 2:
        keep[:] = True
    return sym(np.atleast_2d(np.cov(F[keep], rowvar=False)))
