"""The attribution model against plain baselines on fresh synthetic strokes (issue 10, part 5).

One *evaluation set* (:func:`attribution_set`) is what a user would meet after a study:

* a training study of the six Table 2 players (:func:`puttstat.synth.study.write_synth_study`,
  30 trials each by default) at a trial-to-trial ``variation`` (0.10, 0.15, ...);
* fresh strokes of the same players (20 each: 120 strokes, another seed);
* strokes of the seventh player (:data:`puttstat.synth.study.SEVENTH`, 10 by default), whom
  the study never saw.

Every stroke is fitted like ``puttstat attribute`` fits a query (the default fit, Laplace
feature covariance) and turned into the six phase features; the training strokes too (as
``puttstat study --no-posterior``), so one set costs a few seconds per 100 strokes.
:func:`evaluate_set` trains our model and the scikit-learn baselines on the study and scores
them on the fresh strokes (:func:`puttstat.attribution.evaluation.evaluate_fresh`); :func:`run` repeats it
over seeds and variations and summarises means with standard errors.

Command line (the numbers of the issue's closing note), in :mod:`puttstat.cli.evaluation`::

    python -m puttstat.cli.evaluation --variation 0.10 0.15 --seeds 0 1 2 3 4 -o OUT.json

Examples
--------
>>> summary = summarise([{"models": {"lda": {"log_loss": 0.2}}}, {"models": {"lda": {"log_loss": 0.4}}}])
>>> round(summary["lda"]["log_loss"]["mean"], 3), round(summary["lda"]["log_loss"]["se"], 3)
(0.3, 0.1)
"""
from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.rng import spawn_seeds

from ..attribution.evaluation import evaluate_fresh
from ..attribution.features import FEATURE_NAMES
from ..trials import FIT_EXECUTION, featurize_files
from .study import SEVENTH, player_names, synth_test_strokes, write_synth_study

__all__ = ["attribution_set", "evaluate_set", "summarise", "run", "SUMMARY_KEYS"]


def _featurize(paths: Sequence[Path], seed: int, execution: Execution) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    recs = featurize_files(paths, seed=seed, posterior=False, features=FEATURE_NAMES, execution=execution)
    ok = np.array([r.ok for r in recs], dtype=bool)
    X = np.array([r.features for r in recs if r.ok], dtype=float)
    S = np.array([r.feature_cov for r in recs if r.ok], dtype=float)
    return X, S, ok


def attribution_set(folder, *, variation: float = 0.15, seed: int = 0, n_trials: int = 30,
                    n_test: int = 20, n_unknown: int = 10, execution: Execution | Mapping[str, Any] | None = None,
                    workers: int | None = None) -> dict:
    """Fitted features of one evaluation set (see the module docstring), written under ``folder``.

    Returns ``{"train": (X, S, y), "test": (X, S, y), "variation", "seed", "n_failed"}``
    with the seventh player's strokes labelled :data:`~puttstat.synth.study.SEVENTH` in the
    test part; strokes whose fit fails (rare) are left out and counted in ``n_failed``.

    Parameters
    ----------
    folder : str or os.PathLike
        Where the set's clouds are written.
    variation : float
        Trial-to-trial variation of the players.
    seed : int
        Seeds the study, the fresh strokes, the seventh player and the fits.
    n_trials : int
        Training trials per player.
    n_test : int
        Fresh strokes per known player.
    n_unknown : int
        Strokes of the seventh player.
    execution : swarmfit.execution.Execution, mapping or None
        Where the strokes are fitted (default :data:`puttstat.trials.FIT_EXECUTION`, two processes).
    workers : int, optional
        Deprecated (one release): ``execution=Execution(workers=...)``.

    Returns
    -------
    dict
    """
    execution = execution_from_legacy("attribution_set", execution, default=FIT_EXECUTION, workers=workers)
    s_study, s_test, s_unknown, s_fit = spawn_seeds(int(seed), 4)
    folder = Path(folder)
    study = write_synth_study(folder / "study", n_trials=n_trials, variation=variation, seed=s_study)
    six = player_names()
    train_files = [(f, p) for p in six for f in sorted((study / p).glob("trial*.csv"))]
    test = synth_test_strokes(folder / "test", players=six, n_per_player=n_test, variation=variation,
                              seed=s_test)
    test += synth_test_strokes(folder / "unknown", players=[SEVENTH], n_per_player=n_unknown,
                               variation=variation, seed=s_unknown)
    out: dict = {"variation": float(variation), "seed": int(seed), "n_failed": 0}
    for part, files, s in (("train", train_files, s_fit), ("test", test, s_fit + 1)):
        X, S, ok = _featurize([f for f, _ in files], s, execution)
        y = np.array([p for _, p in files])[ok]
        out[part] = (X, S, y)
        out["n_failed"] += int((~ok).sum())
    return out


