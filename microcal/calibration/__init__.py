"""Camera calibration from photos of a planar target (issue 20): ``microcal calibrate``.

:mod:`~microcal.calibration.targets` finds the target (chessboard, circle grids, the microscope
paper's dots) with sub-pixel accuracy; :mod:`~microcal.calibration.pinhole` is the camera model
(pinhole, Brown-Conrady and rational distortion, OpenCV's conventions) with its analytic
Jacobian; :mod:`~microcal.calibration.zhang` the closed-form start (Zhang 2000);
:mod:`~microcal.calibration.lm` the Levenberg-Marquardt refinement of the intrinsics and every
view's pose; :mod:`~microcal.calibration.fit` the task's calls (``fit_camera``, ``repeat_camera``,
standard errors, leave-one-view-out); :mod:`~microcal.calibration.camera` the result as
``camera.json`` and OpenCV's FileStorage YAML. Synthetic views with a known camera:
:mod:`microcal.synth.camera`.
"""
