"""Deprecated names kept for one release: the one helper that makes microcal's aliases.

Issue 19 moved the focus and distortion modules into sub-packages and gave every task the
same trio (``fit_<task>``, ``repeat_<task>``, ``<task>_posterior``). The old module paths
(``microcal.focuscal``, ``microcal.undistort``, ...) are modules of two lines made by
:func:`alias_module`; the old function names are served by a module's ``__getattr__`` made by
:func:`renamed`. Both warn with a :class:`DeprecationWarning` naming the new path.

Examples
--------
>>> import warnings
>>> __getattr__ = renamed("microcal.aliases", {"make_alias": "alias_module"})
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     fn = __getattr__("make_alias")
>>> fn.__name__, str(caught[0].message)
('alias_module', 'microcal.aliases.make_alias is deprecated (kept for one release): use microcal.aliases.alias_module')
"""
from __future__ import annotations

import importlib
import sys
import warnings
from typing import Any, Callable, Mapping

__all__ = ["alias_module", "renamed"]


def alias_module(old: str, new: str) -> None:
    """Make the module ``old`` (being imported) an alias of ``new``, with a DeprecationWarning.

    Called as the one statement of the old module: ``sys.modules[old]`` becomes ``new``'s
    module, so ``old.name`` is ``new.name`` (old function names included, through ``new``'s
    :func:`renamed` ``__getattr__``) and objects pickled under ``old`` load.

    Parameters
    ----------
    old : str
        The old module's dotted name (its ``__name__``).
    new : str
        The module's dotted name now.
    """
    warnings.warn(f"{old} is deprecated (kept for one release): import {new}", DeprecationWarning, stacklevel=3)
    sys.modules[old] = importlib.import_module(new)


def renamed(module: str, names: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` serving old names of the module's functions, with a DeprecationWarning.

    Parameters
    ----------
    module : str
        The module's dotted name (its ``__name__``).
    names : mapping of str to str
        Old name -> new name in that module.

    Returns
    -------
    callable
        ``__getattr__(name)``: the new object for an old name (after the warning), AttributeError
        for any other name.
    """
    def __getattr__(name: str) -> Any:
        if name not in names:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(f"{module}.{name} is deprecated (kept for one release): use {module}.{names[name]}",
                      DeprecationWarning, stacklevel=2)
        return getattr(sys.modules[module], names[name])

    return __getattr__
