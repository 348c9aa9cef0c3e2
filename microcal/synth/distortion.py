"""Synthetic dot-grid charts with known distortion: points, rendered images and rulers.

After the microscope paper's synthetic test (section 6.4.1, Figure 22): a 19x19 dot chart
seen through a random perspective and radial lens distortion with the optical centre at
(4, -5). The truth is a parameter vector of :mod:`microcal.distortion.model`'s model that maps
the distorted image onto the chart (the reference); the distorted positions are its inverse.

Examples
--------
>>> g = synthetic_grid(seed=0)
>>> g.detected.shape, g.reference.shape, g.size
((361, 2), (361, 2), (1920, 1080))
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmfit.rng import make_rng

from ..distortion.model import TABLE10_BOUNDS, apply_model, image_centre, invert_model

__all__ = ["SyntheticGrid", "random_params", "reference_grid", "synthetic_grid", "render_grid_image",
           "synthetic_ruler"]


@dataclass
class SyntheticGrid:
    """A chart with known truth.

    Attributes
    ----------
    detected : ndarray, shape (rows * cols, 2)
        Distorted dot centres with detection noise, row-major (rows along y).
    exact : ndarray, shape (rows * cols, 2)
        The same without noise.
    reference : ndarray, shape (rows * cols, 2)
        The chart's ideal positions (pixels of the corrected image).
    params : ndarray, shape (15,)
        The true model (distorted -> reference).
    size : (int, int)
    rows, cols : int
    pitch : float
    """

    detected: np.ndarray
    exact: np.ndarray
    reference: np.ndarray
    params: np.ndarray
    size: tuple[int, int]
    rows: int
    cols: int
    pitch: float


def random_params(rng, *, optical_centre=(4.0, -5.0), fraction: float = 0.6,
                  k1: float | None = None) -> np.ndarray:
    """A random model inside ``fraction`` of Table 10's ranges (about their centres).

    Parameters
    ----------
    rng : int or Generator
    optical_centre : (float, float)
        ``(ox, oy)``; the paper's synthetic chart uses (4, -5).
    fraction : float
        Share of each Table 10 range used.
    k1 : float, optional
        Fix the leading radial coefficient (Table 10: within +-0.05; larger values make
        strong barrel (< 0) or pincushion (> 0) correction beyond the paper's box).

    Returns
    -------
    ndarray, shape (15,)

    Examples
    --------
    >>> x = random_params(1)
    >>> x[13:].tolist()
    [4.0, -5.0]
    """
    _, gen = make_rng(rng)
    lo, hi = TABLE10_BOUNDS[:, 0], TABLE10_BOUNDS[:, 1]
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * fraction
    x = mid + half * gen.uniform(-1, 1, 15)
    x[13:15] = optical_centre
    if k1 is not None:
        x[9] = k1
    return x


def reference_grid(rows: int, cols: int, pitch: float, size=(1920, 1080)) -> np.ndarray:
    """Ideal chart positions, row-major, centred on the image centre.

    Parameters
    ----------
    rows, cols : int
        Chart size in dots.
    pitch : float
        Spacing of the dots, pixels.
    size : (int, int)
        Image width and height.

    Returns
    -------
    ndarray, shape (rows * cols, 2)
        Positions ``(x, y)`` in pixels.

    Examples
    --------
    >>> reference_grid(2, 3, 10.0, (101, 51)).tolist()[:3]
    [[40.0, 20.0], [50.0, 20.0], [60.0, 20.0]]
    """
    z = image_centre(size)
    jj, ii = np.meshgrid(np.arange(cols) - (cols - 1) / 2, np.arange(rows) - (rows - 1) / 2)
    return np.column_stack([z[0] + pitch * jj.ravel(), z[1] + pitch * ii.ravel()])


def synthetic_grid(rows: int = 19, cols: int = 19, pitch: float = 50.0, size=(1920, 1080), *,
                   params: np.ndarray | None = None, noise_px: float = 0.05,
                   seed=None, **param_kw) -> SyntheticGrid:
    """A distorted dot chart with detection noise.

    Parameters
    ----------
    rows, cols : int
    pitch : float
        Dot spacing on the chart, pixels of the corrected image.
    size : (int, int)
    params : ndarray, optional
        The true model (default :func:`random_params` with ``param_kw``).
    noise_px : float
        Standard deviation of the Gaussian detection noise per coordinate.
    seed : int or Generator

    Returns
    -------
    SyntheticGrid

    Examples
    --------
    >>> g = synthetic_grid(5, 5, 100.0, seed=1, noise_px=0.0)
    >>> from microcal.distortion.model import apply_model
    >>> bool(np.allclose(apply_model(g.params, g.detected, g.size), g.reference))
    True
    """
    _, gen = make_rng(seed)
    size = (int(size[0]), int(size[1]))
    x = random_params(gen, **param_kw) if params is None else np.asarray(params, dtype=float)
    ref = reference_grid(rows, cols, pitch, size)
    exact = invert_model(x, ref, size)
    detected = exact + noise_px * gen.standard_normal(exact.shape)
    return SyntheticGrid(detected=detected, exact=exact, reference=ref, params=x, size=size,
                         rows=rows, cols=cols, pitch=float(pitch))


def render_grid_image(grid: SyntheticGrid, *, dot_radius: float | None = None, dark: bool = True,
                      noise: float = 2.0, supersample: int = 4, seed=None) -> np.ndarray:
    """Render the chart as the distorted camera sees it (8-bit grey, ``(H, W)``).

    Each pixel is mapped through the true model onto the chart and tested against the dots
    there (``supersample`` squared sub-pixel samples per pixel), so the dots take the shape
    the lens and perspective give them.

    Parameters
    ----------
    grid : SyntheticGrid
    dot_radius : float, optional
        On the chart, pixels (default a quarter of the pitch).
    dark : bool
        Dark dots on a light ground (True) or light on dark.
    noise : float
        Gaussian pixel noise, grey levels.
    supersample : int
    seed : int or Generator

    Returns
    -------
    ndarray of uint8, shape (H, W)

    Examples
    --------
    >>> g = synthetic_grid(3, 3, 100.0, size=(400, 300), seed=0)
    >>> im = render_grid_image(g, seed=0)
    >>> im.shape, im.dtype.name, int(im[150, 200]) < 100
    ((300, 400), 'uint8', True)
    """
    _, gen = make_rng(seed)
    W, H = grid.size
    radius = grid.pitch / 4 if dot_radius is None else float(dot_radius)
    half = int(np.ceil(radius * 1.4 + 3))
    coverage = np.zeros((H, W))
    offs = (np.arange(supersample) + 0.5) / supersample - 0.5
    py, px = np.mgrid[-half:half + 1, -half:half + 1]
    sy, sx = np.meshgrid(offs, offs, indexing="ij")
    centres = np.rint(grid.exact).astype(int)
    for (cx, cy), ref in zip(centres, grid.reference):
        X = (cx + px)[..., None, None] + sx
        Y = (cy + py)[..., None, None] + sy
        q = apply_model(grid.params, np.column_stack([X.ravel(), Y.ravel()]), grid.size)
        inside = (np.hypot(q[:, 0] - ref[0], q[:, 1] - ref[1]) <= radius).reshape(X.shape)
        cov = inside.mean(axis=(2, 3))
        ys, xs = cy + py, cx + px
        ok = (ys >= 0) & (ys < H) & (xs >= 0) & (xs < W)
        np.maximum.at(coverage, (ys[ok], xs[ok]), cov[ok])
    ground, ink = (220.0, 30.0) if dark else (30.0, 220.0)
    image = ground + (ink - ground) * coverage + noise * gen.standard_normal((H, W))
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def synthetic_ruler(params: np.ndarray, size=(1920, 1080), n: int = 12, length_px: float = 500.0,
                    seed=None) -> dict[str, np.ndarray]:
    """Ruler segments of known true length seen through the distortion (Table 13's set-up).

    Segments of ``length_px`` (pixels of the corrected image) at random positions and
    angles, their end points mapped into the distorted image.

    Parameters
    ----------
    params : ndarray, shape (15,)
        The true distortion model (:data:`microcal.distortion.model.PARAM_NAMES` order).
    size : (int, int)
        Image width and height.
    n : int
        Number of segments.
    length_px : float
        True length of every segment, pixels.
    seed : int or Generator, optional
        Positions and angles.

    Returns
    -------
    dict
        ``"distorted"``: ``(n, 4)`` rows ``x1, y1, x2, y2`` in the distorted image;
        ``"true"``: ``(n, 4)`` in the corrected image; ``"length"``: ``(n,)`` true lengths.

    Examples
    --------
    >>> r = synthetic_ruler(random_params(0), n=3, seed=1)
    >>> r["distorted"].shape, bool(np.allclose(r["length"], 500.0))
    ((3, 4), True)
    """
    _, gen = make_rng(seed)
    W, H = size
    ang = gen.uniform(0, np.pi, n)
    dx, dy = np.cos(ang) * length_px / 2, np.sin(ang) * length_px / 2
    cx = gen.uniform(abs(dx).max() + 0.1 * W, W - abs(dx).max() - 0.1 * W, n) if W > 2 * abs(dx).max() + 0.2 * W \
        else np.full(n, W / 2)
    cy = gen.uniform(abs(dy).max() + 0.1 * H, H - abs(dy).max() - 0.1 * H, n) if H > 2 * abs(dy).max() + 0.2 * H \
        else np.full(n, H / 2)
    true = np.column_stack([cx - dx, cy - dy, cx + dx, cy + dy])
    p1 = invert_model(params, true[:, :2], size)
    p2 = invert_model(params, true[:, 2:], size)
    return {"distorted": np.column_stack([p1, p2]), "true": true,
            "length": np.hypot(true[:, 2] - true[:, 0], true[:, 3] - true[:, 1])}

