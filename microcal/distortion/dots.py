"""Dot-grid detection: sub-pixel dot centres ordered into rows x columns.

:func:`detect_dots` thresholds the image (Otsu), labels the blobs of the minority phase
(dark dots on a light chart or light on dark), drops blobs touching the border or far from
the typical dot area, and returns intensity-weighted centroids (weights: the contrast
against the background level, over each blob grown by two pixels).
:func:`order_grid` grows the lattice from the dot nearest the middle, predicting each
neighbour from the local lattice vectors (extrapolating the row or column through the
current dot), so perspective and strong barrel or pincushion distortion, whose lattice
bends slowly, are followed. :func:`fit_reference_grid` gives the ideal square grid fitted
to the ordered dots (a similarity transform; the pitch may be fixed).

Examples
--------
>>> from microcal.synth.distortion import synthetic_grid, render_grid_image
>>> g = synthetic_grid(5, 7, 60.0, size=(640, 480), seed=0)
>>> grid = detect_grid(render_grid_image(g, seed=0), 5, 7)
>>> grid.shape, bool(np.abs(grid.reshape(-1, 2) - g.exact).max() < 0.2)
((5, 7, 2), True)
"""
from __future__ import annotations

import os

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from swarmfit.errors import UserInputError

from ..images import read_raw

__all__ = ["read_grey_image", "detect_dots", "order_grid", "detect_grid", "fit_reference_grid"]


def read_grey_image(path: str | os.PathLike) -> np.ndarray:
    """An image file as a float grey array ``(H, W)`` (colour averaged); one-line errors.

    Parameters
    ----------
    path : str or os.PathLike
        PNG, TIFF, JPEG or BMP file.

    Returns
    -------
    ndarray, shape (H, W)
        Float grey values in the file's own range (0-255 for 8-bit images).

    Raises
    ------
    UserInputError
        The file is missing, unreadable, or not a 2-D image at least 8 pixels on a side.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "bad.png")
    >>> _ = open(p, "wb").write(b"not an image")
    >>> read_grey_image(p)
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: ...bad.png: unreadable or truncated image ...
    """
    image = read_raw(path).astype(float)
    if image.ndim == 3 and image.shape[2] in (3, 4):
        image = image[..., :3].mean(axis=2)
    if image.ndim != 2 or min(image.shape) < 8:
        raise UserInputError(f"{path}: expected a grey or colour image, got an array of shape {image.shape}")
    return image.astype(float)


def _otsu(image: np.ndarray) -> float:
    from skimage.filters import threshold_otsu  # heavy import, used once per image

    return float(threshold_otsu(image))


