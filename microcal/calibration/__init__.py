"""Camera calibration from photos of a planar target (issue 20): ``microcal calibrate``.

:mod:`~microcal.calibration.targets` finds the target (chessboard, circle grids, the microscope
paper's dots) with sub-pixel accuracy; :mod:`~microcal.calibration.pinhole` is the camera model
(pinhole, Brown-Conrady and rational distortion, OpenCV's conventions) with its analytic
Jacobian; :mod:`~microcal.calibration.zhang` the closed-form start (Zhang 2000);
:mod:`~microcal.calibration.lm` the Levenberg-Marquardt refinement of the intrinsics and every
view's pose; :mod:`~microcal.calibration.fit` the task's calls (``fit_camera``, ``repeat_camera``,
standard errors, leave-one-view-out); :mod:`~microcal.calibration.camera` the result as
``camera.json`` and OpenCV's FileStorage YAML; :mod:`~microcal.calibration.paper` the paper's
model fitted to the views (``--model paper``), :mod:`~microcal.calibration.beyond_paper` that
model on one view's image-pixel error and with decentring terms (beyond the paper: the evidence
of ``docs/calibration.md``); :mod:`~microcal.calibration.posterior` emcee intervals. Synthetic
views with a known camera:
:mod:`microcal.synth.camera`.
"""
