"""Per-pixel height maps and all-in-focus images from a focus stack, in one streamed pass.

Shape from focus (Nayar & Nakagawa 1994, *IEEE TPAMI* 16:824-831): every pixel's focus measure is
its local sharpness (a per-pixel measure averaged over a ``window`` x ``window`` neighbourhood);
the pixel's height is the stack index where that measure peaks, refined between steps by a
Gaussian through the three scores around the peak (Nayar & Nakagawa's Gaussian interpolation,
the same three-point fit as :func:`microcal.focus.stack.peak_position`). The all-in-focus image
takes each pixel from the frame where it is sharpest. The microscope paper (Ryan et al. 2022,
*Appl. Sci.* 12:7827, section 3) finds one focus peak per position with a Laplacian measure; this
module gives a peak for every pixel at once.

The stack is streamed: frames are read one at a time and only a handful of ``float32`` arrays the
size of one frame are kept (the best score so far, the scores on either side of it, its index,
the running sum for the confidence, and the best frame's pixels), never the whole focus volume.

Per-pixel measures (names as :data:`microcal.choices.FOCUS_MEASURES`, local means over the window):

``"sml"``         modified Laplacian ``|d2I/dx2| + |d2I/dy2|`` (the sum-modified Laplacian)
``"laplacian"``   squared Laplacian (the local energy of the Laplacian)
``"tenengrad"``   squared Sobel gradient magnitude
``"gradient"``    squared first differences
``"brenner"``     squared difference of pixels two apart (horizontal)
``"normvar"``     local variance divided by the local mean

Examples
--------
>>> from microcal.synth.focus import natural_image, render_depth_stack
>>> depth = np.full((64, 64), 3.4)
>>> stack = render_depth_stack(natural_image(64), depth, 8, seed=0)
>>> fm = focus_map(stack)
>>> abs(float(np.median(fm.depth)) - 3.4) < 0.3
True
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np
from scipy import ndimage

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.inputs import check_distinct_files

from ..choices import FOCUS_MEASURES
from ..images import read_raw
from .stack import IMAGE_SUFFIXES, to_grey

__all__ = ["MAP_DEFAULT_MEASURE", "pixel_focus", "iter_stack", "FocusMap", "focus_map", "focus_map_file"]

#: the per-pixel measure :func:`focus_map` uses by default: the most accurate on real texture
#: (``benchmarks/bench_focus_map.py``)
MAP_DEFAULT_MEASURE = "tenengrad"
_SECOND_DIFF = np.array([1.0, -2.0, 1.0], dtype=np.float32)


def _check_measure(measure: str) -> None:
    if measure not in FOCUS_MEASURES:
        raise UserInputError(f"measure: unknown {measure!r}; expected one of {', '.join(FOCUS_MEASURES)}",
                             parameter="measure")


def _check_window(window: int) -> int:
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1 or window % 2 == 0:
        raise UserInputError(f"window: expected an odd positive number of pixels, got {window!r}", parameter="window")
    return int(window)


def pixel_focus(grey: np.ndarray, measure: str = MAP_DEFAULT_MEASURE, window: int = 9) -> np.ndarray:
    """The focus measure of every pixel of a grey image: local sharpness over a window.

    Parameters
    ----------
    grey : ndarray, shape (h, w)
        Grey image, floats in [0, 1].
    measure : str
        One of :data:`microcal.choices.FOCUS_MEASURES`.
    window : int
        Odd side of the square neighbourhood the per-pixel quantity is averaged over (pixels).

    Returns
    -------
    ndarray, shape (h, w), float32

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> sharp = rng.random((32, 32))
    >>> blurred = ndimage.gaussian_filter(sharp, 2.0)
    >>> bool(np.all(pixel_focus(sharp) > pixel_focus(blurred)))
    True
    """
    _check_measure(measure)
    window = _check_window(window)
    img = np.asarray(grey, dtype=np.float32)
    raw = _PIXEL_FUNCS[measure](img, window)
    return raw if measure == "normvar" else ndimage.uniform_filter(raw, window, mode="reflect")


def _sml(img, _window):
    dxx = ndimage.correlate1d(img, _SECOND_DIFF, axis=1, mode="reflect")
    dyy = ndimage.correlate1d(img, _SECOND_DIFF, axis=0, mode="reflect")
    return np.abs(dxx) + np.abs(dyy)


def _laplacian(img, _window):
    lap = ndimage.laplace(img, mode="reflect")
    return lap * lap


def _tenengrad(img, _window):
    gx = ndimage.sobel(img, axis=1, mode="reflect")
    gy = ndimage.sobel(img, axis=0, mode="reflect")
    return gx * gx + gy * gy


def _gradient(img, _window):
    gx = np.diff(img, axis=1, append=img[:, -1:])
    gy = np.diff(img, axis=0, append=img[-1:, :])
    return gx * gx + gy * gy


def _brenner(img, _window):
    d = np.zeros_like(img)
    d[:, 1:-1] = img[:, 2:] - img[:, :-2]
    return d * d


def _normvar(img, window):
    mean = ndimage.uniform_filter(img, window, mode="reflect")
    var = np.maximum(ndimage.uniform_filter(img * img, window, mode="reflect") - mean * mean, 0)
    return np.where(mean > 0, var / np.maximum(mean, 1e-12), 0).astype(np.float32)


_PIXEL_FUNCS = {"sml": _sml, "laplacian": _laplacian, "tenengrad": _tenengrad, "gradient": _gradient,
                "brenner": _brenner, "normvar": _normvar}


def iter_stack(source: str | os.PathLike) -> tuple[list[str], Iterator[np.ndarray]]:
    """The frames of a focus stack, read one at a time (a folder in name order, or a multi-page TIFF).

    Parameters
    ----------
    source : path
        A folder of images (:data:`microcal.focus.stack.IMAGE_SUFFIXES`) or a TIFF whose pages are the stack.

    Returns
    -------
    names : list of str
        File names, or ``"FILE[page]"`` labels.
    frames : iterator of ndarray
        The frames in order; only one is in memory at a time.

    Raises
    ------
    UserInputError
        No images, a file that is neither a folder nor a TIFF.
    InputFileNotFound
        ``source`` does not exist.
    """
    source = Path(source)
    if source.is_dir():
        files = sorted(p for p in source.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise UserInputError(f"{source}: empty focus stack (no {'/'.join(IMAGE_SUFFIXES)} images)")
        check_distinct_files(files, "images of the focus stack")
        return [p.name for p in files], (read_raw(p) for p in files)
    if not source.is_file():
        raise InputFileNotFound(f"{source}: no such focus stack (folder or multi-page TIFF)")
    if source.suffix.lower() not in (".tif", ".tiff"):
        raise UserInputError(f"{source}: a focus stack is a folder of images or a multi-page TIFF")
    return _tiff_frames(source)


def _tiff_frames(path: Path) -> tuple[list[str], Iterator[np.ndarray]]:
    import tifffile  # heavy; only for multi-page stacks

    try:
        with tifffile.TiffFile(path) as tif:
            n = len(tif.pages)
            shape = tif.pages[0].shape if n else ()
    except Exception as exc:
        raise UserInputError(f"{path}: unreadable TIFF ({type(exc).__name__}: {exc})") from None
    if n == 0:
        raise UserInputError(f"{path}: no readable image page (a damaged or truncated TIFF?)")
    if n == 1 and len(shape) == 3 and shape[-1] not in (3, 4):   # one page holding an (n, h, w) volume
        try:
            volume = tifffile.memmap(path, mode="r")   # uncompressed: streamed from disk
        except Exception:
            volume = tifffile.imread(path)
        return [f"{path.name}[{i}]" for i in range(shape[0])], iter(volume)
    return [f"{path.name}[{i}]" for i in range(n)], _tiff_pages(path)


def _tiff_pages(path: Path) -> Iterator[np.ndarray]:
    import tifffile

    with tifffile.TiffFile(path) as tif:
        for i, page in enumerate(tif.pages):
            try:
                yield np.asarray(page.asarray())
            except Exception as exc:
                raise UserInputError(f"{path}: page {i}: unreadable ({type(exc).__name__}: {exc})") from None


class _PeakTracker:
    """The running per-pixel argmax of the focus scores and the scores on either side of it."""

    def __init__(self, shape, colour_shape):
        self.best = np.full(shape, -np.inf, np.float32)
        self.before = np.full(shape, np.nan, np.float32)
        self.after = np.full(shape, np.nan, np.float32)
        self.index = np.zeros(shape, np.int32)
        self.total = np.zeros(shape, np.float64)
        self.previous = np.full(shape, np.nan, np.float32)
        self.sharpest = np.zeros(colour_shape, np.float32)
        self.count = 0

    def add(self, score: np.ndarray, pixels: np.ndarray) -> None:
        k = self.count
        just_after = self.index == k - 1
        self.after[just_after] = score[just_after]
        better = score > self.best
        self.best[better] = score[better]
        self.before[better] = self.previous[better]
        self.after[better] = np.nan
        self.index[better] = k
        self.sharpest[better] = pixels[better]
        self.total += score
        self.previous = score
        self.count = k + 1

    def depth(self) -> np.ndarray:
        """Sub-step peaks: a Gaussian through the three scores about the peak (a parabola in their logarithms)."""
        a, b, c = self.before.astype(np.float64), self.best.astype(np.float64), self.after.astype(np.float64)
        inside = np.isfinite(a) & np.isfinite(c)
        positive = inside & (a > 0) & (b > 0) & (c > 0)
        la, lb, lc = (np.log(np.where(positive, v, 1.0)) for v in (a, b, c))
        a, b, c = np.where(positive, la, a), np.where(positive, lb, b), np.where(positive, lc, c)
        denom = a - 2.0 * b + c
        use = inside & (denom < 0)
        offset = np.where(use, 0.5 * (a - c) / np.where(use, denom, -1.0), 0.0)
        return (self.index + np.clip(offset, -0.5, 0.5)).astype(np.float32)

    def confidence(self) -> np.ndarray:
        """``1 - mean / peak`` of each pixel's focus curve: 0 where it is flat, towards 1 where it peaks."""
        best = self.best.astype(np.float64)
        mean = self.total / max(self.count, 1)
        return np.where(best > 0, 1.0 - mean / np.where(best > 0, best, 1.0), 0.0).astype(np.float32)


