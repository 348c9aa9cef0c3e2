"""Which attribution model a study uses: the candidate with the lowest cross-validated log loss
(:func:`choose_model`), with its margin over every other candidate as a paired difference and
its standard error over the folds.

The comparison is nested: each candidate's own settings (the signature model's covariance
structure, shrinkage and calibration; logistic regression's ``C``; QDA's shrinkage) are chosen
by an inner cross-validation inside each outer training part, and the candidates are compared
on the outer folds' held-out strokes, the same folds for all
(:func:`puttstat.attribution.evaluation.evaluate_attribution`). The winner's outer log loss is
slightly optimistic (it is the smallest of a few noisy estimates); its margin's standard error
says how much of the win is noise, and ``python -m puttstat.synth.evaluation`` measures the
choice on fresh strokes.

Examples
--------
>>> import numpy as np
>>> losses = {"signature": np.array([0.2, 0.3, 0.2, 0.3]), "lda": np.array([0.4, 0.4, 0.5, 0.3])}
>>> choice = choose_model(losses, np.array([0, 0, 1, 1]))
>>> choice["chosen"], choice["runner_up"], round(choice["margin"]["log_loss_difference"], 3)
('signature', 'lda', -0.15)
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

__all__ = ["fold_paired_difference", "choose_model"]


def fold_paired_difference(ours: np.ndarray, theirs: np.ndarray, folds: np.ndarray) -> dict:
    """The mean per-stroke log-loss difference ``ours - theirs`` and its standard error over the
    folds (the standard deviation of the per-fold mean differences over ``sqrt(k)``).

    Parameters
    ----------
    ours, theirs : ndarray (n,)
        Per-stroke log losses on the same held-out strokes.
    folds : ndarray of int (n,)
        The fold of each stroke.

    Returns
    -------
    dict
        ``log_loss_difference`` (negative: ours better), ``standard_error``, ``n_folds``.

    Examples
    --------
    >>> d = fold_paired_difference(np.array([1.0, 1.0, 2.0, 2.0]), np.zeros(4), np.array([0, 0, 1, 1]))
    >>> d["log_loss_difference"], d["standard_error"]
    (1.5, 0.5)
    """
    diff = np.asarray(ours, dtype=float) - np.asarray(theirs, dtype=float)
    per_fold = np.array([diff[folds == f].mean() for f in np.unique(folds)])
    k = len(per_fold)
    se = float(per_fold.std(ddof=1) / math.sqrt(k)) if k > 1 else None
    return {"log_loss_difference": float(diff.mean()), "standard_error": se, "n_folds": int(k)}


def choose_model(per_stroke: Mapping[str, np.ndarray], folds: np.ndarray) -> dict:
    """The candidate with the lowest mean held-out log loss (ties: the first named), and how it
    compares with every other candidate (:func:`fold_paired_difference`).

    Parameters
    ----------
    per_stroke : mapping of str to ndarray (n,)
        Candidate -> per-stroke held-out log losses, all on the same strokes and folds.
    folds : ndarray of int (n,)

    Returns
    -------
    dict
        ``chosen``, ``log_loss`` (its cross-validated log loss), ``runner_up`` (None with one
        candidate), ``margin`` (chosen minus runner-up), ``against`` (chosen minus each other
        candidate), ``rule``.
    """
    scores = {name: float(np.mean(v)) for name, v in per_stroke.items()}
    order = sorted(scores, key=lambda n: (scores[n], list(scores).index(n)))
    chosen = order[0]
    against = {n: fold_paired_difference(per_stroke[chosen], per_stroke[n], folds) for n in order[1:]}
    runner_up = order[1] if len(order) > 1 else None
    return {"chosen": chosen, "log_loss": scores[chosen], "runner_up": runner_up,
            "margin": against.get(runner_up), "against": against,
            "rule": "the candidate with the lowest cross-validated log loss (outer folds; each candidate's "
                    "settings chosen by inner cross-validation on the outer training part); differences are "
                    "chosen minus the other, standard errors over the folds"}
