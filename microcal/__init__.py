"""microcal: digital-microscope calibration after the PSO microscope paper (Ryan et al. 2022,
*Appl. Sci.* 12, 7827): height from focus, template matching and stitching, point-cloud
registration, colour correction, lens distortion, camera calibration.

One sub-package per task with more than two modules: height from focus :mod:`microcal.focus`
(measures and stacks, per-pixel height maps and all-in-focus images :mod:`microcal.focus.map`, the
calibration polynomial, its lookup, posterior and studies) and lens
distortion :mod:`microcal.distortion` (the paper's model, its fits and posterior, dot grids,
undistortion), camera calibration from target photos :mod:`microcal.calibration` and colour
correction :mod:`microcal.colour` (encodings, patch tables, models, fits, posterior). Matching:
:mod:`~microcal.matching`, :mod:`~microcal.stitching`, their sub-pixel refinement
:mod:`~microcal.subpixel`. Registration: :mod:`~microcal.points`.
Every task offers the same trio:
``fit_<task>``, ``repeat_<task>`` (seeded runs through the runner) and ``<task>_posterior`` where it
has one. Deprecated aliases of the old paths, for one release (:mod:`microcal.aliases` makes them):
:mod:`microcal.focuscal`, :mod:`microcal.focuslookup`, :mod:`microcal.focuspost`,
:mod:`microcal.focusstudy`, :mod:`microcal.dots`, :mod:`microcal.undistort`, :mod:`microcal.colourpost`,
:mod:`microcal.colourmodels`. Shared:
:mod:`~microcal.images` (image files), :mod:`~microcal.results` (the ``--save DIR`` layout),
:mod:`~microcal.repeats` (what every
``repeat_<task>`` does with its ``execution=``), :mod:`~microcal.choices` (the method and other
lists the command line offers, with no import), :mod:`~microcal.report` (the calibration document; its
sections :mod:`~microcal.report_sections`, its summary :mod:`~microcal.report_summary`),
:mod:`microcal.synth` (cases with known truth), :mod:`microcal.cli` (the ``microcal`` command, with
:mod:`~microcal.cli.demo_run`, the demo that runs its commands). Each calibration is a swarmfit
problem fitted, repeated and given a posterior with the engine's calls.
Imports swarmfit and reports, never puttstat. Design notes: ``docs/microcal.md``.
"""


def __getattr__(name: str):
    """``__version__``: the toolkit's installed version (one source, read on first use)."""
    if name == "__version__":
        from swarmfit._version import distribution_version

        return distribution_version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
