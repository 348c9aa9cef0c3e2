"""How far a population's unseen players can be told from its known ones at all (issue 22): oracle
rules that know the truth the population was drawn from (:mod:`puttstat.synth.populations`).

A drawn player's trial varies each of the five free Table 2 phases by a lognormal factor
``exp(variation z)``, ``z`` correlated by the player's correlation matrix; so on the log-scaled
features its strokes are about ``N(log |target|, variation^2 R)`` (:func:`player_truth`; the
fitted strokes' own fit noise comes on top). Two oracles flag a stroke at a stated false-flag rate
(``rate``, default 5 %), their thresholds the ``1 - rate`` quantile of their score on draws from the
known players' true distributions (so their false-flag rate is ``rate`` up to Monte Carlo error):

``density``
    ``-log`` of the known players' true mixture density: the ideal rule of the distance family
    (ours, the Mahalanobis rules), which knows the known players exactly and nothing of the unseen
    one.
``lr``
    The Neyman-Pearson likelihood ratio of the unseen players' true density to the known players':
    the best flagged rate of any rule at that false-flag rate (it knows the unseen players).
``population``
    The likelihood ratio of a *new* player's stroke density to the known players', a new player
    being drawn from the population's distribution (:func:`population_truths`: what
    :mod:`puttstat.synth.populations` draws from, which no study knows). It knows the known players
    exactly and the population, not the unseen players: the Neyman-Pearson test of "a player of this
    population who is not one of these", so on average over unseen players no rule that does not
    know them flags more at that false-flag rate (up to the Monte Carlo error of the mixture and the
    players :func:`~puttstat.synth.populations.random_player` redraws because no curve fits their row).

:func:`oracle_rates` gives each oracle's flagged rate on draws from the unseen players (``power``,
the separability itself) and its flagged and false-flag rates on the population's actual fitted
fresh strokes (what the harness scores the study's rule on).

Examples
--------
>>> mu = np.zeros(2)
>>> known = [(mu, np.eye(2))]
>>> far = [(np.array([6.0, 0.0]), np.eye(2))]
>>> r = oracle_rates(known, far, np.zeros((0, 2)), np.zeros(0, dtype=bool), seed=0, n_draws=2000)
>>> r["lr"]["power"] > 0.99, r["density"]["power"] > 0.9
(True, True)
"""
from __future__ import annotations

import numpy as np

from .populations import FREE_PHASES, VARIATION_RANGE, PopulationPlayer, random_correlation, table2_ranges

__all__ = ["TRUTH_FEATURES", "player_truth", "population_truths", "log_features", "oracle_rates"]

#: the features the oracles score (the five free phases, as ``log |x|``), in
#: :data:`puttstat.attribution.features.FEATURE_NAMES` order (its first five)
TRUTH_FEATURES = FREE_PHASES
#: position in :func:`puttstat.synth.players.sample_player_params`'s factor vector ``z`` of each
#: of :data:`TRUTH_FEATURES` (``z`` is backswing, downswing, follow-through, negative and positive
#: amplitude)
_FACTOR_OF = (0, 3, 1, 2, 4)
#: players of :func:`population_truths`' mixture in :func:`oracle_rates`, and draws per player it
#: scores (its thresholds and power: a 95 % quantile of 5000 draws a player is within about 0.3 %
#: of its own rate)
POPULATION_PLAYERS = 2000
POPULATION_DRAWS = 5000


def player_truth(pp: PopulationPlayer) -> tuple[np.ndarray, np.ndarray]:
    """A drawn player's strokes' distribution on the log-scaled :data:`TRUTH_FEATURES` (before fit noise).

    Parameters
    ----------
    pp : PopulationPlayer

    Returns
    -------
    mean : ndarray (5,)
    cov : ndarray (5, 5)
    """
    mean = np.log(np.abs([float(pp.player.target[k]) for k in TRUTH_FEATURES]))
    R = np.asarray(pp.correlation, dtype=float)[np.ix_(_FACTOR_OF, _FACTOR_OF)]
    return mean, pp.variation ** 2 * R


