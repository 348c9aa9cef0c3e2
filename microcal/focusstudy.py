"""Deprecated: use :mod:`microcal.focus.study` (issue 19 moved this module; this alias goes in the next release)."""
from .aliases import alias_module

alias_module(__name__, "microcal.focus.study")
