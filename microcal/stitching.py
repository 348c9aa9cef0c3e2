"""Stitching overlapping microscope images into one mosaic (microscope paper, section 4; issue 21).

1. **Pairwise offsets.** With ``grid=(rows, cols)`` (tiles in row-major order) and the
   tiles' ``overlap`` fraction, each tile is matched with its right and lower neighbours: the
   neighbour's strip along the shared edge, the overlap less a slack of 35 % of it deep (and
   inset by the slack across), is searched in the tile's last overlap plus slack
   (:func:`microcal.matching.match_stacks`, exact NCC, then the sub-pixel refinement of
   :mod:`microcal.subpixel`). Without a grid every pair is tried: patches cut on a 3 x 3 grid
   of each image are searched in the other by exact NCC, and the integer offset with the most
   votes (at least :data:`MIN_VOTES`) among patches scoring at least ``min_score`` is refined
   to sub-pixel on the pair's whole overlap. A pair whose refined correlation is below
   ``pair_score`` (:data:`MIN_SCORE`) is dropped.
2. **Global placement.** The positions of all tiles solve the weighted least-squares problem
   ``p_j - p_i = d_ij`` over the pairs (weights ``1 / (se^2 + 0.05^2)`` per axis from each
   pair's standard errors; along an edge without corners the refinement's 1 px, and 1 px where
   it gave none); as in Fiji's stitching, the pair with
   the largest residual is cut while it exceeds :data:`MAX_RESIDUAL` (1 px) and the tiles stay
   joined, and the rest are re-weighted by their residuals (IRLS, Huber's weights at 1.4826 x
   the median residual, at least 0.05 px), so that a bad pair that survived the correlation
   threshold is down-weighted; the first tile sits at the origin. Every tile must be joined to
   the others.
3. **Blending.** Each tile is resampled at its fractional position (cubic spline) and weighed
   by its distance to its border (linear feathering); the mosaic is the weighted mean.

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
from .matching import match_stacks, ncc_map
from .subpixel import refine_position

__all__ = ["Offset", "PairOffset", "TilePlacement", "StitchResult", "pair_offset", "grid_pairs", "place",
           "place_robust", "blend", "stitch", "MIN_VOTES", "MIN_SCORE", "SLACK",
           "MAX_RESIDUAL"]

#: patches that must agree on a pair's offset (pairs found without a grid)
MIN_VOTES = 2
#: least refined correlation of a pair kept for the placement
MIN_SCORE = 0.6
#: the grid search's slack about the expected overlap, as a fraction of the overlap
SLACK = 0.35
#: a pair whose residual exceeds this (px) after the placement is cut (if the tiles stay joined)
MAX_RESIDUAL = 1.0
_SE_UNKNOWN = 1.0    # px: the SE given to a pair whose refinement gave none (an edge, or kept on a pixel)
_SE_FLOOR = 0.05     # px: added in quadrature to a pair's SE (interpolation, model error)


@dataclass(frozen=True)
class Offset:
    """Top-left corner of an image in the mosaic, whole pixels.

    Attributes
    ----------
    x, y : int
        Column and row of the image's top-left pixel in the mosaic.
    """

    x: int
    y: int


@dataclass(frozen=True)
class PairOffset:
    """Image ``j``'s origin in image ``i``'s frame: ``(dx, dy)``, with its evidence.

    Attributes
    ----------
    i, j : int
        Indices of the two images.
    dx, dy : float
        Image ``j``'s origin in image ``i``'s frame, pixels (sub-pixel once refined).
    votes : int
        NCC patch votes for the integer offset (1 for a grid pair).
    score : float
        The correlation of the pair's overlap at the offset.
    se : float or None
        Standard error of the offset (the larger axis), pixels.
    se_xy : (float, float) or None
        Per-axis standard errors for the placement's weights (along an edge without corners,
        :data:`microcal.subpixel.EDGE_SE`).
    """

    i: int
    j: int
    dx: float
    dy: float
    votes: int
    score: float
    se: float | None = None
    se_xy: tuple[float, float] | None = None


@dataclass(frozen=True)
class TilePlacement:
    """Where one tile went.

    Attributes
    ----------
    x, y : float
        Its top-left in the mosaic, pixels (sub-pixel).
    residual_px : float
        RMS over its pairs of ``|d_ij - (p_j - p_i)|``, pixels (0 for a tile in no redundant loop).
    pairs : int
        Pairs joining it that the placement used.
    """

    x: float
    y: float
    residual_px: float
    pairs: int


@dataclass
class StitchResult:
    """A stitched mosaic.

    Attributes
    ----------
    mosaic : ndarray
        Float image in ``[0, 1]`` (grey or RGB, as the inputs).
    offsets : list of Offset
        Per input, in order: its top-left in the mosaic, rounded to whole pixels.
    pairs : list of PairOffset
        The pairwise offsets used for the placement.
    residual_px : float
        Largest disagreement between a used pair's offset and the placement, pixels.
    tiles : list of TilePlacement
        Per input: its sub-pixel position in the mosaic and its residual.
    weights : list of float
        The placement's final weight of each pair (1 = trusted fully, 0 = rejected).
    dropped : list of PairOffset
        Pairs below ``min_score``, not used.
    """

    mosaic: np.ndarray
    offsets: list[Offset]
    pairs: list[PairOffset] = field(default_factory=list)
    residual_px: float = 0.0
    tiles: list[TilePlacement] = field(default_factory=list)
    weights: list[float] = field(default_factory=list)
    dropped: list[PairOffset] = field(default_factory=list)

    @property
    def width(self) -> int:
        """Mosaic width, pixels."""
        return int(self.mosaic.shape[1])

    @property
    def height(self) -> int:
        """Mosaic height, pixels."""
        return int(self.mosaic.shape[0])


# ------------------------------------------------------------------ pairs without a grid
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


def _overlap(a_shape, b_shape, dx: int, dy: int, inset: int = 0):
    """The part of ``b`` inside ``a`` when b's origin is at ``(dx, dy)`` in a's frame, shrunk by
    ``inset``: ``(x0, y0, x1, y1)`` in b's frame, or None when too small."""
    x0, y0 = max(0, -dx) + inset, max(0, -dy) + inset
    x1, y1 = min(b_shape[1], a_shape[1] - dx) - inset, min(b_shape[0], a_shape[0] - dy) - inset
    return (x0, y0, x1, y1) if x1 - x0 >= 8 and y1 - y0 >= 8 else None


