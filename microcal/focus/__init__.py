"""Height from focus, one task: focus measures and stacks (:mod:`microcal.focus.stack`), per-pixel
height maps and all-in-focus images in one streamed pass (:mod:`microcal.focus.map`), the
height-from-focus calibration polynomial (:mod:`microcal.focus.fit`: :func:`fit_focus`,
:func:`repeat_focus`), its lookup table (:mod:`microcal.focus.lookup`), its posterior
(:mod:`microcal.focus.posterior`: :func:`focus_posterior`) and the paper's sample-size and
outlier studies (:mod:`microcal.focus.study`, Table 1 of Ryan et al. 2022, section 3).

The names of the old module ``microcal.focus`` (focus measures and stacks) are re-exported here.

Examples
--------
>>> from microcal.synth.focus import calibration_table
>>> fit = fit_focus(calibration_table(60, seed=0).table, order=3)
>>> fit.order
3
"""
from .fit import fit_focus, repeat_focus
from .posterior import focus_posterior
from .stack import (
    IMAGE_SUFFIXES,
    MEASURES,
    FocusStack,
    check_focus_variation,
    focus_measure,
    focus_stack,
    parse_roi,
    peak_position,
    read_stack,
    stack_scores,
    to_grey,
)

__all__ = ["fit_focus", "repeat_focus", "focus_posterior", "MEASURES", "IMAGE_SUFFIXES", "FocusStack",
           "check_focus_variation", "focus_measure", "focus_stack", "parse_roi", "peak_position", "read_stack",
           "stack_scores", "to_grey"]
