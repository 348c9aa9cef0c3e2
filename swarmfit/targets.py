"""Deprecated name of :mod:`swarmfit.densities` (the posterior densities the walkers sample; nothing to
do with ``target=``, the stop rule): kept for one release."""
import warnings

from .densities import (  # noqa: F401
    Conditional,
    FullTarget,
    MarginalTarget,
    always_inside,
    box_inside,
    conditional_draws,
    from_full_theta,
    prior_scale,
    residual_batch,
    to_full_batch,
)

__all__ = ["MarginalTarget", "FullTarget", "Conditional", "prior_scale", "residual_batch",
           "to_full_batch", "from_full_theta", "always_inside", "box_inside", "conditional_draws"]

warnings.warn("swarmfit.targets is deprecated (kept for one release): import swarmfit.densities",
              DeprecationWarning, stacklevel=2)
