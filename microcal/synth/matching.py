"""Template-matching and stitching cases with known truth, cut from real photographs.

scikit-image ships several photographs (``rocket``, ``coffee``, ``astronaut``,
``chelsea``, ``immunohistochemistry``, ...); a case cuts an image and a template (or
overlapping tiles) out of one at known offsets and adds noise to the template.

Examples
--------
>>> case = template_case("rocket", seed=0)
>>> case.image.shape, case.template.shape, (case.x, case.y)
((360, 640, 3), (180, 105, 3), (258, 112))
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from swarmfit.errors import UserInputError
from swarmfit.rng import make_rng

from ..images import as_float_image

__all__ = ["PHOTOS", "GREY_PHOTOS", "photo", "grey_photo", "TemplateCase", "template_case", "tiles_case",
           "SubpixelCase", "subpixel_case", "grid_case", "TABLE4_TRUTH"]

#: photographs bundled with scikit-image (no download) that the cases use
PHOTOS = ("rocket", "coffee", "astronaut", "chelsea", "immunohistochemistry")
#: grey photographs (and textures) bundled with scikit-image for the sub-pixel cases
GREY_PHOTOS = ("camera", "moon", "coins", "brick", "grass", "gravel")
#: the ground truth of the paper's Table 4 (experiment 1): a 105 x 180 template in 640 x 360
TABLE4_TRUTH = (258, 112)


def photo(name: str) -> np.ndarray:
    """A scikit-image photograph as float32 RGB in ``[0, 1]``.

    Parameters
    ----------
    name : str
        One of :data:`PHOTOS`.

    Returns
    -------
    ndarray of float32, shape (H, W, 3)
    """
    if name not in PHOTOS:
        raise UserInputError(f"unknown photograph {name!r}; expected one of {', '.join(PHOTOS)}")
    from skimage import data  # heavy; only synthetic cases need the photographs

    return as_float_image(getattr(data, name)(), name)


def grey_photo(name: str) -> np.ndarray:
    """A scikit-image photograph (:data:`PHOTOS` or :data:`GREY_PHOTOS`), or an image file, as
    float64 grey in [0, 1].

    Parameters
    ----------
    name : str
        A photograph's name or an image file's path (e.g. opencv-doc's ``baboon.jpg``).

    Returns
    -------
    ndarray of float64, shape (H, W)
    """
    if name in PHOTOS:
        return photo(name).astype(np.float64) @ np.array([0.2125, 0.7154, 0.0721])
    if name not in GREY_PHOTOS and os.path.isfile(name):
        from ..images import read_image

        image = read_image(name).astype(np.float64)
        return image @ np.array([0.2125, 0.7154, 0.0721]) if image.ndim == 3 else image
    if name not in GREY_PHOTOS:
        raise UserInputError(f"unknown photograph {name!r}; expected one of {', '.join(PHOTOS + GREY_PHOTOS)}")
    from skimage import data  # heavy; only synthetic cases need the photographs

    return as_float_image(getattr(data, name)(), name).astype(np.float64)


@dataclass
class SubpixelCase:
    """An image and a noisy template whose top-left lies at a known sub-pixel position.

    Attributes
    ----------
    image, template : ndarray of float64, shape (H, W, 1) and (h, w, 1)
        Grey channel stacks.
    x, y : float
        The template's true top-left in ``image``.
    """

    image: np.ndarray
    template: np.ndarray
    x: float
    y: float


_SPECTRA: dict[tuple[str, float], np.ndarray] = {}


def _spectrum(name: str, smooth: float) -> np.ndarray:
    key = (name, float(smooth))
    if key not in _SPECTRA:
        grey = grey_photo(name)
        if smooth > 0:
            from scipy.ndimage import gaussian_filter

            grey = gaussian_filter(grey, smooth)
        # mirrored to twice its size: the periodic scene the FFT assumes has no jump at the
        # photograph's borders, so the shift rings there far less
        _SPECTRA[key] = np.fft.fft2(np.pad(grey, [(0, grey.shape[0]), (0, grey.shape[1])], mode="symmetric"))
    return _SPECTRA[key]


def subpixel_case(name: str = "camera", shift: tuple[float, float] = (0.25, 0.5), *,
                  size: tuple[int, int] = (160, 140), template_size: tuple[int, int] = (64, 48),
                  noise: float = 0.01, smooth: float = 0.0, min_detail: float = 0.05,
                  seed: int | np.random.Generator | None = None) -> SubpixelCase:
    """A grey photograph crop and a template cut from the photograph shifted by ``shift`` (x, y) px.

    The shifted photograph is made by a Fourier shift (the band-limited translation, exact for
    the sampled scene) of the photograph mirrored to twice its size (no jump where the FFT wraps
    around; every crop at least 40 px from the photograph's borders), so the template's top-left
    in the image is an integer minus ``shift``.

    Parameters
    ----------
    name : str
        :data:`GREY_PHOTOS` or :data:`PHOTOS` (as grey).
    shift : (float, float)
        The sub-pixel translation (dx, dy) of the photograph the template is cut from.
    size, template_size : (int, int)
        Width and height of the image and of the template.
    noise : float
        Standard deviation of Gaussian noise added to the template.
    smooth : float
        Gaussian blur (sigma, px) of the photograph first: 0 keeps its detail.
    min_detail : float
        Least standard deviation of the template's grey levels (crops are drawn again, up to
        100 times, until one has it).
    seed : int or Generator, optional
        Where the crops lie, and the noise.

    Returns
    -------
    SubpixelCase

    Examples
    --------
    >>> case = subpixel_case("camera", (0.25, -0.5), seed=0)
    >>> case.image.shape, case.template.shape, (case.x % 1, case.y % 1)
    ((140, 160, 1), (48, 64, 1), (0.75, 0.5))
    """
    _, rng = make_rng(seed)
    spectrum = _spectrum(name, smooth)
    from scipy.ndimage import fourier_shift

    shifted = np.fft.ifft2(fourier_shift(spectrum, (shift[1], shift[0]))).real
    grey = np.fft.ifft2(spectrum).real
    (width, height), (tw, th) = size, template_size
    H, W = grey.shape[0] // 2, grey.shape[1] // 2
    for _ in range(100):   # a template with detail (a crop of flat sky matches anywhere)
        qx, qy = int(rng.integers(40, W - width - 40)), int(rng.integers(40, H - height - 40))
        px, py = qx + int(rng.integers(4, width - tw - 4)), qy + int(rng.integers(4, height - th - 4))
        if float(shifted[py:py + th, px:px + tw].std()) >= min_detail:
            break
    template = shifted[py:py + th, px:px + tw] + rng.normal(0.0, noise, (th, tw))
    return SubpixelCase(image=grey[qy:qy + height, qx:qx + width, None], template=template[..., None],
                        x=px - shift[0] - qx, y=py - shift[1] - qy)


@dataclass
class TemplateCase:
    """An image, a noisy template cut from it, and where the template's top-left lies.

    Attributes
    ----------
    image : ndarray, shape (H, W, 3)
        The image searched.
    template : ndarray
        The noisy template.
    x, y : int
        The template's true top-left corner in ``image``.
    """

    image: np.ndarray
    template: np.ndarray
    x: int
    y: int


def template_case(name: str = "rocket", *, size: tuple[int, int] = (640, 360),
                  template_size: tuple[int, int] = (105, 180), position: tuple[int, int] | None = TABLE4_TRUTH,
                  noise: float = 0.02, seed: int | np.random.Generator | None = None) -> TemplateCase:
    """Cut a ``size`` (width, height) image from a photograph and a noisy template from it.

    Parameters
    ----------
    name : str
        Photograph (:data:`PHOTOS`); it is cropped from its top-left corner.
    size, template_size : (int, int)
        Width and height of the image and the template (defaults: the paper's section 4.2).
    position : (int, int) or None
        The template's top-left in the image (default: Table 4's truth); None draws one.
    noise : float
        Standard deviation of Gaussian noise added to the template (clipped to [0, 1]).
    seed : int or Generator, optional

    Returns
    -------
    TemplateCase
    """
    _, rng = make_rng(seed)
    full = photo(name)
    width, height = min(size[0], full.shape[1]), min(size[1], full.shape[0])
    image = full[:height, :width]
    tw, th = template_size
    if position is None:
        position = (int(rng.integers(0, width - tw + 1)), int(rng.integers(0, height - th + 1)))
    x, y = position
    template = image[y:y + th, x:x + tw]
    template = np.clip(template + rng.normal(0.0, noise, template.shape), 0, 1).astype(np.float32)
    return TemplateCase(image=image.copy(), template=template, x=int(x), y=int(y))


def tiles_case(name: str = "coffee", *, n: int = 3, overlap: float = 0.35,
               seed: int | np.random.Generator | None = None) -> tuple[list[np.ndarray], list[tuple[int, int]]]:
    """Overlapping tiles of a photograph in a row, with small vertical jitter.

    Parameters
    ----------
    name : str
        Photograph (:data:`PHOTOS`).
    n : int
        Number of tiles (2 or more).
    overlap : float
        Fraction of a tile's width shared with its neighbour.
    seed : int or Generator, optional

    Returns
    -------
    tiles : list of ndarray
    offsets : list of (x, y)
        Each tile's top-left corner in the mosaic of all tiles (minimum 0 on each axis).

    Examples
    --------
    >>> tiles, offsets = tiles_case("coffee", n=2, seed=1)
    >>> len(tiles), offsets[0][0]
    (2, 0)
    """
    _, rng = make_rng(seed)
    full = photo(name)
    height, width = full.shape[:2]
    tile_h = int(height * 0.85)
    tile_w = int(width / (n - (n - 1) * overlap))
    step = int(tile_w * (1 - overlap))
    offsets = [(k * step, int(rng.integers(0, height - tile_h + 1))) for k in range(n)]
    offsets = [(min(x, width - tile_w), y) for x, y in offsets]
    tiles = [full[y:y + tile_h, x:x + tile_w].copy() for x, y in offsets]
    ymin = min(y for _, y in offsets)
    return tiles, [(x, y - ymin) for x, y in offsets]


def grid_case(name: str = "camera", *, rows: int = 3, cols: int = 3, overlap: float = 0.15,
              tile_size: tuple[int, int] = (150, 130), jitter: float = 3.0, noise: float = 0.01,
              seed: int | np.random.Generator | None = None) -> tuple[list[np.ndarray], np.ndarray]:
    """A ``rows x cols`` grid of grey tiles cut from a photograph at known sub-pixel positions.

    Tile ``(r, c)`` (row-major) lies at ``(c, r) * (1 - overlap) * tile side`` plus a uniform
    jitter of up to ``jitter`` px on each axis (fractional); its pixels are the photograph's
    Fourier-shifted (:func:`subpixel_case`'s mirrored spectrum) by the fraction, cut at the
    integer part, plus Gaussian noise.

    Parameters
    ----------
    name : str
        :data:`GREY_PHOTOS`, :data:`PHOTOS` (as grey) or an image file.
    rows, cols : int
    overlap : float
        Fraction of a tile's side shared with its neighbour (before the jitter).
    tile_size : (int, int)
        Width and height of every tile.
    jitter : float
        Largest displacement (px) of a tile from its grid place, each axis.
    noise : float
        Standard deviation of the noise added to every tile.
    seed : int or Generator, optional

    Returns
    -------
    tiles : list of ndarray of float32, shape (h, w)
        Row-major.
    positions : ndarray, shape (rows * cols, 2)
        Each tile's true top-left ``(x, y)`` in the photograph.

    Examples
    --------
    >>> tiles, truth = grid_case("camera", seed=0)
    >>> len(tiles), tiles[0].shape, truth.shape
    (9, (130, 150), (9, 2))
    """
    _, rng = make_rng(seed)
    spectrum = _spectrum(name, 0.0)
    from scipy.ndimage import fourier_shift

    tw, th = tile_size
    H, W = spectrum.shape[0] // 2, spectrum.shape[1] // 2
    step_x, step_y = tw * (1 - overlap), th * (1 - overlap)
    span_x, span_y = step_x * (cols - 1) + tw, step_y * (rows - 1) + th
    if span_x + 2 * jitter + 8 > W or span_y + 2 * jitter + 8 > H:
        raise UserInputError(f"{name}: a {rows}x{cols} grid of {tw}x{th} tiles does not fit in {W}x{H}")
    x0 = float(rng.uniform(jitter + 4, W - span_x - jitter - 4))
    y0 = float(rng.uniform(jitter + 4, H - span_y - jitter - 4))
    tiles, positions = [], []
    for r in range(rows):
        for c in range(cols):
            px = x0 + c * step_x + float(rng.uniform(-jitter, jitter))
            py = y0 + r * step_y + float(rng.uniform(-jitter, jitter))
            ix, iy = int(np.floor(px)), int(np.floor(py))
            # shifted(q) = photo(q + f): the tile's pixel p is the photograph at p + (px, py)
            shifted = np.fft.ifft2(fourier_shift(spectrum, (-(py - iy), -(px - ix)))).real
            tile = shifted[iy:iy + th, ix:ix + tw] + rng.normal(0.0, noise, (th, tw))
            tiles.append(np.clip(tile, 0, 1).astype(np.float32))
            positions.append((px, py))
    return tiles, np.array(positions)
