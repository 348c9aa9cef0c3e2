"""Sub-pixel refinement of a template's position (issue 21 item 1).

Every search of :mod:`microcal.matching` stops on a whole pixel; :func:`refine_position` moves
it to the peak of the zero-normalised cross-correlation (NCC) by 2-D quadratic fits on the
correlation surface:

1. The surface is the normalised squared distance ``D(s) = 2 n (1 - NCC(s))`` of the template
   (``n`` values) and the image window at the shift ``s`` from the integer position; the
   window at a fractional shift is sampled from the image's quintic B-spline (:data:`ORDER`;
   the crop around the window is prefiltered once).
2. ``D`` is sampled on a 3 x 3 grid of spacing ``h`` = 0.5 px about the current estimate
   (0.25 px where a sharp ridge makes the wider grid's fit no bowl) and a quadratic
   ``c + b.u + u'Qu`` is fitted to the nine values; its minimum, within a trust region of
   0.5 px, is the next estimate. A grid re-centred on the estimate is symmetric about the true
   peak at convergence, so the fit's pixel-locking bias vanishes (it stops when the step is
   below :data:`TOLERANCE`, or after :data:`MAX_ITER` fits).
3. Standard error: ``D`` is the residual sum of squares of the window against the template in
   units of the template's variance, so ``Q`` is ``J'J`` and the covariance of the peak is
   ``sigma^2 Q^-1`` with ``sigma^2 = D_min / (n - 2)`` (Gauss-Newton's covariance; noise in
   the image and the template both count in ``D_min``). The interpolator's own error is not
   noise: the peak of a quadratic fit on the cubic spline about the quintic's peak differs
   from it by about that error, and that difference is added in quadrature.

Where the fit has no curvature along one direction (an edge), three-point parabolas 1 px and
then 0.5 px apart follow that direction if the surface curves up along it at that span; a
surface with no curvature along it, or a peak that walks more than :data:`MAX_WALK` px from the
start, leaves that direction (or the whole position) where the search put it, and ``note`` says
so.

Examples
--------
>>> import numpy as np
>>> from scipy.ndimage import fourier_shift, gaussian_filter
>>> rng = np.random.default_rng(0)
>>> scene = gaussian_filter(rng.random((80, 80)), 2.0)
>>> shifted = np.fft.ifft2(fourier_shift(np.fft.fft2(scene), (0.25, -0.5))).real
>>> template = shifted[30:50, 30:50, None]   # the scene's window at (x, y) = (30.5, 29.75)
>>> r = refine_position(scene[..., None], template, 30, 30)
>>> round(r.x, 1), round(r.y, 1), r.note
(30.5, 29.8, '')
"""
from __future__ import annotations

from dataclasses import dataclass
from math import comb, factorial

import numpy as np
from scipy.ndimage import spline_filter  # module level: never inside a timed search

__all__ = ["Subpixel", "refine_position", "MAX_ITER", "MAX_WALK", "TOLERANCE", "EDGE_SE"]

#: most quadratic fits of one refinement
MAX_ITER = 30
#: the standard error (px) an edge without corners is given along itself (:attr:`Subpixel.axis_se`)
EDGE_SE = 1.0
#: the refinement stops when a step is shorter than this (px)
TOLERANCE = 2e-3
#: how far (px) the peak may move from the integer start before the refinement gives up
MAX_WALK = 2.0
#: order of the B-spline the image is sampled from between pixels
ORDER = 5
_MARGIN = 8          # crop margin about the window: the spline's prefilter settles within it
_GRID = np.array([(du, dv) for dv in (-1, 0, 1) for du in (-1, 0, 1)], dtype=np.float64)  # (x, y)
_DESIGN = np.column_stack([np.ones(9), _GRID[:, 0], _GRID[:, 1], _GRID[:, 0] ** 2,
                           _GRID[:, 0] * _GRID[:, 1], _GRID[:, 1] ** 2])
_PINV = np.linalg.pinv(_DESIGN)


