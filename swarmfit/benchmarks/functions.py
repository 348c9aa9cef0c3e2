"""Classic vectorised test functions as :class:`~swarmfit.problem.Problem` factories.

Every objective maps ``X`` of shape ``(n, d)`` to ``(n,)`` and is defined at module level,
so the problems pickle (worker processes and Dask workers can receive them). Each factory
records the known optimum in ``problem.extra`` (``"f_opt"``, ``"x_opt"``).

Rastrigin follows the standard form ``sum(x_i**2 - 10 cos(2 pi x_i) + 10)`` on
``[-5.12, 5.12]^D`` (Rastrigin 1974; Muehlenbein, Schomisch & Born 1991). The golf paper
(Couceiro et al., "A methodology for detection and estimation in the analysis of golf
putting", section 6.1, equation (4), citing its reference [68]) prints
``10 cos(cos 2 pi x_i)``, a typo: with it the function would not have its many regularly
spaced local optima (Fig. 9 of the same paper shows the standard function).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from ..errors import UserInputError
from ..problem import Problem

__all__ = [
    "rastrigin_fun", "sphere_fun", "rosenbrock_fun", "ackley_fun", "griewank_fun",
    "rastrigin", "sphere", "rosenbrock", "ackley", "griewank", "FUNCTIONS", "make_problem",
]


def _as_batch(X) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    return X[None, :] if X.ndim == 1 else X


def rastrigin_fun(X: np.ndarray) -> np.ndarray:
    """Rastrigin ``sum(x**2 - 10 cos(2 pi x) + 10)`` of each row; minimum 0 at 0.

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> rastrigin_fun(np.array([[0.0, 0.0], [1.0, 1.0]])).tolist()
    [0.0, 2.0]
    """
    X = _as_batch(X)
    return (X * X - 10.0 * np.cos(2.0 * np.pi * X)).sum(axis=1) + 10.0 * X.shape[1]


def sphere_fun(X: np.ndarray) -> np.ndarray:
    """Sphere ``sum(x**2)`` of each row; minimum 0 at 0.

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> sphere_fun(np.array([[1.0, 2.0]])).tolist()
    [5.0]
    """
    X = _as_batch(X)
    return np.einsum("ij,ij->i", X, X)


def rosenbrock_fun(X: np.ndarray) -> np.ndarray:
    """Rosenbrock ``sum(100 (x_{i+1} - x_i**2)**2 + (1 - x_i)**2)``; minimum 0 at (1, ..., 1).

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> rosenbrock_fun(np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]])).tolist()
    [0.0, 2.0]
    """
    X = _as_batch(X)
    a, b = X[:, :-1], X[:, 1:]
    return (100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2).sum(axis=1)


def ackley_fun(X: np.ndarray) -> np.ndarray:
    """Ackley (a=20, b=0.2, c=2 pi); minimum 0 at 0.

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> abs(float(ackley_fun(np.zeros((1, 5)))[0])) < 1e-12
    True
    """
    X = _as_batch(X)
    d = X.shape[1]
    r = np.sqrt(np.einsum("ij,ij->i", X, X) / d)
    c = np.cos(2.0 * np.pi * X).sum(axis=1) / d
    return -20.0 * np.exp(-0.2 * r) - np.exp(c) + 20.0 + np.e


def griewank_fun(X: np.ndarray) -> np.ndarray:
    """Griewank ``1 + sum(x**2)/4000 - prod(cos(x_i / sqrt(i)))``; minimum 0 at 0.

    Parameters
    ----------
    X : np.ndarray
        Points, one per row.

    Returns
    -------
    np.ndarray

    Examples
    --------
    >>> griewank_fun(np.zeros((2, 3))).tolist()
    [0.0, 0.0]
    """
    X = _as_batch(X)
    i = np.sqrt(np.arange(1, X.shape[1] + 1, dtype=float))
    return 1.0 + np.einsum("ij,ij->i", X, X) / 4000.0 - np.cos(X / i).prod(axis=1)


#: name -> (objective, (low, high) per dimension, x at the optimum, smallest dimension)
FUNCTIONS: dict[str, tuple[Callable[[np.ndarray], np.ndarray], tuple[float, float], float, int]] = {
    "rastrigin": (rastrigin_fun, (-5.12, 5.12), 0.0, 1),
    "sphere": (sphere_fun, (-5.12, 5.12), 0.0, 1),
    "rosenbrock": (rosenbrock_fun, (-5.0, 10.0), 1.0, 2),
    "ackley": (ackley_fun, (-32.768, 32.768), 0.0, 1),
    "griewank": (griewank_fun, (-600.0, 600.0), 0.0, 1),
}


def make_problem(name: str, dim: int = 10) -> Problem:
    """The benchmark ``name`` in ``dim`` dimensions with its standard bounds.

    The problem is named ``"<name>-<dim>"`` and carries ``extra["f_opt"]`` (0 for all
    five) and ``extra["x_opt"]``.

    Parameters
    ----------
    name : str
    dim : int
        Dimension.

    Returns
    -------
    Problem

    Examples
    --------
    >>> p = make_problem("rosenbrock", 4)
    >>> p.name, p.dim, p.extra["f_opt"], p.extra["x_opt"].tolist()
    ('rosenbrock-4', 4, 0.0, [1.0, 1.0, 1.0, 1.0])
    """
    if name not in FUNCTIONS:
        raise UserInputError(f"benchmark: unknown function {name!r}; known: {', '.join(FUNCTIONS)}")
    fun, (lo, hi), x_star, min_dim = FUNCTIONS[name]
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim < min_dim:
        raise UserInputError(f"dim: {name} needs an integer dimension >= {min_dim}, got {dim!r}")
    dim = int(dim)
    return Problem(fun=fun, bounds=[(lo, hi)] * dim, name=f"{name}-{dim}",
                   extra={"f_opt": 0.0, "x_opt": np.full(dim, x_star)})


def rastrigin(dim: int = 30) -> Problem:
    """Rastrigin on ``[-5.12, 5.12]^dim`` (standard form; see the module note on the golf
    paper's equation (4) typo). The golf paper (section 6.1) uses ``dim=30``.

    Parameters
    ----------
    dim : int
        Dimension.

    Returns
    -------
    Problem

    Examples
    --------
    >>> p = rastrigin(30)
    >>> float(p.fun(np.zeros((1, 30)))[0]), p.bounds[0].tolist()
    (0.0, [-5.12, 5.12])
    """
    return make_problem("rastrigin", dim)


def sphere(dim: int = 10) -> Problem:
    """Sphere on ``[-5.12, 5.12]^dim``; minimum 0 at 0.

    Parameters
    ----------
    dim : int
        Dimension.

    Returns
    -------
    Problem

    Examples
    --------
    >>> sphere(3).name
    'sphere-3'
    """
    return make_problem("sphere", dim)


def rosenbrock(dim: int = 10) -> Problem:
    """Rosenbrock on ``[-5, 10]^dim``; minimum 0 at (1, ..., 1).

    Parameters
    ----------
    dim : int
        Dimension.

    Returns
    -------
    Problem

    Examples
    --------
    >>> float(rosenbrock(5).fun(np.ones((1, 5)))[0])
    0.0
    """
    return make_problem("rosenbrock", dim)


def ackley(dim: int = 10) -> Problem:
    """Ackley on ``[-32.768, 32.768]^dim``; minimum 0 at 0.

    Parameters
    ----------
    dim : int
        Dimension.

    Returns
    -------
    Problem

    Examples
    --------
    >>> ackley(2).bounds[0].tolist()
    [-32.768, 32.768]
    """
    return make_problem("ackley", dim)


def griewank(dim: int = 10) -> Problem:
    """Griewank on ``[-600, 600]^dim``; minimum 0 at 0.

    Parameters
    ----------
    dim : int
        Dimension.

    Returns
    -------
    Problem

    Examples
    --------
    >>> griewank(2).bounds[0].tolist()
    [-600.0, 600.0]
    """
    return make_problem("griewank", dim)
