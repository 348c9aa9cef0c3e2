"""Benchmark problems: Rastrigin and friends, and the COCO/BBOB adapter.

Examples
--------
>>> import numpy as np
>>> from swarmfit.benchmarks import rastrigin
>>> p = rastrigin(30)
>>> p.name, float(p.fun(np.zeros((1, 30)))[0])
('rastrigin-30', 0.0)
"""
from .functions import (
    FUNCTIONS,
    ackley,
    ackley_fun,
    griewank,
    griewank_fun,
    make_problem,
    rastrigin,
    rastrigin_fun,
    rosenbrock,
    rosenbrock_fun,
    sphere,
    sphere_fun,
)

__all__ = [
    "FUNCTIONS", "make_problem", "rastrigin", "sphere", "rosenbrock", "ackley", "griewank",
    "rastrigin_fun", "sphere_fun", "rosenbrock_fun", "ackley_fun", "griewank_fun",
    "coco_problem", "coco_problems", "run_coco", "CocoResult", "coco_targets",
]


def __getattr__(name):  # lazy: the COCO adapter imports cocoex
    if name in ("coco_problem", "coco_problems", "run_coco", "CocoResult", "coco_targets"):
        from . import coco

        return getattr(coco, name)
    raise AttributeError(name)
