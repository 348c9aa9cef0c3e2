"""Focus measures on images and the in-focus peak of a focus stack.

The microscope paper (Ryan et al. 2022, *Appl. Sci.* 12:7827, section 3) finds the best
focus position with the camera's "peak focus energy with the Laplacian operator"; this
module gives that measure (the variance of the Laplacian, the default) and five common
alternatives (Pertuz, Puig & Garcia 2013, *Pattern Recognit.* 46:1415-1432, use the same
names), on a whole image or a region, and finds the peak of a stack of images taken at
successive focus positions with sub-step interpolation.

Measures (grey images as floats in [0, 1]; colour images are converted to luminance):

``"laplacian"``   variance of the Laplacian (the paper's camera; :func:`focus_measure`'s default)
``"tenengrad"``   mean squared Sobel gradient magnitude (:func:`focus_stack`'s default: the most accurate
                  peak on real texture, ``benchmarks/bench_focus_map.py``)
``"normvar"``     variance divided by the mean (normalised variance)
``"sml"``         sum-modified Laplacian ``|d2I/dx2| + |d2I/dy2|`` (mean over the image)
``"brenner"``     mean squared difference of pixels two apart (horizontal)
``"gradient"``    energy of the image gradient (mean squared first differences)

Examples
--------
>>> import numpy as np
>>> from scipy import ndimage
>>> rng = np.random.default_rng(0)
>>> sharp = rng.random((64, 64))
>>> blurred = ndimage.gaussian_filter(sharp, 2.0)
>>> all(focus_measure(sharp, m) > focus_measure(blurred, m) for m in MEASURES)
True
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy import ndimage

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.inputs import check_distinct_files

from ..choices import FOCUS_MEASURES, STACK_DEFAULT_MEASURE
from ..images import read_raw

__all__ = ["MEASURES", "IMAGE_SUFFIXES", "focus_measure", "read_stack", "to_grey",
           "parse_roi", "stack_scores", "peak_position", "check_focus_variation", "FocusStack", "focus_stack"]

MEASURES = FOCUS_MEASURES
IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg")
_SECOND_DIFF = np.array([1.0, -2.0, 1.0])
#: a focus curve whose spread (largest minus smallest score) is at most this share of its largest
#: score does not vary: identical images, or images that differ by floating-point rounding only
FLAT_RTOL = 1e-6


def to_grey(image: np.ndarray) -> np.ndarray:
    """A grey float image in [0, 1] from a grey or colour 8/16-bit or float image.

    Parameters
    ----------
    image : ndarray, shape (h, w) or (h, w, 3|4)
        Integer images are scaled by their dtype's maximum; colour is converted to
        luminance (scikit-image's ``rgb2gray``), alpha dropped.

    Returns
    -------
    ndarray, shape (h, w), float

    Examples
    --------
    >>> to_grey(np.full((2, 2), 255, dtype=np.uint8)).tolist()
    [[1.0, 1.0], [1.0, 1.0]]
    """
    from skimage.color import rgb2gray  # heavy import, only for colour images

    img = np.asarray(image)
    if np.issubdtype(img.dtype, np.integer):
        img = img.astype(float) / float(np.iinfo(img.dtype).max)
    else:
        img = img.astype(float)
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = rgb2gray(img[..., :3])
    if img.ndim != 2:
        raise UserInputError(f"image: expected a grey or RGB image, got shape {img.shape}")
    return img


def parse_roi(text: str | None) -> tuple[int, int, int, int] | None:
    """``"X0,Y0,X1,Y1"`` as a tuple of ints (pixels, end exclusive), or None.

    Parameters
    ----------
    text : str or None
        The option's value.

    Returns
    -------
    (int, int, int, int) or None
        ``(x0, y0, x1, y1)``; None when ``text`` is None.

    Raises
    ------
    UserInputError
        Not four integers, or an empty or negative rectangle.

    Examples
    --------
    >>> parse_roi("10,20,110,220")
    (10, 20, 110, 220)
    """
    if text is None:
        return None
    try:
        values = tuple(int(v) for v in str(text).split(","))
    except ValueError:
        raise UserInputError(f"roi: expected X0,Y0,X1,Y1 integers, got {text!r}", parameter="roi") from None
    if len(values) != 4:
        raise UserInputError(f"roi: expected four numbers X0,Y0,X1,Y1, got {text!r}", parameter="roi")
    x0, y0, x1, y1 = values
    if x0 < 0 or y0 < 0 or x1 <= x0 or y1 <= y0:
        raise UserInputError(f"roi: {text!r} is not a region (need 0 <= X0 < X1, 0 <= Y0 < Y1)", parameter="roi")
    return values


def _crop(img: np.ndarray, roi, where: str) -> np.ndarray:
    if roi is None:
        return img
    x0, y0, x1, y1 = roi
    h, w = img.shape[:2]
    if x1 > w or y1 > h:
        raise UserInputError(f"{where}: region {x0},{y0},{x1},{y1} exceeds the image ({w}x{h})")
    out = img[y0:y1, x0:x1]
    if min(out.shape[:2]) < 3:
        raise UserInputError(f"{where}: region {x0},{y0},{x1},{y1} is smaller than 3x3 pixels")
    return out


def focus_measure(image: np.ndarray, measure: str = "laplacian",
                  roi: tuple[int, int, int, int] | None = None) -> float:
    """The sharpness of ``image`` by ``measure`` (larger is sharper).

    Parameters
    ----------
    image : ndarray
        Grey or colour image, integer or float.
    measure : str
        One of :data:`MEASURES`.
    roi : (x0, y0, x1, y1), optional
        Region in pixels (end exclusive); default the whole image.

    Returns
    -------
    float

    Examples
    --------
    >>> img = np.zeros((8, 8)); img[:, 4:] = 1.0
    >>> round(focus_measure(img, "brenner"), 4)   # 2 of the 6 pixel pairs two apart differ by 1
    0.3333
    """
    if measure not in MEASURES:
        raise UserInputError(f"measure: unknown {measure!r}; expected one of {', '.join(MEASURES)}",
                             parameter="measure")
    img = _crop(to_grey(image), roi, "image")
    return float(_MEASURE_FUNCS[measure](img))


def _laplacian(img):
    return ndimage.laplace(img, mode="reflect").var()


def _tenengrad(img):
    gx = ndimage.sobel(img, axis=1, mode="reflect")
    gy = ndimage.sobel(img, axis=0, mode="reflect")
    return np.mean(gx * gx + gy * gy)


def _normvar(img):
    mean = img.mean()
    return img.var() / mean if mean > 0 else 0.0


def _sml(img):
    dxx = ndimage.correlate1d(img, _SECOND_DIFF, axis=1, mode="reflect")
    dyy = ndimage.correlate1d(img, _SECOND_DIFF, axis=0, mode="reflect")
    return np.mean(np.abs(dxx) + np.abs(dyy))


def _brenner(img):
    d = img[:, 2:] - img[:, :-2]
    return np.mean(d * d)


def _gradient(img):
    gx = np.diff(img, axis=1)[:-1, :]
    gy = np.diff(img, axis=0)[:, :-1]
    return np.mean(gx * gx + gy * gy)


_MEASURE_FUNCS = {"laplacian": _laplacian, "tenengrad": _tenengrad, "normvar": _normvar,
                  "sml": _sml, "brenner": _brenner, "gradient": _gradient}


def read_stack(source: str | os.PathLike) -> tuple[list[str], list[np.ndarray]]:
    """The images of a focus stack: a folder of images in name order, or a multi-page TIFF.

    Parameters
    ----------
    source : path
        A folder (files with :data:`IMAGE_SUFFIXES`, sorted by name) or a TIFF file whose
        pages are the stack.

    Returns
    -------
    names : list of str
        File names (folder) or ``"FILE[page]"`` labels (TIFF).
    images : list of ndarray
        All of the same shape.

    Raises
    ------
    UserInputError
        An empty stack, an unreadable image, images of different sizes.
    """
    source = Path(source)
    if source.is_dir():
        files = sorted(p for p in source.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise UserInputError(f"{source}: empty focus stack (no {'/'.join(IMAGE_SUFFIXES)} images)")
        check_distinct_files(files, "images of the focus stack")   # two links to one image
        names, images = [p.name for p in files], [read_raw(p) for p in files]
    elif source.is_file():
        names, images = _read_tiff_pages(source)
    else:
        raise InputFileNotFound(f"{source}: no such focus stack (folder or multi-page TIFF)")
    _check_same_size(source, names, images)
    return names, images


def _read_tiff_pages(path: Path) -> tuple[list[str], list[np.ndarray]]:
    import tifffile  # heavy; only for multi-page stacks

    if path.suffix.lower() not in (".tif", ".tiff"):
        raise UserInputError(f"{path}: a focus stack is a folder of images or a multi-page TIFF")
    log = logging.getLogger("tifffile")   # it logs a damaged page table on stderr: our one line says it
    was_disabled, log.disabled = log.disabled, True
    try:
        with tifffile.TiffFile(path) as tif:
            pages = [np.asarray(page.asarray()) for page in tif.pages]
    except Exception as exc:
        raise UserInputError(f"{path}: unreadable TIFF ({type(exc).__name__}: {exc})") from None
    finally:
        log.disabled = was_disabled
    if len(pages) == 0:
        raise UserInputError(f"{path}: no readable image page (a damaged or truncated TIFF?)")
    if len(pages) == 1 and pages[0].ndim == 3 and pages[0].shape[-1] not in (3, 4):
        pages = list(pages[0])  # one page holding a (n, h, w) volume
    return [f"{path.name}[{i}]" for i in range(len(pages))], pages


def _check_same_size(source: Path, names: list[str], images: list[np.ndarray]) -> None:
    shape = images[0].shape[:2]
    for name, img in zip(names, images):
        if img.shape[:2] != shape:
            raise UserInputError(f"{source}: images of different sizes in the stack: {names[0]} is "
                                 f"{shape[1]}x{shape[0]}, {name} is {img.shape[1]}x{img.shape[0]}")


def stack_scores(images: Sequence[np.ndarray], measure: str = "laplacian",
                 roi: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """The focus measure of every image of a stack.

    Parameters
    ----------
    images : sequence of ndarray
    measure : str
        One of :data:`MEASURES`.
    roi : (x0, y0, x1, y1), optional

    Returns
    -------
    ndarray, shape (n,)

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> img = rng.random((32, 32))
    >>> s = stack_scores([ndimage.gaussian_filter(img, b) for b in (2, 0.5, 2)])
    >>> int(np.argmax(s))
    1
    """
    return np.array([focus_measure(img, measure, roi) for img in images])


def peak_position(scores: np.ndarray, interpolation: str = "gaussian") -> tuple[int, float]:
    """The index of the sharpest image and the sub-step peak through the top three scores.

    ``"gaussian"`` fits a parabola to the logarithms of the three scores around the
    maximum (a Gaussian through three points, exact for a Gaussian focus curve);
    ``"parabolic"`` fits it to the scores themselves. At either end of the stack the
    peak is the end index (no interpolation beyond the data).

    Parameters
    ----------
    scores : ndarray, shape (n,)
    interpolation : {"gaussian", "parabolic", "none"}

    Returns
    -------
    peak_index : int
        0-based index of the largest score.
    peak : float
        Sub-step peak in the same index units.

    Examples
    --------
    >>> z = np.arange(9.0)
    >>> peak_position(np.exp(-(z - 4.3) ** 2 / 4.0))
    (4, 4.3)
    """
    s = np.asarray(scores, dtype=float)
    if s.size == 0 or not np.all(np.isfinite(s)):
        raise UserInputError("focus scores: empty or not finite")
    i = int(np.argmax(s))
    if interpolation not in ("gaussian", "parabolic", "none"):
        raise UserInputError(f"interpolation: unknown {interpolation!r} (gaussian, parabolic, none)",
                             parameter="interpolation")
    if interpolation == "none" or i == 0 or i == s.size - 1:
        return i, float(i)
    a, b, c = s[i - 1:i + 2]
    if interpolation == "gaussian" and min(a, b, c) > 0:
        a, b, c = np.log([a, b, c])
    denom = a - 2.0 * b + c
    offset = 0.5 * (a - c) / denom if denom < 0 else 0.0
    return i, float(round(i + float(np.clip(offset, -0.5, 0.5)), 12))


def _largest_step(images: Sequence[np.ndarray], roi) -> float:
    """The largest pixel difference of any image from the first, in the images' own units."""
    first = _crop(np.asarray(images[0]), roi, "image").astype(float)
    return max(float(np.max(np.abs(_crop(np.asarray(img), roi, "image").astype(float) - first)))
               for img in images)


def check_focus_variation(images: Sequence[np.ndarray], scores: np.ndarray, where: str,
                          measure: str = "laplacian", roi: tuple[int, int, int, int] | None = None) -> None:
    """Refuse a stack without focus variation, whose peak would be an arbitrary index.

    A stack has no focus variation when it holds fewer than two images, when its images differ
    from the first by at most one grey level (integer images: rounding, not focus), or when its
    focus curve's spread (max - min) is at most :data:`FLAT_RTOL` of its largest score (flat or
    identical images, floating-point rounding).

    Parameters
    ----------
    images : sequence of ndarray
        The stack, as read.
    scores : ndarray, shape (n,)
        Their focus measures (:func:`stack_scores`).
    where : str
        The stack's name, for messages.
    measure : str
        The measure's name, for messages.
    roi : (x0, y0, x1, y1), optional
        The region scored.

    Raises
    ------
    UserInputError
        Naming the stack and what is degenerate.

    Examples
    --------
    >>> flat = [np.full((8, 8), 0.5)] * 3
    >>> check_focus_variation(flat, stack_scores(flat), "stack.tif")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: stack.tif: no focus variation: the 3 images give the same laplacian score (0); ...
    """
    s = np.asarray(scores, dtype=float)
    n = len(images)
    if n < 2:
        raise UserInputError(f"{where}: {n} image; a focus stack needs at least two")
    if np.issubdtype(np.asarray(images[0]).dtype, np.integer) and _largest_step(images, roi) <= 1:
        raise UserInputError(f"{where}: no focus variation: the {n} images differ by at most one grey level; "
                             f"there is no focus peak to find")
    spread, top = float(np.max(s) - np.min(s)), float(np.max(np.abs(s)))
    if spread <= FLAT_RTOL * top:
        same = (f"the same {measure} score ({top:g})" if spread == 0
                else f"{measure} scores within {spread / top:.1e} of each other")
        raise UserInputError(f"{where}: no focus variation: the {n} images give {same}; "
                             f"there is no focus peak to find")


@dataclass
class FocusStack:
    """A scored focus stack.

    Attributes
    ----------
    measure : str
    files : list of str
    scores : ndarray
    peak_index : int
    peak : float
    """

    measure: str
    files: list[str]
    scores: np.ndarray
    peak_index: int
    peak: float

    def to_json(self) -> dict:
        """The ``focus-stack --json`` object.

        Returns
        -------
        dict
            ``measure, files, scores, peak_index, peak``.
        """
        return {"measure": self.measure, "files": list(self.files),
                "scores": [float(v) for v in self.scores], "peak_index": int(self.peak_index),
                "peak": float(self.peak)}


def focus_stack(source: str | os.PathLike, measure: str = STACK_DEFAULT_MEASURE,
                roi: tuple[int, int, int, int] | None = None,
                interpolation: str = "gaussian") -> FocusStack:
    """Score a stack (folder or multi-page TIFF) and find its sub-step focus peak.

    Parameters
    ----------
    source : path
        See :func:`read_stack`.
    measure : str
        One of :data:`MEASURES` (default Tenengrad: the most accurate peak on real texture).
    roi : (x0, y0, x1, y1), optional
    interpolation : {"gaussian", "parabolic", "none"}

    Returns
    -------
    FocusStack
    """
    if measure not in MEASURES:
        raise UserInputError(f"measure: unknown {measure!r}; expected one of {', '.join(MEASURES)}",
                             parameter="measure")
    names, images = read_stack(source)
    if roi is not None:
        _crop(images[0], roi, str(source))
    scores = stack_scores(images, measure, roi)
    check_focus_variation(images, scores, str(source), measure, roi)
    index, peak = peak_position(scores, interpolation)
    return FocusStack(measure=measure, files=names, scores=scores, peak_index=index, peak=peak)
