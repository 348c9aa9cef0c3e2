"""Point-cloud pairs with a known rigid transform, after the microscope paper's section 4.4.1.

Cloud A: ``n`` points uniform in ``[0, 300]^2``. Cloud B: A with a share ``dropout`` of its
points replaced by new uniform points (the paper's "random dropout", at most 25 %), Gaussian
position noise of ``noise_px`` per coordinate (the paper's "point mutation"; its "10 %" is not
defined further), rotated by ``theta`` in ``+-20`` degrees about the origin and translated by
``+-20`` pixels (B = R(theta) A + t), plus ``n_extra`` points outside the ``[0, 300]^2``
area (within ``[-100, 400]^2``), shuffled.

Examples
--------
>>> case = registration_case(seed=0)
>>> case.a.shape, case.b.shape
((100, 2), (150, 2))
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmfit.rng import make_rng

__all__ = ["RegistrationCase", "registration_case", "rotation"]


def rotation(theta_deg: float) -> np.ndarray:
    """The 2x2 rotation matrix of ``theta_deg`` degrees (counter-clockwise for y up).

    Parameters
    ----------
    theta_deg : float
        Angle in degrees.

    Returns
    -------
    ndarray, shape (2, 2)

    Examples
    --------
    >>> rotation(90.0).round(12).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
    """
    a = np.deg2rad(theta_deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@dataclass
class RegistrationCase:
    """Two clouds and the truth ``B ~ R(theta_deg) A + (tx, ty)``.

    Attributes
    ----------
    a, b : ndarray, shape (n, 2)
        The two clouds, without correspondences (B: A moved, with dropout, noise and extra points).
    theta_deg : float
        True rotation, degrees.
    tx, ty : float
        True translation.
    """

    a: np.ndarray
    b: np.ndarray
    theta_deg: float
    tx: float
    ty: float

    def true_apply(self, points: np.ndarray) -> np.ndarray:
        """The true transform of ``points``.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Points in A's frame.

        Returns
        -------
        ndarray, shape (n, 2)
            ``R(theta_deg) p + (tx, ty)`` per point.
        """
        return np.asarray(points) @ rotation(self.theta_deg).T + [self.tx, self.ty]


def _outside(gen: np.random.Generator, n: int) -> np.ndarray:
    out = np.empty((0, 2))
    while len(out) < n:
        p = gen.uniform(-100, 400, (2 * n, 2))
        inside = np.all((p >= 0) & (p <= 300), axis=1)
        out = np.vstack([out, p[~inside]])
    return out[:n]


def registration_case(n: int = 100, *, dropout: float = 0.25, noise_px: float = 1.0, n_extra: int = 50,
                      max_angle_deg: float = 20.0, max_shift: float = 20.0, seed=None) -> RegistrationCase:
    """One random pair of clouds (module docstring).

    Parameters
    ----------
    n : int
        Points in A.
    dropout : float
        Share of B's copies replaced by new random points.
    noise_px : float
        Gaussian noise per coordinate, pixels.
    n_extra : int
        Extra points outside the area.
    max_angle_deg, max_shift : float
        Rotation and translation ranges.
    seed : int or Generator

    Returns
    -------
    RegistrationCase
    """
    _, gen = make_rng(seed)
    a = gen.uniform(0, 300, (n, 2))
    b = a + noise_px * gen.standard_normal(a.shape)
    drop = gen.random(n) < dropout
    b[drop] = gen.uniform(0, 300, (int(drop.sum()), 2))
    theta = float(gen.uniform(-max_angle_deg, max_angle_deg))
    t = gen.uniform(-max_shift, max_shift, 2)
    b = b @ rotation(theta).T + t
    b = np.vstack([b, _outside(gen, n_extra)])
    return RegistrationCase(a=a, b=b[gen.permutation(len(b))], theta_deg=theta, tx=float(t[0]), ty=float(t[1]))