def detect_dots(image: np.ndarray, *, polarity: str = "auto", min_area: int = 6) -> np.ndarray:
    """Sub-pixel centres ``(x, y)`` of the dots in ``image``.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        Grey levels.
    polarity : {"auto", "dark", "light"}
        Dots darker or lighter than the chart; ``"auto"``: the phase covering fewer pixels.
    min_area : int
        Smallest blob kept, pixels.

    Returns
    -------
    ndarray, shape (n, 2)
        Intensity-weighted centroids, pixel centres at integer coordinates.

    Examples
    --------
    >>> im = np.full((40, 40), 200.0); im[10:13, 20:23] = 10.0; im[30:33, 5:8] = 10.0
    >>> detect_dots(im).tolist()
    [[21.0, 11.0], [6.0, 31.0]]
    """
    img = np.asarray(image, dtype=float)
    sample = img[::2, ::2]
    t = _otsu(sample)
    dark_share = float(np.mean(sample < t))
    if polarity == "auto":
        polarity = "dark" if dark_share <= 0.5 else "light"
    if polarity not in ("dark", "light"):
        raise UserInputError(f"polarity: expected 'auto', 'dark' or 'light', got {polarity!r}")
    sign = 1.0 if polarity == "dark" else -1.0
    in_dots = sign * (t - sample) > 0
    if not in_dots.any() or in_dots.all():
        return np.zeros((0, 2))
    ground = float(np.median(sample[~in_dots]))
    ink = float(np.median(sample[in_dots]))
    weight = sign * (ground - img)                     # contrast against the chart
    # blobs taken down to 10 % of the contrast: the anti-aliased rims belong to the dot
    labels, n = ndimage.label(weight > 0.1 * sign * (ground - ink))
    if n == 0:
        return np.zeros((0, 2))
    flat = labels.ravel()
    idx = np.flatnonzero(flat)                       # only blob pixels (a few % of the image)
    lab = flat[idx]
    w = np.clip(weight.ravel()[idx], 0, None)
    yy, xx = np.divmod(idx, img.shape[1])
    area = np.bincount(lab, minlength=n + 1)
    sw = np.bincount(lab, w, minlength=n + 1)
    sx = np.bincount(lab, w * xx, minlength=n + 1)
    sy = np.bincount(lab, w * yy, minlength=n + 1)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    ok = (area >= min_area) & (sw > 0)
    ok[0] = False
    ok[border] = False
    if not ok.any():
        return np.zeros((0, 2))
    typical = np.median(area[ok])
    keep = np.flatnonzero(ok & (area > 0.25 * typical) & (area < 4 * typical))
    return np.column_stack([sx[keep] / sw[keep], sy[keep] / sw[keep]])


