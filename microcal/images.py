"""Reading and writing images for the microcal commands, and the colour channels that the
matching losses compare.

Images are read as float32 in ``[0, 1]`` (8- and 16-bit integer images divided by their
type's maximum), grey ``(H, W)`` or colour ``(H, W, 3)``; an alpha channel is dropped.
Every read error is one line naming the file.

Examples
--------
>>> import numpy as np, tempfile, os
>>> path = os.path.join(tempfile.mkdtemp(), "a.png")
>>> write_image(path, np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4))
>>> image = read_image(path)
>>> image.shape, image.dtype, float(image.max())
((3, 4), dtype('float32'), 1.0)
>>> channel_stack(np.zeros((2, 2, 3), np.float32), "hsv").shape
(2, 2, 3)
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.io import atomic_path

__all__ = ["CHANNELS", "read_raw", "read_image", "write_image", "channel_stack", "as_float_image",
           "check_output_format"]

#: the channels a matching loss can compare (microscope paper, section 4.2)
CHANNELS = ("hue", "saturation", "value", "hsv", "grey")

_SUFFIXES = {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp"}


def as_float_image(array: np.ndarray, where: str = "image") -> np.ndarray:
    """An image array as float32 in ``[0, 1]``, grey ``(H, W)`` or colour ``(H, W, 3)``.

    Parameters
    ----------
    array : ndarray
        Integer (scaled by its type's maximum), boolean or float (kept, must lie in
        ``[0, 1]``) data, shape ``(H, W)``, ``(H, W, 1)``, ``(H, W, 3)`` or ``(H, W, 4)``.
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
    if a.ndim == 3 and a.shape[2] in (1, 3, 4):
        a = a[..., 0] if a.shape[2] == 1 else a[..., :3]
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
    """Read a PNG, TIFF (tifffile), JPEG or BMP image with its pixel type kept.

    Parameters
    ----------
    path : path
        The image file.

    Returns
    -------
    ndarray
        As stored: ``(H, W)`` or ``(H, W, C)``, 8/16-bit integers or floats; a multi-page
        TIFF gives its pages stacked first.

    Raises
    ------
    InputFileNotFound
        When the file does not exist.
    UserInputError
        When it is a folder, empty, truncated or not an image.
    """
    import imageio.v3 as iio  # heavy plugin machinery; only commands that read images need it

    path = Path(path)
    if not path.exists():
        raise InputFileNotFound(f"{path}: no such image file")
    if path.is_dir():
        raise UserInputError(f"{path}: expected an image file, found a folder")
    if path.stat().st_size == 0:
        raise UserInputError(f"{path}: empty file, not an image")
    try:
        if path.suffix.lower() in (".tif", ".tiff"):
            import tifffile  # multi-page and 16-bit TIFFs

            return np.asarray(tifffile.imread(path))
        return np.asarray(iio.imread(path))
    except Exception as exc:  # every decoder raises its own types for a damaged file
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserInputError(f"{path}: unreadable or truncated image ({reason[:120]})") from None


def read_image(path: str | os.PathLike, *, with_bits: bool = False):
    """Read an image as float32 in ``[0, 1]`` (see the module doc and :func:`read_raw`).

    Parameters
    ----------
    path : path
        The image file.
    with_bits : bool
        Also return the file's bit depth (16 for 16-bit integer files, else 8).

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
        return image, 16 if np.issubdtype(array.dtype, np.integer) and array.dtype.itemsize >= 2 else 8
    return image


def write_image(path: str | os.PathLike, image: np.ndarray, *, bits: int = 8) -> None:
    """Write a float image in ``[0, 1]`` as an 8- or 16-bit PNG or TIFF, atomically.

    Parameters
    ----------
    path : path
        Output file; its suffix chooses the format (``.png``, ``.tif``, ``.tiff``).
    image : ndarray
        Float values in ``[0, 1]`` (clipped), grey or RGB.
    bits : {8, 16}
        Bit depth of the written file.
    """
    import imageio.v3 as iio  # see read_image

    path = Path(path)
    suffix = path.suffix.lower()
    if bits not in (8, 16):
        raise ValueError(f"bits must be 8 or 16, got {bits}")
    check_output_format(path, bits, np.ndim(image) == 3)
    scale = 255 if bits == 8 else 65535
    data = np.rint(np.clip(np.asarray(image, dtype=np.float64), 0, 1) * scale)
    data = data.astype(np.uint8 if bits == 8 else np.uint16)
    with atomic_path(path) as tmp:
        iio.imwrite(tmp, data, extension=suffix)


def check_output_format(path: str | os.PathLike, bits: int, colour: bool) -> None:
    """Refuse, before any work, an output file that cannot hold the image.

    Parameters
    ----------
    path : path
        The output (``.png``, ``.tif`` or ``.tiff``).
    bits : {8, 16}
    colour : bool

    Examples
    --------
    >>> check_output_format("mosaic.png", 16, True)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: mosaic.png: 16-bit colour output needs a .tif file (...)
    """
    suffix = Path(path).suffix.lower()
    if suffix not in {".png", ".tif", ".tiff"}:
        raise UserInputError(f"{path}: output must be a .png or .tif/.tiff file")
    if suffix == ".png" and bits == 16 and colour:
        raise UserInputError(f"{path}: 16-bit colour output needs a .tif file (the PNG writer "
                             f"holds 16-bit grey only)")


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
        raise UserInputError(f"--channel: unknown channel {channel!r}; expected one of {', '.join(CHANNELS)}")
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
