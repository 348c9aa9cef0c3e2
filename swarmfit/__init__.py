"""swarmfit: swarm and classical optimisers behind one interface, with exact evaluation
counting, repeated seeded studies, posteriors seeded from the swarm and model comparison.
It imports nothing of puttstat, microcal or reports.

``minimize`` (:mod:`swarmfit.api`) runs any method of :mod:`swarmfit.optimisers` (``pso``,
``dpso``, ``clpso``, ``pattern``, ``gradient``, ``nelder-mead``, ``cma``, ``nlopt:*``,
``scipy:*``, ``varpro``, ``random``) on a :class:`Problem` (:mod:`swarmfit.problem`; a plain
vectorised function and bounds are wrapped by :func:`as_problem`) through the one
:class:`~swarmfit.evaluation.Evaluator`, and returns a :class:`Result` (:mod:`swarmfit.result`). ``repeat``
(:mod:`swarmfit.study`, its payload and one run in :mod:`swarmfit.study_payload`, its CSV tables in
:mod:`~swarmfit.study_csv`, long work and the executors in
:mod:`swarmfit.runner` with its resumable :mod:`~swarmfit.checkpoint` folders and
:mod:`~swarmfit.signals`, SIGTERM and SIGHUP as Ctrl-C) runs methods x problems x seeds into pandas tables;
:class:`Execution` (:mod:`~swarmfit.execution`) holds where and how every such function runs its units.
:mod:`swarmfit.posterior` (with :mod:`~swarmfit.densities`, :mod:`~swarmfit.walkers`,
:mod:`~swarmfit.moves` (its emcee classes in :mod:`~swarmfit.emcee_moves`), :mod:`~swarmfit.chain`,
:mod:`~swarmfit.likelihood`) samples
posteriors with emcee; :mod:`swarmfit.fit_report` prints a fit or a posterior as text (lmfit's
layout); :mod:`swarmfit.compare` gives information criteria and PSIS-LOO;
:mod:`swarmfit.robust` robust losses; :mod:`swarmfit.benchmarks` test functions, COCO/BBOB
and the golf paper's Rastrigin experiment; :mod:`swarmfit.io` (with :mod:`~swarmfit.atomic`, the atomic
file writes), :mod:`~swarmfit.csvio`,
:mod:`~swarmfit.inputs` (the same file given twice), :mod:`~swarmfit.outputs` (output folders'
manifests, outputs apart from inputs), :mod:`~swarmfit.rng`, :mod:`~swarmfit.errors`,
:mod:`~swarmfit.extras` (which extra installs an optional package) the shared plumbing;
:mod:`swarmfit.cli` the
``swarmfit`` command, the parser every command line shares and their error convention
(:mod:`swarmfit.cli.run`). Design notes: ``docs/swarmfit.md``.

Old names kept for one release, each a thin module that warns (``DeprecationWarning``) and names the
new one: :mod:`swarmfit.executors` (now :mod:`~swarmfit.study_payload`), :mod:`swarmfit.targets` (now
:mod:`~swarmfit.densities`), :mod:`swarmfit.optimizers` (now :mod:`~swarmfit.optimisers`: one spelling).

Examples
--------
>>> import swarmfit
>>> r = swarmfit.minimize(lambda X: (X ** 2).sum(axis=1), [(-5, 5)] * 3,
...                       method="random", seed=0, max_evals=500)
>>> r.nfev
500
"""
from __future__ import annotations

import importlib

__all__ = ["minimize", "Problem", "as_problem", "Result", "UserInputError", "ObjectiveError", "repeat", "Execution"]

#: public name -> the module defining it, imported on first access so that ``import swarmfit``
#: (and every command's ``--help``/``--version``) does not pull in numpy, pandas or emcee
_LAZY = {"minimize": ".api", "Problem": ".problem", "as_problem": ".problem", "Result": ".result",
         "UserInputError": ".errors", "ObjectiveError": ".errors", "repeat": ".study",
         "Execution": ".execution"}


def __getattr__(name: str):
    if name == "__version__":  # from the installed metadata, read on first use (swarmfit._version)
        from ._version import distribution_version

        return distribution_version()
    if name not in _LAZY:
        raise AttributeError(f"module 'swarmfit' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name], __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