def evaluate_set(data: dict, **model_options) -> dict:
    """Train on the set's study and score our model and the baselines on its fresh strokes.

    Parameters
    ----------
    data : dict
        A set from :func:`attribution_set`.
    **model_options
        Options of the attribution model.

    Returns
    -------
    dict
        Metrics per model (ours and the baselines), with ``variation``, ``seed``, ``n_failed``.
    """
    X, S, y = data["train"]
    Xt, St, yt = data["test"]
    ev = evaluate_fresh(X, y, S, Xt, yt, St, unknown_label=SEVENTH, seed=data["seed"], **model_options)
    ev.update(variation=data["variation"], seed=data["seed"], n_failed=data["n_failed"])
    return ev


#: the metrics :func:`summarise` averages (mean and standard error over seeds)
SUMMARY_KEYS = ("log_loss", "brier", "accuracy", "unknown_flag_rate", "false_flag_rate")


def summarise(evaluations: Sequence[dict]) -> dict:
    """Mean and standard error over seeds of every model's scalar metrics.

    Returns ``{model: {metric: {"mean", "se", "n"}}}``; ``se`` is the standard deviation
    over seeds over ``sqrt(n)`` (None for one seed).

    Parameters
    ----------
    evaluations : sequence of dict
        Results of :func:`evaluate_set` over seeds.

    Returns
    -------
    dict
    """
    out: dict = {}
    names = [m for m in evaluations[0]["models"]]
    for name in names:
        out[name] = {}
        for key in SUMMARY_KEYS:
            vals = np.array([e["models"][name][key] for e in evaluations
                             if e["models"][name].get(key) is not None], dtype=float)
            if len(vals) == 0:
                continue
            se = float(vals.std(ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else None
            out[name][key] = {"mean": float(vals.mean()), "se": se, "n": int(len(vals))}
    return out


def run(variations: Sequence[float], seeds: Sequence[int], *, n_trials: int = 30, n_test: int = 20,
        n_unknown: int = 10, log=None, execution: Execution | Mapping[str, Any] | None = None,
        workers: int | None = None) -> dict:
    """Every (variation, seed) set evaluated, with per-variation summaries.

    Parameters
    ----------
    variations : sequence of float
        Trial-to-trial variations to evaluate.
    seeds : sequence of int
        One set per seed and variation.
    n_trials, n_test, n_unknown : int
        As :func:`attribution_set`.
    log : callable, optional
        ``log(message)`` after each set.
    execution : swarmfit.execution.Execution, mapping or None
        Where the strokes are fitted (default :data:`puttstat.trials.FIT_EXECUTION`, two processes).
    workers : int, optional
        Deprecated (one release): ``execution=Execution(workers=...)``.

    Returns
    -------
    dict
        ``settings`` and per variation the evaluations and their :func:`summarise`.
    """
    execution = execution_from_legacy("run", execution, default=FIT_EXECUTION, workers=workers)
    result: dict = {"settings": {"n_trials": n_trials, "n_test": n_test, "n_unknown": n_unknown,
                                 "uncertainty": "laplace", "seeds": [int(s) for s in seeds]},
                    "variations": {}}
    for v in variations:
        evs = []
        for s in seeds:
            with tempfile.TemporaryDirectory(prefix="puttstat-eval-") as tmp:
                data = attribution_set(tmp, variation=v, seed=s, n_trials=n_trials, n_test=n_test,
                                       n_unknown=n_unknown, execution=execution)
            evs.append(evaluate_set(data))
            if log is not None:
                m = evs[-1]["models"]
                log(f"variation {v} seed {s}: " + ", ".join(
                    f"{k} {m[k]['log_loss']:.3f}/{m[k]['accuracy']:.3f}" for k in m))
        result["variations"][f"{v:g}"] = {"summary": summarise(evs), "runs": evs}
    return result
