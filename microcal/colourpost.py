"""Deprecated (kept for one release): :mod:`microcal.colour.posterior`."""
from .aliases import alias_module

alias_module(__name__, "microcal.colour.posterior")
