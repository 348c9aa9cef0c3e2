"""The names the ``microcal`` command line offers (methods, encodings, focus measures, image
channels), kept here with no import so that registering the commands (``microcal --help``,
``--version``) does not load numpy, pandas or scipy. The library modules take their lists from
here: each task's methods are one name -> function mapping in its module (``microcal.colour.METHODS``),
whose names are :data:`COLOUR_METHODS` (a test checks each pair), and :func:`choose` /
:func:`check_choice` are the one check and the one message for a name that is not offered.

Examples
--------
>>> from microcal.choices import MATCH_METHODS, MATCH_DEFAULT_METHOD
>>> MATCH_DEFAULT_METHOD in MATCH_METHODS
True
"""
from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

__all__ = ["check_choice", "choose", "COLOUR_METHODS", "COLOUR_MODELS", "COLOUR_ENCODINGS", "FOCUS_MEASURES",
           "STACK_DEFAULT_MEASURE", "CALIBRATION_METHODS", "IMAGE_CHANNELS", "MATCH_METHODS", "MATCH_DEFAULT_METHOD",
           "POINTS_METHODS", "DISTORTION_METHODS",
           "CAMERA_TARGETS", "CAMERA_FIX"]

#: colour-correction fits (:mod:`microcal.colour.fit`)
COLOUR_METHODS = ("trimmed", "pinv", "pso", "ciede2000")
#: colour-correction models (:mod:`microcal.colour.models`) and ``auto`` (chosen by leaving one patch out)
COLOUR_MODELS = ("3x3", "affine", "rp2", "rp3", "cheung5", "cheung7", "cheung8", "cheung10", "cheung11", "auto")
#: how patch values are encoded (:mod:`microcal.colour`)
COLOUR_ENCODINGS = ("srgb8", "srgb16", "srgb", "gamma2.2-8", "linear")
#: focus measures (:mod:`microcal.focus.stack`)
FOCUS_MEASURES = ("laplacian", "tenengrad", "normvar", "sml", "brenner", "gradient")
#: ``focus-stack``'s default measure: the most accurate peak on real texture (benchmarks/bench_focus_map.py (b):
#: mean |peak - depth| 0.045 steps, against the Laplacian's 0.264, on 28 stacks of skimage.data photos)
STACK_DEFAULT_MEASURE = "tenengrad"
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


def check_choice(value: Any, choices: Iterable[str], parameter: str, *, also: Iterable[str] = ()) -> str:
    """``value`` when it is one of ``choices`` (or starts as one of ``also``'s patterns, the part before
    ``<``), else the one message for an unknown choice.

    Parameters
    ----------
    value : str
        The name asked for.
    choices : iterable of str
        The names offered (a mapping's keys).
    parameter : str
        The parameter that took it, named by the message (the command line shows its flag).
    also : iterable of str
        Patterns of open-ended names, such as ``"nlopt:<ALGORITHM>"``.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    swarmfit.errors.UserInputError
        ``"<parameter>: unknown '<value>'; expected one of <choices>[ or <also>]"``, with
        ``parameter=`` set (``microcal.cli.FLAGS`` gives the command line's flag).

    Examples
    --------
    >>> check_choice("pso", COLOUR_METHODS, "method")
    'pso'
    >>> check_choice("newton", COLOUR_METHODS, "method")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: method: unknown 'newton'; expected one of trimmed, pinv, pso, ciede2000
    """
    choices, also = tuple(choices), tuple(also)
    if isinstance(value, str) and (value in choices or any(value.startswith(p.split("<")[0]) for p in also)):
        return value
    from swarmfit.errors import UserInputError  # light; kept inside so that this module imports nothing

    more = f" or {', '.join(also)}" if also else ""
    raise UserInputError(f"{parameter}: unknown {value!r}; expected one of {', '.join(choices)}{more}",
                         parameter=parameter)


def choose(methods: Mapping[str, Callable], name: str, parameter: str = "method", *,
           also: Mapping[str, Callable] | None = None) -> Callable:
    """The function of a task's method ``name`` in its name -> function mapping (one check, one message:
    :func:`check_choice`).

    Parameters
    ----------
    methods : mapping of str to callable
        The task's methods (``microcal.colour.METHODS``, ...).
    name : str
        The method asked for.
    parameter : str
        The parameter that took it.
    also : mapping of str to callable, optional
        Open-ended names by pattern (``{"nlopt:<ALGORITHM>": fit}``): a name starting with the
        part before ``<`` gets that function.

    Returns
    -------
    callable
        ``methods[name]`` (or the pattern's function).

    Examples
    --------
    >>> choose({"double": lambda x: 2 * x}, "double")(4)
    8
    """
    also = dict(also or {})
    check_choice(name, methods, parameter, also=also)
    if name in methods:
        return methods[name]
    return next(fn for pattern, fn in also.items() if name.startswith(pattern.split("<")[0]))
