"""Reading and writing images for the microcal commands, and the colour channels that the
matching losses compare.

Images are read as float32 in ``[0, 1]`` (8- and 16-bit integer images divided by their
type's maximum), grey ``(H, W)`` or colour ``(H, W, 3)``; an alpha channel is dropped.
Every read error is one line naming the file.

Depth is kept both ways: PNGs are decoded by libpng (imagecodecs) and TIFFs by tifffile,
so a 16-bit PNG or TIFF, grey or colour, reads as uint16 with every value (Pillow, and
imageio's Pillow plugin, turn a 16-bit colour PNG into 8 bits); :func:`write_raw` and
:func:`write_image` write 8- or 16-bit PNGs and TIFFs of any channel count, and
:func:`check_output_format` refuses, in one line naming the file, an output that cannot
hold the image (a JPEG for a 16-bit image, a PNG for float pixels).

Examples
--------
>>> import numpy as np, tempfile, os
>>> path = os.path.join(tempfile.mkdtemp(), "a.png")
>>> write_image(path, np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4))
>>> image = read_image(path)
>>> image.shape, image.dtype, float(image.max())
((3, 4), dtype('float32'), 1.0)
>>> deep = os.path.join(os.path.dirname(path), "deep.png")
>>> write_raw(deep, np.array([[[0, 257, 65535]]], np.uint16))
>>> read_raw(deep).tolist(), read_raw(deep).dtype
([[[0, 257, 65535]]], dtype('uint16'))
>>> channel_stack(np.zeros((2, 2, 3), np.float32), "hsv").shape
(2, 2, 3)
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.io import atomic_path

from .choices import IMAGE_CHANNELS

__all__ = ["CHANNELS", "read_raw", "read_image", "write_raw", "write_image", "channel_stack", "as_float_image",
           "check_output_format"]

#: the channels a matching loss can compare (microscope paper, section 4.2)
CHANNELS = IMAGE_CHANNELS

_SUFFIXES = {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp"}
_TIFF = (".tif", ".tiff")
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_DEPTHS = {8: np.uint8, 16: np.uint16, 32: np.float32}   # bits (read_image's with_bits) -> pixel type


def as_float_image(array: np.ndarray, where: str = "image") -> np.ndarray:
    """An image array as float32 in ``[0, 1]``, grey ``(H, W)`` or colour ``(H, W, 3)``.

    Parameters
    ----------
    array : ndarray
        Integer (scaled by its type's maximum), boolean or float (kept, must lie in
        ``[0, 1]``) data, shape ``(H, W)``, ``(H, W, 1)``, ``(H, W, 2)`` (grey and alpha),
        ``(H, W, 3)`` or ``(H, W, 4)``.
    where : str
        Named in error messages (a file name).

    Returns
    -------
    ndarray of float32

    Examples
    --------
    >>> as_float_image(np.array([[0, 255]], np.uint8)).tolist()
    [[0.0, 1.0]]
    """
    a = np.asarray(array)
    if a.ndim == 3 and a.shape[2] in (1, 2, 3, 4):
        a = a[..., 0] if a.shape[2] <= 2 else a[..., :3]
    if a.ndim not in (2, 3) or min(a.shape[:2]) < 1:
        raise UserInputError(f"{where}: expected a grey or RGB image, got an array of shape {a.shape}")
    if a.dtype == bool:
        return a.astype(np.float32)
    if np.issubdtype(a.dtype, np.integer):
        return (a.astype(np.float64) / np.iinfo(a.dtype).max).astype(np.float32)
    if not np.issubdtype(a.dtype, np.floating):
        raise UserInputError(f"{where}: unsupported pixel type {a.dtype}")
    out = a.astype(np.float32)
    if not np.all(np.isfinite(out)):
        raise UserInputError(f"{where}: image has NaN or infinite pixels")
    if out.min() < 0 or out.max() > 1:
        raise UserInputError(f"{where}: float pixels must lie in [0, 1] "
                             f"(found {out.min():.3g} to {out.max():.3g})")
    return out


def read_raw(path: str | os.PathLike) -> np.ndarray:
    """Read a PNG (libpng, via imagecodecs), TIFF (tifffile), JPEG or BMP image as stored.

    Parameters
    ----------
    path : path
        The image file. A PNG is recognised by its signature, whatever its suffix.

    Returns
    -------
    ndarray
        As stored: ``(H, W)`` or ``(H, W, C)``, 8/16-bit integers (a 16-bit PNG or TIFF, grey
        or colour, is uint16 with its full values) or floats; a multi-page TIFF gives its pages
        stacked first.

    Raises
    ------
    InputFileNotFound
        When the file does not exist.
    UserInputError
        When it is a folder, empty, truncated or not an image.

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "a.tif")
    >>> write_raw(path, np.array([[1, 300, 65535]], np.uint16))
    >>> read_raw(path).tolist()
    [[1, 300, 65535]]
    """
    path = Path(path)
    if not path.exists():
        raise InputFileNotFound(f"{path}: no such image file")
    if path.is_dir():
        raise UserInputError(f"{path}: expected an image file, found a folder")
    if path.stat().st_size == 0:
        raise UserInputError(f"{path}: empty file, not an image")
    try:
        return _decode(path)
    except Exception as exc:  # every decoder raises its own types for a damaged file
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserInputError(f"{path}: unreadable or truncated image ({reason[:120]})") from None


def _decode(path: Path) -> np.ndarray:
    if path.suffix.lower() in _TIFF:
        import tifffile  # multi-page and 16-bit TIFFs

        return np.asarray(tifffile.imread(path))
    with open(path, "rb") as f:
        is_png = f.read(len(_PNG_SIGNATURE)) == _PNG_SIGNATURE
    if is_png:
        import imagecodecs  # libpng: 16-bit colour PNGs keep their 16 bits (Pillow gives 8)

        return np.asarray(imagecodecs.png_decode(path.read_bytes()))
    import imageio.v3 as iio  # heavy plugin machinery; only JPEG and BMP need it

    return np.asarray(iio.imread(path))


def read_image(path: str | os.PathLike, *, with_bits: bool = False):
    """Read an image as float32 in ``[0, 1]`` (see the module doc and :func:`read_raw`).

    Parameters
    ----------
    path : path
        The image file.
    with_bits : bool
        Also return the file's depth in bits: 16 for 16-bit (or deeper) integer files, 32 for
        float files, else 8 (what :func:`write_image` takes to write an output as deep).

    Returns
    -------
    ndarray of float32, shape (H, W) or (H, W, 3)
        And, with ``with_bits``, the bit depth.

    Raises
    ------
    InputFileNotFound, UserInputError
        As :func:`read_raw`, and for arrays that are not a grey or colour image.
    """
    array = read_raw(path)
    image = as_float_image(array, str(path))
    if with_bits:
        return image, _bits(array.dtype)
    return image


def write_raw(path: str | os.PathLike, array: np.ndarray) -> None:
    """Write an image array at its own depth, atomically: an 8- or 16-bit PNG (libpng, via
    imagecodecs) or a TIFF of any pixel type (tifffile).

    Parameters
    ----------
    path : path
        Output file; its suffix chooses the format (``.png``, ``.tif``, ``.tiff``).
    array : ndarray
        Grey ``(H, W)``, grey and alpha ``(H, W, 2)``, RGB ``(H, W, 3)`` or RGBA ``(H, W, 4)``;
        uint8 or uint16 for a PNG.

    Raises
    ------
    UserInputError
        When the format cannot hold the pixels (:func:`check_output_format`); nothing is written.

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "rgb16.png")
    >>> write_raw(path, np.full((2, 3, 3), 4097, np.uint16))
    >>> read_raw(path).dtype, int(read_raw(path).max())
    (dtype('uint16'), 4097)
    """
    data = np.ascontiguousarray(array)
    check_output_format(path, data.dtype)
    if not (data.ndim == 2 or (data.ndim == 3 and data.shape[2] in (2, 3, 4))) or min(data.shape[:2]) < 1:
        raise ValueError(f"{path}: expected a grey, grey+alpha, RGB or RGBA array, got shape {data.shape}")
    with atomic_path(path) as tmp:
        if Path(path).suffix.lower() == ".png":
            import imagecodecs  # see read_raw

            tmp.write_bytes(imagecodecs.png_encode(data))
        else:
            _write_tiff(tmp, data)


def _write_tiff(path: Path, data: np.ndarray) -> None:
    import tifffile

    channels = 1 if data.ndim == 2 else data.shape[2]
    layout = {"photometric": "rgb" if channels >= 3 else "minisblack"}
    if channels > 1:   # samples interleaved in one page: an (H, W, 2) array is not H pages of W x 2
        layout["planarconfig"] = "contig"
    if channels in (2, 4):
        layout["extrasamples"] = ["unassalpha"]
    tifffile.imwrite(path, data, **layout)


def _bits(dtype: np.dtype) -> int:
    if np.issubdtype(dtype, np.floating):
        return 32
    return 16 if np.issubdtype(dtype, np.integer) and dtype.itemsize >= 2 else 8


def write_image(path: str | os.PathLike, image: np.ndarray, *, bits: int = 8) -> None:
    """Write a float image in ``[0, 1]`` as an 8- or 16-bit PNG or TIFF, or a float32 TIFF,
    atomically.

    Parameters
    ----------
    path : path
        Output file; its suffix chooses the format (``.png``, ``.tif``, ``.tiff``).
    image : ndarray
        Float values in ``[0, 1]`` (clipped, then rounded to the nearest level), grey or RGB.
    bits : {8, 16, 32}
        Depth of the written file: 8- or 16-bit integers, or float32 (32, TIFF only).

    Examples
    --------
    >>> import tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "g.png")
    >>> write_image(path, np.array([[0.0, 0.5, 1.0]]), bits=16)
    >>> read_raw(path).tolist()
    [[0, 32768, 65535]]
    """
    dtype = _DEPTHS.get(bits)
    if dtype is None:
        raise ValueError(f"bits must be 8, 16 or 32, got {bits}")
    check_output_format(path, dtype)
    data = np.clip(np.asarray(image, dtype=np.float64), 0, 1)
    if dtype != np.float32:
        data = np.rint(data * np.iinfo(dtype).max)
    write_raw(path, data.astype(dtype))


def check_output_format(path: str | os.PathLike, depth: int | np.dtype | type = 8) -> None:
    """Refuse, before any work, an output file that cannot hold the image losslessly.

    PNG holds 8- and 16-bit integers (grey, grey and alpha, RGB, RGBA); TIFF holds every
    pixel type; nothing else is written (JPEG is lossy and 8-bit only).

    Parameters
    ----------
    path : path
        The output file.
    depth : {8, 16, 32} or dtype
        Bits per sample of the image to write (32: float32), or its pixel type (``uint16``, ...).

    Raises
    ------
    UserInputError
        One line naming ``path`` and the formats that hold the image.

    Examples
    --------
    >>> check_output_format("mosaic.png", 16)
    >>> check_output_format("mosaic.jpg", 16)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: mosaic.jpg: a .jpg file cannot hold 16-bit pixels; write .png or ...
    """
    if isinstance(depth, int):
        if depth not in _DEPTHS:
            raise ValueError(f"depth must be 8, 16, 32 or a pixel type, got {depth}")
        depth = _DEPTHS[depth]
    dtype = np.dtype(depth)
    suffix = Path(path).suffix.lower()
    if suffix in _TIFF or (suffix == ".png" and dtype in (np.uint8, np.uint16)):
        return
    if dtype == np.uint8:
        raise UserInputError(f"{path}: output must be a .png or .tif/.tiff file")
    if dtype == np.uint16:
        kind = f"a {suffix} file" if suffix else "a file without a .png or .tif suffix"
        raise UserInputError(f"{path}: {kind} cannot hold 16-bit pixels; write .png or .tif/.tiff "
                             f"(both keep 16 bits)")
    raise UserInputError(f"{path}: {dtype} pixels need a .tif/.tiff output (a PNG holds 8- or 16-bit "
                         f"integers only)")


def channel_stack(image: np.ndarray, channel: str, where: str = "image") -> np.ndarray:
    """The channels a loss compares, as float32 ``(H, W, C)``.

    Parameters
    ----------
    image : ndarray
        Float image in ``[0, 1]``, grey ``(H, W)`` or RGB ``(H, W, 3)``.
    channel : {"hue", "saturation", "value", "hsv", "grey"}
        HSV components (scikit-image's ``rgb2hsv``; ``value`` is the paper's "lightness"),
        all three, or the luminance (``rgb2gray``). A grey image has only ``grey`` and
        ``value`` (the same thing for it).
    where : str
        Named in error messages.

    Returns
    -------
    ndarray of float32, shape (H, W, C) with C = 3 for ``hsv`` else 1
    """
    from skimage.color import rgb2gray, rgb2hsv  # heavy; imported when a loss is built

    if channel not in CHANNELS:
        raise UserInputError(f"channel: unknown channel {channel!r}; expected one of {', '.join(CHANNELS)}",
                             parameter="channel")
    image = np.asarray(image)
    if image.ndim == 2:
        if channel not in ("grey", "value"):
            raise UserInputError(f"{where}: a grey image has no {channel} channel (use grey or value)")
        return image.astype(np.float32)[..., None]
    if channel == "grey":
        return rgb2gray(image).astype(np.float32)[..., None]
    hsv = rgb2hsv(image).astype(np.float32)
    if channel == "hsv":
        return hsv
    return hsv[..., ("hue", "saturation", "value").index(channel), None].copy()


def image_suffix_ok(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a file type that :func:`read_image` is meant for.

    Parameters
    ----------
    path : str or os.PathLike
        A file name.

    Returns
    -------
    bool
        True for the image suffixes the readers accept (PNG, TIFF, JPEG, BMP).
    """
    return Path(path).suffix.lower() in _SUFFIXES
