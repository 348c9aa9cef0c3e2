"""Colour encodings and colour difference: the sRGB curve (IEC 61966-2-1), the paper's power 2.2,
linear values, CIELAB and CIEDE2000 of linear sRGB.

Encodings (:data:`ENCODINGS`): ``srgb8``, ``srgb16`` and ``srgb`` (0-255, 0-65535, 0-1) through the
IEC 61966-2-1 sRGB transfer function (linear segment below 0.04045, power 2.4 above);
``gamma2.2-8`` the paper's ``(v / 255) ** 2.2``; ``linear`` as given, out-of-gamut values
(negative, above 1) included.

Examples
--------
>>> round(float(linearise(np.array(128.0), "srgb8")), 4)
0.2159
"""
from __future__ import annotations

import numpy as np

from ..choices import COLOUR_ENCODINGS

__all__ = ["ENCODINGS", "ENCODING_SCALE", "GAMMA", "srgb_decode", "srgb_encode", "linearise", "encode", "encode_as",
           "linear_to_lab", "delta_e00"]

ENCODINGS = COLOUR_ENCODINGS
#: full scale of each encoding's values (``None``: linear, any finite value)
ENCODING_SCALE = {"srgb8": 255.0, "srgb16": 65535.0, "srgb": 1.0, "gamma2.2-8": 255.0, "linear": None}
#: the paper's display gamma (``gamma2.2-8`` and its total absolute error)
GAMMA = 2.2


def srgb_decode(values: np.ndarray) -> np.ndarray:
    """Linear values of sRGB-encoded values in [0, 1]: the IEC 61966-2-1 transfer function.

    Parameters
    ----------
    values : array_like
        Encoded values (any shape), nominally in [0, 1].

    Returns
    -------
    ndarray
        ``v / 12.92`` for ``v <= 0.04045``, else ``((v + 0.055) / 1.055) ** 2.4``.

    Examples
    --------
    >>> srgb_decode(np.array([0.0, 0.04045, 1.0])).round(6).tolist()
    [0.0, 0.003131, 1.0]
    """
    v = np.asarray(values, float)
    return np.where(v <= 0.04045, v / 12.92, ((np.abs(v) + 0.055) / 1.055) ** 2.4)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """sRGB-encoded values of linear values: the inverse of :func:`srgb_decode` (no clipping).

    Parameters
    ----------
    linear : array_like
        Linear values (any shape).

    Returns
    -------
    ndarray
        ``12.92 l`` for ``l <= 0.0031308``, else ``1.055 l ** (1 / 2.4) - 0.055``.

    Examples
    --------
    >>> float(srgb_encode(srgb_decode(np.array(0.5))))
    0.5
    """
    x = np.asarray(linear, float)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.abs(x) ** (1 / 2.4) - 0.055)


def linearise(values: np.ndarray, encoding: str = "srgb8") -> np.ndarray:
    """Linear RGB of patch or pixel values in an encoding (:data:`ENCODINGS`).

    Parameters
    ----------
    values : array_like
        Colour values (any shape).
    encoding : str
        ``"srgb8"``, ``"srgb16"``, ``"srgb"``: values over 255, 65535 or 1 through the sRGB curve
        (:func:`srgb_decode`); ``"gamma2.2-8"``: the paper's ``(v / 255) ** 2.2``; ``"linear"``:
        returned as floats.

    Returns
    -------
    ndarray
        Linear RGB, same shape.

    Examples
    --------
    >>> linearise(np.array([255.0, 0.0])).tolist()
    [1.0, 0.0]
    >>> round(float(linearise(np.array(128.0), "srgb8")), 4), round(float(linearise(np.array(128.0), "gamma2.2-8")), 4)
    (0.2159, 0.2195)
    """
    v = np.asarray(values, dtype=float)
    if encoding == "linear":
        return v
    scaled = v / ENCODING_SCALE[encoding]
    return scaled ** GAMMA if encoding == "gamma2.2-8" else srgb_decode(scaled)


def encode(linear: np.ndarray, curve: str = "gamma2.2") -> np.ndarray:
    """Display values in [0, 1]: clipped linear values encoded by the paper's power ``1/2.2``
    (its total absolute error) or the sRGB curve (``curve="srgb"``).

    Parameters
    ----------
    linear : array_like
        Linear RGB values (any shape).
    curve : {"gamma2.2", "srgb"}

    Returns
    -------
    ndarray
        The display values, same shape, in [0, 1].

    Examples
    --------
    >>> encode(np.array([1.5, -0.1])).tolist()
    [1.0, 0.0]
    """
    x = np.clip(np.asarray(linear, float), 0.0, 1.0)
    return srgb_encode(x) if curve == "srgb" else x ** (1.0 / GAMMA)


def encode_as(linear: np.ndarray, encoding: str) -> np.ndarray:
    """Values in an encoding's own range (the inverse of :func:`linearise`; clipped but for ``linear``).

    Parameters
    ----------
    linear : array_like
    encoding : str
        One of :data:`ENCODINGS`.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> encode_as(linearise(np.array([10.0, 128.0])), "srgb8").round(6).tolist()
    [10.0, 128.0]
    """
    if encoding == "linear":
        return np.asarray(linear, float)
    shown = encode(linear, "gamma2.2" if encoding == "gamma2.2-8" else "srgb")
    return ENCODING_SCALE[encoding] * shown


#: linear sRGB (D65) -> CIE XYZ, IEC 61966-2-1
_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
_D65_WHITE = _RGB_TO_XYZ.sum(axis=1)


def linear_to_lab(linear: np.ndarray) -> np.ndarray:
    """CIELAB (D65 white) of linear sRGB values, without clipping (out-of-gamut colours keep theirs).

    Parameters
    ----------
    linear : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)
        ``L*, a*, b*``.

    Examples
    --------
    >>> linear_to_lab(np.array([1.0, 1.0, 1.0])).round(6).tolist()
    [100.0, 0.0, 0.0]
    """
    xyz = np.asarray(linear, float) @ _RGB_TO_XYZ.T / _D65_WHITE
    eps = (6 / 29) ** 3
    f = np.where(xyz > eps, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)


def delta_e00(a_linear: np.ndarray, b_linear: np.ndarray) -> np.ndarray:
    """CIEDE2000 between linear sRGB colours (:func:`linear_to_lab`, scikit-image's ``deltaE_ciede2000``).

    Parameters
    ----------
    a_linear, b_linear : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> float(delta_e00(np.array([0.2, 0.3, 0.4]), np.array([0.2, 0.3, 0.4])))
    0.0
    """
    from skimage.color import deltaE_ciede2000  # only for the metrics

    return deltaE_ciede2000(linear_to_lab(a_linear), linear_to_lab(b_linear))
