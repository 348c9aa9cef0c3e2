"""Per-player studies after the golf paper, Sect. 6.2, Figs. 11-14 and Table 2.

:func:`player_ellipses` and :func:`paper_outliers`: the paper's rule (axis-aligned 1-sd
ellipses of the pairs ``(a_k, b_k)`` and ``(a_k, c_k)``; a trial outside at least K of the
2K ellipses is an outlier); :func:`calibrated_outliers`: the default rule of a study (robust
Mahalanobis distance of five Table 2 quantities, cutoff simulated for the player's trial
count so that 2.5 % of clean trials are flagged); :func:`player_signature`: the inliers'
average curve (Fig. 14) and its Table 2 quantities (exact: the average is a sum of ``n K``
sinusoids); :func:`signature_table`: Table 2. How the paper's rule is read, and why it is
not the default: ``docs/puttstat.md`` (Signatures and outliers).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> params = np.array([[20.0, 0.02, -0.1], [6.0, 0.035, 0.5], [2.0, 0.045, 1.0]])
>>> trials = params * (1 + 0.05 * rng.standard_normal((30, 3, 3)))
>>> flags = paper_outliers(trials)
>>> flags.outlier.shape, int(flags.outside.shape[1])
((30,), 6)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

from swarmfit.errors import UserInputError

__all__ = [
    "PHASE_NAMES",
    "SIGNATURE_COLUMNS",
    "Ellipse",
    "OutlierFlags",
    "PlayerSignature",
    "ellipse_pairs",
    "player_ellipses",
    "outside_ellipses",
    "paper_outliers",
    "OUTLIER_FEATURES",
    "OUTLIER_RATE",
    "OUTLIER_RULES",
    "RobustOutlierFlags",
    "calibrated_outliers",
    "model_curve",
    "average_curve",
    "phases_from_curve",
    "average_curve_phases",
    "player_signature",
    "signature_table",
]

from .model import DEFAULT_FPS
from .phases import (
    DEFAULT_T_MAX,
    PHASE_NAMES,  # the Table 2 quantities (plus the impact speed)
    stroke_phases,
)
from .robust import robust_outlier_flags

#: columns of :func:`signature_table`
SIGNATURE_COLUMNS = (
    ("player", "n_trials", "n_inliers", "n_outliers")
    + PHASE_NAMES
    + tuple(f"{name}_sd" for name in PHASE_NAMES)
    + ("outlier_rule",)
)


@dataclass(frozen=True)
class Ellipse:
    """One of the paper's ellipses: axis-aligned, centre = mean, semi-axes = 1 sd.

    ``names`` are the two parameters, e.g. ``("a1", "b1")``.

    Examples
    --------
    >>> e = Ellipse(("a1", "b1"), centre=(10.0, 0.02), semi_axes=(2.0, 0.001))
    >>> e.contains(np.array([[10.0, 0.02], [13.0, 0.02]])).tolist()
    [True, False]

    Attributes
    ----------
    names : (str, str)
        The two parameters.
    centre : (float, float)
        The trials' mean of the pair.
    semi_axes : (float, float)
        Their standard deviations.
    """

    names: tuple[str, str]
    centre: tuple[float, float]
    semi_axes: tuple[float, float]

    def radius2(self, points: np.ndarray) -> np.ndarray:
        """Squared normalised radius ``sum(((p - centre) / semi_axes) ** 2)`` per point.

        A zero semi-axis (all trials equal in that coordinate) gives 0 for points on
        the centre line and infinity elsewhere.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Points in the ellipse's two parameters.

        Returns
        -------
        ndarray, shape (n,)
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        d = points - np.asarray(self.centre)
        s = np.asarray(self.semi_axes, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            z2 = np.where(s > 0, (d / np.where(s > 0, s, 1.0)) ** 2, np.where(d == 0, 0.0, np.inf))
        return z2.sum(axis=1)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """True where a point is inside or on the ellipse.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Points in the ellipse's two parameters.

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        return self.radius2(points) <= 1.0

    def to_json(self) -> dict:
        """The ellipse as JSON values.

        Returns
        -------
        dict
            ``names``, ``centre``, ``semi_axes``.
        """
        return {"names": list(self.names), "centre": list(self.centre), "semi_axes": list(self.semi_axes)}


@dataclass
class OutlierFlags:
    """Result of :func:`paper_outliers` for one player.

    ``outside[i, j]`` is True when trial ``i`` lies outside ellipse ``j`` (ellipses in
    the order of :func:`ellipse_pairs`); ``n_outside`` counts them per trial and
    ``outlier`` applies the threshold ``min_outside``.

    Attributes
    ----------
    ellipses : list of Ellipse
        The player's ``2 K`` ellipses.
    outside : ndarray of bool, shape (n_trials, 2K)
        Trial outside ellipse.
    n_outside : ndarray of int, shape (n_trials,)
        Ellipses each trial lies outside.
    outlier : ndarray of bool, shape (n_trials,)
        ``n_outside >= min_outside``.
    min_outside : int
        The threshold.
    """

    ellipses: list[Ellipse]
    outside: np.ndarray
    n_outside: np.ndarray
    outlier: np.ndarray
    min_outside: int

    @property
    def inlier(self) -> np.ndarray:
        return ~self.outlier


def ellipse_pairs(components: int) -> list[tuple[tuple[str, str], tuple[int, int, int]]]:
    """The paper's parameter pairs: per sinusoid k, ``(a_k, b_k)`` then ``(a_k, c_k)``.

    Returns ``[((x_name, y_name), (k, x_index, y_index)), ...]`` with 0-based ``k`` and
    column indices into ``(a, b, c)``.

    Parameters
    ----------
    components : int
        K.

    Returns
    -------
    list of ((str, str), (int, int, int))

    Examples
    --------
    >>> [names for names, _ in ellipse_pairs(2)]
    [('a1', 'b1'), ('a1', 'c1'), ('a2', 'b2'), ('a2', 'c2')]
    """
    pairs = []
    for k in range(int(components)):
        pairs.append(((f"a{k + 1}", f"b{k + 1}"), (k, 0, 1)))
        pairs.append(((f"a{k + 1}", f"c{k + 1}"), (k, 0, 2)))
    return pairs


def _check_params(params) -> np.ndarray:
    params = np.asarray(params, dtype=float)
    if params.ndim == 2 and params.shape[1] % 3 == 0 and params.shape[1] > 0:
        params = params.reshape(params.shape[0], -1, 3)  # flat (n, 3K) vectors
    if params.ndim != 3 or params.shape[2] != 3:
        raise UserInputError(f"params: expected shape (n_trials, K, 3), got {params.shape}")
    if not np.all(np.isfinite(params)):
        raise UserInputError("params: contains NaN or infinity")
    return params


def _pair_points(params: np.ndarray, index: tuple[int, int, int]) -> np.ndarray:
    k, i, j = index
    return np.column_stack([params[:, k, i], params[:, k, j]])


def player_ellipses(params, *, ddof: int = 1) -> list[Ellipse]:
    """The ``2 K`` ellipses of one player (golf paper, Sect. 6.2, Figs. 11-13).

    Centre = mean of the trials' pair, semi-axes = standard deviation (``ddof=1``).

    Parameters
    ----------
    params : array_like, shape (n_trials, K, 3)
        The player's trials.
    ddof : int
        Degrees of freedom of the standard deviation.

    Returns
    -------
    list of Ellipse

    Examples
    --------
    >>> p = np.array([[[1.0, 0.01, 0.0]], [[3.0, 0.03, 2.0]]])
    >>> e = player_ellipses(p)[0]
    >>> e.names, e.centre, tuple(round(s, 4) for s in e.semi_axes)
    (('a1', 'b1'), (2.0, 0.02), (1.4142, 0.0141))
    """
    params = _check_params(params)
    if params.shape[0] <= ddof:
        raise UserInputError(f"params: need more than {ddof} trials for a standard deviation, got {params.shape[0]}")
    out = []
    for names, index in ellipse_pairs(params.shape[1]):
        pts = _pair_points(params, index)
        centre = pts.mean(axis=0)
        sd = pts.std(axis=0, ddof=ddof)
        out.append(Ellipse(names, (float(centre[0]), float(centre[1])), (float(sd[0]), float(sd[1]))))
    return out


def outside_ellipses(params, ellipses: Sequence[Ellipse]) -> np.ndarray:
    """Boolean ``(n_trials, 2 K)``: trial outside each ellipse (strictly).

    Parameters
    ----------
    params : array_like, shape (n_trials, K, 3)
        The trials' parameters.
    ellipses : sequence of Ellipse
        ``2 K`` ellipses in the order of :func:`ellipse_pairs`.

    Returns
    -------
    ndarray of bool, shape (n_trials, 2K)
    """
    params = _check_params(params)
    pairs = ellipse_pairs(params.shape[1])
    if len(pairs) != len(ellipses):
        raise UserInputError(f"ellipses: expected {len(pairs)} for K = {params.shape[1]}, got {len(ellipses)}")
    cols = [~e.contains(_pair_points(params, index)) for e, (_, index) in zip(ellipses, pairs)]
    return np.column_stack(cols)


def paper_outliers(params, *, min_outside: int | None = None, ddof: int = 1) -> OutlierFlags:
    """The golf paper's outlier rule (Sect. 6.2): outside >= 3 of the 6 ellipses.

    Parameters
    ----------
    params : array (n_trials, K, 3)
        One player's trials, canonical ``(a_k, b_k, c_k)``.
    min_outside : int, optional
        Outlier threshold; default ``K`` (3 of 6 for the paper's K = 3).
    ddof : int
        Degrees of freedom of the standard deviation (1, Matlab's ``std``).

    Returns
    -------
    OutlierFlags

    Examples
    --------
    >>> p = np.array([[[10.0, 0.02, 0.0]]] * 9 + [[[30.0, 0.04, 2.0]]])
    >>> paper_outliers(p, min_outside=2).outlier.tolist()[-2:]
    [False, True]
    """
    params = _check_params(params)
    K = params.shape[1]
    min_outside = K if min_outside is None else int(min_outside)
    if not 1 <= min_outside <= 2 * K:
        raise UserInputError(f"min_outside: expected 1..{2 * K}, got {min_outside}")
    ellipses = player_ellipses(params, ddof=ddof)
    outside = outside_ellipses(params, ellipses)
    n_outside = outside.sum(axis=1)
    return OutlierFlags(ellipses, outside, n_outside, n_outside >= min_outside, min_outside)


# ----------------------------------------------------------------------------- calibrated rule

#: features of the calibrated outlier rule: the five Table 2 quantities that are not sums
#: of others (on a log scale). The impact speed is left out: it is nearly a function of the
#: amplitude and the downswing, so the covariance is nearly singular along it and tiny
#: departures from that relation gave huge distances to clean trials.
OUTLIER_FEATURES = ("backswing_frames", "neg_amplitude", "downswing_frames", "follow_through_frames",
                    "pos_amplitude")
#: default false-flag rate of the calibrated rule (share of clean trials flagged)
OUTLIER_RATE = 0.025
#: the outlier rules of a study (``--outlier-rule``)
OUTLIER_RULES = ("calibrated", "paper")
@dataclass
class RobustOutlierFlags:
    """Result of :func:`calibrated_outliers` for one player.

    ``d2`` are the trials' squared robust Mahalanobis distances, ``cutoff`` the
    calibrated threshold (``outlier = d2 > cutoff``), ``method`` ``"mcd"`` (reweighted
    minimum covariance determinant), ``"classical"`` (sample mean and covariance, for
    too few trials for the MCD) or ``"none"`` (too few trials for any covariance: nothing
    flagged).

    Attributes
    ----------
    d2 : ndarray, shape (n_trials,)
    cutoff : float
    outlier : ndarray of bool, shape (n_trials,)
    rate : float
        Share of clean trials the cutoff flags.
    method : {"mcd", "classical", "none"}
    features : tuple of str
        The phase quantities the distances are computed on.
    """

    d2: np.ndarray
    cutoff: float
    outlier: np.ndarray
    rate: float
    method: str
    features: tuple = OUTLIER_FEATURES

    @property
    def inlier(self) -> np.ndarray:
        return ~self.outlier

    def to_json(self) -> dict:
        """The rule's settings as JSON values.

        Returns
        -------
        dict
            ``rule, method, rate, cutoff, features`` (``cutoff`` None when infinite).
        """
        return {"rule": "calibrated", "method": self.method, "rate": self.rate,
                "cutoff": self.cutoff if math.isfinite(self.cutoff) else None, "features": list(self.features)}


def _outlier_matrix(features) -> np.ndarray:
    if isinstance(features, Mapping):
        try:
            cols = [np.asarray(features[name], dtype=float).reshape(-1) for name in OUTLIER_FEATURES]
        except KeyError as exc:
            raise UserInputError(f"trial phases: missing {exc.args[0]!r}") from None
        Z = np.column_stack(cols)
    else:
        Z = np.atleast_2d(np.asarray(features, dtype=float))
    if not np.all(np.isfinite(Z)):
        raise UserInputError("trial phases: contain NaN or infinity")
    return Z


def calibrated_outliers(features, *, rate: float = OUTLIER_RATE, log_scale: bool = True,
                        seed=0) -> RobustOutlierFlags:
    """The calibrated outlier rule: robust Mahalanobis distance with a stated false-flag rate.

    A trial is an outlier when its squared Mahalanobis distance to the player's robust
    centre, under the player's robust covariance (reweighted minimum covariance
    determinant, :func:`puttstat.robust.mcd_distances`), exceeds the cutoff that a share ``rate`` of
    clean trials exceeds (:func:`puttstat.robust.mcd_cutoff`: calibrated for the player's number of
    trials, so the rate holds at ``n = 30`` and not only asymptotically). Features are
    the five Table 2 phase quantities (:data:`OUTLIER_FEATURES`), as ``log |x|`` by default
    (durations and amplitudes vary multiplicatively). With fewer than ``2 (d + 1)``
    trials the MCD is not defined well; the sample mean and covariance are used with the
    exact cutoff for in-sample distances of Gaussian data
    (:func:`puttstat.robust.robust_outlier_flags`); with ``d + 1`` trials or fewer nothing is
    flagged.

    Parameters
    ----------
    features : mapping name -> (n,) or array (n, d)
        The player's trial phases (a mapping holding :data:`OUTLIER_FEATURES`) or a
        feature matrix.
    rate : float in (0, 0.5)
        False-flag rate: the expected share of clean trials flagged (default 2.5 %).
    log_scale : bool
        Use ``log |x|`` of every feature whose trials all have one sign (the others as
        they are).
    seed : int or Generator
        Random starts of the MCD.

    Returns
    -------
    RobustOutlierFlags

    Examples
    --------
    >>> rng = np.random.default_rng(3)
    >>> Z = rng.normal(size=(30, 5)); Z[0] += 8.0
    >>> flags = calibrated_outliers(Z, log_scale=False)
    >>> bool(flags.outlier[0]), int(flags.outlier[1:].sum()) <= 2
    (True, True)
    """
    if not 0 < rate < 0.5:
        raise UserInputError(f"outlier rate: expected a value in (0, 0.5), got {rate}")
    Z = _outlier_matrix(features)
    if log_scale:
        one_sign = (Z > 0).all(axis=0) | (Z < 0).all(axis=0)
        Z = np.where(one_sign, np.log(np.abs(np.where(one_sign, Z, 1.0))), Z)
    d2, cutoff, method = robust_outlier_flags(Z, rate=rate, seed=seed)
    return RobustOutlierFlags(d2, float(cutoff), d2 > cutoff, float(rate), method)


def model_curve(params, t) -> np.ndarray:
    """``x(t) = sum_k a_k sin(b_k t + c_k)`` for one ``(K, 3)`` or many ``(n, K, 3)`` sets.

    Parameters
    ----------
    params : array_like, shape (K, 3) or (n, K, 3)
        Parameters.
    t : array_like, shape (m,)
        Frames.

    Returns
    -------
    ndarray, shape (m,) or (n, m)

    Examples
    --------
    >>> float(model_curve([[2.0, 0.5, 0.0]], [np.pi])[0])
    2.0
    """
    params = np.asarray(params, dtype=float)
    t = np.asarray(t, dtype=float)
    single = params.ndim == 2
    p = params[None] if single else params
    a, b, c = p[..., 0], p[..., 1], p[..., 2]  # (n, K)
    x = (a[:, :, None] * np.sin(b[:, :, None] * t[None, None, :] + c[:, :, None])).sum(axis=1)
    return x[0] if single else x


def average_curve(params, t) -> np.ndarray:
    """Fig. 14: the mean over trials of the model curves, on the grid ``t`` (frames).

    Parameters
    ----------
    params : array_like, shape (n, K, 3)
        The trials' parameters.
    t : array_like
        Frames.

    Returns
    -------
    ndarray, shape (len(t),)

    Examples
    --------
    >>> p = np.array([[[1.0, 1.0, 0.0]], [[3.0, 1.0, 0.0]]])
    >>> round(float(average_curve(p, [np.pi / 2])[0]), 6)
    2.0
    """
    params = _check_params(params)
    return model_curve(params, t).mean(axis=0)


def _parabolic_extreme(t: np.ndarray, x: np.ndarray, i: int) -> tuple[float, float]:
    """Refine a sampled extreme at index ``i`` with the parabola through 3 samples."""
    if i <= 0 or i >= len(x) - 1:
        return float(t[i]), float(x[i])
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    den = y0 - 2 * y1 + y2
    if den == 0:
        return float(t[i]), float(y1)
    off = 0.5 * (y0 - y2) / den
    step = t[i + 1] - t[i]
    return float(t[i] + off * step), float(y1 - 0.25 * (y0 - y2) * off)


def phases_from_curve(t, x, fps: float = DEFAULT_FPS) -> dict[str, float]:
    """The Table 2 quantities measured on a sampled curve ``x(t)`` (``t`` in frames).

    Same definitions as the parametric phases (golf paper, Table 2; issue 4): the stroke
    starts at the first grid point (``t[0]``, the address frame); backswing = start to
    the most negative position (``neg_amplitude``, cm); impact = first return to the
    address position ``x = 0`` after it (linear interpolation between samples);
    follow-through = impact to the most positive position after impact
    (``pos_amplitude``); ``putt_frames`` = start to that maximum; ``time_s`` =
    ``putt_frames / fps``; ``impact_speed`` = ``dx/dt`` at impact in m/s. Extremes are
    refined by parabolic interpolation, so a fine grid gives sub-frame precision.

    Raises :class:`~swarmfit.errors.UserInputError` when the curve has no backswing
    below 0 or never returns to 0 after it.

    Parameters
    ----------
    t : array_like
        Frames of the samples, increasing.
    x : array_like
        Positions in cm.
    fps : float
        Frame rate.

    Returns
    -------
    dict of str to float
        :data:`puttstat.phases.PHASE_NAMES` -> value.

    Examples
    --------
    >>> t = np.arange(0, 300, 0.1)
    >>> x = -20 * np.sin(np.pi * t / 150)      # back to 0 at frame 150, max at 225
    >>> ph = phases_from_curve(t, x)
    >>> round(ph["backswing_frames"], 2), round(ph["neg_amplitude"], 2), round(ph["impact_frame"], 2)
    (75.0, -20.0, 150.0)
    >>> round(ph["follow_through_frames"], 1), round(ph["pos_amplitude"], 2)
    (75.0, 20.0)
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or t.shape != x.shape or len(t) < 5:
        raise UserInputError("curve: t and x must be 1-D arrays of the same length (>= 5 points)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x))):
        raise UserInputError("curve: contains NaN or infinity")
    i_min = int(np.argmin(x))
    if x[i_min] >= 0:
        raise UserInputError("curve: no backswing (the curve never goes below the address position)")
    after = np.nonzero(x[i_min:] >= 0)[0]
    if len(after) == 0:
        raise UserInputError("curve: the putter never comes back to the address position (no impact)")
    j = i_min + int(after[0])
    t0, t1, x0, x1 = t[j - 1], t[j], x[j - 1], x[j]
    t_imp = float(t0 + (0 - x0) * (t1 - t0) / (x1 - x0)) if x1 != x0 else float(t1)
    slope = (x1 - x0) / (t1 - t0)  # cm per frame
    i_max = j + int(np.argmax(x[j:]))
    t_min, x_min = _parabolic_extreme(t, x, i_min)
    t_max, x_max = _parabolic_extreme(t, x, i_max)
    start = float(t[0])
    out = {
        "backswing_frames": t_min - start,
        "neg_amplitude": x_min,
        "downswing_frames": t_imp - t_min,
        "impact_frame": t_imp - start,
        "follow_through_frames": t_max - t_imp,
        "pos_amplitude": x_max,
        "putt_frames": t_max - start,
        "time_s": (t_max - start) / float(fps),
        "impact_speed": float(slope) * float(fps) / 100.0,
    }
    return out


def average_curve_phases(params, *, t_end: float, fps: float = DEFAULT_FPS, name: str = "") -> dict[str, float]:
    """Exact Table 2 quantities of the average of the curves ``params`` (n, K, 3).

    The average is the ``n K``-sinusoid curve with amplitudes ``a / n``; its phases come
    from :func:`puttstat.phases.stroke_phases` (same definitions as single trials).

    Parameters
    ----------
    params : array_like, shape (n, K, 3)
        The trials' parameters.
    t_end : float
        End of the window, frames.
    fps : float
        Frame rate.
    name : str
        Name for error messages.

    Returns
    -------
    dict of str to float
        :data:`puttstat.phases.PHASE_NAMES` -> value.

    Examples
    --------
    >>> p = np.array([[[10.0, np.pi / 100, -np.pi]], [[30.0, np.pi / 100, -np.pi]]])
    >>> round(average_curve_phases(p, t_end=160)["neg_amplitude"], 6)
    -20.0
    """
    params = _check_params(params)
    n = params.shape[0]
    flat = params.copy()
    flat[..., 0] /= n
    return stroke_phases(flat.reshape(-1), fps=fps, t_max=float(t_end), name=name)


@dataclass
class PlayerSignature:
    """One player's signature: outlier flags, the inliers' average curve, Table 2 row.

    ``phases`` are measured on the average curve; ``spread`` is the standard deviation
    (``ddof=1``) of each trial quantity across the inliers. When the rule flags every
    trial (possible with a handful of trials), all trials are averaged and
    ``n_inliers`` is 0. ``flags`` are always the paper's (its ellipses are drawn);
    ``outlier`` and ``rule`` say which rule chose the inliers.

    Attributes
    ----------
    player : str
    flags : OutlierFlags
        The paper's rule's flags.
    t : ndarray
        Frames of the average curve.
    curve : ndarray
        The inliers' average curve on ``t`` (Fig. 14).
    phases : dict of str to float
        Table 2 quantities of the average curve.
    spread : dict of str to float
        Standard deviation of each trial quantity over the inliers.
    n_trials : int
    extra : dict
        More details (the window, the number of inliers averaged).
    outlier : ndarray of bool or None
        The flags of the rule that chose the inliers (None: the paper's).
    rule : str
        That rule's name.
    """

    player: str
    flags: OutlierFlags
    t: np.ndarray
    curve: np.ndarray
    phases: dict[str, float]
    spread: dict[str, float]
    n_trials: int = 0
    extra: dict = field(default_factory=dict)
    #: the applied rule's outlier flags (None: the paper's, ``flags.outlier``) and its name
    outlier: np.ndarray | None = None
    rule: str = "paper"

    @property
    def outliers(self) -> np.ndarray:
        """The applied rule's outlier flags per trial."""
        return self.flags.outlier if self.outlier is None else self.outlier

    @property
    def n_inliers(self) -> int:
        return int((~self.outliers).sum())

    def row(self) -> dict:
        """The signature-table row (see :data:`SIGNATURE_COLUMNS`).

        Returns
        -------
        dict
        """
        row = {"player": self.player, "n_trials": self.n_trials, "n_inliers": self.n_inliers,
               "n_outliers": self.n_trials - self.n_inliers}
        row.update({name: self.phases.get(name, math.nan) for name in PHASE_NAMES})
        row.update({f"{name}_sd": self.spread.get(name, math.nan) for name in PHASE_NAMES})
        row["outlier_rule"] = self.rule
        return row


def player_signature(
    player: str,
    params,
    trial_phases: Mapping[str, Sequence[float]] | None = None,
    *,
    t_end: float | None = None,
    fps: float = DEFAULT_FPS,
    step: float = 0.05,
    min_outside: int | None = None,
    curve_phases: Callable[..., dict] | None = None,
    outlier=None,
    rule: str = "paper",
) -> PlayerSignature:
    """The golf paper's per-player signature (Sect. 6.2, Fig. 14, Table 2).

    Parameters
    ----------
    player : str
    params : array (n_trials, K, 3)
        The player's fitted trials in canonical form.
    trial_phases : mapping name -> sequence (n_trials,), optional
        Each trial's phase quantities; their standard deviation over the inliers is the
        spread. Without it the spread is NaN.
    t_end : float, optional
        End of the window on which the average curve's phases are measured (frames;
        default :data:`puttstat.phases.DEFAULT_T_MAX`). The study passes the median last
        frame of the player's inlier trials, so the curve is not extrapolated far.
    fps : float
        Frame rate for ``time_s`` and ``impact_speed``.
    step : float
        Grid step in frames (fine grid: sub-frame phase times).
    min_outside : int, optional
        Outlier threshold (default K: 3 of 6).
    curve_phases : callable, optional
        ``curve_phases(t, x, fps) -> dict`` measuring a sampled average curve; default:
        exact phases of the average as a sum of ``n K`` sinusoids
        (:func:`puttstat.phases.phases_batch`).
    outlier : bool array (n_trials,), optional
        Outlier flags of another rule (e.g. :func:`calibrated_outliers`) that choose the
        inliers instead of the paper's rule; ``rule`` names it.

    Returns
    -------
    PlayerSignature

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> base = np.array([[20.0, 0.021, -3.0], [2.0, 0.042, -3.0], [0.5, 0.045, 0.5]])
    >>> trials = base * (1 + 0.03 * rng.standard_normal((20, 3, 3)))
    >>> sig = player_signature("P1", trials, t_end=250)
    >>> sig.n_trials, sig.phases["neg_amplitude"] < 0
    (20, True)
    """
    params = _check_params(params)
    flags = paper_outliers(params, min_outside=min_outside)
    if outlier is not None:
        outlier = np.asarray(outlier, dtype=bool)
        if outlier.shape != (params.shape[0],):
            raise UserInputError(f"outlier: expected {params.shape[0]} flags, got shape {outlier.shape}")
    inl = flags.inlier if outlier is None else ~outlier
    if not inl.any():  # every trial an outlier (possible with very few trials): keep them all
        inl = np.ones_like(inl)

    t_end = DEFAULT_T_MAX if t_end is None else float(t_end)
    t = np.arange(0.0, t_end + step / 2, step)
    curve = average_curve(params[inl], t)
    if curve_phases is None:
        phases = average_curve_phases(params[inl], t_end=t_end, fps=fps, name=player)
    else:
        phases = curve_phases(t, curve, fps)
    spread = {}
    if trial_phases is not None:
        for name in PHASE_NAMES:
            if name in trial_phases:
                v = np.asarray(trial_phases[name], dtype=float)
                if v.shape != (params.shape[0],):
                    raise UserInputError(f"trial_phases[{name!r}]: expected {params.shape[0]} values, got {v.shape}")
                vi = v[inl]
                vi = vi[np.isfinite(vi)]
                spread[name] = float(vi.std(ddof=1)) if len(vi) > 1 else math.nan
    return PlayerSignature(player, flags, t, curve, phases, spread, n_trials=int(params.shape[0]),
                           outlier=outlier, rule=str(rule))


def signature_table(signatures: Sequence[PlayerSignature]):
    """Table 2 as a pandas DataFrame, one row per player (:data:`SIGNATURE_COLUMNS`).

    Parameters
    ----------
    signatures : sequence of PlayerSignature
        One per player.

    Returns
    -------
    pandas.DataFrame

    Examples
    --------
    >>> rng = np.random.default_rng(2)
    >>> base = np.array([[20.0, 0.021, -3.0], [2.0, 0.042, -3.0], [0.5, 0.045, 0.5]])
    >>> sig = player_signature("P1", base * (1 + 0.03 * rng.standard_normal((10, 3, 3))), t_end=250)
    >>> list(signature_table([sig]).columns[:4])
    ['player', 'n_trials', 'n_inliers', 'n_outliers']
    """
    import pandas as pd

    return pd.DataFrame([s.row() for s in signatures], columns=list(SIGNATURE_COLUMNS))
