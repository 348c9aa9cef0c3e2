"""Deprecated name of :mod:`swarmfit.optimisers` (one spelling of optimiser in our own names): kept for
one release. ``swarmfit.optimizers`` and each of its modules (``swarmfit.optimizers.pso``, ...) are the
modules of :mod:`swarmfit.optimisers` themselves, with a DeprecationWarning naming the new package.
"""
import importlib
import importlib.abc
import importlib.util
import sys
import warnings

from ..optimisers import *  # noqa: F401,F403  (the registry's names)
from ..optimisers import __all__  # noqa: F401

_OLD, _NEW = __name__, __name__.replace("optimizers", "optimisers")

warnings.warn(f"{_OLD} is deprecated (kept for one release): import {_NEW}", DeprecationWarning, stacklevel=2)


class _RenamedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """``import swarmfit.optimizers.X`` gives the module ``swarmfit.optimisers.X`` (one module object, so
    its classes and functions are the same objects under both names)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname.startswith(_OLD + ".") and importlib.util.find_spec(_NEW + fullname[len(_OLD):]) is not None:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        module = importlib.import_module(_NEW + spec.name[len(_OLD):])
        spec.loader_state = module.__spec__    # the import machinery sets __spec__ to the old name's
        return module

    def exec_module(self, module):
        """The module ran under its new name already: give it back its own spec."""
        module.__spec__ = module.__spec__.loader_state


if not any(isinstance(f, _RenamedModules) for f in sys.meta_path):
    sys.meta_path.append(_RenamedModules())
