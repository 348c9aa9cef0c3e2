"""Deprecated (kept for one release): :mod:`microcal.colour.models`."""
from .aliases import alias_module

alias_module(__name__, "microcal.colour.models")