@dataclass(frozen=True)
class Subpixel:
    """A refined position.

    Attributes
    ----------
    x, y : float
        Top-left of the template in the image, pixels (sub-pixel).
    se_x, se_y : float or None
        Standard errors, pixels (None where the surface gives none).
    ncc : float or None
        The correlation at the refined position (None where the integer position was kept).
    iterations : int
        Quadratic fits made.
    note : str
        Empty, or why the integer position was kept.
    axis_se : (float, float) or None
        Per-axis standard errors that also exist for an edge without corners: the direction
        without curvature counts :data:`EDGE_SE` px (for weighing the pair in a placement).
    """

    x: float
    y: float
    se_x: float | None
    se_y: float | None
    ncc: float | None
    iterations: int
    note: str = ""
    axis_se: tuple[float, float] | None = None


def _bspline(t: float, order: int) -> float:
    """The centred B-spline of ``order`` at ``t`` (its explicit sum of truncated powers)."""
    half = (order + 1) / 2
    total = 0.0
    for k in range(order + 2):
        base = t + half - k
        if base > 0:
            total += (-1) ** k * comb(order + 1, k) * base ** order
    return total / factorial(order)


def _spline_weights(frac: float, order: int = ORDER) -> np.ndarray:
    """The ``order + 1`` tap weights, taps from ``-(order // 2)``, for a fraction in [0, 1)."""
    return np.array([_bspline(frac - tap, order) for tap in range(-(order // 2), order // 2 + 2)])


class _Sampler:
    """Windows of the image at fractional positions, from a prefiltered crop."""

    def __init__(self, image: np.ndarray, x: int, y: int, h: int, w: int, order: int = ORDER):
        m, self.order = _MARGIN, order
        self.y0, self.x0, self.h, self.w = y - m, x - m, h, w
        ys = np.clip(np.arange(y - m, y + h + m), 0, image.shape[0] - 1)
        xs = np.clip(np.arange(x - m, x + w + m), 0, image.shape[1] - 1)
        crop = np.asarray(image, dtype=np.float64)[np.ix_(ys, xs)]
        self.coef = np.stack([spline_filter(crop[..., k], order=order, mode="mirror")
                              for k in range(crop.shape[2])], axis=-1)

    def windows(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """The windows with top-left ``(x, y)`` for every ``x`` in ``xs`` and ``y`` in ``ys``
        (image coordinates, fractional), shape ``(len(ys) * len(xs), h * w * C)``, rows by y."""
        half, coef = self.order // 2, self.coef
        across = np.empty((len(xs),) + (coef.shape[0], self.w, coef.shape[2]))
        tmp = np.empty_like(across[0])
        for k, x in enumerate(xs):          # every crop row resampled at the window's columns
            base = int(np.floor(x))
            c0 = base - half - self.x0
            weights = _spline_weights(x - base, self.order)
            np.multiply(coef[:, c0:c0 + self.w], weights[0], out=across[k])
            for t in range(1, len(weights)):
                across[k] += np.multiply(coef[:, c0 + t:c0 + t + self.w], weights[t], out=tmp)
        out = np.empty((len(ys), len(xs), self.h, self.w, coef.shape[2]))
        tmp = np.empty_like(out[0, 0])
        for j, y in enumerate(ys):
            base = int(np.floor(y))
            r0 = base - half - self.y0
            weights = _spline_weights(y - base, self.order)
            for k in range(len(xs)):
                np.multiply(across[k, r0:r0 + self.h], weights[0], out=out[j, k])
                for t in range(1, len(weights)):
                    out[j, k] += np.multiply(across[k, r0 + t:r0 + t + self.h], weights[t], out=tmp)
        return out.reshape(len(ys) * len(xs), -1)


def _distances(sampler: _Sampler, t_unit: np.ndarray, cx: float, cy: float, step: float) -> np.ndarray:
    """``D = 2 n (1 - NCC)`` at the 3 x 3 grid of spacing ``step`` about ``(cx, cy)`` (``t_unit``
    has mean 0, so the windows need no centring for the product)."""
    offsets = np.array([-step, 0.0, step])
    win = sampler.windows(cx + offsets, cy + offsets)
    n = win.shape[1]
    s1 = win.sum(axis=1)
    var = np.maximum(np.einsum("kn,kn->k", win, win) - s1 * s1 / n, 0.0)
    norm = np.sqrt(var)
    ncc = np.where(norm > 0, win @ t_unit.ravel() / np.where(norm > 0, norm, 1.0), 0.0)
    return 2.0 * t_unit.size * (1.0 - ncc)


def _bowl_fit(values: np.ndarray, step: float):
    """The fitted minimum ``u`` (px, from the grid centre), ``Q`` (per px^2), ``D`` there, and
    whether ``Q`` is a bowl; along a direction without curvature (an edge) ``u`` does not move."""
    c, bx, by, qxx, qxy, qyy = _PINV @ values
    q = np.array([[qxx, qxy / 2], [qxy / 2, qyy]]) / step ** 2
    b = np.array([bx, by]) / step
    if not np.all(np.isfinite(q)):
        return np.zeros(2), q, float(c), False
    lam, vec = np.linalg.eigh(q)
    good = lam > 1e-6 * max(float(lam.max()), 1e-300)
    coords = np.where(good, -0.5 * (vec.T @ b) / np.where(good, lam, 1.0), 0.0)
    u = vec @ coords
    return u, q, float(c + 0.5 * b @ u), bool(good.all())


def refine_position(image: np.ndarray, template: np.ndarray, x: int, y: int) -> Subpixel:
    """Refine the integer top-left ``(x, y)`` of ``template`` in ``image`` to the NCC peak.

    Parameters
    ----------
    image, template : ndarray, shape (H, W, C) and (h, w, C)
        Channel stacks (:func:`microcal.images.channel_stack`); of several channels, the one
        where the template varies most is refined on.
    x, y : int
        The integer position a search found.

    Returns
    -------
    Subpixel
        ``note`` says why the integer position was kept, if it was.

    Examples
    --------
    >>> img = np.random.default_rng(1).random((30, 30, 1))
    >>> r = refine_position(img, img[5:20, 8:22], 8, 5)
    >>> (round(r.x, 1), round(r.y, 1), r.note)
    (8.0, 5.0, '')
    """
    h, w = template.shape[:2]
    if template.shape[2] > 1:   # one channel, the template's most varied: a third of HSV's work
        k = int(np.argmax(np.asarray(template, dtype=np.float64).reshape(-1, template.shape[2]).var(axis=0)))
        image, template = image[..., k:k + 1], template[..., k:k + 1]
    tc = np.asarray(template, dtype=np.float64) - float(np.mean(template))
    norm = float(np.sqrt((tc * tc).sum()))
    if norm == 0:
        return Subpixel(float(x), float(y), None, None, None, 0, "flat template: the integer position")
    t_unit = tc / norm
    walk = _walk(_Sampler(image, int(x), int(y), h, w), t_unit, float(x), float(y), (x, y))
    if isinstance(walk, str):
        return _kept(x, y, 0, walk)
    cx, cy, it, q, d_min, bowl, ncc = walk
    along = None if bowl else _along_edge(_Sampler(image, int(x), int(y), h, w), t_unit, cx, cy, q, (x, y))
    if along is not None:     # a weak curvature along the edge, seen over a wider span
        cx, cy, cov, ncc = along
        se = np.sqrt(np.maximum(np.diag(cov), 0.0))
        return Subpixel(cx, cy, float(se[0]), float(se[1]), ncc, it, axis_se=(float(se[0]), float(se[1])),
                        note="weak curvature along one direction: refined along it by a wider parabola")
    if not bowl:
        return Subpixel(cx, cy, None, None, ncc, it, axis_se=_edge_se(q, d_min, t_unit.size),
                        note="no curvature along one direction (an edge without "
                                                   "corners): refined across it only, no standard error")
    # the interpolator's share: one quadratic fit on the cubic spline about the quintic's peak
    # moves by about the difference of the two splines' peaks
    shift, _, _, _ = _bowl_fit(_distances(_Sampler(image, int(x), int(y), h, w, order=3), t_unit, cx, cy, 0.5),
                               0.5)
    cov = max(d_min, 0.0) / max(t_unit.size - 2, 1) * np.linalg.inv(q)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0) + shift ** 2)
    return Subpixel(cx, cy, float(se[0]), float(se[1]), ncc, it, axis_se=(float(se[0]), float(se[1])))


def _along_edge(sampler: _Sampler, t_unit: np.ndarray, cx: float, cy: float, q: np.ndarray,
                start: tuple[int, int]):
    """Three-point parabolas of spacing 1 px, then 0.5 px, along ``Q``'s flat direction: the new
    centre, the covariance and the NCC there; None where ``D`` does not curve up along it."""
    if not np.all(np.isfinite(q)):
        return None
    lam, vec = np.linalg.eigh(q)
    if lam[1] <= 0:
        return None                                # no curvature across either: nothing to go on
    flat, sharp = vec[:, 0], vec[:, 1]
    n = t_unit.size

    def d_at(px: float, py: float) -> float:
        win = sampler.windows(np.array([px]), np.array([py]))[0]
        win = win - win.mean()
        norm = float(np.sqrt(win @ win))
        return 2.0 * n * (1.0 - (float(win @ t_unit.ravel()) / norm if norm > 0 else 0.0))

    for k in range(8):
        spacing = 1.0 if k == 0 else 0.5
        vals = [d_at(cx + t * flat[0], cy + t * flat[1]) for t in (-spacing, 0.0, spacing)]
        curv = vals[0] + vals[2] - 2 * vals[1]
        if curv <= 1e-8 * n:
            return None
        t = float(np.clip(0.5 * spacing * (vals[0] - vals[2]) / curv, -spacing, spacing))
        cx, cy = cx + t * flat[0], cy + t * flat[1]
        if max(abs(cx - start[0]), abs(cy - start[1])) > MAX_WALK:
            return None
        if abs(t) < TOLERANCE:
            break
    else:
        return None
    c_flat = curv / (2 * spacing ** 2)
    sigma2 = max(vals[1], 0.0) / max(n - 2, 1)
    cov = sigma2 * (np.outer(sharp, sharp) / max(float(lam[1]), 1e-300) + np.outer(flat, flat) / c_flat)
    return cx, cy, cov, 1.0 - vals[1] / (2.0 * n)


def _edge_se(q: np.ndarray, d_min: float, n: int) -> tuple[float, float] | None:
    """Per-axis SEs where ``Q`` has a direction without curvature (it counts EDGE_SE px)."""
    if not np.all(np.isfinite(q)):
        return None
    lam, vec = np.linalg.eigh(q)
    sigma2 = max(d_min, 0.0) / max(n - 2, 1)
    var = np.where(lam > 1e-6 * max(float(lam.max()), 1e-300), sigma2 / np.maximum(lam, 1e-300), EDGE_SE ** 2)
    cov = (vec * var) @ vec.T
    return float(np.sqrt(cov[0, 0])), float(np.sqrt(cov[1, 1]))


def _walk(sampler: _Sampler, t_unit: np.ndarray, cx: float, cy: float, start: tuple[int, int]):
    """Quadratic fits re-centred until the step is below :data:`TOLERANCE`: the peak, fits made, the last
    ``Q``, ``D`` at the peak, whether ``Q`` is a bowl and the NCC there; or why it gave up.

    A trust region keeps each step within ``radius`` of the grid centre (the fit of a narrow
    valley points far outside the grid it saw); a step that climbs is undone and the radius made
    half that step's length.
    """
    step, radius, back = 0.5, 0.5, None
    for it in range(1, MAX_ITER + 1):
        values = _distances(sampler, t_unit, cx, cy, step)
        if back is not None and values[4] > back[2]:  # the last step climbed: undo it, go shorter
            cx, cy, _, values, last = back
            radius = min(radius, last) / 2
        fit = _bowl_fit(values, step)
        if not fit[3] and step > 0.25:   # a sharp ridge: a closer grid may see the bowl
            step = 0.25
            values = _distances(sampler, t_unit, cx, cy, step)
            fit = _bowl_fit(values, step)
        u, q, d_min, bowl = fit
        length = float(np.hypot(*u))
        if length > radius:
            u = u * (radius / length)
        back = (cx, cy, values[4], values, min(length, radius))
        cx, cy = cx + float(u[0]), cy + float(u[1])
        if max(abs(cx - start[0]), abs(cy - start[1])) > MAX_WALK:
            return f"the correlation peak walked more than {MAX_WALK:g} px away"
        if float(np.abs(u).max()) < TOLERANCE or radius < TOLERANCE:
            break
    else:
        return f"no convergence in {MAX_ITER} quadratic fits"
    # the last fit, about a centre within TOLERANCE of the peak, gives Q and D there
    return cx, cy, it, q, d_min, bowl, float(1.0 - values[4] / (2.0 * t_unit.size))


def _kept(x: int, y: int, iterations: int, why: str) -> Subpixel:
    return Subpixel(float(x), float(y), None, None, None, iterations, why)
