"""One lens seen in several views: the microscope paper's model (:mod:`microcal.distortion.model`)
with the radial terms and the optical centre (``k1..k4, ox, oy``) shared by every view and one
homography (``h11..h32``, ``h33 = 1``) per view (issue 20: a ``view`` column of
``microcal distortion --points/--reference``).

The fit minimises the paper's loss (Ryan et al. 2022, section 6, equation (21)) summed over the
views: the squared distances between each view's corrected detections and its reference points.
It is Levenberg-Marquardt (MINPACK through SciPy), unbounded like the one-view ``lm``, with the
analytic Jacobian (:func:`~microcal.distortion.model.model_jacobian`, one block per view) from
the closed-form start of every view (:func:`~microcal.distortion.model.homography_start`).

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid
>>> a = synthetic_grid(6, 8, 100.0, seed=1, noise_px=0.0)
>>> b = synthetic_grid(6, 8, 100.0, params=a.params.copy(), seed=2, noise_px=0.0)
>>> fit = fit_shared_lens([a.detected, b.detected], [a.reference, b.reference], a.size)
>>> bool(fit.max_px_error < 1e-6), fit.n_views
(True, 2)
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError

from .model import PARAM_NAMES, apply_model, check_points, homography_start, model_jacobian, norm_radius

__all__ = ["LENS_NAMES", "SharedLensFit", "fit_shared_lens", "group_views"]

#: the shared parameters, in the order of :attr:`SharedLensFit.lens`
LENS_NAMES = ["k1", "k2", "k3", "k4", "ox", "oy"]
_H = list(range(8))             # h11..h32 in PARAM_NAMES
_LENS = list(range(9, 15))      # k1..oy in PARAM_NAMES


@dataclass
class SharedLensFit:
    """One lens fitted to several views.

    Attributes
    ----------
    lens : ndarray, shape (6,)
        ``k1, k2, k3, k4, ox, oy`` (:data:`LENS_NAMES`).
    homographies : ndarray, shape (n_views, 8)
        Each view's ``h11..h32`` (``h33 = 1``).
    size : (int, int)
    rho : float
    labels : list of str
        The views' names, in order.
    view_rms_px, view_max_px : ndarray, shape (n_views,)
        Each view's RMS and largest distance between corrected detections and the reference.
    loss : float
        Sum of squared distances over every view.
    max_px_error, mean_px_error : float
    n_points : int
    nfev : int
    time_s : float
    """

    lens: np.ndarray
    homographies: np.ndarray
    size: tuple[int, int]
    rho: float
    labels: list
    view_rms_px: np.ndarray
    view_max_px: np.ndarray
    loss: float
    max_px_error: float
    mean_px_error: float
    n_points: int
    nfev: int
    time_s: float

    @property
    def n_views(self) -> int:
        """How many views were fitted."""
        return len(self.homographies)

    def view_params(self, k: int | None = None) -> np.ndarray:
        """The 15 parameters of view ``k`` (:data:`PARAM_NAMES` order), or of the lens alone
        (identity homography: distorted to undistorted image pixels) when ``k`` is None.

        Parameters
        ----------
        k : int, optional

        Returns
        -------
        ndarray, shape (15,)
        """
        x = np.zeros(15)
        x[[0, 4, 8]] = 1.0
        if k is not None:
            x[_H] = self.homographies[k]
        x[_LENS] = self.lens
        return x

    def lens_dict(self) -> dict[str, float]:
        """The shared parameters by name.

        Returns
        -------
        dict of str to float
            :data:`LENS_NAMES` -> value.
        """
        return {n: float(v) for n, v in zip(LENS_NAMES, self.lens)}


def group_views(labels: Sequence) -> tuple[list[str], np.ndarray]:
    """The distinct view labels in order of first appearance and each row's view index.

    Parameters
    ----------
    labels : sequence
        One label per point (numbers or names).

    Returns
    -------
    names : list of str
    index : ndarray of int, shape (len(labels),)

    Examples
    --------
    >>> group_views(["b", "a", "b"])
    (['b', 'a'], array([0, 1, 0]))
    """
    names: list[str] = []
    where: dict[str, int] = {}
    index = np.empty(len(labels), dtype=int)
    for i, lab in enumerate(labels):
        key = str(lab).strip()
        if key not in where:
            where[key] = len(names)
            names.append(key)
        index[i] = where[key]
    return names, index


def _residuals_and_jacobian(theta, dets, refs, size, rho, need_jacobian: bool):
    lens, H = theta[:6], theta[6:].reshape(-1, 8)
    res, blocks = [], []
    n_par = len(theta)
    for k, (det, ref) in enumerate(zip(dets, refs)):
        x = np.zeros(15)
        x[_H], x[8], x[_LENS] = H[k], 1.0, lens
        res.append((apply_model(x, det, size, rho) - ref).ravel())
        if need_jacobian:
            Jk = model_jacobian(x, det, size, rho)
            J = np.zeros((2 * len(det), n_par))
            J[:, :6] = Jk[:, _LENS]
            J[:, 6 + 8 * k: 14 + 8 * k] = Jk[:, _H]
            blocks.append(J)
    return np.concatenate(res), (np.vstack(blocks) if need_jacobian else None)


def fit_shared_lens(detected: Sequence[np.ndarray], reference: Sequence[np.ndarray], size: Sequence[int], *,
                    labels: Sequence[str] | None = None) -> SharedLensFit:
    """Fit one lens (radial terms and centre) shared by every view, with one homography per view.

    Parameters
    ----------
    detected, reference : sequence of ndarray, shape (m_k, 2)
        Each view's distorted detections and reference points (at least 8 pairs a view).
    size : (int, int)
        Image width and height (every view's).
    labels : sequence of str, optional
        The views' names (default ``"0", "1", ...``).

    Returns
    -------
    SharedLensFit

    Examples
    --------
    >>> from microcal.synth.distortion import synthetic_grid
    >>> a = synthetic_grid(5, 7, 120.0, seed=3)
    >>> fit = fit_shared_lens([a.detected], [a.reference], a.size)
    >>> fit.n_views, fit.homographies.shape
    (1, (1, 8))
    """
    from scipy.optimize import least_squares

    if len(detected) != len(reference) or len(detected) < 1:
        raise UserInputError(f"views: {len(detected)} detected and {len(reference)} reference views; "
                             "expected the same number, at least one")
    labels = [str(k) for k in range(len(detected))] if labels is None else [str(s) for s in labels]
    pairs = []
    for name, det, ref in zip(labels, detected, reference):
        try:
            pairs.append(check_points(det, ref))
        except UserInputError as exc:
            raise UserInputError(f"view {name}: {str(exc).removeprefix('points: ')}") from None
    dets, refs = [p[0] for p in pairs], [p[1] for p in pairs]
    size = (int(size[0]), int(size[1]))
    rho = norm_radius(*size)
    theta0 = np.concatenate([np.zeros(6)] + [homography_start(d, r, size)[_H] for d, r in zip(dets, refs)])
    t0 = time.perf_counter()
    res = least_squares(lambda t: _residuals_and_jacobian(t, dets, refs, size, rho, False)[0], theta0,
                        jac=lambda t: _residuals_and_jacobian(t, dets, refs, size, rho, True)[1],
                        method="lm", x_scale="jac", ftol=1e-12, xtol=1e-12, gtol=1e-12)
    elapsed = time.perf_counter() - t0
    r, _ = _residuals_and_jacobian(res.x, dets, refs, size, rho, False)
    err = np.hypot(r[0::2], r[1::2])
    counts = np.cumsum([0] + [len(d) for d in dets])
    per_view = [err[counts[k]:counts[k + 1]] for k in range(len(dets))]
    return SharedLensFit(lens=res.x[:6].copy(), homographies=res.x[6:].reshape(-1, 8).copy(), size=size, rho=rho,
                         labels=labels, view_rms_px=np.array([np.sqrt(np.mean(e ** 2)) for e in per_view]),
                         view_max_px=np.array([e.max() for e in per_view]), loss=float(np.sum(err ** 2)),
                         max_px_error=float(err.max()), mean_px_error=float(err.mean()), n_points=len(err),
                         nfev=int(res.nfev), time_s=elapsed)


assert PARAM_NAMES[9:15] == LENS_NAMES  # the shared block is the model's k1..oy