def _refine_pair(a: np.ndarray, b: np.ndarray, dx: int, dy: int):
    """The sub-pixel offset about the integer ``(dx, dy)`` on the pair's overlap: (dx, dy, ncc, se)."""
    box = _overlap(a.shape, b.shape, dx, dy, inset=3)
    if box is None:
        return float(dx), float(dy), 0.0, None, None
    x0, y0, x1, y1 = box
    template = b[y0:y1, x0:x1]
    if float(np.ptp(template)) <= 1e-6:
        return float(dx), float(dy), 0.0, None, None
    r = refine_position(a, template, x0 + dx, y0 + dy)
    se = None if r.se_x is None else max(r.se_x, r.se_y)
    return r.x - x0, r.y - y0, (0.0 if r.ncc is None else r.ncc), se, r.axis_se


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
        Refined to sub-pixel on the whole overlap (its ``score`` is the overlap's correlation).
    """
    votes = [(dx, dy, s) for dx, dy, s in _votes(b, a, frac, min_score)]
    votes += [(-dx, -dy, s) for dx, dy, s in _votes(a, b, frac, min_score)]
    if not votes:
        return None
    (dx, dy), count = Counter((dx, dy) for dx, dy, _ in votes).most_common(1)[0]
    if count < MIN_VOTES:
        return None
    fx, fy, score, se, se_xy = _refine_pair(a, b, dx, dy)
    if abs(fx - dx) > 1.5 or abs(fy - dy) > 1.5:     # the refinement left the voted pixel: keep the vote
        fx, fy, se, se_xy = float(dx), float(dy), None, None
    return PairOffset(i=i, j=j, dx=fx, dy=fy, votes=count, score=score, se=se, se_xy=se_xy)


# --------------------------------------------------------------------------- grid pairs
def _parse_neighbours(rows: int, cols: int) -> list[tuple[int, int, str]]:
    pairs = []
    for r in range(rows):
        for c in range(cols):
            k = r * cols + c
            if c + 1 < cols:
                pairs.append((k, k + 1, "right"))
            if r + 1 < rows:
                pairs.append((k, k + cols, "down"))
    return pairs


def _grid_pair(a: np.ndarray, b: np.ndarray, i: int, j: int, side: str, overlap: float) -> PairOffset | None:
    """Neighbour ``b`` (right of or below ``a``) searched about the expected overlap.

    The template is ``b``'s strip along the shared edge, ``overlap - slack`` deep and inset by
    the slack across; it lies inside ``a`` for any offset within the slack of the expected one,
    and is searched in ``a``'s last ``overlap + slack`` of the side.
    """
    if side == "down":   # the same search on the transposed tiles
        found = _grid_pair(a.transpose(1, 0, 2), b.transpose(1, 0, 2), i, j, "right", overlap)
        return None if found is None else PairOffset(i, j, found.dy, found.dx, 1, found.score, found.se,
                                                     None if found.se_xy is None else found.se_xy[::-1])
    w, hb = a.shape[1], b.shape[0]
    share = overlap * w
    slack = max(2, int(round(SLACK * share)))
    depth, x_from = int(share) - slack, max(0, int(round(w - share)) - slack)
    if depth < 4 or hb - 2 * slack < 8:
        return None
    template = b[slack:hb - slack, :depth]
    region = a[:, x_from:]
    if float(np.ptp(template)) <= 1e-6 or region.shape[1] < depth or region.shape[0] < template.shape[0]:
        return None
    m = match_stacks(template, region, "ncc", subpixel=False)
    r = refine_position(region, template, m.x, m.y)
    se = None if r.se_x is None else max(r.se_x, r.se_y)
    return PairOffset(i=i, j=j, dx=x_from + r.x, dy=r.y - slack, votes=1, score=1.0 - m.loss, se=se,
                      se_xy=r.axis_se)


def grid_pairs(stacks: Sequence[np.ndarray], rows: int, cols: int, overlap: float) -> list[PairOffset | None]:
    """The offsets of every tile's right and lower neighbour (tiles in row-major order).

    Parameters
    ----------
    stacks : sequence of ndarray, shape (H, W, C)
        Channel stacks, ``rows * cols`` of them.
    rows, cols : int
    overlap : float
        The fraction of a tile's side shared with its neighbour (the search allows
        :data:`SLACK` of it either way).

    Returns
    -------
    list of PairOffset or None
        None where the expected overlap is too small to search.
    """
    return [_grid_pair(stacks[i], stacks[j], i, j, side, overlap) for i, j, side in _parse_neighbours(rows, cols)]


# --------------------------------------------------------------------------- placement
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


def _check_joined(n: int, pairs: Sequence[PairOffset], names: Sequence[str] | None) -> None:
    groups = _components(n, pairs)
    if len(groups) > 1:
        names = list(names) if names is not None else [f"image {k + 1}" for k in range(n)]
        alone = sorted(set(range(n)) - next(g for g in groups if 0 in g))
        raise UserInputError(f"{', '.join(names[k] for k in alone)}: no overlap found with "
                             f"{names[0]} or the images joined to it (need a shared region with "
                             f"matching detail)")


def _solve(n: int, pairs: Sequence[PairOffset], weights: np.ndarray) -> np.ndarray:
    """Weighted least squares, x and y each with its own weights (``weights`` shape (pairs, 2))."""
    rows = np.zeros((len(pairs) + 1, n))
    rhs = np.zeros((len(pairs) + 1, 2))
    for r, p in enumerate(pairs):
        rows[r, p.j], rows[r, p.i] = 1.0, -1.0
        rhs[r] = (p.dx, p.dy)
    rows[-1, 0] = 1.0                               # the first image at the origin
    sol = np.zeros((n, 2))
    for axis in (0, 1):
        sw = np.sqrt(np.r_[weights[:, axis], max(float(weights.max(initial=1.0)), 1.0) * 1e3])[:, None]
        sol[:, axis] = np.linalg.lstsq(rows * sw, rhs[:, axis:axis + 1] * sw, rcond=None)[0][:, 0]
    return sol - sol[0]


def _prior(pairs: Sequence[PairOffset]) -> np.ndarray:
    """Per pair and axis ``1 / (se^2 + floor^2)``; a pair without SEs counts _SE_UNKNOWN px."""
    se = np.array([p.se_xy if p.se_xy is not None else
                   ((p.se, p.se) if p.se is not None else (_SE_UNKNOWN, _SE_UNKNOWN)) for p in pairs], dtype=float)
    return 1.0 / (se ** 2 + _SE_FLOOR ** 2)


def _residuals(pairs: Sequence[PairOffset], positions: np.ndarray) -> np.ndarray:
    return np.array([np.hypot(*(positions[p.j] - positions[p.i] - (p.dx, p.dy))) for p in pairs])


def place_robust(n: int, pairs: Sequence[PairOffset], names: Sequence[str] | None = None,
                 iterations: int = 6, max_residual: float = MAX_RESIDUAL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sub-pixel positions ``(n, 2)`` as ``(x, y)`` by weighted least squares made robust.

    First, as Fiji's stitching does, the pair with the largest residual is cut while it exceeds
    ``max_residual`` and the tiles stay joined without it (re-solving after each cut); then
    ``iterations`` re-weightings by Huber's weights of the residuals (scale 1.4826 x their median,
    at least 0.05 px) down-weight the pairs that disagree more than the rest.

    Parameters
    ----------
    n : int
        Number of images.
    pairs : sequence of PairOffset
    names : sequence of str, optional
        Image names for the error message.
    iterations : int
        Huber re-weightings.
    max_residual : float
        Residual (px) above which a pair is cut.

    Returns
    -------
    positions : ndarray of float, shape (n, 2)
        Relative to the first image.
    residuals : ndarray, shape (len(pairs),)
        ``|d_ij - (p_j - p_i)|`` per pair, pixels.
    weights : ndarray, shape (len(pairs),)
        The final robust factor of each pair, in [0, 1] (0: cut).

    Raises
    ------
    UserInputError
        When some image overlaps none of the others.

    Examples
    --------
    >>> pairs = [PairOffset(0, 1, 10.0, 0.0, 1, 1.0), PairOffset(1, 2, 10.1, 0.0, 1, 1.0),
    ...          PairOffset(0, 2, 20.0, 0.0, 1, 1.0), PairOffset(0, 2, 27.0, 0.0, 1, 1.0)]
    >>> positions, residuals, weights = place_robust(3, pairs)
    >>> positions[:, 0].round(1).tolist(), weights.round(1).tolist()
    ([0.0, 10.0, 20.0], [1.0, 1.0, 1.0, 0.0])
    """
    _check_joined(n, pairs, names)
    if not pairs:
        return np.zeros((n, 2)), np.zeros(0), np.zeros(0)
    prior = _prior(pairs)
    robust = np.ones(len(pairs))
    positions = _solve(n, pairs, prior)
    while True:                                   # cut the worst pair while it is far off
        res = np.where(robust > 0, _residuals(pairs, positions), -1.0)
        k = int(np.argmax(res))
        if res[k] <= max_residual:
            break
        trial = robust.copy()
        trial[k] = 0.0
        if len(_components(n, [p for p, w in zip(pairs, trial) if w > 0])) > 1:
            break                                 # a pair a tile hangs on alone is never cut
        robust = trial
        positions = _solve(n, pairs, prior * robust[:, None])
    kept = robust > 0
    for _ in range(iterations):
        res = _residuals(pairs, positions)
        scale = max(1.4826 * float(np.median(res[kept])), _SE_FLOOR)
        robust = np.where(kept, np.minimum(1.0, 1.345 * scale / np.maximum(res, 1e-12)), 0.0)
        positions = _solve(n, pairs, prior * robust[:, None])
    return positions, _residuals(pairs, positions), robust


