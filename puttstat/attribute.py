"""Who made this stroke? P(player | stroke) from the players' signatures.

The golf paper (Sect. 6.2, last paragraph) ends with "a given putting stroke has a higher
probability of belonging to a player instead of another" but never computes it. This
module does, for small studies (15-30 trials per player):

Features
    By default the six phase quantities of a fitted stroke (Table 2 columns that are not
    sums of others): ``backswing_frames``, ``neg_amplitude``, ``downswing_frames``,
    ``follow_through_frames``, ``pos_amplitude``, ``impact_speed``. They describe the
    curve, not the parametrisation, so they do not suffer from the label switching and
    phase wrapping of raw sinusoid parameters (two parameter sets giving the same curve
    give the same features); ``impact_frame``, ``putt_frames`` and ``time_s`` are sums of
    these and would make covariances singular. The canonical parameters themselves
    (:func:`feature_set` ``"params"``/``"both"``; angles handled as circular) are
    available, but a stroke's sinusoids partly cancel (amplitudes of 15-30 cm for a
    20 cm backswing), so quite different parameter vectors draw nearly the same curve:
    on the synthetic Table 2 players, fitted parameters classified at chance level
    where the phase quantities reached ~98 % accuracy.
Class model
    Durations, amplitudes and speeds are modelled on a log scale (``log |x|``: they vary
    multiplicatively from trial to trial); then one Gaussian per player on the features, ``N(mu_c, Sigma_c)``, with
    ``Sigma_c = (1 - lam) S_c + lam P``: the class sample covariance shrunk toward the
    pooled within-class covariance ``P``, itself Ledoit-Wolf shrunk toward a scaled
    identity (in standardised units), so no covariance is ever singular. ``lam`` is
    chosen by stratified cross-validated log loss over a grid (``shrinkage="auto"``),
    together with the structure: full covariances, or diagonal ones (variances only,
    the naive-Bayes family) (``structure="auto"``): the most pooled candidate within two
    standard errors of the best (``lam = 1``, full, is LDA's shared covariance).
    The mean's own uncertainty inflates the covariance by ``1 + 1/n_c``.
Stroke uncertainty
    A stroke's features are not exact: each stroke carries a feature covariance
    ``Sigma_x`` (from its posterior samples, or a Laplace approximation of its fit).
    The predictive likelihood is ``N(x; mu_c, (1 + 1/n_c) Sigma_c + Sigma_x)``. With
    ``deconvolve=True`` the training strokes' mean covariance is first subtracted from
    each class covariance (their spread already contains their own fit noise), with an
    eigenvalue floor, so the noise is not counted twice.
Calibration
    ``P(c | x) = (1 - eps) softmax((log L_c + log pi_c) / T) + eps / C``; the temperature
    ``T`` (temperature scaling, searched in [0.5, 50]) and the small uniform floor
    ``eps`` (0.001-0.03: no player is ever given less than ``eps / C``, which bounds the
    cost of a stroke unlike its player's training strokes) minimise the log loss of
    out-of-fold predictions on the training data.
Unknown player
    ``D2 = min_c`` squared Mahalanobis distance of ``x`` to the players under the
    predictive covariances. A stroke is "unknown" when ``D2`` exceeds the ``1 - q``
    quantile (``q = unknown_quantile``, default 0.03) of the out-of-fold ``D2`` of the
    training strokes: about ``q`` of known players' strokes are flagged. The threshold and
    ``q`` are stored in ``model.json``.

Import cost matters here: ``puttstat attribute`` loads a model with numpy only
(:class:`AttributionModel`); the scikit-learn estimator :class:`SignatureClassifier`
(``fit``, ``predict_proba``, ``classes_``, ``get_params``; usable in pipelines and
``cross_val_score``) is built on first access so scikit-learn is imported only by those
who use it.

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 4.0)])
>>> y = np.repeat(["P1", "P2"], 20)
>>> model = fit_attribution(X, y, feature_names=["f1", "f2"], seed=0)
>>> p = model.predict_proba(np.array([[0.0, 0.0], [4.0, 4.0]]))
>>> p.argmax(axis=1).tolist(), bool(np.allclose(p.sum(axis=1), 1))
([0, 1], True)
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from swarmfit.errors import UserInputError

__all__ = [
    "SCHEMA_VERSION",
    "FEATURE_NAMES",
    "AttributionModel",
    "fit_attribution",
    "features_from_phases",
    "stroke_features",
    "feature_set",
    "feature_jacobian",
    "laplace_param_cov",
    "classification_metrics",
    "evaluate_attribution",
    "evaluate_fresh",
    "pooled_mahalanobis_unknown",
    "load_model",
    "SignatureClassifier",  # noqa: F822 (defined lazily by __getattr__: scikit-learn is heavy)
]

#: ``model.json`` schema; a model of another version is refused on load
SCHEMA_VERSION = "puttstat.attribution/1"
#: the default features: phase quantities that are not sums of others (see module doc)
FEATURE_NAMES = (
    "backswing_frames",
    "neg_amplitude",
    "downswing_frames",
    "follow_through_frames",
    "pos_amplitude",
    "impact_speed",
)
#: grid of class-to-pooled shrinkage weights tried by ``shrinkage="auto"``
SHRINKAGE_GRID = (0.05, 0.15, 0.3, 0.5, 0.75, 1.0)
_LOG2PI = math.log(2.0 * math.pi)


def features_from_phases(phases: Mapping[str, float], names: Sequence[str] = FEATURE_NAMES) -> np.ndarray:
    """The feature vector of one stroke from its phase quantities.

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

    Examples
    --------
    >>> t = np.arange(100.0)
    >>> x = np.array([10.0, 0.03, -3.0])
    >>> from puttstat.model import curve
    >>> y = curve(x, t) + np.random.default_rng(0).normal(0, 0.5, 100)
    >>> laplace_param_cov(x, t, y).shape
    (3, 3)
    """
    from .model import curve, jacobian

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

    Examples
    --------
    >>> feature_set("both", 1)
    ['backswing_frames', 'neg_amplitude', 'downswing_frames', 'follow_through_frames', 'pos_amplitude',
     'impact_speed', 'a1', 'b1', 'c1']
    """
    from .model import param_names

    sets = {"phases": list(FEATURE_NAMES), "params": param_names(components),
            "both": list(FEATURE_NAMES) + param_names(components)}
    if name not in sets:
        raise UserInputError(f"features: expected one of {', '.join(sets)}, got {name!r}")
    return sets[name]


