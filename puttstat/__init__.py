"""puttstat: golf putting analysis after the golf paper (marker detection, sum-of-sinusoids
stroke models with honest uncertainty, player signatures and probabilistic attribution).

The pipeline: :mod:`~puttstat.video` (frames) -> :mod:`~puttstat.detect` (the red marker,
Sect. 4; :mod:`~puttstat.autodetect` finds a marker of any hue on its own) -> :mod:`~puttstat.cloud`
(point clouds in cm) and :mod:`~puttstat.segmentation`
(a track cut into strokes) ->
:mod:`~puttstat.model` (K sinusoids, bounds, canonical form) -> :mod:`~puttstat.fit`
(:func:`~puttstat.fit.fit_stroke`) and :mod:`~puttstat.posterior` (credible intervals) ->
:mod:`~puttstat.phases` (Table 2's quantities; :mod:`~puttstat.columns` names them with their units in
the files) -> :mod:`~puttstat.signature` and
:mod:`~puttstat.robust` (ellipses, outlier rules, average curves, Table 2) ->
:mod:`puttstat.attribution` (who made this stroke?) -> :mod:`~puttstat.study` (with
:mod:`~puttstat.trials`, the per-trial fits on the runner) and :mod:`~puttstat.study_archive` (a whole
study, saved) -> :mod:`~puttstat.report` (its
HTML/PDF document, with :mod:`~puttstat.report_sections`, :mod:`~puttstat.report_figures` and
:mod:`~puttstat.report_summary`, its first page).
Beside it: :mod:`~puttstat.optimiser_comparison` (Table 1), :mod:`~puttstat.model_selection`
(K = 1..4), :mod:`puttstat.synth` (players, strokes, videos and studies with known truth),
:mod:`~puttstat.inputs` (checks of a command's inputs before any work), :mod:`~puttstat.defaults`
(defaults the help shows, with no import), :mod:`puttstat.data` (Table 2,
the solved synthetic players), :mod:`puttstat.cli` (the ``puttstat`` command, with the demo that
runs its commands, :mod:`~puttstat.cli.demo_run`). Imports swarmfit and reports, never microcal.
Design notes: ``docs/puttstat.md``.
Old names kept for one release, each warning (``DeprecationWarning``) and naming the new one:
:mod:`puttstat.optimisers` (now :mod:`~puttstat.optimiser_comparison`).
"""


def __getattr__(name: str):
    """``__version__``: the toolkit's installed version (one source, read on first use)."""
    if name == "__version__":
        from swarmfit._version import distribution_version

        return distribution_version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