def place(n: int, pairs: Sequence[PairOffset], names: Sequence[str] | None = None) -> tuple[np.ndarray, float]:
    """Whole-pixel positions ``(n, 2)`` from pairwise offsets (:func:`place_robust`, rounded).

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
        Largest pair disagreement with the (unrounded) placement, pixels.

    Raises
    ------
    UserInputError
        When some image overlaps none of the others.
    """
    positions, residuals, _ = place_robust(n, pairs, names)
    return np.rint(positions).astype(int), float(residuals.max(initial=0.0))


# ------------------------------------------------------------------------------ blending
def _feather(h: int, w: int) -> np.ndarray:
    wy = np.minimum(np.arange(1, h + 1), np.arange(h, 0, -1)).astype(np.float64)
    wx = np.minimum(np.arange(1, w + 1), np.arange(w, 0, -1)).astype(np.float64)
    return np.minimum.outer(wy, wx)


def _at_fraction(image: np.ndarray, fx: float, fy: float) -> np.ndarray:
    """``image`` resampled so that its pixel ``(0, 0)`` lands ``(fx, fy)`` px right and down."""
    if abs(fx) < 1e-6 and abs(fy) < 1e-6:
        return image
    from scipy.ndimage import shift  # only a sub-pixel placement needs it

    return shift(image.astype(np.float64), (fy, fx) + (0,) * (image.ndim - 2), order=3, mode="nearest")


