"""Which attribution model a study uses (:func:`choose_model`): the candidate with the lowest
cross-validated log loss, unless it beats the preferred candidate by no more than one paired standard
error (or :data:`TIE`), with its margin over every other candidate as a paired difference and its
standard error over the folds. The preferred candidate is the stack
(:mod:`puttstat.attribution.stacking`) when it is among them, kept unless beaten by more than
:data:`STACK_SELECTION_SE` standard errors; else our signature model.

The preference for the signature model is the one-standard-error rule: a win inside the noise of
the folds is no evidence, and a study of well-separated players has several candidates within a
thousandth of each other in cross-validated log loss whose fresh-stroke log losses differ by ten
times that (a Gaussian naive Bayes, 0.0002 ahead of the signature model with a standard error of
0.005 over five folds, is overconfident on the few fresh strokes it gets wrong).

The comparison is nested: each candidate's own settings (the signature model's covariance
structure, shrinkage and calibration; logistic regression's ``C``; QDA's shrinkage) are chosen
by an inner cross-validation inside each outer training part, and the candidates are compared
on the outer folds' held-out strokes, the same folds for all
(:func:`puttstat.attribution.evaluation.evaluate_attribution`). The winner's outer log loss is
slightly optimistic (it is the smallest of a few noisy estimates); its margin's standard error
says how much of the win is noise, and ``python -m puttstat.cli.evaluation --populations N``
measures the choice on fresh strokes.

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

__all__ = ["fold_paired_difference", "choose_model", "PREFERRED", "TIE", "STACK_SELECTION_SE"]

#: the candidate kept unless another beats it by more than one paired standard error
PREFERRED = "signature"
#: ... and by more than this in log loss (the issue's ties)
TIE = 0.005
#: with the stack among the candidates (:mod:`puttstat.attribution.stacking`) it is the one kept, unless
#: another beats it by more than this many paired standard errors (it contains every candidate: one of
#: them alone must be better beyond the noise of five folds; the tolerance of
#: :data:`puttstat.attribution.crossval.SELECTION_SE`)
STACK_SELECTION_SE = 2.0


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


def _keeps_preferred(per_stroke: Mapping[str, np.ndarray], folds: np.ndarray, best: str,
                     preferred: str | None, tie: float, tolerance_se: float) -> bool:
    if preferred is None or preferred == best or preferred not in per_stroke:
        return False
    d = fold_paired_difference(per_stroke[best], per_stroke[preferred], folds)
    return -d["log_loss_difference"] <= max(tie, tolerance_se * (d["standard_error"] or 0.0))


def choose_model(per_stroke: Mapping[str, np.ndarray], folds: np.ndarray, *, preferred: str | None = PREFERRED,
                 tie: float = TIE, tolerance_se: float = 1.0) -> dict:
    """The candidate with the lowest mean held-out log loss (ties: the first named), or
    ``preferred`` when the lowest beats it by at most one paired standard error or ``tie``; and
    how the chosen compares with every other candidate (:func:`fold_paired_difference`).

    Parameters
    ----------
    per_stroke : mapping of str to ndarray (n,)
        Candidate -> per-stroke held-out log losses, all on the same strokes and folds.
    folds : ndarray of int (n,)
    preferred : str or None
        The candidate kept within the noise (None: always the lowest).
    tie : float
        Log-loss differences this small are ties even with a smaller standard error.
    tolerance_se : float
        How many paired standard errors the lowest must beat ``preferred`` by
        (:data:`STACK_SELECTION_SE` when ``preferred`` is the stack).

    Returns
    -------
    dict
        ``chosen``, ``log_loss`` (its cross-validated log loss), ``lowest`` (the candidate with
        the lowest log loss), ``runner_up`` (the best of the others; None with one candidate),
        ``margin`` (chosen minus runner-up), ``against`` (chosen minus each other candidate),
        ``preferred``, ``tolerance_se``, ``rule``.

    Examples
    --------
    >>> folds = np.array([0, 0, 1, 1])
    >>> near = {"signature": np.array([0.20, 0.30, 0.20, 0.30]), "lda": np.array([0.20, 0.29, 0.21, 0.28])}
    >>> choose_model(near, folds)["chosen"], choose_model(near, folds, preferred=None)["chosen"]
    ('signature', 'lda')
    """
    scores = {name: float(np.mean(v)) for name, v in per_stroke.items()}
    order = sorted(scores, key=lambda n: (scores[n], list(scores).index(n)))
    lowest = order[0]
    chosen = preferred if _keeps_preferred(per_stroke, folds, lowest, preferred, tie, tolerance_se) else lowest
    order = [chosen] + [n for n in order if n != chosen]
    against = {n: fold_paired_difference(per_stroke[chosen], per_stroke[n], folds) for n in order[1:]}
    runner_up = order[1] if len(order) > 1 else None
    return {"chosen": chosen, "log_loss": scores[chosen], "lowest": lowest, "runner_up": runner_up,
            "preferred": preferred, "tolerance_se": float(tolerance_se),
            "margin": against.get(runner_up), "against": against,
            "rule": "the candidate with the lowest cross-validated log loss (outer folds; each candidate's "
                    "settings chosen by inner cross-validation on the outer training part)"
                    + ("" if preferred is None else
                       f", unless it beats {preferred} by no more than {tolerance_se:g} paired standard error(s) "
                       f"or {tie:g} (then {preferred})")
                    + "; differences are chosen minus the other, standard errors over the folds"}
