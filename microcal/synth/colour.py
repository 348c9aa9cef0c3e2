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

from ..colour import encode, table5

__all__ = ["TRUE_CCM", "SyntheticChart", "colour_chart", "patch_frame"]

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
    encoding : {"srgb8", "linear"}
        ``"srgb8"``: written as 0-255 display values (3 decimals); ``"linear"``: as given (6 decimals).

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
    out = np.round(255.0 * encode(v), 3) if encoding == "srgb8" else np.round(v, 6)
    frame = pd.DataFrame(out, columns=["r", "g", "b"])
    frame.insert(0, "patch", np.arange(1, len(v) + 1))
    return frame