def population_truths(n_players: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`player_truth` of ``n_players`` players drawn as :func:`puttstat.synth.populations.random_player`
    draws them (each free phase uniform in Table 2's range, the variation uniform in
    :data:`~puttstat.synth.populations.VARIATION_RANGE`, a :func:`~puttstat.synth.populations.random_correlation`),
    without solving their curves: a player's solved phases are its row's
    (``random_player`` solves without a downswing step). Their equal-weight mixture is a new
    player's stroke density on the log-scaled :data:`TRUTH_FEATURES` (the ``population`` oracle).

    Parameters
    ----------
    n_players : int
    seed : int

    Returns
    -------
    list of (mean, cov)

    Examples
    --------
    >>> truths = population_truths(3, seed=0)
    >>> len(truths), truths[0][0].shape, truths[0][1].shape
    (3, (5,), (5, 5))
    """
    rng = np.random.default_rng(seed)
    ranges = table2_ranges()
    out = []
    for _ in range(n_players):
        row = np.array([rng.uniform(*ranges[k]) for k in TRUTH_FEATURES])
        variation = rng.uniform(*VARIATION_RANGE)
        R = random_correlation(rng)[np.ix_(_FACTOR_OF, _FACTOR_OF)]
        out.append((np.log(np.abs(row)), variation ** 2 * R))
    return out


def log_features(X) -> np.ndarray:
    """The first five features (:data:`TRUTH_FEATURES`) of fitted strokes as ``log |x|``.

    Parameters
    ----------
    X : array (n, >= 5)

    Returns
    -------
    ndarray (n, 5)

    Examples
    --------
    >>> log_features(np.array([[1.0, -1.0, 1.0, 1.0, 1.0, 3.0]])).tolist()
    [[0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    return np.log(np.abs(np.asarray(X, dtype=float)[:, :len(TRUTH_FEATURES)]))


def _log_mixture(Z: np.ndarray, truths, chunk: int = 1000) -> np.ndarray:
    """``log`` of the equal-weight mixture of the Gaussians ``truths`` at the rows of ``Z`` (all
    components at once: whitened by their inverse Cholesky factors, ``chunk`` rows at a time)."""
    means = np.array([m for m, _ in truths])
    W = np.linalg.inv(np.linalg.cholesky(np.array([c for _, c in truths])))   # (k, d, d)
    Wm = np.einsum("kij,kj->ki", W, means)[:, :, None]
    d = means.shape[1]
    const = np.log(np.abs(np.diagonal(W, axis1=1, axis2=2))).sum(axis=1) - 0.5 * d * np.log(2 * np.pi)
    out = np.empty(len(Z))
    for i in range(0, len(Z), chunk):
        w = W @ Z[i:i + chunk].T - Wm                                          # (k, d, n)
        out[i:i + chunk] = np.logaddexp.reduce(const[:, None] - 0.5 * np.einsum("kdn,kdn->kn", w, w), axis=0)
    return out - np.log(len(truths))


def _draws(truths, n: int, rng) -> np.ndarray:
    return np.vstack([rng.multivariate_normal(m, c, n) for m, c in truths])


def oracle_rates(known, unseen, Z_fresh, unseen_mask, *, rate: float = 0.05, seed: int = 0,
                 n_draws: int = 20000, population=None) -> dict:
    """The ``density`` and ``lr`` oracles (see the module docstring) of one population, and the
    ``population`` oracle when ``population`` is given.

    Parameters
    ----------
    known, unseen : sequence of (mean, cov)
        :func:`player_truth` of the known and of the unseen players.
    Z_fresh : array (m, 5)
        The fresh strokes' :func:`log_features` (known players' and unseen players').
    unseen_mask : array of bool (m,)
        Which fresh strokes are the unseen players'.
    rate : float
        The stated false-flag rate.
    seed : int
        Seeds the draws.
    n_draws : int
        Draws per known player (the threshold) and per unseen player (the power).
    population : sequence of (mean, cov), optional
        :func:`population_truths`: the ``population`` oracle's new-player mixture (scored on the
        first :data:`POPULATION_DRAWS` draws of each player).

    Returns
    -------
    dict
        Per oracle: ``power`` (mean over the unseen players of the share of their draws flagged),
        ``flagged_rate`` and ``false_flag_rate`` on the fresh strokes (None without such strokes),
        ``threshold``.
    """
    rng = np.random.default_rng(seed)
    Zk = [_draws([k], n_draws, rng) for k in known]
    Zu = [_draws([u], n_draws, rng) for u in unseen]
    Z_fresh = np.asarray(Z_fresh, dtype=float)
    mask = np.asarray(unseen_mask, dtype=bool)
    scores = {"density": (lambda Z: -_log_mixture(Z, known), n_draws),
              "lr": (lambda Z: _log_mixture(Z, unseen) - _log_mixture(Z, known), n_draws)}
    if population is not None:
        scores["population"] = (lambda Z: _log_mixture(Z, population) - _log_mixture(Z, known),
                                min(n_draws, POPULATION_DRAWS))
    out = {}
    for name, (score, n) in scores.items():
        thr = float(np.quantile(score(np.vstack([z[:n] for z in Zk])), 1.0 - rate))
        flags = score(Z_fresh) > thr if len(Z_fresh) else np.zeros(0, dtype=bool)
        out[name] = {"power": float(np.mean([np.mean(score(z[:n]) > thr) for z in Zu])),
                     "flagged_rate": float(flags[mask].mean()) if mask.any() else None,
                     "false_flag_rate": float(flags[~mask].mean()) if (~mask).any() else None,
                     "threshold": thr}
    return out
