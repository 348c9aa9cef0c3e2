"""The names the ``microcal`` command line offers (methods, encodings, focus measures, image
channels), kept here with no import so that registering the commands (``microcal --help``,
``--version``) does not load numpy, pandas or scipy. The library modules take their lists from
here (``microcal.colour.METHODS`` is :data:`COLOUR_METHODS`): one list per choice.

Examples
--------
>>> from microcal.choices import MATCH_METHODS, MATCH_DEFAULT_METHOD
>>> MATCH_DEFAULT_METHOD in MATCH_METHODS
True
"""
from __future__ import annotations

__all__ = ["COLOUR_METHODS", "COLOUR_ENCODINGS", "FOCUS_MEASURES", "CALIBRATION_METHODS", "IMAGE_CHANNELS",
           "MATCH_METHODS", "MATCH_DEFAULT_METHOD", "POINTS_METHODS", "DISTORTION_METHODS", "CAMERA_TARGETS",
           "CAMERA_FIX"]

#: colour-correction fits (:mod:`microcal.colour`)
COLOUR_METHODS = ("trimmed", "pinv", "pso")
#: how patch values are encoded (:mod:`microcal.colour`)
COLOUR_ENCODINGS = ("srgb8", "linear")
#: focus measures (:mod:`microcal.focus.stack`)
FOCUS_MEASURES = ("laplacian", "tenengrad", "normvar", "sml", "brenner", "gradient")
#: height-from-focus calibration fits (:mod:`microcal.focus.fit`)
CALIBRATION_METHODS = ("robust", "huber", "lts", "lstsq", "pso", "cma")
#: image channels template matching works on (:mod:`microcal.images`)
IMAGE_CHANNELS = ("hue", "saturation", "value", "hsv", "grey")
#: template-matching searches (:mod:`microcal.matching`) and the default one
MATCH_METHODS = ("sea", "exhaustive", "pyramid", "pso", "pso-ramp", "dpso", "ncc")
MATCH_DEFAULT_METHOD = "sea"
#: point-cloud registration fits (:mod:`microcal.points`)
POINTS_METHODS = ("robust", "pso", "pso-trimmed", "icp")
#: lens-distortion fits (:mod:`microcal.distortion.fit`)
DISTORTION_METHODS = ("lm", "lm-fd", "pso", "cma")
#: calibration targets camera calibration finds in photos (:mod:`microcal.calibration.targets`)
CAMERA_TARGETS = ("chessboard", "circles", "asymmetric-circles", "dots")
#: what a camera fit can hold fixed (:mod:`microcal.calibration.lm`)
CAMERA_FIX = ("aspect", "principal-point", "tangential", "k3")
