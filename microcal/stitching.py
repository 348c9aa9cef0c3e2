"""Stitching overlapping microscope images into one mosaic (microscope paper, section 4).

1. **Pairwise offsets.** For every pair of images, patches cut on a 3 x 3 grid of each
   image are searched in the other by exact normalised cross-correlation
   (:func:`microcal.matching.ncc_map`); a patch that lies in the overlap is found with a
   correlation near 1, and every such patch votes for the same integer offset. The
   offset with the most votes (at least :data:`MIN_VOTES`) among patches scoring at least
   ``min_score`` joins the pair.
2. **Global placement.** The positions of all images (the first at the origin) solve the
   weighted least-squares problem ``p_j - p_i = d_ij`` over the joined pairs (weights: the
   votes), so that a loop of pairs that does not close exactly is spread evenly; positions
   are rounded to whole pixels. Every image must be joined to the others.
3. **Blending.** Feathered seams: each image weighs its pixels by their distance to its
   border, and the mosaic is the weighted mean where images overlap.

Translation only (the microscope's stage moves without rotating).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> scene = rng.random((60, 90))
>>> tiles = [scene[:, :50], scene[5:, 35:]]
>>> result = stitch(tiles)
>>> [(o.x, o.y) for o in result.offsets], result.mosaic.shape
([(0, 0), (35, 5)], (60, 90))
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from swarmfit.errors import UserInputError

from .images import channel_stack
from .matching import ncc_map

__all__ = ["Offset", "PairOffset", "StitchResult", "pair_offset", "place", "blend", "stitch",
           "MIN_VOTES"]

#: patches that must agree on a pair's offset
MIN_VOTES = 2


@dataclass(frozen=True)
class Offset:
    """Top-left corner of an image in the mosaic, pixels.

    Attributes
    ----------
    x, y : int
        Column and row of the image's top-left pixel in the mosaic.
    """

    x: int
    y: int


@dataclass(frozen=True)
class PairOffset:
    """Image ``j``'s origin in image ``i``'s frame: ``(dx, dy)``, with its vote count.

    Attributes
    ----------
    i, j : int
        Indices of the two images.
    dx, dy : int
        Image ``j``'s origin in image ``i``'s frame, pixels.
    votes : int
        NCC patch votes for this offset.
    score : float
        Best NCC score among the patch votes for this offset.
    """

    i: int
    j: int
    dx: int
    dy: int
    votes: int
    score: float


@dataclass
class StitchResult:
    """A stitched mosaic.

    Attributes
    ----------
    mosaic : ndarray
        Float image in ``[0, 1]`` (grey or RGB, as the inputs).
    offsets : list of Offset
        Per input, in order.
    pairs : list of PairOffset
        The pairwise offsets used for the placement.
    residual_px : float
        Largest disagreement between a pair's offset and the placement, pixels.
    """

    mosaic: np.ndarray
    offsets: list[Offset]
    pairs: list[PairOffset] = field(default_factory=list)
    residual_px: float = 0.0

    @property
    def width(self) -> int:
        """Mosaic width, pixels."""
        return int(self.mosaic.shape[1])

    @property
    def height(self) -> int:
        """Mosaic height, pixels."""
        return int(self.mosaic.shape[0])


def _patch_grid(shape: tuple[int, int], frac: float) -> list[tuple[int, int, int, int]]:
    """Top-left corners and sizes of a 3 x 3 grid of patches, ``frac`` of each side."""
    h, w = shape
    ph, pw = max(8, int(h * frac)), max(8, int(w * frac))
    ys = np.linspace(0, h - ph, 3).astype(int)
    xs = np.linspace(0, w - pw, 3).astype(int)
    return [(int(y), int(x), ph, pw) for y in ys for x in xs]


def _votes(src: np.ndarray, dst: np.ndarray, frac: float, min_score: float) -> list[tuple[int, int, float]]:
    """Offsets ``(dx, dy)`` of ``src``'s origin in ``dst``'s frame voted by src's patches."""
    found = []
    for y, x, ph, pw in _patch_grid(src.shape[:2], frac):
        patch = src[y:y + ph, x:x + pw]
        if ph > dst.shape[0] or pw > dst.shape[1] or patch.std() < 1e-6:
            continue
        m = ncc_map(dst, patch)
        qy, qx = np.unravel_index(int(np.argmax(m)), m.shape)
        if m[qy, qx] >= min_score:
            found.append((int(qx - x), int(qy - y), float(m[qy, qx])))
    return found


def pair_offset(a: np.ndarray, b: np.ndarray, *, i: int = 0, j: int = 1, frac: float = 0.25,
                min_score: float = 0.9) -> PairOffset | None:
    """The offset of ``b``'s origin in ``a``'s frame, or None when they do not overlap.

    Parameters
    ----------
    a, b : ndarray, shape (H, W, C)
        Channel stacks of two images.
    i, j : int
        Their indices (recorded).
    frac : float
        Patch side as a fraction of the image side.
    min_score : float
        Least correlation of a voting patch.

    Returns
    -------
    PairOffset or None
    """
    votes = [(dx, dy, s) for dx, dy, s in _votes(b, a, frac, min_score)]
    votes += [(-dx, -dy, s) for dx, dy, s in _votes(a, b, frac, min_score)]
    if not votes:
        return None
    (dx, dy), count = Counter((dx, dy) for dx, dy, _ in votes).most_common(1)[0]
    if count < MIN_VOTES:
        return None
    score = max(s for vx, vy, s in votes if (vx, vy) == (dx, dy))
    return PairOffset(i=i, j=j, dx=dx, dy=dy, votes=count, score=score)


