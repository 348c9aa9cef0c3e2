"""Noise models for posteriors: Gaussian and Student-t log-likelihoods of residuals.

A Student-t likelihood with ``nu`` degrees of freedom and scale ``sigma``,

    log p(r | sigma) = log G((nu+1)/2) - log G(nu/2) - log(sqrt(nu pi) sigma)
                       - (nu+1)/2 log(1 + r^2 / (nu sigma^2)),

has heavy tails: a gross outlier costs only about ``(nu + 1) log|r|`` instead of
``r^2 / (2 sigma^2)``, so it barely moves the posterior of the model (Lange, Little &
Taylor 1989, *J. Am. Stat. Assoc.* 84:881-896). ``nu = 4`` is a common robust default;
``nu -> inf`` is the Gaussian.

Examples
--------
>>> import numpy as np
>>> r = np.array([[0.0, 1.0, 50.0]])
>>> g = gaussian_loglik(r, np.array([0.0]))
>>> t = student_t_loglik(r, np.array([0.0]), 4.0)
>>> bool(t[0] > g[0])  # the outlier at 50 sigma costs far less under the t
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln

from .errors import UserInputError

__all__ = ["LIKELIHOODS", "StudentT", "check_likelihood", "gaussian_loglik", "student_t_loglik",
           "pointwise_loglik"]

#: noise models of :func:`swarmfit.posterior.sample_posterior`
LIKELIHOODS = ("gaussian", "student-t")


@dataclass(frozen=True)
class StudentT:
    """The Student-t noise model with ``df`` degrees of freedom (``"student-t"`` is ``StudentT()``).

    Parameters
    ----------
    df : float
        Degrees of freedom ``nu`` (default 4, a common robust choice).

    Parameters
    ----------
    likelihood : {"gaussian", "student-t"}
        The noise model.
    df : float or None
        Student-t degrees of freedom (default 4); ignored for ``"gaussian"``.

    Returns
    -------
    float or None
        The degrees of freedom, None for Gaussian noise.

    Raises
    ------
    UserInputError
        An unknown model or degrees of freedom that are not positive and finite.

    Examples
    --------
    >>> StudentT(3).df
    3
    """

    df: float = 4.0


def check_likelihood(likelihood: str | StudentT) -> float | None:
    """Validate a noise model; return the Student-t degrees of freedom (None for Gaussian).

    Parameters
    ----------
    likelihood : {"gaussian", "student-t"} or StudentT
        ``"student-t"`` is ``StudentT()`` (4 degrees of freedom).

    Returns
    -------
    float or None

    Examples
    --------
    >>> check_likelihood("student-t"), check_likelihood(StudentT(df=7)), check_likelihood("gaussian")
    (4.0, 7.0, None)
    """
    if isinstance(likelihood, str) and likelihood == "student-t":
        likelihood = StudentT()
    if isinstance(likelihood, StudentT):
        try:
            nu = float(likelihood.df)
        except (TypeError, ValueError):
            nu = math.nan
        if not (np.isfinite(nu) and nu > 0):
            raise UserInputError(f"df: expected positive degrees of freedom, got {likelihood.df!r}")
        return nu
    if likelihood != "gaussian":
        raise UserInputError(f"likelihood: unknown {likelihood!r}; expected one of {', '.join(LIKELIHOODS)}"
                             " or a StudentT(df)")
    return None


def gaussian_loglik(R: np.ndarray, log_sigma: np.ndarray) -> np.ndarray:
    """Total Gaussian log-likelihood of residual rows ``R[n, m]`` with ``log sigma[n]``.

    Parameters
    ----------
    R : ndarray, shape (n, m)
    log_sigma : ndarray, shape (n,)

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> round(float(gaussian_loglik(np.zeros((1, 2)), np.zeros(1))[0]), 4)
    -1.8379
    """
    return pointwise_loglik(R, log_sigma, None).sum(axis=1)


def student_t_loglik(R: np.ndarray, log_sigma: np.ndarray, df: float) -> np.ndarray:
    """Total Student-t log-likelihood of residual rows ``R[n, m]`` with scale ``exp(log_sigma[n])``.

    Parameters
    ----------
    R : ndarray, shape (n, m)
    log_sigma : ndarray, shape (n,)
    df : float
        Degrees of freedom ``nu``.

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> from scipy import stats
    >>> r = np.array([[0.3, -2.0]])
    >>> bool(np.isclose(student_t_loglik(r, np.log([1.5]), 3.0)[0], stats.t.logpdf(r, 3, scale=1.5).sum()))
    True
    """
    return pointwise_loglik(R, log_sigma, df).sum(axis=1)


def pointwise_loglik(R: np.ndarray, log_sigma: np.ndarray, df: float | None) -> np.ndarray:
    """Per-residual log-likelihood ``[n, m]``: Gaussian (``df=None``) or Student-t.

    Parameters
    ----------
    R : ndarray, shape (n, m)
        Residuals of ``n`` parameter sets at ``m`` data points.
    log_sigma : ndarray, shape (n,)
        Log noise scale of each parameter set.
    df : float or None
        Student-t degrees of freedom; None for Gaussian noise.

    Returns
    -------
    ndarray, shape (n, m)
        Log density of every residual.

    Examples
    --------
    >>> pointwise_loglik(np.zeros((1, 3)), np.zeros(1), None).shape
    (1, 3)
    """
    R = np.asarray(R, dtype=float)
    logs = np.asarray(log_sigma, dtype=float)[:, None]
    z2 = R * R / np.exp(2.0 * logs)
    if df is None:
        return -0.5 * math.log(2 * math.pi) - logs - 0.5 * z2
    nu = float(df)
    const = gammaln(0.5 * (nu + 1.0)) - gammaln(0.5 * nu) - 0.5 * math.log(nu * math.pi)
    return const - logs - 0.5 * (nu + 1.0) * np.log1p(z2 / nu)
