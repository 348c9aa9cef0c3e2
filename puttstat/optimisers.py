"""Deprecated name of :mod:`puttstat.optimiser_comparison` (the golf paper's Table 1, optimisers
compared on stroke fits): kept for one release."""
import warnings

from .optimiser_comparison import (  # noqa: F401
    DEFAULT_TOL,
    FAIR_MAX_EVALS,
    ITERATIONS,
    METHODS,
    PAPER_METHODS,
    RESULT_FILE,
    RUNS_DIR,
    OptimiserComparison,
    compare_optimisers,
    comparison_signature,
    runs_table,
    stroke_problems,
)

__all__ = ["METHODS", "PAPER_METHODS", "ITERATIONS", "DEFAULT_TOL", "FAIR_MAX_EVALS", "RESULT_FILE", "RUNS_DIR",
           "OptimiserComparison", "compare_optimisers", "stroke_problems", "comparison_signature",
           "runs_table"]

warnings.warn("puttstat.optimisers is deprecated (kept for one release): import puttstat.optimiser_comparison",
              DeprecationWarning, stacklevel=2)
