"""How many sinusoids does a stroke need? K = 1..4 compared under one likelihood.

The golf paper (Sect. 6, Fig. 5) chose three sinusoids by the fitted MSE alone (2.66,
0.71 and 0.69 for one, two and three on its stroke), a number that can only go down as
K grows. Here every K is fitted (:func:`puttstat.fit.fit_stroke`) and compared with
:mod:`swarmfit.compare`'s convention -- the Gaussian log-likelihood with the noise at its
MLE, ``k = 3K + 1`` parameters (the noise counted) -- by AIC, AICc and BIC, and, from the
posterior of every K (:func:`puttstat.posterior.stroke_posterior`), by PSIS-LOO
(``elpd_loo``, higher is better) with stacking weights.

Choice of ``best`` (``criterion="loo"``, the default)
-----------------------------------------------------
The **smallest K whose elpd_loo is within max(4, 2 dse) of the highest**, ``dse`` being the
standard error of that K's difference to the best (:func:`arviz.compare`). Why:

* LOO measures what a model is for -- predicting held-out points of the same stroke --
  with the posterior's own uncertainty, and needs no parameter count. BIC and AIC
  count ``3K + 1`` parameters as if every one were identifiable, which fails exactly
  where the question is asked: a superfluous sinusoid has an amplitude near zero (its
  frequency and phase are then undetermined) or merges with another one.
* Differences smaller than about 4 (Vehtari et al.'s rule of thumb for elpd) or than two
  standard errors are noise; among models that predict equally well the simplest is
  kept (parsimony, and stable phases). One sinusoid plus noise thus gives K = 1, while
  a stroke whose backswing and follow-through differ needs K >= 2.

``criterion="bic"`` (smallest BIC) or ``"aicc"`` choose without posteriors (faster).

Examples
--------
>>> rule_best_loo([-300.0, -250.0, -249.0, -249.5], [20.0, 1.5, 0.0, 0.8])   # K = 2 suffices
1
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import pandas as pd

from swarmfit.compare import akaike_weights, information_criteria, loo, loo_compare
from swarmfit.errors import UserInputError
from swarmfit.rng import legacy_seed, make_rng, spawn_seeds

from .fit import fit_stroke
from .model import MAX_COMPONENTS
from .posterior import stroke_posterior

__all__ = ["ModelComparison", "compare_stroke_models", "rule_best_loo", "CRITERIA", "ROW_KEYS",
           "LOO_THRESHOLD"]

#: how ``best`` can be chosen
CRITERIA = ("loo", "bic", "aicc")
#: keys of every row of :meth:`ModelComparison.to_json_dict`
ROW_KEYS = ("components", "n_params", "mse", "loglik", "aic", "aicc", "bic", "elpd_loo",
            "elpd_se", "p_loo", "n_bad_k", "weight", "aic_weight", "bic_weight", "converged")
#: elpd differences below this are treated as noise (Vehtari et al., loo FAQ)
LOO_THRESHOLD = 4.0


def rule_best_loo(elpd: Sequence[float], dse: Sequence[float], threshold: float = LOO_THRESHOLD) -> int:
    """Index of the simplest model whose elpd is within ``max(threshold, 2 dse)`` of the best.

    ``elpd`` and ``dse`` are ordered from the simplest model up; ``dse`` is each model's
    standard error of the difference to the best (0 for the best).

    Parameters
    ----------
    elpd : sequence of float
        PSIS-LOO expected log predictive density per model, simplest first.
    dse : sequence of float
        Standard error of each model's difference to the best.
    threshold : float
        Smallest elpd difference that counts.

    Returns
    -------
    int
        Index into ``elpd``.

    Examples
    --------
    >>> rule_best_loo([-100.0, -98.0], [3.0, 0.0])
    0
    """
    e = np.asarray(elpd, dtype=float)
    s = np.asarray(dse, dtype=float)
    if e.size == 0 or e.shape != s.shape or not np.all(np.isfinite(e)):
        raise UserInputError("rule_best_loo: expected finite elpd values and their dse")
    gap = e.max() - e
    ok = gap <= np.maximum(threshold, 2.0 * np.nan_to_num(s, nan=0.0))
    return int(np.flatnonzero(ok)[0])


@dataclass
class ModelComparison:
    """The comparison of K = 1..max for one stroke.

    Attributes
    ----------
    table : DataFrame
        One row per K (index ``components``), columns :data:`ROW_KEYS`.
    best : int
        The chosen K (rule in the module docstring).
    criterion : str
    fits : dict of int to StrokeFit
    posteriors : dict of int to StrokePosterior (empty with ``posterior=False``)
    file : str
    seed : int
    """

    table: pd.DataFrame
    best: int
    criterion: str
    fits: dict
    posteriors: dict
    file: str = ""
    seed: int = 0
    info: dict = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """The table as JSON-friendly dicts (NaN becomes None).

        Returns
        -------
        list of dict
            One dict per K with the keys of :data:`ROW_KEYS`.
        """
        out = []
        for _, r in self.table.iterrows():
            row = {}
            for key in ROW_KEYS:
                v = r.get(key)
                if key in ("components", "n_params", "n_bad_k") and v is not None and np.isfinite(v):
                    row[key] = int(v)
                elif key == "converged":
                    row[key] = None if v is None or (isinstance(v, float) and np.isnan(v)) else bool(v)
                else:
                    row[key] = None if v is None or not np.isfinite(float(v)) else float(v)
            out.append(row)
        return out

    def to_json_dict(self) -> dict[str, Any]:
        """``{"file", "models": [row per K], "best", "criterion", "seed", "skipped"}``
        (``skipped``: values of K with too few points, 3K + 2 needed).

        Returns
        -------
        dict
        """
        return {"file": self.file, "models": self.rows(), "best": int(self.best),
                "criterion": self.criterion, "seed": int(self.seed),
                "skipped": [int(k) for k in self.info.get("skipped_components", [])]}


def compare_stroke_models(cloud, max_components: int = MAX_COMPONENTS, *, seed: int | np.random.Generator | None = None,
                          method: str = "varpro", criterion: str = "loo",
                          posterior_options: dict | None = None, start: str = "error") -> ModelComparison:
    """Fit K = 1..``max_components`` sinusoids to one stroke and compare them.

    Parameters
    ----------
    cloud : puttstat.cloud.Cloud
        The stroke (``frame``, ``x_cm``).
    max_components : int
        Largest K (1..4).
    seed : int or Generator, optional
        Seeds of every fit and posterior are derived from it.
    method : str
        Fit method of :func:`puttstat.fit.fit_stroke`.
    criterion : {"loo", "bic", "aicc"}
        How ``best`` is chosen; ``"loo"`` needs a posterior per K (the default).
    posterior_options : dict, optional
        Passed to :func:`puttstat.posterior.stroke_posterior`; default 8000 steps, 2000
        draws and no time limit (``max_time`` adds one, and makes seeded results depend on
        the machine's speed).
    start : {"error", "auto"}
        A cloud that does not start at frame 0 (:func:`puttstat.fit.prepare_cloud`).

    Returns
    -------
    ModelComparison
    """
    if isinstance(max_components, bool) or not isinstance(max_components, (int, np.integer)) \
            or not 1 <= max_components <= MAX_COMPONENTS:
        raise UserInputError(f"max_components: expected an integer 1..{MAX_COMPONENTS}, got {max_components!r}",
                             parameter="max_components")
    if criterion not in CRITERIA:
        raise UserInputError(f"criterion: expected one of {', '.join(CRITERIA)}, got {criterion!r}")
    if criterion == "loo" and max_components < 2:
        criterion_used = "bic"
    else:
        criterion_used = criterion
    seed_int, _ = make_rng(seed)
    seeds = spawn_seeds(seed_int, 2 * max_components)
    # a step budget, no wall-clock limit unless asked for: a seed gives the same numbers on every machine
    opts = {"max_time": None, "max_steps": 8000, "max_draws": 2000}
    opts.update(posterior_options or {})
    n_points = len(np.asarray(cloud.frame))
    Ks = [k for k in range(1, int(max_components) + 1) if n_points >= 3 * k + 2]
    skipped = [k for k in range(1, int(max_components) + 1) if k not in Ks]
    if not Ks:
        raise UserInputError(f"{getattr(cloud, 'path', None) or 'cloud'}: {n_points} points are too few "
                             "for even one sinusoid (need at least 5)")
    fits, posts, rows = {}, {}, {}
    for k in Ks:
        fit = fit_stroke(cloud, method=method, components=k, seed=seeds[2 * (k - 1)], start=start)
        fits[k] = fit
        n = int(len(fit.frames))
        ic = information_criteria(float(fit.mse) * n, n, 3 * k)
        rows[k] = {"components": k, "n_params": 3 * k, "mse": float(fit.mse), "loglik": ic["loglik"],
                   "aic": ic["aic"], "aicc": ic["aicc"], "bic": ic["bic"]}
        if criterion_used == "loo":
            posts[k] = stroke_posterior(fit, seed=seeds[2 * (k - 1) + 1], **opts)
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "components"
    table["aic_weight"] = akaike_weights(table["aic"].to_numpy())
    table["bic_weight"] = akaike_weights(table["bic"].to_numpy())
    info: dict[str, Any] = {}
    if posts:
        names = {k: f"K{k}" for k in posts}
        cmp = loo_compare({names[k]: posts[k].posterior for k in posts}, method="stacking", seed=legacy_seed(seed_int))
        table["elpd_loo"] = [float(cmp.loc[names[k], "elpd_loo"]) for k in table.index]
        table["elpd_se"] = [float(cmp.loc[names[k], "se"]) for k in table.index]
        table["p_loo"] = [float(cmp.loc[names[k], "p_loo"]) for k in table.index]
        table["dse"] = [float(cmp.loc[names[k], "dse"]) for k in table.index]
        table["weight"] = [float(cmp.loc[names[k], "weight"]) for k in table.index]
        table["converged"] = [bool(posts[k].converged) for k in table.index]

        table["n_bad_k"] = [loo(posts[k].posterior)["n_bad_k"] for k in table.index]
        best_i = rule_best_loo(table["elpd_loo"].to_numpy(), table["dse"].to_numpy())
        best = int(table.index[best_i])
    else:
        for col in ("elpd_loo", "elpd_se", "p_loo", "dse"):
            table[col] = np.nan
        table["n_bad_k"] = np.nan
        table["converged"] = None
        col = "bic" if criterion_used == "bic" else "aicc"
        table["weight"] = table[f"{col}_weight"] if col == "bic" else akaike_weights(table["aicc"].to_numpy())
        best = int(table[col].idxmin())
    info["criterion_requested"] = criterion
    info["skipped_components"] = skipped  # too few points (need 3K + 2: 3K parameters, noise, one spare)
    return ModelComparison(table=table, best=best, criterion=criterion_used, fits=fits, posteriors=posts,
                           file=str(getattr(cloud, "path", "") or getattr(cloud, "name", "") or ""),
                           seed=seed_int, info=info)
