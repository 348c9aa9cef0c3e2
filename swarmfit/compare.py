"""Model comparison under one log-likelihood convention: AIC, AICc, BIC, Akaike weights,
PSIS-LOO (ArviZ) with stacking / pseudo-BMA weights.

Convention
----------
Every criterion here uses the **Gaussian log-likelihood with the noise at its maximum-
likelihood value**: for ``n`` residuals with sum of squares ``SSE``,
``sigma^2_mle = SSE / n`` and

    loglik = -n/2 (log(2 pi sigma^2_mle) + 1).

The number of parameters ``k`` counts the noise too: ``k = n_params + 1``. Then

* ``AIC  = 2k - 2 loglik`` (Akaike 1974),
* ``AICc = AIC + 2k(k + 1) / (n - k - 1)`` (Hurvich & Tsai 1989; infinite when
  ``n <= k + 1``),
* ``BIC  = k log n - 2 loglik`` (Schwarz 1978),
* Akaike weights ``w_i ~ exp(-(IC_i - min IC) / 2)`` (Burnham & Anderson 2002, ch. 2.9).

The posterior criterion uses the *same* Gaussian likelihood, pointwise, with ``sigma`` a
parameter of the posterior: PSIS-LOO (Vehtari, Gelman & Gabry 2017) from
``log p(y_i | theta_s, sigma_s)`` of every posterior draw (``log_likelihood`` group of an
ArviZ ``InferenceData``, as :meth:`swarmfit.posterior.Posterior.to_inference_data` makes
it): ``elpd_loo`` (higher is better), its standard error, ``p_loo``, and the Pareto ``k``
diagnostics (``k > 0.7``: the estimate for that point is unreliable). Stacking and
pseudo-BMA weights come from :func:`arviz.compare`.

Examples
--------
>>> round(gaussian_loglik(sse=10.0, n=100), 4)
-26.7646
>>> ll = gaussian_loglik(sse=10.0, n=100)
>>> round(aic(ll, 3), 3), round(bic(ll, 3, 100), 3)
(59.529, 67.345)
"""
from __future__ import annotations

import math
import warnings
from typing import Any, Mapping

import numpy as np
import pandas as pd

from .errors import UserInputError

__all__ = [
    "gaussian_loglik",
    "aic",
    "aicc",
    "bic",
    "akaike_weights",
    "information_criteria",
    "loo",
    "loo_compare",
    "compare_models",
]


def _check_n(n: Any) -> int:
    if isinstance(n, bool) or not float(n).is_integer() or n < 1:
        raise UserInputError(f"n: expected a positive number of data points, got {n!r}")
    return int(n)


def gaussian_loglik(sse: float, n: int) -> float:
    """Gaussian log-likelihood with ``sigma^2`` at its MLE ``sse / n``.

    Parameters
    ----------
    sse : float
    n : int
        Number of points.

    Returns
    -------
    float

    Examples
    --------
    >>> gaussian_loglik(sse=4.0, n=4) == -2 * (math.log(2 * math.pi) + 1)
    True
    """
    n = _check_n(n)
    sse = float(sse)
    if not (np.isfinite(sse) and sse >= 0):
        raise UserInputError(f"sse: expected a finite non-negative sum of squares, got {sse!r}")
    if sse == 0:
        return math.inf
    return -0.5 * n * (math.log(2 * math.pi * sse / n) + 1.0)


def aic(loglik: float, k: int) -> float:
    """Akaike's information criterion ``2k - 2 loglik`` (``k`` includes the noise).

    Parameters
    ----------
    loglik : float
        Maximised log-likelihood.
    k : int
        Number of parameters.

    Returns
    -------
    float

    Examples
    --------
    >>> aic(-10.0, 2)
    24.0
    """
    return 2.0 * k - 2.0 * float(loglik)


def aicc(loglik: float, k: int, n: int) -> float:
    """Small-sample AIC ``AIC + 2k(k+1)/(n-k-1)``; ``inf`` when ``n <= k + 1``.

    Parameters
    ----------
    loglik : float
        Maximised log-likelihood.
    k : int
        Number of parameters.
    n : int
        Number of points.

    Returns
    -------
    float

    Examples
    --------
    >>> aicc(-10.0, 2, 10)
    25.714285714285715
    """
    n = _check_n(n)
    if n - k - 1 <= 0:
        return math.inf
    return aic(loglik, k) + 2.0 * k * (k + 1) / (n - k - 1)


