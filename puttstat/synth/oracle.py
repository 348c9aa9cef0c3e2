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

from .populations import FREE_PHASES, PopulationPlayer

__all__ = ["TRUTH_FEATURES", "player_truth", "log_features", "oracle_rates"]

#: the features the oracles score (the five free phases, as ``log |x|``), in
#: :data:`puttstat.attribution.features.FEATURE_NAMES` order (its first five)
TRUTH_FEATURES = FREE_PHASES
#: position in :func:`puttstat.synth.players.sample_player_params`'s factor vector ``z`` of each
#: of :data:`TRUTH_FEATURES` (``z`` is backswing, downswing, follow-through, negative and positive
#: amplitude)
_FACTOR_OF = (0, 3, 1, 2, 4)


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


def _log_mixture(Z: np.ndarray, truths) -> np.ndarray:
    """``log`` of the equal-weight mixture of the Gaussians ``truths`` at the rows of ``Z``."""
    cols = []
    for mean, cov in truths:
        L = np.linalg.cholesky(cov)
        z = np.linalg.solve(L, (Z - mean).T)
        cols.append(-0.5 * np.sum(z * z, axis=0) - np.sum(np.log(np.diag(L))) - 0.5 * len(mean) * np.log(2 * np.pi))
    return np.logaddexp.reduce(np.column_stack(cols), axis=1) - np.log(len(truths))


def _draws(truths, n: int, rng) -> np.ndarray:
    return np.vstack([rng.multivariate_normal(m, c, n) for m, c in truths])


def oracle_rates(known, unseen, Z_fresh, unseen_mask, *, rate: float = 0.05, seed: int = 0,
                 n_draws: int = 20000) -> dict:
    """The ``density`` and ``lr`` oracles (see the module docstring) of one population.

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

    Returns
    -------
    dict
        Per oracle: ``power`` (mean over the unseen players of the share of their draws flagged),
        ``flagged_rate`` and ``false_flag_rate`` on the fresh strokes (None without such strokes),
        ``threshold``.
    """
    rng = np.random.default_rng(seed)
    Zk = _draws(known, n_draws, rng)
    Zu = [_draws([u], n_draws, rng) for u in unseen]
    Z_fresh = np.asarray(Z_fresh, dtype=float)
    mask = np.asarray(unseen_mask, dtype=bool)
    scores = {"density": lambda Z: -_log_mixture(Z, known),
              "lr": lambda Z: _log_mixture(Z, unseen) - _log_mixture(Z, known)}
    out = {}
    for name, score in scores.items():
        thr = float(np.quantile(score(Zk), 1.0 - rate))
        flags = score(Z_fresh) > thr if len(Z_fresh) else np.zeros(0, dtype=bool)
        out[name] = {"power": float(np.mean([np.mean(score(z) > thr) for z in Zu])),
                     "flagged_rate": float(flags[mask].mean()) if mask.any() else None,
                     "false_flag_rate": float(flags[~mask].mean()) if (~mask).any() else None,
                     "threshold": thr}
    return out