def _basis(points: np.ndarray, tree: cKDTree, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Lattice vectors at ``seed``: the neighbour vector nearest +x and the one nearest +y."""
    _, idx = tree.query(points[seed], k=min(9, len(points)))
    vec = points[idx[1:]] - points[seed]
    near = vec[np.argsort(np.hypot(*vec.T))[:4]]
    ex = near[np.argmax(near[:, 0] / np.hypot(*near.T))]
    ey = near[np.argmax(near[:, 1] / np.hypot(*near.T))]
    return ex, ey


def _predict(pos: dict, p: np.ndarray, i: int, j: int, di: int, dj: int, default: np.ndarray) -> np.ndarray:
    """Where the neighbour ``(i + di, j + dj)`` of the dot ``(i, j)`` at ``p`` should be."""
    back = pos.get((i - di, j - dj))
    if back is not None:
        return 2 * p - back                                  # extrapolate along the line
    for si in (-1, 1):                                       # the parallel step of a neighbour line
        a, b = pos.get((i + si * dj, j + si * di)), pos.get((i + si * dj + di, j + si * di + dj))
        if a is not None and b is not None:
            return p + (b - a)
    return p + default


def order_grid(points: np.ndarray, rows: int, cols: int, *, source: str = "image") -> np.ndarray:
    """Order dot centres into a ``(rows, cols, 2)`` lattice (rows along y, columns along x).

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Dot centres (extra, off-lattice dots are ignored).
    rows, cols : int
    source : str
        Name of the input for messages.

    Returns
    -------
    ndarray, shape (rows, cols, 2)

    Raises
    ------
    UserInputError
        When fewer dots than ``rows * cols`` are found or they do not form that lattice
        (the message says how many were found).

    Examples
    --------
    >>> pts = np.array([[x * 10.0, y * 10.0] for y in range(3) for x in range(4)])[::-1]
    >>> order_grid(pts, 3, 4)[0, :2].tolist()
    [[0.0, 0.0], [10.0, 0.0]]
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    want = rows * cols
    if len(pts) < want:
        raise UserInputError(f"{source}: found {len(pts)} dots, fewer than the {rows}x{cols} = {want} asked for")
    tree = cKDTree(pts)
    seed = int(np.argmin(np.hypot(*(pts - np.median(pts, axis=0)).T)))
    ex, ey = _basis(pts, tree, seed)
    pitch = float(np.median(tree.query(pts, k=2)[0][:, 1]))
    pos, owner, queue = {(0, 0): pts[seed]}, {seed}, [(0, 0)]
    while queue:
        i, j = queue.pop(0)
        p = pos[(i, j)]
        for di, dj, default in ((0, 1, ex), (0, -1, -ex), (1, 0, ey), (-1, 0, -ey)):
            key = (i + di, j + dj)
            if key in pos:
                continue
            guess = _predict(pos, p, i, j, di, dj, default)
            dist, k = tree.query(guess)
            if dist < 0.3 * pitch and k not in owner:
                pos[key], _ = pts[k], owner.add(k)
                queue.append(key)
    ii = np.array([k[0] for k in pos])
    jj = np.array([k[1] for k in pos])
    shape = (ii.max() - ii.min() + 1, jj.max() - jj.min() + 1)
    if shape != (rows, cols) or len(pos) != want:
        raise UserInputError(f"{source}: found {len(pos)} dots on a lattice of {shape[0]}x{shape[1]} "
                             f"({len(pts)} dots detected); expected {rows}x{cols} = {want}")
    grid = np.empty((rows, cols, 2))
    for (i, j), p in pos.items():
        grid[i - ii.min(), j - jj.min()] = p
    return grid


def detect_grid(image: np.ndarray, rows: int, cols: int, *, polarity: str = "auto",
                source: str = "image") -> np.ndarray:
    """:func:`detect_dots` then :func:`order_grid`: the ``(rows, cols, 2)`` dot centres.

    Parameters
    ----------
    image : ndarray, shape (H, W)
        Grey image of the dot chart.
    rows, cols : int
        Dots per column and per row of the chart.
    polarity : {"auto", "dark", "light"}
        Dark dots on a light ground or the reverse (``"auto"``: from the image).
    source : str
        Name used in error messages (the image file).

    Returns
    -------
    ndarray, shape (rows, cols, 2)
        Dot centres ``(x, y)`` in pixels, row by row from the top left.

    Raises
    ------
    UserInputError
        Fewer dots than the grid needs, or dots that do not form a ``rows x cols`` lattice.
    """
    return order_grid(detect_dots(image, polarity=polarity), rows, cols, source=source)


def fit_reference_grid(grid: np.ndarray, pitch: float | None = None) -> np.ndarray:
    """The ideal square grid fitted to ordered dots (least-squares similarity transform).

    Parameters
    ----------
    grid : ndarray, shape (rows, cols, 2)
    pitch : float, optional
        Fix the spacing (pixels); default fitted.

    Returns
    -------
    ndarray, shape (rows, cols, 2)

    Examples
    --------
    >>> g = np.stack(np.meshgrid(np.arange(3) * 5.0 + 1, np.arange(2) * 5.0 + 2), -1)
    >>> bool(np.allclose(fit_reference_grid(g), g)), fit_reference_grid(g, pitch=4.0)[0, 1].tolist()
    (True, [6.0, 2.5])
    """
    rows, cols = grid.shape[:2]
    jj, ii = np.meshgrid(np.arange(cols, dtype=float), np.arange(rows, dtype=float))
    ideal = np.column_stack([jj.ravel(), ii.ravel()])
    obs = grid.reshape(-1, 2)
    mi, mo = ideal.mean(0), obs.mean(0)
    a, b = ideal - mi, obs - mo
    # complex form of a similarity: b ~ s e^{i phi} a
    za, zb = a[:, 0] + 1j * a[:, 1], b[:, 0] + 1j * b[:, 1]
    m = np.vdot(za, zb) / np.vdot(za, za)
    if pitch is not None:
        if not (np.isfinite(pitch) and pitch > 0):
            raise UserInputError(f"pitch: expected a positive number, got {pitch}", parameter="pitch")
        m = m / abs(m) * pitch
    fitted = m * za
    return (np.column_stack([fitted.real, fitted.imag]) + mo).reshape(rows, cols, 2)
