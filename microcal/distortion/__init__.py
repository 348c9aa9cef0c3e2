"""Lens distortion, one task: the microscope paper's 15-parameter model
(:mod:`microcal.distortion.model`, Ryan et al. 2022, section 6, equations (11)-(20), Table 10),
its fits (:mod:`microcal.distortion.fit`: :func:`fit_distortion`, :func:`repeat_distortion`), its
posterior (:mod:`microcal.distortion.posterior`: :func:`distortion_posterior`), the targets' dot
grids (:mod:`microcal.distortion.dots`) and using a fitted model: model files, corrected images,
ruler lengths (:mod:`microcal.distortion.undistort`).

The names of the old modules ``microcal.distortion`` and ``microcal.undistort`` are re-exported here.

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid
>>> g = synthetic_grid(rows=6, cols=6, pitch=120.0, seed=2)
>>> bool(fit_distortion(g.detected, g.reference, g.size).max_px_error < 0.3)
True
"""
from ..aliases import renamed
from .fit import METHODS, DistortionFit, fit_distortion, repeat_distortion
from .model import (
    LSQ_BOUNDS,
    PAPER_RADIUS,
    PAPER_SIZE,
    PARAM_NAMES,
    TABLE10_BOUNDS,
    apply_model,
    distortion_problem,
    identity_params,
    image_centre,
    invert_model,
    model_jacobian,
    norm_radius,
    point_errors,
)
from .posterior import distortion_posterior
from .undistort import (
    MODEL_FORMAT,
    MODEL_VERSION,
    DistortionModel,
    check_in_frame,
    check_point_spread,
    load_model,
    model_json,
    ruler_lengths,
    undistort_image,
)
from .views import SharedLensFit, fit_shared_lens

__all__ = ["fit_distortion", "repeat_distortion", "distortion_posterior", "fit_shared_lens", "SharedLensFit",
           "METHODS", "DistortionFit",
           "LSQ_BOUNDS", "PAPER_RADIUS", "PAPER_SIZE", "PARAM_NAMES", "TABLE10_BOUNDS", "apply_model",
           "distortion_problem", "identity_params", "image_centre", "invert_model", "model_jacobian", "norm_radius",
           "point_errors", "MODEL_FORMAT", "MODEL_VERSION", "DistortionModel", "check_in_frame",
           "check_point_spread", "load_model", "model_json", "ruler_lengths", "undistort_image"]

__getattr__ = renamed(__name__, {"repeat_fits": "repeat_distortion"})