def _feature_columns(params, phases, names, ref) -> np.ndarray:
    """Feature matrix ``(n, d)`` from parameter rows ``(n, 3K)`` and phase columns; angles
    ``c_k`` are unwrapped around the reference parameters ``ref`` (the point fit)."""
    from .model import param_names

    params = np.atleast_2d(np.asarray(params, dtype=float))
    pn = param_names(params.shape[1] // 3)
    cols = []
    for n in names:
        if n in pn:
            j = pn.index(n)
            v = params[:, j]
            if n.startswith("c"):
                v = ref[j] + _wrap_angle(v - ref[j])
            cols.append(v)
        elif n in phases:
            cols.append(np.asarray(phases[n], dtype=float).reshape(-1))
        else:
            raise UserInputError(f"features: {n!r} is neither a phase nor a parameter of a {len(pn) // 3}-sinusoid fit")
    return np.column_stack(cols)


def feature_covariance_from_params(param_draws, *, fps: float, t_max: float,
                                   names: Sequence[str] = FEATURE_NAMES, ref=None) -> tuple[np.ndarray, int]:
    """Covariance of the features over parameter draws ``(n, 3K)`` (their phases and, for
    parameter features, the draws themselves).

    Draws whose phases are undefined are dropped; returns the covariance and the number of
    draws used.
    """
    from .phases import phases_batch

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
    """``d features / d params`` at ``x`` by central differences (``(d, 3K)``).

    Steps are 1 % of each parameter's standard deviation (from ``param_cov``; else
    ``1e-6`` relative), small enough that the phases stay on the same extrema.
    """
    from .phases import phases_batch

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

    ``fit`` needs ``x`` (flat canonical parameters), ``frames``, ``x_cm``, ``fps`` and
    ``phases`` (a :class:`puttstat.fit.StrokeFit`).
    """
    from swarmfit.rng import make_rng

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
        w, v = np.linalg.eigh(_sym(cov))
        root = v * np.sqrt(np.clip(w, 0.0, None))
        draws = x_par + rng.standard_normal((int(n_draws), len(w))) @ root.T
        cov, _ = feature_covariance_from_params(draws, fps=float(fit.fps), t_max=t_max, names=names, ref=x_par)
        return x, cov
    if laplace != "delta":
        raise UserInputError(f"laplace: expected 'delta' or 'draws', got {laplace!r}")
    G = feature_jacobian(x_par, fps=float(fit.fps), t_max=t_max, names=names, param_cov=cov)
    cov = _sym(G @ cov @ G.T)
    return x, cov


# ----------------------------------------------------------------------------- numerics

def _sym(a: np.ndarray) -> np.ndarray:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def _eig_floor(a: np.ndarray, floor: float) -> np.ndarray:
    """Symmetric matrix with eigenvalues raised to at least ``floor``."""
    w, v = np.linalg.eigh(_sym(a))
    return _sym((v * np.maximum(w, floor)) @ v.T)


def _ledoit_wolf(xc: np.ndarray) -> tuple[np.ndarray, float]:
    """Ledoit-Wolf (2004) shrinkage of the covariance of centred rows toward ``mu I``."""
    n, d = xc.shape
    s = xc.T @ xc / n
    mu = np.trace(s) / d
    delta = np.sum((s - mu * np.eye(d)) ** 2) / d
    if delta <= 0 or n < 2:
        return mu * np.eye(d), 1.0
    beta = np.sum((xc[:, :, None] * xc[:, None, :] - s) ** 2) / (n * n * d)
    gamma = float(min(beta, delta) / delta)
    return (1 - gamma) * s + gamma * mu * np.eye(d), gamma


@dataclass
class _Fitted:
    means: np.ndarray  # (C, d)
    covs: np.ndarray  # (C, d, d), class covariances (before the 1 + 1/n inflation)
    counts: np.ndarray  # (C,)
    pooled_gamma: float


def _wrap_angle(a):
    return np.mod(a + math.pi, 2 * math.pi) - math.pi


def _deviations(X, mean, circ):
    """``X - mean`` with circular features (radians) wrapped into ``[-pi, pi)``."""
    d = X - mean
    if circ is not None and circ.any():
        d[..., circ] = _wrap_angle(d[..., circ])
    return d


def _log_transform(X, X_cov, mask):
    """``log |x|`` on the features in ``mask``; covariances by the delta method."""
    if not mask.any():
        return X, X_cov
    ax = np.abs(X[:, mask])
    if np.any(ax == 0):
        raise UserInputError("features: a log-scaled feature is 0 (a degenerate stroke)")
    X = X.copy()
    X[:, mask] = np.log(ax)
    if X_cov is not None:
        D = np.ones_like(X)
        D[:, mask] = 1.0 / ax
        X_cov = X_cov * D[:, :, None] * D[:, None, :]
    return X, X_cov


def _typical_noise(covs: np.ndarray) -> np.ndarray:
    """Mean of stroke covariances, leaving out those with a trace above 3 times the
    median (a few badly determined strokes must not shrink a whole class)."""
    tr = np.trace(covs, axis1=1, axis2=2)
    keep = tr <= 3.0 * np.median(tr)
    return covs[keep].mean(axis=0) if keep.any() else covs.mean(axis=0)


def robust_cov(F: np.ndarray) -> np.ndarray:
    """Covariance of draws ``(n, d)`` without the far tails: draws more than 6 scaled
    MADs from the median in any feature are left out (phases can jump for a few draws
    when another extremum becomes the global one).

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
    return _sym(np.atleast_2d(np.cov(F[keep], rowvar=False)))


def _class_mean(Xc, circ):
    m = Xc.mean(axis=0)
    if circ is not None and circ.any():
        m[circ] = np.arctan2(np.sin(Xc[:, circ]).mean(axis=0), np.cos(Xc[:, circ]).mean(axis=0))
    return m


def _fit_gaussians(X, yi, n_classes, lam, X_cov, deconvolve, scale, circ=None, diagonal=False) -> _Fitted:
    """Class means and shrunk covariances, in the original units (circular features:
    circular means, wrapped deviations; ``diagonal``: variances only)."""
    d = X.shape[1]
    Zc = None if X_cov is None else X_cov / np.outer(scale, scale)
    means = np.zeros((n_classes, d))
    raw = np.zeros((n_classes, d, d))
    counts = np.zeros(n_classes, dtype=int)
    noise = np.zeros((n_classes, d, d))
    centred = []
    for c in range(n_classes):
        xc = X[yi == c]
        counts[c] = len(xc)
        if len(xc) == 0:
            means[c] = np.nan
            continue
        means[c] = _class_mean(xc, circ)
        dev = _deviations(xc, means[c], circ) / scale
        centred.append(dev)
        if len(xc) > 1:
            raw[c] = dev.T @ dev / (len(xc) - 1)
        if Zc is not None:
            noise[c] = _typical_noise(Zc[yi == c])
    allc = np.vstack(centred)
    dof = max(len(allc) - n_classes, 1)
    pooled_lw, gamma = _ledoit_wolf(allc * math.sqrt(len(allc) / dof))
    if diagonal:
        pooled_lw = np.diag(np.sum(allc * allc, axis=0) / dof)
        gamma = 0.0
        raw = raw * np.eye(d)
        noise = noise * np.eye(d)
    pooled_noise = (noise * counts[:, None, None]).sum(axis=0) / counts.sum()
    tiny = 1e-9 * max(np.trace(pooled_lw) / d, 1e-300) + 1e-12
    covs = np.zeros_like(raw)
    for c in range(n_classes):
        w = lam if counts[c] > 1 else 1.0
        cov = (1 - w) * raw[c] + w * pooled_lw
        if deconvolve and Zc is not None:
            expected_noise = (1 - w) * noise[c] + w * pooled_noise
            floor = 0.1 * max(np.linalg.eigvalsh(_sym(cov)).min(), tiny)
            cov = _eig_floor(cov - expected_noise, floor)
        covs[c] = _eig_floor(cov, tiny)
    back = np.outer(scale, scale)
    return _Fitted(means, covs * back, counts, gamma)


def _log_likelihoods(X, X_cov, means, covs, counts, circ=None) -> tuple[np.ndarray, np.ndarray]:
    """``log N(x; mu_c, (1 + 1/n_c) Sigma_c + Sigma_x)`` and the squared Mahalanobis
    distances, both ``(n, C)``."""
    n, d = X.shape
    C = len(means)
    logl = np.empty((n, C))
    maha = np.empty((n, C))
    for c in range(C):
        cov = (1.0 + 1.0 / max(counts[c], 1)) * covs[c]
        cov = np.broadcast_to(cov, (n, d, d)) if X_cov is None else cov[None] + X_cov
        L = np.linalg.cholesky(_sym(cov))
        r = _deviations(X, means[c], circ)[:, :, None]
        z = np.linalg.solve(L, r)[:, :, 0]
        m2 = np.sum(z * z, axis=1)
        logdet = 2.0 * np.sum(np.log(np.diagonal(L, axis1=1, axis2=2)), axis=1)
        logl[:, c] = -0.5 * (m2 + logdet + d * _LOG2PI)
        maha[:, c] = m2
    return logl, maha


def _softmax(z: np.ndarray) -> np.ndarray:
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


#: mixing weights with the uniform distribution tried by the calibration: a stroke never
#: gets less than ``eps / C`` for any player (robust to unlike or mislabelled strokes)
FLOOR_GRID = (1e-3, 3e-3, 1e-2, 3e-2)
#: temperature search range
T_RANGE = (0.5, 50.0)


def _calibrated(logits: np.ndarray, T: float, eps: float) -> np.ndarray:
    p = _softmax(logits / T)
    return (1.0 - eps) * p + eps / p.shape[1]


#: probability clip of the log loss the model is fitted and selected on (calibration,
#: shrinkage/structure search, ``info["out_of_fold_log_loss"]``): it only keeps ``log 0``
#: away (with ``temperature="auto"`` the calibration floor bounds every probability by
#: ``eps / C`` anyway; a fixed temperature has no floor)
FIT_PROBA_CLIP = 1e-300
#: probability clip of the reported log loss (:func:`classification_metrics` and the
#: paired comparison in :func:`evaluate_attribution`): scikit-learn's former ``log_loss``
#: default ``eps``, so ours and the baselines (whose probabilities can be exactly 0) are scored
#: alike and one stroke costs at most ``-log 1e-15 = 34.5`` nats
REPORT_PROBA_CLIP = 1e-15


def _stroke_log_loss(p: np.ndarray, yi: np.ndarray, clip: float) -> np.ndarray:
    """Per-stroke log loss ``-log max(p[i, y_i], clip)``, ``(n,)``.

    The one helper for every log loss here, with two clips on purpose (not unified:
    either choice would change results): :data:`FIT_PROBA_CLIP` for fitting and model
    selection, :data:`REPORT_PROBA_CLIP` for reported metrics (comparable with the
    scikit-learn baselines).

    Examples
    --------
    >>> _stroke_log_loss(np.array([[0.5, 0.5], [1.0, 0.0]]), np.array([0, 1]), 1e-15).round(3).tolist()
    [0.693, 34.539]
    """
    return -np.log(np.clip(p[np.arange(len(yi)), yi], clip, None))


def _proba_log_loss(p: np.ndarray, yi: np.ndarray) -> float:
    """Mean fitting log loss (:data:`FIT_PROBA_CLIP`)."""
    return float(np.mean(_stroke_log_loss(p, yi, FIT_PROBA_CLIP)))


def _fit_calibration(logits: np.ndarray, yi: np.ndarray) -> tuple[float, float]:
    """Temperature ``T`` (Guo et al. 2017) and uniform floor ``eps`` minimising the log loss
    of ``(1 - eps) softmax(logits / T) + eps / C`` on out-of-fold logits."""
    lo0, hi0 = (math.log(v) for v in T_RANGE)
    best = (math.inf, 1.0, FLOOR_GRID[0])
    for eps in FLOOR_GRID:
        def f(logt):
            return _proba_log_loss(_calibrated(logits, math.exp(logt), eps), yi)

        grid = np.linspace(lo0, hi0, 41)
        vals = [f(g) for g in grid]
        i = int(np.argmin(vals))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        for _ in range(30):  # golden-section refinement in log T
            a, b = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
            if f(a) < f(b):
                hi = b
            else:
                lo = a
        logt = 0.5 * (lo + hi)
        val = f(logt)
        if val < best[0]:
            best = (val, math.exp(logt), eps)
    return float(best[1]), float(best[2])


def stratified_folds(yi: np.ndarray, n_splits: int, seed) -> np.ndarray:
    """Fold index per sample: each class dealt round-robin over ``n_splits`` folds after a
    seeded shuffle (numpy only; the same folds for a given seed).

    Examples
    --------
    >>> f = stratified_folds(np.array([0] * 6 + [1] * 4), 2, seed=0)
    >>> sorted(np.bincount(f[:6]).tolist()), sorted(np.bincount(f[6:]).tolist())
    ([3, 3], [2, 2])
    """
    from swarmfit.rng import make_rng

    _, rng = make_rng(seed)
    folds = np.empty(len(yi), dtype=int)
    offset = 0
    for c in np.unique(yi):
        idx = np.nonzero(yi == c)[0]
        idx = idx[rng.permutation(len(idx))]
        folds[idx] = (np.arange(len(idx)) + offset) % n_splits
        offset += len(idx)
    return folds


# ----------------------------------------------------------------------------- the model

@dataclass
class AttributionModel:
    """A fitted attribution model: plain arrays, JSON round trip, numpy-only predictions.

    Build one with :func:`fit_attribution` (or :class:`SignatureClassifier`), save it
    with :meth:`save`, load it with :func:`load_model`.
    """

    classes: list[str]
    feature_names: list[str]
    means: np.ndarray
    covs: np.ndarray
    counts: np.ndarray
    priors: np.ndarray
    temperature: float = 1.0
    shrinkage: float = 0.5
    pooled_gamma: float = 0.0
    unknown_quantile: float = 0.03
    unknown_threshold: float = math.inf
    deconvolve: bool = True
    floor: float = 0.0
    circular: list[str] = field(default_factory=list)
    log_features: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def _circ(self) -> np.ndarray:
        return np.array([n in self.circular for n in self.feature_names], dtype=bool)

    # -- predictions
    def _check_X(self, X, X_cov):
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X[None]
        d = len(self.feature_names)
        if X.ndim != 2 or X.shape[1] != d:
            raise UserInputError(f"features: expected shape (n, {d}), got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise UserInputError("features: contain NaN or infinity")
        if X_cov is not None:
            X_cov = np.asarray(X_cov, dtype=float)
            if X_cov.ndim == 2:
                X_cov = X_cov[None]
            if X_cov.shape != (X.shape[0], d, d):
                raise UserInputError(f"feature covariances: expected shape {(X.shape[0], d, d)}, got {X_cov.shape}")
            if not np.all(np.isfinite(X_cov)):
                raise UserInputError("feature covariances: contain NaN or infinity")
            X_cov = _sym(X_cov)
        if self.log_features:
            X, X_cov = _log_transform(X, X_cov, np.array([n in self.log_features for n in self.feature_names]))
        return X, X_cov

    def log_likelihoods(self, X, X_cov=None) -> np.ndarray:
        """``log p(x | player)`` under the predictive Gaussians, ``(n, C)``."""
        X, X_cov = self._check_X(X, X_cov)
        return _log_likelihoods(X, X_cov, self.means, self.covs, self.counts, self._circ)[0]

    def logits(self, X, X_cov=None) -> np.ndarray:
        """Uncalibrated ``log p(x | c) + log pi_c``."""
        return self.log_likelihoods(X, X_cov) + np.log(self.priors)

    def predict_proba(self, X, X_cov=None) -> np.ndarray:
        """Calibrated ``P(player | stroke)``, ``(n, C)``, rows summing to 1."""
        return _calibrated(self.logits(X, X_cov), self.temperature, self.floor)

    def predict(self, X, X_cov=None) -> np.ndarray:
        """The most probable player per stroke."""
        return np.asarray(self.classes, dtype=object)[self.predict_proba(X, X_cov).argmax(axis=1)]

    def distance2(self, X, X_cov=None) -> np.ndarray:
        """Squared Mahalanobis distance to the nearest player (the unknown score)."""
        X, X_cov = self._check_X(X, X_cov)
        return _log_likelihoods(X, X_cov, self.means, self.covs, self.counts, self._circ)[1].min(axis=1)

    def is_unknown(self, X, X_cov=None) -> np.ndarray:
        """True where a stroke is unlike every known player (``distance2 > threshold``)."""
        return self.distance2(X, X_cov) > self.unknown_threshold

    def attribute(self, X, X_cov=None) -> list[dict]:
        """One dict per stroke: ``probabilities`` (player -> p), ``player``, ``unknown``,
        ``distance2``."""
        p = self.predict_proba(X, X_cov)
        d2 = self.distance2(X, X_cov)
        out = []
        for row, dd in zip(p, d2):
            out.append({
                "probabilities": {c: float(v) for c, v in zip(self.classes, row)},
                "player": self.classes[int(row.argmax())],
                "unknown": bool(dd > self.unknown_threshold),
                "distance2": float(dd),
            })
        return out

    # -- persistence
    def to_json(self) -> dict:
        """Plain JSON dict (``schema_version`` first); :meth:`from_json` reads it back."""
        return {
            "schema_version": SCHEMA_VERSION,
            "classes": list(self.classes),
            "feature_names": list(self.feature_names),
            "means": self.means.tolist(),
            "covariances": self.covs.tolist(),
            "counts": [int(c) for c in self.counts],
            "priors": self.priors.tolist(),
            "temperature": float(self.temperature),
            "floor": float(self.floor),
            "circular_features": list(self.circular),
            "log_features": list(self.log_features),
            "shrinkage": float(self.shrinkage),
            "pooled_ledoit_wolf": float(self.pooled_gamma),
            "deconvolve": bool(self.deconvolve),
            "unknown": {
                "rule": "unknown when the squared Mahalanobis distance to the nearest player "
                        "(predictive covariance) exceeds the threshold",
                "quantile": float(self.unknown_quantile),
                "threshold": float(self.unknown_threshold) if math.isfinite(self.unknown_threshold) else None,
            },
            "info": self.info,
        }

    @classmethod
    def from_json(cls, obj, *, source: str = "model") -> "AttributionModel":
        """Rebuild from :meth:`to_json`; a wrong version or a damaged object is a
        :class:`~swarmfit.errors.UserInputError` naming ``source``.

        Fields added to schema version 1 after its first files were written default to
        what the model did before they existed, so older files predict as they did:
        ``log_features`` to ``[]`` (no log scale), ``circular_features`` to ``[]`` (no
        angle wrapping) and ``floor`` to ``0`` (plain ``softmax(logits / T)``).
        """
        if not isinstance(obj, dict):
            raise UserInputError(f"{source}: not an attribution model (expected a JSON object)")
        version = obj.get("schema_version")
        if version != SCHEMA_VERSION:
            raise UserInputError(f"{source}: model schema version {version!r} is not supported "
                                 f"(this puttstat reads {SCHEMA_VERSION!r}); retrain with `puttstat study`")
        try:
            classes = [str(c) for c in obj["classes"]]
            names = [str(n) for n in obj["feature_names"]]
            C, d = len(classes), len(names)
            means = np.asarray(obj["means"], dtype=float).reshape(C, d)
            covs = np.asarray(obj["covariances"], dtype=float).reshape(C, d, d)
            counts = np.asarray(obj["counts"], dtype=int).reshape(C)
            priors = np.asarray(obj["priors"], dtype=float).reshape(C)
            thr = obj["unknown"]["threshold"]
            model = cls(classes, names, means, covs, counts, priors,
                        temperature=float(obj["temperature"]), shrinkage=float(obj["shrinkage"]),
                        pooled_gamma=float(obj.get("pooled_ledoit_wolf", 0.0)),
                        unknown_quantile=float(obj["unknown"]["quantile"]),
                        unknown_threshold=math.inf if thr is None else float(thr),
                        deconvolve=bool(obj.get("deconvolve", True)), floor=float(obj.get("floor", 0.0)),
                        circular=[str(n) for n in obj.get("circular_features", [])],
                        log_features=[str(n) for n in obj.get("log_features", [])],
                        info=dict(obj.get("info", {})))
        except (KeyError, TypeError, ValueError) as exc:
            raise UserInputError(f"{source}: damaged attribution model ({type(exc).__name__}: {exc})") from None
        ok = (C >= 1 and np.all(np.isfinite(means)) and np.all(np.isfinite(covs)) and np.all(counts >= 1)
              and np.all(priors > 0) and abs(priors.sum() - 1) < 1e-6 and model.temperature > 0
              and 0 <= model.floor < 1 and set(model.circular) <= set(names)
              and set(model.log_features) <= set(names))
        if ok:
            try:
                np.linalg.cholesky(_sym(covs))
            except np.linalg.LinAlgError:
                ok = False
        if not ok:
            raise UserInputError(f"{source}: damaged attribution model (non-finite or invalid values)")
        return model

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``model.json`` atomically."""
        from swarmfit.io import write_json_atomic

        return write_json_atomic(path, self.to_json())


def load_model(path: str | os.PathLike) -> AttributionModel:
    """Read a model from ``model.json`` or from a folder holding one.

    Examples
    --------
    >>> load_model("/nonexistent/model.json")  # doctest: +IGNORE_EXCEPTION_DETAIL
    Traceback (most recent call last):
    swarmfit.errors.InputFileNotFound: /nonexistent/model.json: no such file
    """
    from swarmfit.io import read_json

    path = Path(path)
    if path.is_dir():
        path = path / "model.json"
    obj = read_json(path, "model file")
    return AttributionModel.from_json(obj, source=str(path))


# ----------------------------------------------------------------------------- training

def _encode(y) -> tuple[list, np.ndarray]:
    y = np.asarray(y)
    if y.ndim != 1:
        raise UserInputError(f"labels: expected a 1-D array, got shape {y.shape}")
    classes, yi = np.unique(y, return_inverse=True)
    return list(classes), yi.astype(int)


def _out_of_fold(X, yi, C, lam, X_cov, deconvolve, scale, folds, priors, circ=None, diagonal=False):
    """Out-of-fold logits and nearest-player distances."""
    logits = np.empty((len(X), C))
    d2 = np.empty(len(X))
    for f in np.unique(folds):
        tr, te = folds != f, folds == f
        g = _fit_gaussians(X[tr], yi[tr], C, lam, None if X_cov is None else X_cov[tr], deconvolve, scale, circ,
                           diagonal)
        counts = np.maximum(g.counts, 1)
        present = g.counts > 0
        means = np.where(present[:, None], g.means, 0.0)
        ll, m2 = _log_likelihoods(X[te], None if X_cov is None else X_cov[te], means, g.covs, counts, circ)
        ll[:, ~present] = -np.inf
        m2[:, ~present] = np.inf
        logits[te] = ll + np.log(priors)
        d2[te] = m2.min(axis=1)
    return logits, d2


#: the search's tolerance in standard errors of the paired per-stroke log-loss difference
#: (see :func:`_search`)
SELECTION_SE = 2.0


def _search(X, yi, C, X_cov, deconvolve, scale, folds, pri, circ, structures, lams):
    """Cross-validated search over (structure, shrinkage), each candidate calibrated on its
    out-of-fold logits; returns the chosen key, its out-of-fold ``(logits, d2, T, eps)``
    and every candidate's log loss.

    The choice prefers pooling: among the candidates whose log loss exceeds the best one's
    by at most :data:`SELECTION_SE` (2) standard errors of the paired per-stroke
    difference, the one with the largest shrinkage toward the pooled covariance (ties: the
    lower log loss). A less pooled model must be better beyond the noise of its
    out-of-fold estimate (the standard-error rule of Hastie, Tibshirani & Friedman,
    *Elements of Statistical Learning*, Sect. 7.10, with two standard errors). With 15-30
    strokes per player the out-of-fold estimate of a little-shrunk candidate is noisy, and
    picking the plain minimum chose class covariances that predicted fresh strokes worse
    than the pooled (LDA-like) one: the pooled Gaussian on log-scaled features is the
    model under which LDA is optimal, here calibrated in addition.
    """
    per_stroke, kept = {}, {}
    for st in structures:
        for lam_try in lams:
            lg, d2 = _out_of_fold(X, yi, C, lam_try, X_cov, deconvolve, scale, folds, pri, circ, st == "diagonal")
            T_try, eps_try = _fit_calibration(lg, yi)
            per_stroke[(st, lam_try)] = _stroke_log_loss(_calibrated(lg, T_try, eps_try), yi, FIT_PROBA_CLIP)
            kept[(st, lam_try)] = (lg, d2, T_try, eps_try)
    scores = {k: float(v.mean()) for k, v in per_stroke.items()}
    best = min(scores, key=scores.get)  # (ties: the first)
    n = len(yi)
    near = [k for k, v in per_stroke.items()
            if (v - per_stroke[best]).mean() <= SELECTION_SE * (v - per_stroke[best]).std(ddof=1) / math.sqrt(n)]
    choice = min(near, key=lambda k: (-k[1], scores[k]))
    return choice, kept[choice], scores


def fit_attribution(
    X,
    y,
    X_cov=None,
    *,
    feature_names: Sequence[str] | None = None,
    shrinkage: float | str = "auto",
    temperature: float | str = "auto",
    unknown_quantile: float = 0.03,
    deconvolve: bool = True,
    priors: str | Sequence[float] = "uniform",
    cv: int = 5,
    circular: Sequence[str] | None = None,
    structure: str = "auto",
    log_transform: str | bool | Sequence[str] = "auto",
    seed=0,
) -> AttributionModel:
    """Train the attribution model (see the module docstring for the method).

    Parameters
    ----------
    X : array (n, d)
        Features of the training strokes (e.g. :data:`FEATURE_NAMES`).
    y : array (n,)
        Player labels.
    X_cov : array (n, d, d), optional
        Each stroke's feature covariance (fit uncertainty).
    shrinkage : "auto" or float in [0, 1]
        Weight of the pooled covariance; "auto" picks it on the grid
        :data:`SHRINKAGE_GRID` by stratified ``cv``-fold log loss.
    temperature : "auto" or float > 0
        "auto" fits it, with the uniform floor ``eps`` (:data:`FLOOR_GRID`), on
        out-of-fold predictions; a number fixes ``T`` (and ``eps = 0``).
    unknown_quantile : float in (0, 0.5)
        Share of (out-of-fold) training strokes above the unknown threshold.
    deconvolve : bool
        Subtract the training strokes' own fit covariance from the class covariances.
    priors : "uniform", "empirical" or a sequence
        Class priors.
    cv : int
        Folds for the shrinkage, temperature and threshold (reduced to the smallest
        class size; with fewer than 2 trials per class: ``T = 1``, in-sample threshold).
    structure : "auto", "full" or "diagonal"
        Class covariance structure; "auto" picks it with the shrinkage by
        cross-validated log loss ("diagonal" is the naive-Bayes family: variances only,
        shrunk toward the pooled variances).
    circular : list of str, optional
        Features that are angles (radians; wrapped means and deviations). Default: the
        names ``c1, c2, ...`` (sinusoid phases).
    log_transform : "auto", False or list of str
        Features modelled as ``log |x|`` (durations, amplitudes and speeds vary
        multiplicatively from trial to trial, so their logs are closer to Gaussian).
        "auto": every non-circular feature whose training values all have one sign and
        are never 0. Stroke covariances are transformed by the delta method.
    seed : int or Generator
        Fold assignment.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> X = np.vstack([rng.normal(m, 1.0, size=(15, 3)) for m in (0.0, 3.0, 6.0)])
    >>> m = fit_attribution(X, np.repeat(["a", "b", "c"], 15), seed=1)
    >>> m.classes, m.temperature > 0, 0 < m.shrinkage <= 1
    (['a', 'b', 'c'], True, True)
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[0] < 2 or X.shape[1] < 1:
        raise UserInputError(f"features: expected shape (n >= 2, d >= 1), got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise UserInputError("features: contain NaN or infinity")
    classes, yi = _encode(y)
    if len(yi) != len(X):
        raise UserInputError(f"labels: {len(yi)} labels for {len(X)} strokes")
    C, d = len(classes), X.shape[1]
    if X_cov is not None:
        X_cov = np.asarray(X_cov, dtype=float)
        if X_cov.shape != (len(X), d, d) or not np.all(np.isfinite(X_cov)):
            raise UserInputError(f"feature covariances: expected finite values of shape {(len(X), d, d)}")
        X_cov = _sym(X_cov)
    names = list(feature_names) if feature_names is not None else [f"x{i}" for i in range(d)]
    if len(names) != d:
        raise UserInputError(f"feature_names: {len(names)} names for {d} features")
    if circular is None:
        circular = [n for n in names if re.fullmatch(r"c\d+", n)]
    circular = [str(n) for n in circular]
    if not set(circular) <= set(names):
        raise UserInputError(f"circular: {sorted(set(circular) - set(names))} are not feature names")
    circ = np.array([n in circular for n in names], dtype=bool)
    if log_transform == "auto":
        log_names = [n for i, n in enumerate(names) if not circ[i]
                     and (np.all(X[:, i] > 0) or np.all(X[:, i] < 0))]
    elif log_transform is False or log_transform is None:
        log_names = []
    else:
        log_names = [str(n) for n in log_transform]
        if not set(log_names) <= set(names) or set(log_names) & set(circular):
            raise UserInputError("log_transform: expected names of non-circular features")
    log_mask = np.array([n in log_names for n in names], dtype=bool)
    X, X_cov = _log_transform(X, X_cov, log_mask)
    if not 0 < unknown_quantile < 0.5:
        raise UserInputError(f"unknown_quantile: expected a value in (0, 0.5), got {unknown_quantile}")
    counts = np.bincount(yi, minlength=C)
    if isinstance(priors, str):
        if priors == "uniform":
            pri = np.full(C, 1.0 / C)
        elif priors == "empirical":
            pri = counts / counts.sum()
        else:
            raise UserInputError(f"priors: expected 'uniform', 'empirical' or numbers, got {priors!r}")
    else:
        pri = np.asarray(priors, dtype=float)
        if pri.shape != (C,) or np.any(pri <= 0):
            raise UserInputError(f"priors: expected {C} positive numbers")
        pri = pri / pri.sum()
    sd = X.std(axis=0)
    if circ.any():
        R = np.hypot(np.cos(X[:, circ]).mean(axis=0), np.sin(X[:, circ]).mean(axis=0))
        sd[circ] = np.sqrt(-2.0 * np.log(np.clip(R, 1e-12, 1.0)))  # circular standard deviation
    scale = np.where(sd > 0, sd, 1.0)
    n_splits = int(min(cv, counts.min())) if C > 1 else 0
    folds = stratified_folds(yi, n_splits, seed) if n_splits >= 2 else None

    info: dict = {"n_strokes": int(len(X)), "cv_folds": n_splits if folds is not None else 0}
    if structure not in ("auto", "full", "diagonal"):
        raise UserInputError(f"structure: expected 'auto', 'full' or 'diagonal', got {structure!r}")
    if shrinkage != "auto":
        lam = float(shrinkage)
        if not 0 <= lam <= 1:
            raise UserInputError(f"shrinkage: expected 'auto' or a number in [0, 1], got {shrinkage!r}")
    structures = ("full", "diagonal") if structure == "auto" else (structure,)
    lams = SHRINKAGE_GRID if shrinkage == "auto" else (lam,)
    searched = None  # the winner's out-of-fold (logits, d2) and calibration, kept from the search
    if folds is None:
        diagonal, lam = structures[0] == "diagonal", (0.5 if shrinkage == "auto" else lam)
    elif len(structures) * len(lams) == 1:
        diagonal = structures[0] == "diagonal"
    else:
        best, searched, scores = _search(X, yi, C, X_cov, deconvolve, scale, folds, pri, circ, structures, lams)
        diagonal, lam = best[0] == "diagonal", float(best[1])
        info["cv_log_loss"] = {f"{k[0]}:{k[1]}": float(v) for k, v in scores.items()}
        info["selection"] = (f"the most pooled candidate within {SELECTION_SE:g} standard errors of the best "
                             "cross-validated log loss")
    info["structure"] = "diagonal" if diagonal else "full"

    g = _fit_gaussians(X, yi, C, lam, X_cov, deconvolve, scale, circ, diagonal)
    if searched is not None:
        lg, d2 = searched[:2]
    elif folds is not None:
        lg, d2 = _out_of_fold(X, yi, C, lam, X_cov, deconvolve, scale, folds, pri, circ, diagonal)
    else:
        ll, m2 = _log_likelihoods(X, X_cov, g.means, g.covs, g.counts, circ)
        lg, d2 = ll + np.log(pri), m2.min(axis=1)
    eps = 0.0
    if temperature == "auto":
        if searched is not None:
            T, eps = searched[2:]
        else:
            T, eps = _fit_calibration(lg, yi) if folds is not None else (1.0, FLOOR_GRID[0])
    else:
        T = float(temperature)
        if not T > 0:
            raise UserInputError(f"temperature: expected 'auto' or a positive number, got {temperature!r}")
    thr = float(np.quantile(d2[np.isfinite(d2)], 1.0 - unknown_quantile)) if np.any(np.isfinite(d2)) else math.inf
    info["out_of_fold_log_loss"] = _proba_log_loss(_calibrated(lg, T, eps), yi)
    return AttributionModel([str(c) for c in classes], names, g.means, g.covs, g.counts, pri,
                            temperature=T, shrinkage=lam, pooled_gamma=g.pooled_gamma,
                            unknown_quantile=float(unknown_quantile), unknown_threshold=thr,
                            deconvolve=bool(deconvolve), floor=eps, circular=circular,
                            log_features=log_names, info=info)


# ----------------------------------------------------------------------------- scikit-learn

def _build_sklearn_classifier():
    from sklearn.base import BaseEstimator, ClassifierMixin
    from sklearn.utils.multiclass import check_classification_targets
    from sklearn.utils.validation import check_is_fitted, validate_data

    class SignatureClassifier(ClassifierMixin, BaseEstimator):
        """scikit-learn estimator around :func:`fit_attribution` (see the module doc).

        ``fit(X, y, X_cov=None)``, ``predict_proba(X, X_cov=None)``, ``predict``,
        ``classes_``, ``is_unknown``; hyper-parameters as in :func:`fit_attribution`.
        ``model_`` is the fitted :class:`AttributionModel` (save it as ``model.json``).

        Examples
        --------
        >>> import numpy as np
        >>> from sklearn.model_selection import cross_val_score
        >>> rng = np.random.default_rng(0)
        >>> X = np.vstack([rng.normal(m, 1.0, size=(20, 2)) for m in (0.0, 5.0)])
        >>> y = np.repeat([0, 1], 20)
        >>> float(cross_val_score(SignatureClassifier(), X, y, cv=4).mean()) > 0.9
        True
        """

        def __init__(self, shrinkage="auto", temperature="auto", unknown_quantile=0.03,
                     deconvolve=True, priors="uniform", cv=5, structure="auto", log_transform="auto",
                     random_state=0):
            self.structure = structure
            self.log_transform = log_transform
            self.shrinkage = shrinkage
            self.temperature = temperature
            self.unknown_quantile = unknown_quantile
            self.deconvolve = deconvolve
            self.priors = priors
            self.cv = cv
            self.random_state = random_state

        def fit(self, X, y, X_cov=None):
            X, y = validate_data(self, X, y, dtype=np.float64)
            check_classification_targets(y)
            self.classes_ = np.unique(y)
            if len(self.classes_) < 2:
                raise ValueError("SignatureClassifier needs at least 2 classes; got 1 class")
            yi = np.searchsorted(self.classes_, y)
            names = [str(n) for n in getattr(self, "feature_names_in_", [f"x{i}" for i in range(X.shape[1])])]
            self.model_ = fit_attribution(
                X, yi, X_cov, feature_names=names, shrinkage=self.shrinkage, temperature=self.temperature,
                unknown_quantile=self.unknown_quantile, deconvolve=self.deconvolve, priors=self.priors,
                cv=self.cv, structure=self.structure, log_transform=self.log_transform,
                seed=self.random_state)
            self.model_.classes = [str(c) for c in self.classes_]
            return self

        def _X(self, X):
            check_is_fitted(self, "model_")
            return validate_data(self, X, dtype=np.float64, reset=False)

        def predict_proba(self, X, X_cov=None):
            X = self._X(X)
            return self.model_.predict_proba(X, X_cov)

        def predict_log_proba(self, X, X_cov=None):
            return np.log(np.clip(self.predict_proba(X, X_cov), 1e-300, None))

        def predict(self, X, X_cov=None):
            proba = self.predict_proba(X, X_cov)
            return self.classes_[proba.argmax(axis=1)]

        def is_unknown(self, X, X_cov=None):
            X = self._X(X)
            return self.model_.is_unknown(X, X_cov)

    SignatureClassifier.__module__ = __name__
    SignatureClassifier.__qualname__ = "SignatureClassifier"
    return SignatureClassifier


def __getattr__(name):  # PEP 562: scikit-learn is imported only when the estimator is used
    if name == "SignatureClassifier":
        cls = _build_sklearn_classifier()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ----------------------------------------------------------------------------- evaluation

def classification_metrics(proba, yi, classes: Sequence[str], *, n_bins: int = 10) -> dict:
    """Accuracy, log loss, Brier score, expected calibration error, confusion matrix and
    one-vs-rest reliability curves of probabilistic predictions.

    ``proba`` is ``(n, C)``, ``yi`` the true class indices. The Brier score is the mean
    over strokes of ``sum_c (p_c - [y = c])^2`` (0 best, 2 worst); the expected
    calibration error (ECE) is top-label: ``sum_bins n_b / n * |accuracy_b -
    confidence_b|`` over ``n_bins`` equal-width confidence bins. Reliability curves: per
    class, strokes binned by ``p_c``; per bin the mean ``p_c``, the observed frequency of
    the class and the count (empty bins left out).

    Examples
    --------
    >>> m = classification_metrics(np.array([[0.9, 0.1], [0.2, 0.8]]), np.array([0, 1]), ["a", "b"])
    >>> m["accuracy"], round(m["log_loss"], 4), m["confusion_matrix"]
    (1.0, 0.1643, [[1, 0], [0, 1]])
    """
    proba = np.asarray(proba, dtype=float)
    yi = np.asarray(yi, dtype=int)
    n, C = proba.shape
    onehot = np.zeros_like(proba)
    onehot[np.arange(n), yi] = 1.0
    pred = proba.argmax(axis=1)
    conf = proba.max(axis=1)
    correct = (pred == yi).astype(float)
    edges = np.linspace(0.0, 1.0, n_bins + 1)

    def bin_of(p):  # bin k holds [k / n_bins, (k + 1) / n_bins); 1.0 goes to the last bin
        return np.clip(np.floor(p * n_bins + 1e-9).astype(int), 0, n_bins - 1)

    b = bin_of(conf)
    ece = 0.0
    for k in range(n_bins):
        m = b == k
        if m.any():
            ece += m.sum() / n * abs(correct[m].mean() - conf[m].mean())
    cm = np.zeros((C, C), dtype=int)
    np.add.at(cm, (yi, pred), 1)
    reliability = {}
    for c, name in enumerate(classes):
        bc = bin_of(proba[:, c])
        curve = []
        for k in range(n_bins):
            m = bc == k
            if m.any():
                curve.append({"bin": [float(edges[k]), float(edges[k + 1])],
                              "mean_predicted": float(proba[m, c].mean()),
                              "observed": float(onehot[m, c].mean()), "count": int(m.sum())})
        reliability[str(name)] = curve
    return {
        "n": int(n),
        "accuracy": float(correct.mean()),
        "log_loss": float(np.mean(_stroke_log_loss(proba, yi, REPORT_PROBA_CLIP))),
        "brier": float(np.mean(np.sum((proba - onehot) ** 2, axis=1))),
        "ece": float(ece),
        "classes": [str(c) for c in classes],
        "confusion_matrix": cm.tolist(),
        "reliability": reliability,
    }


def baseline_estimators(seed=0) -> dict:
    """The scikit-learn baselines fitted on the same features (imports scikit-learn).

    * ``qda``: standardised quadratic discriminant analysis with shrunk class
      covariances (``solver="eigen"``), ``shrinkage`` chosen by inner 3-fold log loss on
      ``[0.03, 0.1, 0.3, 0.6, 0.9]`` (never 0: singular class covariances with few trials);
    * ``lda``: linear discriminant analysis with Ledoit-Wolf shrinkage (``lsqr``);
    * ``gaussian_nb``: Gaussian naive Bayes;
    * ``logistic``: standardised multinomial logistic regression, ``C`` chosen among
      ``10^-2 .. 10^2`` by inner 3-fold log loss (``LogisticRegressionCV``).
    """
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis, QuadraticDiscriminantAnalysis
    from sklearn.linear_model import LogisticRegressionCV
    from sklearn.model_selection import GridSearchCV, StratifiedKFold
    from sklearn.naive_bayes import GaussianNB
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    inner = StratifiedKFold(3, shuffle=True, random_state=int(seed) % (2**32))
    qda = GridSearchCV(QuadraticDiscriminantAnalysis(solver="eigen"),
                       {"shrinkage": [0.03, 0.1, 0.3, 0.6, 0.9]}, scoring="neg_log_loss", cv=inner)
    return {
        "qda": make_pipeline(StandardScaler(), qda),
        "lda": LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto"),
        "gaussian_nb": GaussianNB(),
        "logistic": make_pipeline(StandardScaler(), LogisticRegressionCV(
            Cs=np.logspace(-2, 2, 5), cv=inner, scoring="neg_log_loss", tol=1e-3, max_iter=300)),
    }


def evaluate_attribution(X, y, X_cov=None, *, n_splits: int = 5, seed=0, baselines: bool = True,
                         feature_names: Sequence[str] | None = None, **model_options) -> dict:
    """Stratified ``n_splits``-fold cross-validation of the attribution model and the
    scikit-learn baselines on the same folds and features.

    Returns a JSON-ready dict: ``{"cv": {...}, "models": {name: metrics}, "best_baseline",
    "unknown_rate_known"}`` where metrics are :func:`classification_metrics` and
    ``unknown_rate_known`` is the share of (held-out) known strokes our model flags.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, size=(15, 2)) for m in (0.0, 3.0)])
    >>> ev = evaluate_attribution(X, np.repeat(["a", "b"], 15), baselines=False)
    >>> ev["models"]["signature"]["accuracy"] > 0.8
    True
    """
    from swarmfit.rng import make_rng

    X = np.asarray(X, dtype=float)
    classes, yi = _encode(y)
    C = len(classes)
    counts = np.bincount(yi, minlength=C)
    k = int(min(n_splits, counts.min()))
    if C < 2 or k < 2:
        raise UserInputError("evaluation: needs at least 2 players with at least 2 trials each")
    seed_int, _ = make_rng(seed)
    folds = stratified_folds(yi, k, seed_int)
    proba = np.empty((len(X), C))
    unknown = np.zeros(len(X), dtype=bool)
    for f in range(k):
        tr, te = folds != f, folds == f
        m = fit_attribution(X[tr], yi[tr], None if X_cov is None else X_cov[tr],
                            feature_names=feature_names, seed=seed_int + f, **model_options)
        xc = None if X_cov is None else X_cov[te]
        proba[te] = m.predict_proba(X[te], xc)
        unknown[te] = m.is_unknown(X[te], xc)
    models = {"signature": classification_metrics(proba, yi, classes)}
    per_stroke = {"signature": _stroke_log_loss(proba, yi, REPORT_PROBA_CLIP)}
    out = {"cv": {"method": "stratified k-fold", "n_splits": k, "seed": seed_int},
           "models": models, "unknown_rate_known": float(unknown.mean())}
    if baselines:
        for name, est in baseline_estimators(seed_int).items():
            pb = np.empty((len(X), C))
            for f in range(k):
                tr, te = folds != f, folds == f
                pb[te] = _baseline_proba(est, X[tr], yi[tr], X[te], C)
            models[name] = classification_metrics(pb, yi, classes)
            per_stroke[name] = _stroke_log_loss(pb, yi, REPORT_PROBA_CLIP)
        base = [n for n in models if n != "signature"]
        best = min(base, key=lambda n: models[n]["log_loss"])
        out["best_baseline"] = best
        diff = per_stroke["signature"] - per_stroke[best]
        out["vs_best_baseline"] = {
            "baseline": best, "log_loss_difference": float(diff.mean()),
            "standard_error": float(diff.std(ddof=1) / math.sqrt(len(diff))),
            "note": "paired over the same held-out strokes; negative = ours better"}
    return out


def _baseline_proba(est, X_train, y_train, X_test, n_classes: int) -> np.ndarray:
    """A clone of the scikit-learn ``est`` fitted on the training part; its probabilities on
    ``X_test`` over all ``n_classes`` (a class missing from the training part gets 0)."""
    import warnings

    from sklearn.base import clone

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = clone(est).fit(X_train, y_train)
        pr = e.predict_proba(X_test)
    full = np.zeros((len(X_test), n_classes))
    full[:, np.asarray(e.classes_, dtype=int)] = pr
    return full


#: false-flag rate of the plain Mahalanobis unknown-player rule of the baselines
BASELINE_UNKNOWN_RATE = 0.05


def _pooled_d2(X_train, yi_train, X_test) -> np.ndarray:
    """Squared Mahalanobis distance of ``X_test`` to the nearest class mean under the pooled
    within-class sample covariance of the training strokes."""
    classes = np.unique(yi_train)
    means = np.array([X_train[yi_train == c].mean(axis=0) for c in classes])
    dev = X_train - means[np.searchsorted(classes, yi_train)]
    L = np.linalg.cholesky(_sym(dev.T @ dev / max(len(X_train) - len(classes), 1)))
    diff = (np.asarray(X_test, dtype=float)[:, None, :] - means[None]).reshape(-1, X_train.shape[1])
    z = np.linalg.solve(L, diff.T).T
    return np.sum(z * z, axis=1).reshape(len(X_test), len(classes)).min(axis=1)


def pooled_mahalanobis_unknown(X_train, yi_train, X_test, *, rate: float = BASELINE_UNKNOWN_RATE,
                               n_splits: int = 5, seed=0):
    """The plain unknown-player baseline: squared Mahalanobis distance to the nearest class
    mean under the pooled within-class sample covariance (LDA's class conditionals),
    flagged above the ``1 - rate`` quantile of the training strokes' out-of-fold distances
    (stratified ``n_splits`` folds), so that about ``rate`` of known strokes are flagged.
    Returns ``(d2, flags, threshold)`` for ``X_test``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, (50, 2)) for m in (0.0, 5.0)])
    >>> d2, flag, thr = pooled_mahalanobis_unknown(X, np.repeat([0, 1], 50), np.array([[0.0, 0.0], [20.0, 0.0]]))
    >>> flag.tolist()
    [False, True]
    """
    X_train = np.asarray(X_train, dtype=float)
    yi_train = np.asarray(yi_train)
    folds = stratified_folds(yi_train, int(min(n_splits, np.bincount(yi_train).min())), seed)
    oof = np.empty(len(X_train))
    for f in np.unique(folds):
        tr, te = folds != f, folds == f
        oof[te] = _pooled_d2(X_train[tr], yi_train[tr], X_train[te])
    thr = float(np.quantile(oof, 1.0 - rate))
    d2 = _pooled_d2(X_train, yi_train, X_test)
    return d2, d2 > thr, thr


def evaluate_fresh(X, y, X_cov, X_test, y_test, X_cov_test=None, *, unknown_label: str | None = None,
                   seed=0, baselines: bool = True, feature_names: Sequence[str] | None = None,
                   **model_options) -> dict:
    """Train on ``(X, y)`` and score on fresh strokes, ours and the scikit-learn baselines.

    Test strokes labelled ``unknown_label`` belong to a player the training never saw: they
    are left out of the classification metrics (:func:`classification_metrics` on the
    known test strokes) and give ``unknown_flag_rate`` (share flagged unknown), while
    ``false_flag_rate`` is the share of known test strokes flagged. Our model flags by
    :meth:`AttributionModel.is_unknown`; the ``lda`` baseline by
    :func:`pooled_mahalanobis_unknown` (a plain Mahalanobis threshold at 5 % out-of-fold
    false flags; the other baselines have no unknown rule: None).
    ``vs_best_baseline`` pairs the per-stroke log losses with the baseline of least log loss.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = np.vstack([rng.normal(m, 1.0, (20, 2)) for m in (0.0, 4.0)])
    >>> Xt = np.vstack([rng.normal(m, 1.0, (5, 2)) for m in (0.0, 4.0, 30.0)])
    >>> ev = evaluate_fresh(X, np.repeat(["a", "b"], 20), None, Xt, np.repeat(["a", "b", "z"], 5),
    ...                     unknown_label="z", baselines=False)
    >>> ev["models"]["signature"]["unknown_flag_rate"]
    1.0
    """
    from swarmfit.rng import make_rng

    X, X_test = np.asarray(X, dtype=float), np.asarray(X_test, dtype=float)
    y_test = np.asarray(y_test)
    classes, yi = _encode(y)
    unk = (y_test == unknown_label) if unknown_label is not None else np.zeros(len(y_test), dtype=bool)
    if not set(y_test[~unk]) <= set(classes):
        raise UserInputError(f"test labels: {sorted(set(y_test[~unk]) - set(classes))} are not training players")
    yt = np.searchsorted(classes, y_test[~unk])
    seed_int, _ = make_rng(seed)
    model = fit_attribution(X, yi, X_cov, feature_names=feature_names, seed=seed_int, **model_options)
    flags = model.is_unknown(X_test, X_cov_test)
    proba = {"signature": model.predict_proba(X_test[~unk], None if X_cov_test is None else X_cov_test[~unk])}
    unknown = {"signature": flags}
    if baselines:
        for name, est in baseline_estimators(seed_int).items():
            proba[name] = _baseline_proba(est, X, yi, X_test[~unk], len(classes))
        unknown["lda"] = pooled_mahalanobis_unknown(X, yi, X_test, seed=seed_int)[1]
    models = {}
    for name, p in proba.items():
        m = classification_metrics(p, yt, classes)
        fl = unknown.get(name)
        m["unknown_flag_rate"] = float(fl[unk].mean()) if fl is not None and unk.any() else None
        m["false_flag_rate"] = float(fl[~unk].mean()) if fl is not None else None
        models[name] = m
    out = {"n_train": int(len(X)), "n_test_known": int((~unk).sum()), "n_test_unknown": int(unk.sum()),
           "models": models, "model_info": {k: model.info.get(k) for k in ("structure", "cv_log_loss")}}
    out["model_info"].update(shrinkage=model.shrinkage, temperature=model.temperature, floor=model.floor)
    if baselines:
        base = [n for n in models if n != "signature"]
        best = min(base, key=lambda n: models[n]["log_loss"])
        diff = (_stroke_log_loss(proba["signature"], yt, REPORT_PROBA_CLIP)
                - _stroke_log_loss(proba[best], yt, REPORT_PROBA_CLIP))
        out["best_baseline"] = best
        out["vs_best_baseline"] = {"baseline": best, "log_loss_difference": float(diff.mean()),
                                   "standard_error": float(diff.std(ddof=1) / math.sqrt(len(diff))),
                                   "note": "paired over the same fresh strokes; negative = ours better"}
    return out
