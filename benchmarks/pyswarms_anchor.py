"""Run pyswarms, the benchmarks' anchor, without side effects on the checkout or the process.

pyswarms' ``Reporter`` (built when pyswarms is imported and again by every optimiser) calls
``logging.config.dictConfig`` with a file handler on ``<current folder>/report.log`` and a
stream handler on the root logger, and its optimisers draw from numpy's global generator.
:func:`isolated_pyswarms` imports and runs it in a temporary working folder, keeps its INFO
messages off stderr, and afterwards restores the root logger (closing pyswarms' handlers),
the working folder and the global random state.

Not a benchmark itself (``run_all.py`` runs ``bench_*.py`` only).
"""
from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from typing import Iterator

from swarmfit.rng import preserve_global_random_state

__all__ = ["isolated_pyswarms"]


@contextlib.contextmanager
def isolated_pyswarms() -> Iterator[object]:
    """Yield the ``pyswarms`` module, imported and run in a temporary working folder.

    Returns
    -------
    contextmanager
        Yields the module; on exit the working folder, the root logger and numpy's and
        Python's global random state are as before.

    Examples
    --------
    >>> import numpy as np
    >>> with isolated_pyswarms() as ps:
    ...     np.random.seed(0)
    ...     opt = ps.single.GlobalBestPSO(n_particles=10, dimensions=2,
    ...                                   options={"c1": 0.5, "c2": 0.3, "w": 0.9})
    ...     best, _ = opt.optimize(lambda X: (X ** 2).sum(1), iters=5, verbose=False)
    """
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    quiet = logging.getLogger("pyswarms")
    quiet_level = quiet.level
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="pyswarms-") as tmp, preserve_global_random_state():
        os.chdir(tmp)
        try:
            quiet.setLevel(logging.WARNING)
            import pyswarms  # heavy, bench-only: imported here so its log file lands in tmp

            yield pyswarms
        finally:
            os.chdir(old)
            for handler in root.handlers:
                if handler not in handlers:
                    handler.close()
            root.handlers[:] = handlers
            root.setLevel(level)
            quiet.setLevel(quiet_level)