def blend(images: Sequence[np.ndarray], positions: np.ndarray) -> tuple[np.ndarray, list[Offset]]:
    """Feathered mosaic of ``images`` placed at ``positions`` (``(x, y)`` per image, sub-pixel).

    Parameters
    ----------
    images : sequence of ndarray
        Float images, all grey or all RGB.
    positions : ndarray, shape (n, 2)
        Fractional positions are honoured by resampling each image (cubic spline).

    Returns
    -------
    mosaic : ndarray of float32
    offsets : list of Offset
        Each image's top-left corner in the mosaic, rounded.
    """
    pos = np.asarray(positions, dtype=np.float64)
    pos = pos - pos.min(axis=0)
    base = np.rint(pos).astype(int)
    height = int(max(b[1] + im.shape[0] for b, im in zip(base, images)))
    width = int(max(b[0] + im.shape[1] for b, im in zip(base, images)))
    extra = images[0].shape[2:]
    acc = np.zeros((height, width) + extra, dtype=np.float64)
    total = np.zeros((height, width), dtype=np.float64)
    for (x, y), (px, py), im in zip(base.tolist(), pos.tolist(), images):
        h, w = im.shape[:2]
        weight = _feather(h, w)
        placed = _at_fraction(im, px - x, py - y)
        acc[y:y + h, x:x + w] += placed * (weight[..., None] if extra else weight)
        total[y:y + h, x:x + w] += weight
    covered = total > 0
    out = np.zeros_like(acc)
    out[covered] = acc[covered] / (total[covered][:, None] if extra else total[covered])
    return np.clip(out, 0.0, 1.0).astype(np.float32), [Offset(int(x), int(y)) for x, y in base.tolist()]