def _components(n: int, pairs: Sequence[PairOffset]) -> list[set[int]]:
    parent = list(range(n))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for p in pairs:
        parent[root(p.j)] = root(p.i)
    groups: dict[int, set[int]] = {}
    for k in range(n):
        groups.setdefault(root(k), set()).add(k)
    return list(groups.values())


def place(n: int, pairs: Sequence[PairOffset], names: Sequence[str] | None = None) -> tuple[np.ndarray, float]:
    """Positions ``(n, 2)`` as ``(x, y)`` from pairwise offsets, by weighted least squares.

    Parameters
    ----------
    n : int
        Number of images.
    pairs : sequence of PairOffset
    names : sequence of str, optional
        Image names for the error message.

    Returns
    -------
    positions : ndarray of int, shape (n, 2)
        Relative to the first image.
    residual : float
        Largest pair disagreement with the placement, pixels.

    Raises
    ------
    UserInputError
        When some image overlaps none of the others.
    """
    groups = _components(n, pairs)
    if len(groups) > 1:
        names = list(names) if names is not None else [f"image {k + 1}" for k in range(n)]
        alone = sorted(set(range(n)) - next(g for g in groups if 0 in g))
        raise UserInputError(f"{', '.join(names[k] for k in alone)}: no overlap found with "
                             f"{names[0]} or the images joined to it (need a shared region with "
                             f"matching detail)")
    rows = np.zeros((len(pairs) + 1, n))
    rhs = np.zeros((len(pairs) + 1, 2))
    weights = np.ones(len(pairs) + 1)
    for r, p in enumerate(pairs):
        rows[r, p.j], rows[r, p.i] = 1.0, -1.0
        rhs[r] = (p.dx, p.dy)
        weights[r] = np.sqrt(p.votes)
    rows[-1, 0], weights[-1] = 1.0, 1e3  # the first image at the origin
    sol, *_ = np.linalg.lstsq(rows * weights[:, None], rhs * weights[:, None], rcond=None)
    residual = float(np.abs(rows[:-1] @ sol - rhs[:-1]).max()) if pairs else 0.0
    return np.rint(sol - sol[0]).astype(int), residual


def _feather(h: int, w: int) -> np.ndarray:
    wy = np.minimum(np.arange(1, h + 1), np.arange(h, 0, -1)).astype(np.float64)
    wx = np.minimum(np.arange(1, w + 1), np.arange(w, 0, -1)).astype(np.float64)
    return np.minimum.outer(wy, wx)


def blend(images: Sequence[np.ndarray], positions: np.ndarray) -> tuple[np.ndarray, list[Offset]]:
    """Feathered mosaic of ``images`` placed at ``positions`` (``(x, y)`` per image).

    Parameters
    ----------
    images : sequence of ndarray
        Float images, all grey or all RGB.
    positions : ndarray of int, shape (n, 2)

    Returns
    -------
    mosaic : ndarray of float32
    offsets : list of Offset
        Each image's top-left corner in the mosaic.
    """
    pos = np.asarray(positions) - np.asarray(positions).min(axis=0)
    height = int(max(p[1] + im.shape[0] for p, im in zip(pos, images)))
    width = int(max(p[0] + im.shape[1] for p, im in zip(pos, images)))
    extra = images[0].shape[2:]
    acc = np.zeros((height, width) + extra, dtype=np.float64)
    total = np.zeros((height, width), dtype=np.float64)
    for (x, y), im in zip(pos.tolist(), images):
        h, w = im.shape[:2]
        weight = _feather(h, w)
        acc[y:y + h, x:x + w] += im * (weight[..., None] if extra else weight)
        total[y:y + h, x:x + w] += weight
    covered = total > 0
    out = np.zeros_like(acc)
    out[covered] = acc[covered] / (total[covered][:, None] if extra else total[covered])
    return out.astype(np.float32), [Offset(int(x), int(y)) for x, y in pos.tolist()]


def stitch(images: Sequence[np.ndarray], *, names: Sequence[str] | None = None,
           channel: str = "grey", min_score: float = 0.9) -> StitchResult:
    """Stitch two or more overlapping images (float, grey or RGB) into one mosaic.

    Parameters
    ----------
    images : sequence of ndarray
        At least two images of one kind (all grey or all RGB).
    names : sequence of str, optional
        File names, for error messages.
    channel : str
        What the matching compares (see :func:`microcal.images.channel_stack`).
    min_score : float
        Least correlation of a voting patch.

    Returns
    -------
    StitchResult

    Raises
    ------
    UserInputError
        Fewer than two images, grey and colour mixed, an image that overlaps no other.
    """
    names = list(names) if names is not None else [f"image {k + 1}" for k in range(len(images))]
    if len(images) < 2:
        raise UserInputError("stitch: need at least two images")
    kinds = {im.ndim for im in images}
    if len(kinds) > 1:
        grey = [n for n, im in zip(names, images) if im.ndim == 2]
        raise UserInputError(f"{grey[0]}: grey image among colour images (all inputs must have the "
                             f"same channels)")
    stacks = [channel_stack(im, channel, n) for im, n in zip(images, names)]
    pairs = [p for i in range(len(stacks)) for j in range(i + 1, len(stacks))
             if (p := pair_offset(stacks[i], stacks[j], i=i, j=j, min_score=min_score)) is not None]
    positions, residual = place(len(images), pairs, names)
    mosaic, offsets = blend(images, positions)
    return StitchResult(mosaic=mosaic, offsets=offsets, pairs=pairs, residual_px=residual)
