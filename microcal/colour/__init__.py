"""Colour correction, one task: a chart's measured patches mapped to their reference colours.

After the microscope paper (Ryan et al. 2022, *Appl. Sci.* 12:7827, section 5, Tables 5-8):
:mod:`microcal.colour.space` (encodings: the IEC 61966-2-1 sRGB curve, the paper's power 2.2,
linear; CIELAB and CIEDE2000), :mod:`microcal.colour.patches` (patch tables, numbered or named,
and the checks of their colours), :mod:`microcal.colour.models` (root-polynomial and Cheung
models beside the 3x3, the CIEDE2000 fit, leave-one-patch-out choice), :mod:`microcal.colour.fit`
(:func:`fit_colour`, :func:`repeat_colour`, metrics, :func:`apply_ccm`) and
:mod:`microcal.colour.posterior` (:func:`colour_posterior`, loaded when first asked for: emcee).

The names of the old module ``microcal.colour`` are re-exported here; ``microcal.colourpost`` and
``microcal.colourmodels`` are deprecated aliases of the last two.

Examples
--------
>>> import numpy as np
>>> measured, reference = table5()
>>> fit = fit_colour(measured, reference, "pinv")
>>> np.round(fit.ccm[0], 3).tolist()   # Table 6: 1.855, -0.750, -0.174
[1.857, -0.751, -0.175]
"""
import importlib

from ..aliases import renamed
from .fit import (
    MAX_SUBSETS,
    METHODS,
    CCMFit,
    apply_ccm,
    ccm_problem,
    check_against_closed_form,
    colour_metrics,
    fit_colour,
    mean_delta_e,
    polish,
    predict,
    repeat_colour,
)
from .patches import (
    COLORCHECKER_NAMES,
    CONDITION_RTOL,
    DUPLICATE_RTOL,
    RANK_RTOL,
    TABLE6,
    TABLE8,
    check_colour_rank,
    check_duplicates,
    check_patches,
    patch_key,
    read_patches,
    table5,
)
from .space import (
    ENCODING_SCALE,
    ENCODINGS,
    GAMMA,
    delta_e00,
    encode,
    encode_as,
    linear_to_lab,
    linearise,
    srgb_decode,
    srgb_encode,
)

__all__ = ["ENCODINGS", "ENCODING_SCALE", "GAMMA", "METHODS", "MAX_SUBSETS", "RANK_RTOL", "CONDITION_RTOL",
           "DUPLICATE_RTOL", "COLORCHECKER_NAMES", "TABLE6", "TABLE8", "CCMFit", "table5", "read_patches", "patch_key",
           "check_patches", "check_colour_rank", "check_duplicates", "linearise", "encode", "encode_as",
           "srgb_decode", "srgb_encode", "linear_to_lab", "delta_e00", "fit_colour", "repeat_colour", "predict",
           "polish", "check_against_closed_form", "colour_metrics", "mean_delta_e", "ccm_problem", "apply_ccm",
           "colour_posterior"]

_renamed = renamed(__name__, {"fit_ccm": "fit_colour"})


def __getattr__(name: str):
    """``colour_posterior`` from :mod:`microcal.colour.posterior` (emcee only when asked for); the old
    names (``fit_ccm``) with a DeprecationWarning."""
    if name == "colour_posterior":
        return importlib.import_module(".posterior", __name__).colour_posterior
    return _renamed(name)
