"""``microcal calibrate --model paper``: the microscope paper's 15-parameter model
(:mod:`microcal.distortion.model`: radial k1..k4 about an optical centre, then a homography;
Ryan et al. 2022, section 6) fitted to calibration views as ``microcal distortion`` fits it: each
view's reference is the target's ideal grid placed on its detections by a least-squares
similarity (as ``fit_reference_grid`` does for a dot-grid image), and the lens (k1..k4, ox, oy)
is shared by every view with one homography per view (:func:`microcal.distortion.views.fit_shared_lens`;
one view: the paper's single-view fit).

Errors are reported in image pixels, as a pinhole camera's reprojection errors are: each reference
point is mapped back through the model (:func:`~microcal.distortion.model.invert_model`) and
compared with its detection. The leave-one-view-out error of a view fits the lens without it,
then only that view's homography with the lens held.

Examples
--------
>>> from microcal.synth.camera import synthetic_views
>>> vs = synthetic_views(n_views=3, seed=2, noise_px=0.1)
>>> fit = fit_paper([v.object_points for v in vs], [v.image_points for v in vs], (640, 480))
>>> bool(fit.rms_px < 0.3), fit.view_rms_px.shape
(True, (3,))
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ..distortion.model import PARAM_NAMES, apply_model, fold_over, invert_model
from ..distortion.views import LENS_NAMES, SharedLensFit, fit_shared_lens
from .fit import one_blas_thread

__all__ = ["PaperFit", "similar_reference", "fit_paper", "paper_leave_one_view_out", "paper_json"]


def similar_reference(plane: np.ndarray, detected: np.ndarray) -> np.ndarray:
    """The target's points placed on the detections by the least-squares similarity (scale,
    rotation, shift): the ideal reference of the paper's model, in about image pixels.

    Parameters
    ----------
    plane : ndarray, shape (m, 2) or (m, 3)
        The target's coordinates (``Z`` ignored).
    detected : ndarray, shape (m, 2)
        Their detections, pixels.

    Returns
    -------
    ndarray, shape (m, 2)

    Examples
    --------
    >>> sq = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    >>> similar_reference(sq, 3 * sq[:, ::-1] + 5).round(6).tolist()[0]
    [6.5, 6.5]
    """
    a = np.asarray(plane, dtype=float)[:, :2]
    b = np.asarray(detected, dtype=float)
    ma, mb = a.mean(0), b.mean(0)
    za = (a[:, 0] - ma[0]) + 1j * (a[:, 1] - ma[1])
    zb = (b[:, 0] - mb[0]) + 1j * (b[:, 1] - mb[1])
    m = np.vdot(za, zb) / np.vdot(za, za)
    z = m * za
    return np.column_stack([z.real + mb[0], z.imag + mb[1]])


@dataclass
class PaperFit:
    """The paper's model fitted to views, with errors in image pixels.

    Attributes
    ----------
    lens : SharedLensFit
        The fit (lens, homographies, errors in the reference's frame).
    references : list of ndarray
        Each view's reference points.
    residuals : list of ndarray, shape (m_k, 2)
        Each view's image-space error (model's image of the reference minus the detection).
    rms_px : float
    view_rms_px : ndarray, shape (n_views,)
    """

    lens: SharedLensFit
    references: list
    residuals: list
    rms_px: float
    view_rms_px: np.ndarray

    @property
    def n_views(self) -> int:
        """How many views were fitted."""
        return self.lens.n_views


def _image_residuals(params: np.ndarray, reference: np.ndarray, detected: np.ndarray, size) -> np.ndarray:
    return invert_model(params, reference, size) - detected


def _rms(res: Sequence[np.ndarray]) -> float:
    return float(np.sqrt(np.mean(np.concatenate([(r ** 2).sum(1) for r in res]))))


@one_blas_thread
def fit_paper(object_points: Sequence[np.ndarray], image_points: Sequence[np.ndarray], image_size: Sequence[int],
              *, labels: Sequence[str] | None = None) -> PaperFit:
    """Fit the paper's model to calibration views (module docstring).

    Parameters
    ----------
    object_points : sequence of ndarray, shape (m_k, 2 or 3)
        The target's points per view.
    image_points : sequence of ndarray, shape (m_k, 2)
        Their detections, pixels.
    image_size : (int, int)
    labels : sequence of str, optional
        The views' names.

    Returns
    -------
    PaperFit
    """
    dets = [np.asarray(q, dtype=float) for q in image_points]
    refs = [similar_reference(o, q) for o, q in zip(object_points, dets)]
    lens = fit_shared_lens(dets, refs, image_size, labels=labels)
    res = [_image_residuals(lens.view_params(k), refs[k], dets[k], lens.size) for k in range(len(dets))]
    return PaperFit(lens=lens, references=refs, residuals=res, rms_px=_rms(res),
                    view_rms_px=np.array([_rms([r]) for r in res]))


def _fit_homography(lens: np.ndarray, detected: np.ndarray, reference: np.ndarray, size) -> np.ndarray:
    """The 15 parameters with ``lens`` held and the homography fitted to one view."""
    from scipy.optimize import least_squares

    from ..distortion.model import homography_start, model_jacobian

    x = homography_start(detected, reference, size)
    x[9:] = lens

    def full(h):
        y = x.copy()
        y[:8] = h
        return y

    res = least_squares(lambda h: (apply_model(full(h), detected, size) - reference).ravel(), x[:8],
                        jac=lambda h: model_jacobian(full(h), detected, size)[:, :8], method="lm", x_scale="jac")
    return full(res.x)


@one_blas_thread
def paper_leave_one_view_out(fit: PaperFit, image_points: Sequence[np.ndarray]) -> np.ndarray:
    """Each view's image-space RMS when the lens is fitted without it (NaN with fewer than 2 views).

    Parameters
    ----------
    fit : PaperFit
    image_points : sequence of ndarray
        The detections the fit used, in its order.

    Returns
    -------
    ndarray, shape (n_views,)
    """
    n = fit.n_views
    out = np.full(n, np.nan)
    if n < 2:
        return out
    dets = [np.asarray(q, dtype=float) for q in image_points]
    for i in range(n):
        keep = [j for j in range(n) if j != i]
        lens = fit_shared_lens([dets[j] for j in keep], [fit.references[j] for j in keep], fit.lens.size).lens
        x = _fit_homography(lens, dets[i], fit.references[i], fit.lens.size)
        out[i] = _rms([_image_residuals(x, fit.references[i], dets[i], fit.lens.size)])
    return out


def paper_json(fit: PaperFit, records: Sequence[Any], *, lovo: np.ndarray | None = None,
               extra: Mapping[str, Any] | None = None) -> dict:
    """The ``camera.json`` object of ``--model paper``.

    Parameters
    ----------
    fit : PaperFit
    records : sequence of ViewRecord
        Every input image, in order; the used ones in the order they were fitted.
    lovo : ndarray, optional
        :func:`paper_leave_one_view_out`.
    extra : mapping, optional

    Returns
    -------
    dict
        ``model`` ("paper"), ``rms_px`` (image pixels), ``params`` (the lens: k1..k4, ox, oy),
        ``image_size``, ``norm_radius``, ``at_bounds`` (empty: unbounded), ``leave_one_view_out_rms_px``,
        ``views`` (``file``, ``used``, ``reason``, ``rms_px``, ``lovo_rms_px``, ``homography``
        h11..h32 with h33 = 1, ``n_points``, ``grid``, ``detector``), ``warnings`` (a radial
        correction that folds over inside the image: :func:`~microcal.distortion.model.fold_over`)
        and more.
    """
    from .camera import lovo_summary

    L = fit.lens
    used = iter(range(fit.n_views))
    views = []
    for r in records:
        v: dict[str, Any] = {"file": r.file, "used": r.used, "reason": r.reason}
        if r.detection is not None:
            v.update({"n_points": int(len(r.detection.image_points)), "grid": [r.detection.rows, r.detection.cols],
                      "detector": r.detection.detector})
        if r.used:
            k = next(used)
            v.update({"rms_px": float(fit.view_rms_px[k]),
                      "lovo_rms_px": None if lovo is None or not np.isfinite(lovo[k]) else float(lovo[k]),
                      "homography": dict(zip(PARAM_NAMES[:8], map(float, L.homographies[k])))})
        views.append(v)
    counts = [len(r) for r in fit.residuals]
    out = {"model": "paper", "rms_px": fit.rms_px, "params": dict(zip(LENS_NAMES, map(float, L.lens))),
           "image_size": list(L.size), "norm_radius": float(L.rho), "at_bounds": [],
           "leave_one_view_out_rms_px": None if lovo is None else lovo_summary(lovo, counts),
           "reference_rms": float(np.sqrt(L.loss / L.n_points)), "n_views_used": fit.n_views,
           "n_points": L.n_points, "nfev": L.nfev, "fit_time_s": L.time_s, "views": views,
           "warnings": [w for w in [fold_over(L.view_params(None), L.size, L.rho)] if w]}
    out.update(extra or {})
    return out