@dataclass
class FocusMap:
    """A height map from focus and the all-in-focus image.

    Attributes
    ----------
    depth : ndarray, shape (h, w), float32
        Sub-step peak of every pixel, stack-index units (0 = the first frame).
    all_in_focus : ndarray, shape (h, w) or (h, w, c), float32
        Each pixel from the frame where it is sharpest, in the frames' units.
    confidence : ndarray, shape (h, w), float32
        ``1 - mean / peak`` of the pixel's focus curve (0 flat: no texture to judge focus by).
    measure : str
    window : int
    files : list of str
    time_s : float
        Seconds spent reading and scoring the stack.
    """

    depth: np.ndarray
    all_in_focus: np.ndarray
    confidence: np.ndarray
    measure: str
    window: int
    files: list
    time_s: float


def _check_frame(frame: np.ndarray, shape, name: str, where: str) -> None:
    if frame.shape != shape:
        raise UserInputError(f"{where}: images of different sizes in the stack: {name} is "
                             f"{frame.shape[1]}x{frame.shape[0]}, the first is {shape[1]}x{shape[0]}")


def focus_map(frames: Iterable[np.ndarray], measure: str = MAP_DEFAULT_MEASURE, window: int = 9, *,
              names: list | None = None, where: str = "stack") -> FocusMap:
    """The per-pixel height (sub-step stack index), all-in-focus image and confidence of a focus stack.

    Parameters
    ----------
    frames : iterable of ndarray
        The stack's images in focus order, grey or colour, integer or float; consumed one at a time.
    measure : str
        Per-pixel focus measure, one of :data:`microcal.choices.FOCUS_MEASURES` (default
        :data:`MAP_DEFAULT_MEASURE`).
    window : int
        Odd side of the neighbourhood the measure is averaged over (pixels).
    names : list of str, optional
        Frame names for messages and the result.
    where : str
        The stack's name for messages.

    Returns
    -------
    FocusMap

    Raises
    ------
    UserInputError
        Fewer than two frames, frames of different sizes, an unknown measure or a bad window.

    Examples
    --------
    >>> from microcal.synth.focus import natural_image, render_depth_stack
    >>> depth = np.tile(np.linspace(2, 6, 64), (64, 1))
    >>> fm = focus_map(render_depth_stack(natural_image(64), depth, 9, seed=1), window=7)
    >>> fm.depth.shape, fm.depth.dtype.name
    ((64, 64), 'float32')
    """
    _check_measure(measure)
    window = _check_window(window)
    start = time.perf_counter()
    tracker, shape, count = None, None, 0
    for k, frame in enumerate(frames):
        frame = np.asarray(frame)
        name = names[k] if names and k < len(names) else f"frame {k}"
        if tracker is None:
            shape = frame.shape
            tracker = _PeakTracker(frame.shape[:2], frame.shape)
        _check_frame(frame, shape, name, where)
        tracker.add(pixel_focus(to_grey(frame), measure, window), frame)
        count = k + 1
    if count < 2:
        raise UserInputError(f"{where}: {count} image; a focus stack needs at least two")
    return FocusMap(depth=tracker.depth(), all_in_focus=tracker.sharpest, confidence=tracker.confidence(),
                    measure=measure, window=window, files=list(names or range(count)),
                    time_s=time.perf_counter() - start)


def focus_map_file(source: str | os.PathLike, measure: str = MAP_DEFAULT_MEASURE, window: int = 9) -> FocusMap:
    """:func:`focus_map` of a stack on disk (a folder of images or a multi-page TIFF), streamed.

    Parameters
    ----------
    source : path
        See :func:`iter_stack`.
    measure : str
        See :func:`focus_map`.
    window : int
        See :func:`focus_map`.

    Returns
    -------
    FocusMap
        ``time_s`` includes reading the frames.
    """
    _check_measure(measure)
    _check_window(window)
    start = time.perf_counter()
    names, frames = iter_stack(source)
    result = focus_map(frames, measure, window, names=names, where=str(source))
    result.time_s = time.perf_counter() - start
    return result
