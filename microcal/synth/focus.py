"""Synthetic focus stacks and height-from-focus calibration tables with known truth.

Calibration tables follow the microscope paper's generator (Ryan et al. 2022, section
3.1.1): a second-order ground truth ``a0 = 3.4, a1 = 0.022, a2 = 0.00003`` with uniform
noise of +-2 steps. The paper does not give the height unit of those coefficients; with
height in units of the 10 um linear encoder they map the 0-25 mm range onto 3.4-246
focus steps, i.e. ``steps = 3.4 + 2.2 h + 0.3 h^2`` with ``h`` in mm (:data:`PAPER_TRUTH`).

Examples
--------
>>> cal = calibration_table(260, seed=0, n_outliers=5)
>>> len(cal.table), len(cal.outlier_rows), list(cal.table.columns)
(260, 5, ['height_mm', 'focus_steps'])
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import ndimage

from swarmfit.rng import make_rng

__all__ = ["PAPER_TRUTH", "SyntheticCalibration", "calibration_table", "true_steps",
           "natural_image", "render_stack", "render_depth_stack"]

#: the paper's second-order ground truth, coefficients lowest order first, height in mm
PAPER_TRUTH = (3.4, 2.2, 0.3)


def true_steps(height_mm: np.ndarray, coefficients=PAPER_TRUTH) -> np.ndarray:
    """The true focus position (steps) at ``height_mm``.

    Parameters
    ----------
    height_mm : array_like
        Heights in mm.
    coefficients : array_like
        Raw polynomial coefficients, constant term first (default: the paper's calibration).

    Returns
    -------
    ndarray
        Focus positions in motor steps, same shape as ``height_mm``.

    Examples
    --------
    >>> true_steps(np.array([0.0, 25.0])).round(2).tolist()
    [3.4, 245.9]
    """
    return np.polynomial.polynomial.polyval(np.asarray(height_mm, float), np.asarray(coefficients, float))


@dataclass
class SyntheticCalibration:
    """A calibration table and its truth.

    Attributes
    ----------
    table : DataFrame
        Columns ``height_mm, focus_steps``.
    coefficients : tuple of float
        The true curve, lowest order first.
    outlier_rows : ndarray of int
        1-based data rows that are gross outliers.
    """

    table: pd.DataFrame
    coefficients: tuple
    outlier_rows: np.ndarray


def calibration_table(n: int = 260, *, seed=None, noise: float = 2.0, n_outliers: int = 0,
                      outlier_size: tuple[float, float] = (15.0, 60.0),
                      height_range: tuple[float, float] = (0.0, 25.0),
                      coefficients=PAPER_TRUTH, noise_kind: str = "uniform") -> SyntheticCalibration:
    """A noisy calibration table, with optional gross outliers.

    Parameters
    ----------
    n : int
        Points (the paper's ``S_Z``; it settles on 260).
    seed : int or Generator, optional
    noise : float
        Half-width of the uniform noise (steps), or the standard deviation with
        ``noise_kind="gaussian"``.
    n_outliers : int
        Gross outliers: focus steps off by ``outlier_size`` steps (random sign).
    outlier_size : (float, float)
        Range of the outliers' offsets.
    height_range : (float, float)
        Heights drawn uniformly in this range (mm), sorted.
    coefficients : sequence of float
        The true curve.
    noise_kind : {"uniform", "gaussian"}

    Returns
    -------
    SyntheticCalibration
    """
    _, rng = make_rng(seed)
    h = np.sort(rng.uniform(*height_range, size=n))
    steps = true_steps(h, coefficients)
    if noise_kind == "uniform":
        steps = steps + rng.uniform(-noise, noise, size=n)
    else:
        steps = steps + noise * rng.standard_normal(n)
    rows = np.sort(rng.choice(n, size=n_outliers, replace=False)) if n_outliers else np.zeros(0, int)
    steps[rows] += rng.choice([-1.0, 1.0], size=rows.size) * rng.uniform(*outlier_size, size=rows.size)
    table = pd.DataFrame({"height_mm": np.round(h, 5), "focus_steps": np.round(steps, 4)})
    return SyntheticCalibration(table=table, coefficients=tuple(coefficients), outlier_rows=rows + 1)


def natural_image(size: int = 128) -> np.ndarray:
    """A natural grey test image in [0, 1] (scikit-image's bundled ``camera``, resized).

    Parameters
    ----------
    size : int
        Side of the square image, pixels.

    Returns
    -------
    ndarray, shape (size, size)

    Examples
    --------
    >>> natural_image(64).shape
    (64, 64)
    """
    from skimage import data, transform  # heavy; only for rendering

    img = data.camera().astype(float) / 255.0
    return transform.resize(img, (size, size), anti_aliasing=True)


def render_stack(n: int = 15, focus: float = 7.3, *, seed=None, size: int = 128,
                 blur_per_step: float = 0.6, min_blur: float = 0.5, noise: float = 0.01,
                 image: np.ndarray | None = None, bit_depth: int = 8) -> list[np.ndarray]:
    """A focus stack: a natural image blurred away from a known focus position, with noise.

    Image ``i`` is blurred by a Gaussian of standard deviation
    ``sqrt(min_blur^2 + (blur_per_step * (i - focus))^2)`` (defocus growing linearly
    with the distance from focus), plus Gaussian noise, quantised to ``bit_depth``.

    Parameters
    ----------
    n : int
        Images in the stack.
    focus : float
        True focus position in index units (sub-step).
    seed : int or Generator, optional
    size : int
        Image side (pixels) when ``image`` is not given.
    blur_per_step, min_blur, noise : float
        Defocus per step (pixels), the in-focus blur, and the noise standard deviation
        (fraction of full scale).
    image : ndarray, optional
        The scene (grey floats in [0, 1]).
    bit_depth : {8, 16}

    Returns
    -------
    list of ndarray
        ``uint8`` or ``uint16`` images.

    Examples
    --------
    >>> stack = render_stack(5, 2.0, seed=0, size=32)
    >>> len(stack), stack[0].dtype.name
    (5, 'uint8')
    """
    _, rng = make_rng(seed)
    scene = natural_image(size) if image is None else np.asarray(image, float)
    top = 255 if bit_depth == 8 else 65535
    dtype = np.uint8 if bit_depth == 8 else np.uint16
    out = []
    for i in range(n):
        sigma = np.hypot(min_blur, blur_per_step * (i - focus))
        img = ndimage.gaussian_filter(scene, sigma, mode="reflect")
        img = img + noise * rng.standard_normal(img.shape)
        out.append(np.clip(np.round(img * top), 0, top).astype(dtype))
    return out


def render_depth_stack(scene: np.ndarray, depth: np.ndarray, n: int, *, seed=None, blur_per_step: float = 0.6,
                       min_blur: float = 0.5, noise: float = 0.01, bit_depth: int = 8) -> list[np.ndarray]:
    """A focus stack of a scene whose height varies: pixel ``(y, x)`` is in focus at stack index ``depth[y, x]``.

    Frame ``i`` blurs every pixel by a Gaussian of standard deviation
    ``sqrt(min_blur^2 + (blur_per_step * (i - depth))^2)`` (as :func:`render_stack`, per pixel): the
    scene is blurred at each distinct standard deviation of the frame (at most 48; a smooth depth map
    is blended linearly between 48 levels) and every pixel takes its own, then noise and quantisation.

    Parameters
    ----------
    scene : ndarray, shape (h, w) or (h, w, 3)
        The scene, floats in [0, 1] (grey or colour).
    depth : ndarray, shape (h, w)
        True in-focus stack index of every pixel (sub-step).
    n : int
        Frames in the stack.
    seed : int or Generator, optional
    blur_per_step, min_blur, noise : float
        As :func:`render_stack`.
    bit_depth : {8, 16}

    Returns
    -------
    list of ndarray
        ``uint8`` or ``uint16`` frames, the scene's shape.

    Examples
    --------
    >>> depth = np.full((16, 16), 2.0); depth[:, 8:] = 5.0
    >>> stack = render_depth_stack(natural_image(16), depth, 7, seed=0)
    >>> len(stack), stack[0].shape
    (7, (16, 16))
    """
    _, rng = make_rng(seed)
    scene = np.asarray(scene, float)
    depth = np.asarray(depth, float)
    if depth.shape != scene.shape[:2]:
        raise ValueError(f"depth: shape {depth.shape} is not the scene's {scene.shape[:2]}")
    top = 255 if bit_depth == 8 else 65535
    dtype = np.uint8 if bit_depth == 8 else np.uint16
    out = []
    for i in range(n):
        img = _blur_per_pixel(scene, np.hypot(min_blur, blur_per_step * (i - depth)))
        img = img + noise * rng.standard_normal(img.shape)
        out.append(np.clip(np.round(img * top), 0, top).astype(dtype))
    return out


def _blur_per_pixel(scene: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Each pixel of ``scene`` blurred by its own Gaussian ``sigma`` (exact for up to 48 distinct values)."""
    def blurred(s):
        return ndimage.gaussian_filter(scene, (s, s, 0) if scene.ndim == 3 else s, mode="reflect")

    levels = np.unique(sigma)
    out = np.empty_like(scene)
    if levels.size <= 48:
        for s in levels:
            out[sigma == s] = blurred(s)[sigma == s]
        return out
    grid = np.linspace(sigma.min(), sigma.max(), 48)
    pos = np.interp(sigma, grid, np.arange(grid.size))
    lo = np.minimum(np.floor(pos).astype(int), grid.size - 2)
    w = (pos - lo)[..., None] if scene.ndim == 3 else pos - lo
    below = blurred(grid[0])
    for j in range(grid.size - 1):
        above = blurred(grid[j + 1])
        here = lo == j
        out[here] = ((1 - w) * below + w * above)[here]
        below = above
    return out
