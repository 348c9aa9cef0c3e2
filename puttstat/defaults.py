"""Defaults the ``puttstat`` command line shows in its help, kept here with no import so that
registering the commands (``puttstat --help``, ``--version``) does not load numpy; the library
modules take them from here (``puttstat.segmentation.MIN_REST_S`` is :data:`MIN_REST_S`).

Examples
--------
>>> from puttstat.defaults import MIN_REST_S
>>> MIN_REST_S
0.08
"""
from __future__ import annotations

__all__ = ["MIN_REST_S"]

#: shortest address rest (seconds) between strokes unless ``min_rest_s`` is given
MIN_REST_S = 0.08
