"""Synthetic colour charts with a known colour-correction matrix, with optional glare.

Examples
--------
>>> chart = colour_chart(seed=0, glare=2)
>>> chart.measured.shape, len(chart.glare_patches)
((24, 3), 2)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from swarmfit.rng import make_rng

from ..colour import encode_as, table5

__all__ = ["TRUE_CCM", "CAMERAS", "ILLUMINANTS", "SyntheticChart", "colour_chart", "camera_chart", "patch_frame",
           "colour_science"]

#: a camera-like correction (rows sum to 1: white stays white), near the paper's Table 6
TRUE_CCM = np.array([[1.80, -0.65, -0.15], [-0.25, 1.60, -0.35], [0.05, -0.60, 1.55]])


@dataclass
class SyntheticChart:
    """Linear measured and reference values of a chart and the truth.

    Attributes
    ----------
    measured, reference : ndarray, shape (n, 3)
        Linear RGB in [0, 1].
    ccm : ndarray, shape (3, 3)
        The true matrix: ``reference = ccm @ measured + noise`` on the clean patches.
    glare_patches : list of int
        1-based patches corrupted by glare.
    """

    measured: np.ndarray
    reference: np.ndarray
    ccm: np.ndarray
    glare_patches: list[int]


def colour_chart(*, seed=None, ccm=TRUE_CCM, noise: float = 0.002, glare: int = 0,
                 glare_amount: float = 0.25, reference: np.ndarray | None = None) -> SyntheticChart:
    """A chart whose measured colours are the reference mapped by ``inv(ccm)``, plus noise.

    Parameters
    ----------
    seed : int or Generator, optional
    ccm : ndarray, shape (3, 3)
        The true correction.
    noise : float
        Standard deviation of Gaussian noise on the reference values (linear units).
    glare : int
        Patches (chosen at random) whose measurement is brightened by specular glare.
    glare_amount : float
        Linear white added to the glare patches' measurements.
    reference : ndarray, optional
        Reference colours (default Table 5's 24 reference patches).

    Returns
    -------
    SyntheticChart
    """
    _, rng = make_rng(seed)
    ref = table5()[1] if reference is None else np.asarray(reference, float)
    ref = np.clip(ref, 0.02, 0.95)
    measured = ref @ np.linalg.inv(ccm).T
    measured = np.clip(measured, 0.005, 1.0)
    reference_noisy = np.clip(measured @ ccm.T + noise * rng.standard_normal(ref.shape), 0.0, 1.0)
    rows = sorted(rng.choice(ref.shape[0], size=glare, replace=False).tolist()) if glare else []
    measured = measured.copy()
    measured[rows] = np.clip(measured[rows] + glare_amount, 0.0, 1.0)
    return SyntheticChart(measured=measured, reference=reference_noisy, ccm=np.asarray(ccm, float),
                          glare_patches=[r + 1 for r in rows])


def patch_frame(values: np.ndarray, encoding: str = "srgb8") -> pd.DataFrame:
    """A patch table (``patch, r, g, b``) of linear values in the given encoding.

    Parameters
    ----------
    values : ndarray, shape (p, 3)
        Linear RGB per patch.
    encoding : str
        One of :data:`microcal.colour.ENCODINGS`: ``"srgb8"`` written as 0-255 sRGB values (3
        decimals), the others in their own range; ``"linear"``: as given (6 decimals).

    Returns
    -------
    pandas.DataFrame
        Columns ``patch`` (1..p), ``r``, ``g``, ``b``: the microcal colour CSV layout.

    Examples
    --------
    >>> patch_frame(np.array([[1.0, 0.0, 0.25]]), "linear").values.tolist()
    [[1.0, 1.0, 0.0, 0.25]]
    """
    v = np.asarray(values, float)
    out = np.round(encode_as(v, encoding), 3 if encoding in ("srgb8", "srgb16", "gamma2.2-8") else 6)
    frame = pd.DataFrame(out, columns=["r", "g", "b"])
    frame.insert(0, "patch", np.arange(1, len(v) + 1))
    return frame


def colour_science():
    """The ``colour`` package (colour-science), imported without its side effect on numpy: importing it
    sets ``numpy.set_printoptions(legacy="1.13")`` for the whole process, after which ``str`` of a
    float64 has 12 significant digits, so CSVs written later in the process (pandas writes object
    columns with ``str``) lost digits. The print options are put back as they were.

    Returns
    -------
    module
        ``colour``.

    Examples
    --------
    >>> before = np.get_printoptions()
    >>> colour_science().__name__, np.get_printoptions() == before
    ('colour', True)
    """
    options = np.get_printoptions()
    import colour

    np.set_printoptions(**options)
    return colour


#: cameras with measured spectral sensitivities in colour-science (the Canon from its rawtoaces data)
CAMERAS = ("Nikon 5100 (NPL)", "Sigma SDMerill (NPL)", "Canon EOS 5D Mark II")
#: capture illuminants of :func:`camera_chart`: daylight, tungsten, a fluorescent tube, horizon light
ILLUMINANTS = ("D65", "A", "FL2", "D50")


def _camera_sensitivities(camera: str):
    colour = colour_science()

    if camera in colour.MSDS_CAMERA_SENSITIVITIES:
        return colour.MSDS_CAMERA_SENSITIVITIES[camera]
    if camera != "Canon EOS 5D Mark II":
        raise ValueError(f"camera: unknown {camera!r}; expected one of {', '.join(CAMERAS)}")
    from pathlib import Path

    from colour.characterisation.aces_it import ROOT_RESOURCES_RAWTOACES

    table = np.loadtxt(Path(ROOT_RESOURCES_RAWTOACES) / "CANON_EOS_5DMark_II_RGB_Sensitivities.csv",
                       delimiter=",", skiprows=1)
    return colour.characterisation.RGB_CameraSensitivities(table[:, 1:], table[:, 0], labels=("R", "G", "B"))


def camera_chart(camera: str = CAMERAS[0], illuminant: str = "D65", *, noise: float = 0.004, seed=None,
                 chart: str = "BabelColor Average", exposure: float = 0.85) -> SyntheticChart:
    """A ColorChecker as a real camera records it: measured spectra, measured camera sensitivities.

    Camera RGB is the sum over wavelength (400-700 nm, 10 nm) of the camera's measured
    sensitivity, the illuminant's spectrum and the patch's measured reflectance
    (colour-science's ``MSDS_CAMERA_SENSITIVITIES`` and ``SDS_COLOURCHECKERS``), white-balanced
    and exposed so that the perfect white's green is ``exposure``, plus noise (shot-like, its
    standard deviation ``noise * sqrt(v)``, and ``noise / 10`` read noise). The reference is the
    patch's colour under that illuminant as linear sRGB (CIE 1931 2-degree observer, Bradford
    adaptation to D65), unclipped: out-of-gamut patches (cyan) have negative values.

    Parameters
    ----------
    camera : str
        One of :data:`CAMERAS`.
    illuminant : str
        A colour-science illuminant (:data:`ILLUMINANTS` are the benchmark's).
    noise : float
        Noise scale (linear units at full scale).
    seed : int or Generator, optional
    chart : str
        A key of ``colour.SDS_COLOURCHECKERS``.
    exposure : float
        The perfect white's green channel before noise.

    Returns
    -------
    SyntheticChart
        ``ccm`` is the least-squares 3x3 of the noise-free values (the best linear camera model,
        not a truth: real sensitivities are not a linear mix of the eye's).

    Examples
    --------
    >>> c = camera_chart(seed=0)   # doctest: +SKIP
    >>> c.measured.shape, bool(c.reference[17, 0] < 0)   # doctest: +SKIP
    ((24, 3), True)
    """
    import warnings

    colour = colour_science()

    with warnings.catch_warnings():   # colour-science says it trims the spectra to 400-700 nm: that is the point
        warnings.simplefilter("ignore", colour.utilities.ColourRuntimeWarning)
        return _camera_chart(camera, illuminant, noise, seed, chart, exposure)


def _camera_chart(camera, illuminant, noise, seed, chart, exposure) -> SyntheticChart:
    colour = colour_science()

    shape = colour.SpectralShape(400, 700, 10)
    sens = _camera_sensitivities(camera).copy().align(shape)
    light = colour.SDS_ILLUMINANTS[illuminant].copy().align(shape)
    sds = [sd.copy().align(shape) for sd in colour.SDS_COLOURCHECKERS[chart].values()]
    rho = np.array([sd.values for sd in sds])                          # (24, wavelengths)
    raw = (rho * light.values) @ sens.values                           # (24, 3)
    white = light.values @ sens.values
    clean = exposure * raw / white                                     # white-balanced, white's green = exposure
    _, rng = make_rng(seed)
    sd = noise * np.sqrt(np.clip(clean, 0.0, None)) + noise / 10
    measured = clean + sd * rng.standard_normal(clean.shape)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    xyz = np.array([colour.sd_to_XYZ(s, cmfs, light) for s in sds]) / 100.0
    white_xy = colour.XYZ_to_xy(colour.sd_to_XYZ(colour.sd_ones(shape), cmfs, light) / 100.0)
    reference = colour.XYZ_to_RGB(xyz, colour.RGB_COLOURSPACES["sRGB"], illuminant=white_xy,
                                  chromatic_adaptation_transform="Bradford", apply_cctf_encoding=False)
    ccm = np.linalg.lstsq(clean, reference, rcond=None)[0].T
    return SyntheticChart(measured=measured, reference=np.asarray(reference, float), ccm=ccm, glare_patches=[])