def bic(loglik: float, k: int, n: int) -> float:
    """Schwarz's Bayesian information criterion ``k log n - 2 loglik``.

    Parameters
    ----------
    loglik : float
        Maximised log-likelihood.
    k : int
        Number of parameters.
    n : int
        Number of points.

    Returns
    -------
    float

    Examples
    --------
    >>> round(bic(-10.0, 2, 100), 4)
    29.2103
    """
    return k * math.log(_check_n(n)) - 2.0 * float(loglik)


def akaike_weights(values: Any) -> np.ndarray:
    """Weights ``exp(-delta/2)`` normalised to one, ``delta = IC - min IC`` (lower IC is
    better); infinite criteria get weight 0.

    Parameters
    ----------
    values : Any

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> akaike_weights([10.0, 12.0]).round(4).tolist()
    [0.7311, 0.2689]
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or v.size == 0:
        raise UserInputError("akaike_weights: expected a non-empty list of criterion values")
    if np.isnan(v).any():
        raise UserInputError("akaike_weights: NaN criterion value")
    finite = np.isfinite(v)
    if not finite.any():
        raise UserInputError("akaike_weights: every criterion is infinite")
    w = np.zeros_like(v)
    w[finite] = np.exp(-0.5 * (v[finite] - v[finite].min()))
    return w / w.sum()


def information_criteria(sse: float, n: int, n_params: int) -> dict[str, float]:
    """``loglik``, ``k``, ``aic``, ``aicc``, ``bic`` of a least-squares fit (module convention).

    Parameters
    ----------
    sse : float
        Sum of squared residuals at the optimum.
    n : int
        Number of data points.
    n_params : int
        Fitted parameters of the model (the noise is added: ``k = n_params + 1``).

    Returns
    -------
    dict[str, float]

    Examples
    --------
    >>> ic = information_criteria(sse=10.0, n=100, n_params=2)
    >>> ic["k"], round(ic["aic"], 3)
    (3, 59.529)
    """
    if isinstance(n_params, bool) or not float(n_params).is_integer() or n_params < 0:
        raise UserInputError(f"n_params: expected a non-negative integer, got {n_params!r}")
    n = _check_n(n)
    k = int(n_params) + 1
    ll = gaussian_loglik(sse, n)
    return {"n": n, "k": k, "sse": float(sse), "mse": float(sse) / n, "loglik": ll,
            "aic": aic(ll, k), "aicc": aicc(ll, k, n), "bic": bic(ll, k, n)}


def _idata(obj: Any):
    if hasattr(obj, "to_inference_data"):
        return obj.to_inference_data()
    if hasattr(obj, "log_likelihood") and hasattr(obj, "groups"):
        return obj
    raise UserInputError(f"expected a Posterior or an ArviZ InferenceData with a log_likelihood "
                         f"group, got {type(obj).__name__}")


def loo(posterior: Any) -> dict[str, Any]:
    """PSIS-LOO of a posterior (a :class:`~swarmfit.posterior.Posterior` or InferenceData).

    Returns ``elpd_loo``, ``se``, ``p_loo``, ``pareto_k`` (array, one per point),
    ``n_bad_k`` (points with ``k > 0.7``) and ``warning`` (ArviZ's flag).

    Parameters
    ----------
    posterior : Any

    Returns
    -------
    dict[str, Any]

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.posterior import Schedule, sample_posterior
    >>> from swarmfit.problem import Problem
    >>> y = 0.5 + 0.1 * np.sin(7 * np.linspace(0, 1, 20))
    >>> prob = Problem.from_residuals(lambda x: x[0] - y, [(0, 1)], batch_residuals=lambda X: X[:, :1] - y)
    >>> post = sample_posterior(prob, x0=[0.5], seed=0, mode="full",
    ...                         schedule=Schedule(min_steps=200, max_steps=400))
    >>> r = loo(post)
    >>> sorted(r)[:3], r["pareto_k"].shape
    (['elpd_loo', 'n_bad_k', 'p_loo'], (20,))
    """
    import arviz as az

    idata = _idata(posterior)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = az.loo(idata, pointwise=True)
    k = np.asarray(res.pareto_k, dtype=float)
    return {"elpd_loo": float(res.elpd_loo), "se": float(res.se), "p_loo": float(res.p_loo),
            "pareto_k": k, "n_bad_k": int(np.sum(k > 0.7)), "warning": bool(res.warning)}


def loo_compare(posteriors: Mapping[str, Any], method: str = "stacking", seed: int | None = 0) -> pd.DataFrame:
    """:func:`arviz.compare` on PSIS-LOO: ranks, ``elpd_loo``, ``elpd_diff``, ``dse``,
    ``weight`` (stacking by default, or ``"pseudo-BMA"`` / ``"BB-pseudo-BMA"``).

    Parameters
    ----------
    posteriors : Mapping[str, Any]
    method : str
        Method name.
    seed : int | None

    Returns
    -------
    pd.DataFrame

    Examples
    --------
    >>> import numpy as np
    >>> from swarmfit.posterior import Schedule, sample_posterior
    >>> from swarmfit.problem import Problem
    >>> y = 0.5 + 0.1 * np.sin(7 * np.linspace(0, 1, 20))
    >>> prob = Problem.from_residuals(lambda x: x[0] - y, [(0, 1)], batch_residuals=lambda X: X[:, :1] - y)
    >>> post = sample_posterior(prob, x0=[0.5], seed=0, mode="full",
    ...                         schedule=Schedule(min_steps=200, max_steps=400))
    >>> df = loo_compare({"a": post, "b": post})
    >>> bool(abs(df["weight"].sum() - 1) < 1e-6)
    True
    """
    import arviz as az

    if method not in ("stacking", "pseudo-BMA", "BB-pseudo-BMA"):
        raise UserInputError(f"method: expected 'stacking', 'pseudo-BMA' or 'BB-pseudo-BMA', got {method!r}")
    if len(posteriors) < 2:
        raise UserInputError("loo_compare: need at least two models")
    data = {str(name): _idata(p) for name, p in posteriors.items()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        df = az.compare(data, ic="loo", method=method, seed=seed)
    return df.rename(columns={"elpd_loo": "elpd_loo"})


def compare_models(models: Mapping[str, Mapping[str, Any]], *, method: str = "stacking",
                   seed: int | None = 0) -> pd.DataFrame:
    """One table comparing fitted models: information criteria and, when every model has a
    posterior, PSIS-LOO with weights.

    Parameters
    ----------
    models : mapping of name to dict
        Each with ``sse`` (sum of squared residuals at the optimum), ``n`` (data
        points), ``n_params`` (fitted parameters, noise excluded) and optionally
        ``posterior`` (a :class:`~swarmfit.posterior.Posterior` or InferenceData).
    method : str
        Weighting of :func:`arviz.compare` for ``loo_weight``.

    Returns
    -------
    DataFrame
        Index: model name, in the given order. Columns ``n, k, sse, mse, loglik, aic,
        aicc, bic, aic_weight, aicc_weight, bic_weight`` and, with posteriors,
        ``elpd_loo, se, p_loo, n_bad_k, loo_weight, elpd_diff, dse``.

    Examples
    --------
    >>> df = compare_models({"one": {"sse": 50.0, "n": 100, "n_params": 3},
    ...                      "two": {"sse": 20.0, "n": 100, "n_params": 6}})
    >>> df["aic"].idxmin(), round(float(df["aic_weight"].sum()), 6)
    ('two', 1.0)
    """
    if not models:
        raise UserInputError("compare_models: no models given")
    rows = {}
    for name, spec in models.items():
        for key in ("sse", "n", "n_params"):
            if key not in spec:
                raise UserInputError(f"compare_models: model {name!r} lacks {key!r}")
        rows[str(name)] = information_criteria(spec["sse"], spec["n"], spec["n_params"])
    df = pd.DataFrame.from_dict(rows, orient="index")
    if df["n"].nunique() != 1:
        raise UserInputError("compare_models: the models were fitted to different numbers of points "
                             f"({sorted(df['n'].unique().tolist())}); criteria are not comparable")
    for ic in ("aic", "aicc", "bic"):
        df[f"{ic}_weight"] = akaike_weights(df[ic].to_numpy())
    posts = {str(n): s.get("posterior") for n, s in models.items()}
    if all(p is not None for p in posts.values()):
        loos = {n: loo(p) for n, p in posts.items()}
        for col in ("elpd_loo", "se", "p_loo", "n_bad_k"):
            df[col] = [loos[n][col] for n in df.index]
        if len(posts) >= 2:
            cmp = loo_compare(posts, method=method, seed=seed)
            df["loo_weight"] = [float(cmp.loc[n, "weight"]) for n in df.index]
            df["elpd_diff"] = [float(cmp.loc[n, "elpd_diff"]) for n in df.index]
            df["dse"] = [float(cmp.loc[n, "dse"]) for n in df.index]
        else:
            df["loo_weight"] = 1.0
            df["elpd_diff"] = 0.0
            df["dse"] = 0.0
    return df
