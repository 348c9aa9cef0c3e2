"""Registry of optimisation methods, named by strings.

Each family lives in its own module and is imported only when one of its methods is
asked for (so optional dependencies cost nothing until used). A module provides

``run(ev, *, rng, x0, options, algorithm) -> str | None``

where ``ev`` is a :class:`swarmfit.evaluation.Evaluator` (the only way to evaluate the
objective), ``rng`` the run's :class:`numpy.random.Generator`, ``x0`` an optional start,
``options`` the user's dict, and ``algorithm`` the part after the colon of a name such
as ``"nlopt:GN_CRS2_LM"`` (``None`` otherwise). ``run`` updates ``ev.nit`` and
``ev.set_population`` as it goes and returns its own stop reason (``"converged"``,
``"max_iter"``), or lets :class:`~swarmfit.errors.StopSearch` propagate. A module whose
local methods take infinite bounds says which with ``infinite_bounds(algorithm) -> bool``.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from ..errors import UserInputError

__all__ = ["MethodSpec", "resolve", "available_methods", "method_families", "merge_options"]

#: plain method names -> (module, algorithm passed to ``run``)
_NAMED: dict[str, tuple[str, str | None]] = {
    "random": ("random_search", None),
    "pso": ("pso", None),
    "dpso": ("dpso", None),
    "clpso": ("pso", "clpso"),
    "pattern": ("pattern", None),
    "gradient": ("scipy", "gradient"),
    "nelder-mead": ("scipy", "nelder-mead"),
    "cma": ("cma", None),
    "varpro": ("varpro", None),
}
#: prefixes "family:ALGORITHM" -> module
_PREFIXED: dict[str, str] = {
    "nlopt": "nlopt",
    "scipy": "scipy",
    "cma": "cma",
}


@dataclass(frozen=True)
class MethodSpec:
    """A resolved method: its name, module and algorithm.

    Attributes
    ----------
    name : str
        The method name as given (``"nlopt:LN_SBPLX"``).
    module : str
        Module under :mod:`swarmfit.optimisers` that runs it.
    algorithm : str or None
        The part after the colon, if any.
    """

    name: str
    module: str
    algorithm: str | None

    def load(self):
        """Load.

        Returns
        -------
        object
        """
        return importlib.import_module(f"{__name__}.{self.module}")

    def run(self, ev, *, rng, x0, options) -> str | None:
        """Run.

        Parameters
        ----------
        ev : Evaluator
            The run's evaluator (every evaluation goes through it).
        rng : numpy.random.Generator
            The run's randomness.
        x0 : ndarray or None
            Optional start point.
        options : dict or None
            Method options (see the module's ``DEFAULTS``).

        Returns
        -------
        str | None
        """
        mod = self.load()
        check = getattr(mod, "check_algorithm", None)
        if check is not None:
            check(self.algorithm)
        return mod.run(ev, rng=rng, x0=x0, options=options, algorithm=self.algorithm)

    def infinite_bounds(self) -> bool:
        """Whether the method accepts infinite bounds (a module says so with ``infinite_bounds``).

        Returns
        -------
        bool

        Examples
        --------
        >>> resolve("scipy:L-BFGS-B").infinite_bounds(), resolve("dpso").infinite_bounds()
        (True, False)
        """
        check = getattr(self.load(), "infinite_bounds", None)
        return bool(check is not None and check(self.algorithm))


def resolve(method: str) -> MethodSpec:
    """Map a method name to its :class:`MethodSpec`; unknown names raise a clear error.

    Parameters
    ----------
    method : str
        Method name.

    Returns
    -------
    MethodSpec

    Examples
    --------
    >>> resolve("nlopt:GN_CRS2_LM").algorithm
    'GN_CRS2_LM'
    >>> resolve("simulated-annealing")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: method: unknown method 'simulated-annealing'; known: random, ..., cma:<ALGORITHM>
    """
    if not isinstance(method, str) or not method:
        raise UserInputError(f"method: expected a method name string, got {method!r}")
    if method in _NAMED:
        module, algorithm = _NAMED[method]
        return MethodSpec(method, module, algorithm)
    family, sep, algorithm = method.partition(":")
    if sep and family in _PREFIXED and algorithm:
        return MethodSpec(method, _PREFIXED[family], algorithm)
    known = ", ".join(_NAMED) + ", or " + ", ".join(f"{p}:<ALGORITHM>" for p in _PREFIXED)
    raise UserInputError(f"method: unknown method {method!r}; known: {known}")


def available_methods() -> list[str]:
    """Plain method names (prefixed families accept any algorithm of theirs).

    Returns
    -------
    list[str]
    """
    return list(_NAMED)


def method_families() -> list[str]:
    """Prefixes of the method families named ``PREFIX:<ALGORITHM>``.

    Returns
    -------
    list of str
        The prefixes, e.g. ``"nlopt"`` for ``"nlopt:GN_CRS2_LM"``.

    Examples
    --------
    >>> method_families()
    ['nlopt', 'scipy', 'cma']
    """
    return list(_PREFIXED)


def merge_options(defaults: dict[str, Any], options: dict[str, Any] | None, method: str,
                  presets: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """Defaults, then a named ``preset`` (``options["preset"]``), then the user's options.

    Unknown keys raise a clear error naming the method and the valid keys.

    Parameters
    ----------
    defaults : dict[str, Any]
    options : dict[str, Any] | None
        Method options (see the module's ``DEFAULTS``).
    method : str
        Method name.
    presets : dict[str, dict[str, Any]] | None

    Returns
    -------
    dict[str, Any]

    Examples
    --------
    >>> merge_options({"w": 0.7, "n": 10}, {"n": 20}, "pso")
    {'w': 0.7, 'n': 20}
    """
    opts = dict(options or {})
    out = dict(defaults)
    preset = opts.pop("preset", None)
    if preset is not None:
        if not presets or preset not in presets:
            raise UserInputError(f"options.preset: {method} has no preset {preset!r}; "
                                 f"known: {', '.join(sorted(presets or {})) or 'none'}")
        out.update(presets[preset])
    unknown = sorted(set(opts) - set(out))
    if unknown:
        raise UserInputError(f"options: {method} does not take {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(sorted(out))}")
    out.update(opts)
    return out