# ------------------------------------------------------------------------------- stitch
def _check_grid(n: int, grid, overlap) -> None:
    if grid is None:
        if overlap is not None:
            raise UserInputError("overlap: needs --grid (the overlap of neighbours in a grid)", parameter="overlap")
        return
    rows, cols = grid
    if rows < 1 or cols < 1 or rows * cols != n:
        raise UserInputError(f"grid: {rows}x{cols} needs {rows * cols} tiles, got {n}", parameter="grid")
    if overlap is None or not 0.02 <= overlap <= 0.9:
        raise UserInputError(f"overlap: expected a fraction between 0.02 and 0.9, got {overlap}", parameter="overlap")


def stitch(images: Sequence[np.ndarray], *, names: Sequence[str] | None = None,
           channel: str = "grey", min_score: float = 0.9, grid: tuple[int, int] | None = None,
           overlap: float | None = None, pair_score: float = MIN_SCORE) -> StitchResult:
    """Stitch two or more overlapping images (float, grey or RGB) into one mosaic.

    Parameters
    ----------
    images : sequence of ndarray
        At least two images of one kind (all grey or all RGB); with ``grid``, in row-major order.
    names : sequence of str, optional
        File names, for error messages.
    channel : str
        What the matching compares (see :func:`microcal.images.channel_stack`).
    min_score : float
        Least correlation of a voting patch (pairs found without a grid).
    grid : (int, int), optional
        Rows and columns of a tile grid: only neighbours are matched, about ``overlap``.
    overlap : float, optional
        With ``grid``: the fraction of a tile's side shared with its neighbour (default 0.15).
    pair_score : float
        Least refined correlation of a pair kept for the placement (:data:`MIN_SCORE`).

    Returns
    -------
    StitchResult

    Raises
    ------
    UserInputError
        Fewer than two images, grey and colour mixed, a grid that does not fit the tiles, an image
        that overlaps no other.
    """
    names = list(names) if names is not None else [f"image {k + 1}" for k in range(len(images))]
    if len(images) < 2:
        raise UserInputError("stitch: need at least two images")
    if grid is not None and overlap is None:
        overlap = 0.15
    _check_grid(len(images), grid, overlap)
    kinds = {im.ndim for im in images}
    if len(kinds) > 1:
        grey = [n for n, im in zip(names, images) if im.ndim == 2]
        raise UserInputError(f"{grey[0]}: grey image among colour images (all inputs must have the "
                             f"same channels)")
    stacks = [channel_stack(im, channel, n) for im, n in zip(images, names)]
    if grid is not None:
        found = [p for p in grid_pairs(stacks, grid[0], grid[1], overlap) if p is not None]
    else:
        found = [p for i in range(len(stacks)) for j in range(i + 1, len(stacks))
                 if (p := pair_offset(stacks[i], stacks[j], i=i, j=j, min_score=min_score)) is not None]
    pairs = [p for p in found if p.score >= pair_score]
    dropped = [p for p in found if p.score < pair_score]
    positions, residuals, weights = place_robust(len(images), pairs, names)
    mosaic, offsets = blend(images, positions)
    origin = positions.min(axis=0)
    tiles = [_tile(k, positions[k] - origin, pairs, residuals, weights) for k in range(len(images))]
    used = weights > 0.5
    return StitchResult(mosaic=mosaic, offsets=offsets, pairs=pairs,
                        residual_px=float(residuals[used].max(initial=0.0)), tiles=tiles,
                        weights=[float(w) for w in weights], dropped=dropped)


def _tile(k: int, position: np.ndarray, pairs, residuals: np.ndarray, weights: np.ndarray) -> TilePlacement:
    mine = [r for p, r, w in zip(pairs, residuals, weights) if k in (p.i, p.j) and w > 0.5]
    rms = float(np.sqrt(np.mean(np.square(mine)))) if mine else 0.0
    return TilePlacement(x=float(position[0]), y=float(position[1]), residual_px=rms, pairs=len(mine))
