"""Template matching for image stitching (microscope paper, section 4, Table 4).

A template ``T`` (``h x w``) is searched in an image ``I`` (``H x W``) over every integer
top-left position ``(x, y)``, ``0 <= x <= W - w``, ``0 <= y <= H - h``.

Losses (section 4.2)
    ``sad``: the mean absolute difference over the template's pixels of one HSV channel
    (hue, saturation, value = the paper's "lightness"), of all three, or of the grey
    luminance: the paper's sum of absolute differences divided by ``h w C``. Hue is
    compared as a plain number, as in the paper.
    ``ncc``: one minus the zero-normalised cross-correlation of the window and the
    template (all channels together), the loss of scikit-image's ``match_template``.

Searches (:data:`METHODS`): ``sea`` (default; the exact SAD minimum, the same position as
``exhaustive``, by multilevel successive elimination), ``exhaustive``, ``pyramid``
(coarse-to-fine, not guaranteed exact), ``pso`` / ``pso-ramp`` (the paper's PSO, section 4.3,
with c2 fixed or ramped; Table 4), ``dpso`` (the golf paper's Darwinian PSO) and ``ncc`` (the
exact NCC maximum). Every search ends with a sub-pixel refinement (quadratic fits on the NCC
surface, :mod:`microcal.subpixel`: ``position`` and ``position_se``), and a swarm's best is
checked against the exact search on the same input (a worse one is replaced, and said in
``note``). How each works, and the settings taken from the paper:
``docs/microcal.md`` (Template matching and stitching).

Examples
--------
>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> image = rng.random((40, 60)).astype(np.float32)
>>> template = image[12:24, 30:45]
>>> r = match_template(template, image, channel="grey")
>>> (r.x, r.y, r.loss)
(30, 12, 0.0)
>>> r.x == match_template(template, image, method="exhaustive", channel="grey").x
True
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.signal import fftconvolve  # module level: the NCC search's time holds no import

import swarmfit
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution, execution_from_legacy
from swarmfit.rng import spawn_seeds

from .choices import MATCH_DEFAULT_METHOD, choose
from .images import channel_stack
from .repeats import run_seeded
from .subpixel import refine_position

__all__ = ["METHODS", "DEFAULT_METHOD", "MatchResult", "match_template", "match_stacks", "repeat_match", "table4",
           "sad_map", "sad_at", "ncc_map", "PSO_SETTINGS", "check_detail"]

#: the default search (see the module docstring)
DEFAULT_METHOD = MATCH_DEFAULT_METHOD

#: the microscope paper's section 4.3 PSO, c2 fixed (``pso``) or ramped (``pso-ramp``)
PSO_SETTINGS: dict[str, dict[str, Any]] = {
    "pso": {"particles": 50, "rho2": 0.9, "rho1": 0.5, "rho3": 0.0, "w": 0.9, "vmax": 0.3,
            "vmax_frac": None, "max_iter": 5000},
    "pso-ramp": {"preset": "microscope-matching"},
    "dpso": {"swarms": 5, "particles": 10, "min_particles": 5, "max_particles": 20,
             "max_iter": 5000},
}
_DPSO_STALL = 300
_SWARMS = ("pso", "pso-ramp", "dpso")
_LEVELS = (2, 6, 18)  # blocks per side of the successive elimination levels
_FULL_FRACTION = 8  # whole-map bounds while more than 1/8 of the positions survive


@dataclass
class MatchResult:
    """Where the template was found.

    Attributes
    ----------
    x, y : int
        Top-left corner of the template in the image, pixels.
    loss : float
        The method's loss there (mean absolute difference, or 1 - NCC for ``ncc``).
    nfev : int
        Loss evaluations: windows compared pixel by pixel (``sea``, ``exhaustive``,
        ``pyramid``), objective calls of the swarm (``pso``, ``dpso``: particles times
        cycles, plus the final descent), or positions scored (``ncc``).
    time_s : float
        Seconds of the search alone (reading and colour conversion excluded).
    method, channel : str
    seed : int or None
        The seed of a stochastic search.
    unique_positions : int
        Distinct positions whose loss was computed.
    position : (float, float) or None
        The sub-pixel top-left ``(x, y)`` (:func:`microcal.subpixel.refine_position`), None when
        not refined.
    position_se : (float, float) or None
        Its standard errors, pixels (None where the correlation surface gives none).
    note : str
        Empty, or what the refinement or the exact check did (a swarm's worse position replaced).
    """

    x: int
    y: int
    loss: float
    nfev: int
    time_s: float
    method: str
    channel: str
    seed: int | None = None
    unique_positions: int = 0
    position: tuple[float, float] | None = None
    position_se: tuple[float, float] | None = None
    note: str = ""

    def estimate(self):
        """The match for :func:`swarmfit.fit_report.fit_report` (``microcal match --report``): the
        sub-pixel top-left corner ``x``, ``y`` with its standard errors (the whole-pixel one,
        without, where it was not refined).

        Returns
        -------
        swarmfit.fit_report.Estimate

        Examples
        --------
        >>> from swarmfit.fit_report import fit_report
        >>> r = MatchResult(3, 4, 0.1, 10, 0.0, "sea", "value", position=(3.2, 4.1), position_se=(0.05, 0.04))
        >>> fit_report(r.estimate()).splitlines()[-1]
        '    y:  4.1 +/- 0.04 (0.98%)  90% [4.03421, 4.16579]'
        """
        from swarmfit.fit_report import Estimate

        info = [("method", self.method), ("channel", self.channel), ("seed", self.seed), ("loss", f"{self.loss:.6g}"),
                ("evaluations", self.nfev), ("whole pixel", f"({self.x}, {self.y})")]
        if self.note:
            info.append(("note", self.note))
        refined = self.position is not None
        se = None if self.position_se is None else [float(v) for v in self.position_se]
        return Estimate(["x", "y"], list(self.position) if refined else [self.x, self.y], se if refined else None,
                        None, info)

    def to_json_dict(self) -> dict[str, Any]:
        """The fields as plain JSON values.

        Returns
        -------
        dict
            Every field by name, ``time_s`` as ``fit_time_s`` (what the JSON outputs call it).
        """
        return {("fit_time_s" if k == "time_s" else k): v for k, v in asdict(self).items()}


# ------------------------------------------------------------------ the loss
def check_detail(stack: np.ndarray, where: str, channel: str = "value") -> None:
    """Refuse a template or image without detail in the compared channel.

    A flat template (or a flat image) gives every position the same loss: the position found
    would be an arbitrary one (the first, or wherever the swarm stopped). Flat means the channel
    varies by at most 1e-6 (a 16-bit grey level is 1.5e-5); the hue of grey pixels is flat.

    Parameters
    ----------
    stack : ndarray, shape (h, w, C)
        The channel stack (:func:`microcal.images.channel_stack`).
    where : str
        The file, for messages.
    channel : str
        The channel compared, for messages.

    Raises
    ------
    UserInputError
        Naming the file and the channel.

    Examples
    --------
    >>> check_detail(np.full((8, 8, 1), 0.5, np.float32), "t.png")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: t.png: no detail in the value channel (every pixel 0.5): it matches ...
    """
    values = np.asarray(stack, dtype=float)
    if values.size and float(np.ptp(values)) <= 1e-6:
        raise UserInputError(f"{where}: no detail in the {channel} channel (every pixel {values.flat[0]:.3g}): "
                             f"it matches everywhere equally")


def _check_sizes(image: np.ndarray, template: np.ndarray) -> None:
    if image.shape[2] != template.shape[2]:
        raise UserInputError(f"template has {template.shape[2]} channels, image has {image.shape[2]}")
    h, w = template.shape[:2]
    if h > image.shape[0] or w > image.shape[1]:
        raise UserInputError(f"template ({w}x{h} px) is larger than the image "
                             f"({image.shape[1]}x{image.shape[0]} px)")


def sad_at(image: np.ndarray, template: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """Sum of absolute differences of the template and the windows at ``(ys, xs)``.

    Parameters
    ----------
    image, template : ndarray, shape (H, W, C) and (h, w, C)
        Channel stacks (:func:`microcal.images.channel_stack`).
    ys, xs : array of int
        Top-left positions.

    Returns
    -------
    ndarray of float64, the SAD per position (summed in float64)

    Examples
    --------
    >>> img = np.arange(12.0).reshape(3, 4, 1)
    >>> sad_at(img, img[1:, 1:3], np.array([1, 0]), np.array([1, 0])).tolist()
    [0.0, 20.0]
    """
    h, w = template.shape[:2]
    buf = np.empty(template.shape, dtype=np.result_type(image, template))
    out = np.empty(len(ys), dtype=np.float64)
    for k, (y, x) in enumerate(zip(np.asarray(ys).tolist(), np.asarray(xs).tolist())):
        np.subtract(image[y:y + h, x:x + w], template, out=buf)
        out[k] = np.abs(buf, out=buf).sum(dtype=np.float64)
    return out


def sad_map(image: np.ndarray, template: np.ndarray) -> np.ndarray:
    """The SAD of every position, shape ``(H - h + 1, W - w + 1)``: the brute force.

    One whole-map operation per template pixel; each template row is summed in the
    working precision, the rows in float64.

    Parameters
    ----------
    image, template : ndarray, shape (H, W, C) and (h, w, C)

    Returns
    -------
    ndarray of float64

    Examples
    --------
    >>> img = np.arange(12.0).reshape(3, 4, 1)
    >>> m = sad_map(img, img[1:, 1:3])
    >>> m.shape, int(m.argmin()), float(m.min())
    ((2, 3), 4, 0.0)
    """
    h, w, c = template.shape
    ph, pw = image.shape[0] - h + 1, image.shape[1] - w + 1
    dtype = np.result_type(image, template)
    out = np.zeros((ph, pw), dtype=np.float64)
    row = np.empty((ph, pw, c), dtype=dtype)
    buf = np.empty((ph, pw, c), dtype=dtype)
    for dy in range(h):
        row[...] = 0
        for dx in range(w):
            np.subtract(image[dy:dy + ph, dx:dx + pw], template[dy, dx], out=buf)
            row += np.abs(buf, out=buf)
        out += row.sum(axis=2, dtype=np.float64)
    return out


def ncc_map(image: np.ndarray, template: np.ndarray) -> np.ndarray:
    """Zero-normalised cross-correlation of the template with every window.

    All channels form one vector, as scikit-image's ``match_template`` does for a
    template with the image's channel depth; a flat window or template scores 0.

    Parameters
    ----------
    image, template : ndarray, shape (H, W, C) and (h, w, C)

    Returns
    -------
    ndarray of float64, shape (H - h + 1, W - w + 1), values in [-1, 1]

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> img = rng.random((20, 30, 1))
    >>> m = ncc_map(img, img[5:12, 8:20])
    >>> [int(v) for v in np.unravel_index(m.argmax(), m.shape)], round(float(m.max()), 6)
    ([5, 8], 1.0)
    """
    h, w, c = template.shape
    n = h * w * c
    centred = template - template.mean()
    num = sum(fftconvolve(image[..., k], centred[::-1, ::-1, k], mode="valid") for k in range(c))
    s1 = _box_sums(_integral(image), h, w).sum(axis=2)
    s2 = _box_sums(_integral(image * image), h, w).sum(axis=2)
    var_window = np.maximum(s2 - s1 * s1 / n, 0.0)
    den = np.sqrt(var_window * float((centred * centred).sum()))
    ok = den > 1e-12 * max(n, 1)
    out = np.zeros_like(num)
    out[ok] = num[ok] / den[ok]
    return np.clip(out, -1.0, 1.0)


# ------------------------------------------------------ successive elimination
def _integral(image: np.ndarray) -> np.ndarray:
    """Integral image with a zero first row and column, shape (H + 1, W + 1, C)."""
    s = np.zeros((image.shape[0] + 1, image.shape[1] + 1, image.shape[2]), dtype=np.float64)
    np.cumsum(np.cumsum(image, axis=0, dtype=np.float64), axis=1, out=s[1:, 1:])
    return s


def _box_sums(s: np.ndarray, bh: int, bw: int) -> np.ndarray:
    """Sums of every ``bh x bw`` box from an integral image, shape (H-bh+1, W-bw+1, C)."""
    return s[bh:, bw:] - s[:-bh, bw:] - s[bh:, :-bw] + s[:-bh, :-bw]


def _blocks(h: int, w: int, per_side: int) -> list[tuple[int, int, int, int]]:
    """A ``per_side x per_side`` partition of the template (capped by its size)."""
    ey = np.linspace(0, h, min(per_side, h) + 1).astype(int)
    ex = np.linspace(0, w, min(per_side, w) + 1).astype(int)
    return [(int(y0), int(y1 - y0), int(x0), int(x1 - x0))
            for y0, y1 in zip(ey[:-1], ey[1:]) for x0, x1 in zip(ex[:-1], ex[1:])]


def _bound_full(s_img: np.ndarray, s_tpl: np.ndarray, blocks, ph: int, pw: int) -> np.ndarray:
    """The block lower bound at every position (whole-map slices; for many survivors)."""
    bound = np.zeros((ph, pw), dtype=np.float64)
    boxes: dict[tuple[int, int], np.ndarray] = {}
    for oy, bh, ox, bw in blocks:
        if (bh, bw) not in boxes:
            boxes[(bh, bw)] = _box_sums(s_img, bh, bw)
        t = _box_sums(s_tpl[oy:oy + bh + 1, ox:ox + bw + 1], bh, bw)[0, 0]
        bound += np.abs(boxes[(bh, bw)][oy:oy + ph, ox:ox + pw] - t).sum(axis=2)
    return bound


def _bound_at(s_img: np.ndarray, s_tpl: np.ndarray, blocks, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """Each block's lower bound at the positions ``(ys, xs)``, shape (len(blocks), n).

    The four corners of every window block are gathered from the flattened integral
    image with one ``take`` each (flat indices: a base per block and position plus the
    block's corner offsets).
    """
    stride = s_img.shape[1]
    flat = s_img.reshape(-1, s_img.shape[2])
    oy, bh, ox, bw = (np.array(v)[:, None] for v in zip(*blocks))
    base = (ys[None, :] + oy) * stride + (xs[None, :] + ox)
    down, right = bh * stride, bw

    def corners(values: np.ndarray, index: np.ndarray) -> np.ndarray:
        return (np.take(values, index + down + right, axis=0) - np.take(values, index + right, axis=0)
                - np.take(values, index + down, axis=0) + np.take(values, index, axis=0))

    win = corners(flat, base)
    tpl = s_tpl[oy + bh, ox + bw] - s_tpl[oy, ox + bw] - s_tpl[oy + bh, ox] + s_tpl[oy, ox]
    diff = np.abs(np.subtract(win, tpl, out=win), out=win)
    total = diff[..., 0].copy()
    for k in range(1, diff.shape[2]):  # a few channels: slice adds beat a reduce on the last axis
        total += diff[..., k]
    return total


def _row_sad(image: np.ndarray, template: np.ndarray, ys: np.ndarray, xs: np.ndarray,
             r0: int, r1: int) -> np.ndarray:
    """SAD over template rows ``r0:r1`` at the positions ``(ys, xs)``."""
    return sad_at(image[r0:], template[r0:r1], ys, xs)


def _search_sea(image: np.ndarray, template: np.ndarray) -> tuple[int, int, float, int, int]:
    h, w, c = template.shape
    ph, pw = image.shape[0] - h + 1, image.shape[1] - w + 1
    s_img, s_tpl = _integral(image), _integral(template)
    tol = 1e-9 * h * w * c  # integral-image rounding, far below any real SAD difference
    level = _blocks(h, w, 1)
    bound = _bound_full(s_img, s_tpl, level, ph, pw).ravel()
    survivors = np.arange(ph * pw)
    first = int(np.argmin(bound))
    best = float(sad_at(image, template, [first // pw], [first % pw])[0])
    nfev = 1
    survivors, per_block = survivors[bound <= best + tol], None
    for per_side in _LEVELS:
        blocks = _blocks(h, w, per_side)
        if survivors.size <= 16 or len(blocks) * 32 > h * w:
            break  # the pixel-by-pixel comparison of the survivors is cheaper than more levels
        level = blocks
        per_block = _bound_at(s_img, s_tpl, level, survivors // pw, survivors % pw)
        total = per_block.sum(axis=0)
        lead = int(survivors[int(np.argmin(total))])  # the likeliest match tightens the best
        best = min(best, float(sad_at(image, template, [lead // pw], [lead % pw])[0]))
        nfev += 1
        keep = total <= best + tol
        survivors, per_block = survivors[keep], per_block[:, keep]
    # partial distance elimination, block row by block row: exact SAD of the rows done
    # plus the block bounds of the rows to come
    if per_block is None:
        level = _blocks(h, w, 1)
        per_block = _bound_at(s_img, s_tpl, level, survivors // pw, survivors % pw)
    row_edges = sorted({oy for oy, _, _, _ in level} | {h})
    row_of = np.searchsorted(row_edges, [oy for oy, _, _, _ in level], side="right") - 1
    rest = np.zeros((len(row_edges) - 1, survivors.size))
    np.add.at(rest, row_of, per_block)
    done = np.zeros(survivors.size)
    for r in range(len(row_edges) - 1):
        done += _row_sad(image, template, survivors // pw, survivors % pw, row_edges[r], row_edges[r + 1])
        nfev += 0 if r else survivors.size
        keep = done + rest[r + 1:].sum(axis=0) <= best + tol
        survivors, done, rest = survivors[keep], done[keep], rest[:, keep]
    k = int(np.argmin(done))  # survivors stay in row-major order: ties go to the first
    i = int(survivors[k])
    return i % pw, i // pw, float(done[k]), nfev, nfev


# ------------------------------------------------------------- other searches
def _search_exhaustive(image, template):
    m = sad_map(image, template)
    y, x = np.unravel_index(int(np.argmin(m)), m.shape)
    return int(x), int(y), float(m[y, x]), m.size, m.size


def _search_ncc(image, template):
    m = ncc_map(image, template)
    y, x = np.unravel_index(int(np.argmax(m)), m.shape)
    return int(x), int(y), float(1.0 - m[y, x]), m.size, m.size


def _pyramid(image: np.ndarray, template: np.ndarray, min_side: int = 12):
    from skimage.transform import downscale_local_mean  # heavy; only the pyramid uses it

    levels = [(image, template)]
    while min(levels[-1][1].shape[:2]) >= 2 * min_side and levels[-1][0].shape[0] >= 4:
        img, tpl = levels[-1]
        levels.append((downscale_local_mean(img, (2, 2, 1)), downscale_local_mean(tpl, (2, 2, 1))))
    return levels[::-1]


def _search_pyramid(image, template, keep: int = 5, radius: int = 2):
    levels = _pyramid(image, template)
    coarse = sad_map(*levels[0])
    order = np.argsort(coarse, axis=None, kind="stable")[:keep]
    cands = [(int(i // coarse.shape[1]), int(i % coarse.shape[1])) for i in order]
    nfev = coarse.size
    for img, tpl in levels[1:]:
        ph, pw = img.shape[0] - tpl.shape[0] + 1, img.shape[1] - tpl.shape[1] + 1
        pts = {(min(max(2 * y + dy, 0), ph - 1), min(max(2 * x + dx, 0), pw - 1))
               for y, x in cands for dy in range(-radius, radius + 2) for dx in range(-radius, radius + 2)}
        ys, xs = (np.array(v) for v in zip(*sorted(pts)))
        vals = sad_at(img, tpl, ys, xs)
        nfev += vals.size
        order = np.argsort(vals, kind="stable")[:keep]
        cands = [(int(ys[k]), int(xs[k])) for k in order]
    y, x = cands[0]
    return x, y, float(sad_at(image, template, [y], [x])[0]), nfev, nfev


class _LatticeLoss:
    """The SAD at rounded positions of ``[0, 1]^2``, each position computed once."""

    def __init__(self, image: np.ndarray, template: np.ndarray):
        self.image, self.template = image, template
        self.ph = image.shape[0] - template.shape[0] + 1
        self.pw = image.shape[1] - template.shape[1] + 1
        self.cache = np.full(self.ph * self.pw, np.nan)

    def index(self, u: np.ndarray) -> np.ndarray:
        x = np.rint(np.clip(u[:, 0], 0, 1) * (self.pw - 1)).astype(np.intp)
        y = np.rint(np.clip(u[:, 1], 0, 1) * (self.ph - 1)).astype(np.intp)
        return y * self.pw + x

    def values(self, flat: np.ndarray) -> np.ndarray:
        missing = np.unique(flat[np.isnan(self.cache[flat])])
        if missing.size:
            self.cache[missing] = sad_at(self.image, self.template, missing // self.pw, missing % self.pw)
        return self.cache[flat]

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return self.values(self.index(np.atleast_2d(u)))

    @property
    def unique(self) -> int:
        return int(np.count_nonzero(~np.isnan(self.cache)))


def _descend(loss: _LatticeLoss, flat: int) -> tuple[int, int]:
    """Move to the best of the 8 neighbours until none is better; returns (flat, evals)."""
    evals = 0
    current = float(loss.values(np.array([flat]))[0])
    while True:
        y, x = divmod(flat, loss.pw)
        nb = [(y + dy) * loss.pw + (x + dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)
              if (dy or dx) and 0 <= y + dy < loss.ph and 0 <= x + dx < loss.pw]
        if not nb:
            return flat, evals
        vals = loss.values(np.array(nb, dtype=np.intp))
        evals += len(nb)
        k = int(np.argmin(vals))
        if vals[k] >= current:
            return flat, evals
        flat, current = nb[k], float(vals[k])


def _search_swarm(image, template, method: str, seed, cycles: int | None):
    loss = _LatticeLoss(image, template)
    name = "dpso" if method == "dpso" else "pso"
    stagnation = _DPSO_STALL * 50 if method == "dpso" else None
    options = dict(PSO_SETTINGS[method])
    if cycles is not None:
        options["max_iter"] = int(cycles)
    result = swarmfit.minimize(loss, [(0.0, 1.0), (0.0, 1.0)], method=name, seed=seed,
                               options=options, stagnation=stagnation)
    if result.stop_reason == "interrupted":   # Ctrl-C: no position found (and no run saved as finished)
        raise KeyboardInterrupt
    flat, extra = _descend(loss, int(loss.index(result.x[None, :])[0]))
    return (flat % loss.pw, flat // loss.pw, float(loss.cache[flat]), int(result.nfev) + extra,
            loss.unique, result.seed)


def _exact(search):
    """A search without randomness as a :data:`METHODS` entry (no seed, no cycles)."""
    def run(image, template, method, seed, cycles):
        return (*search(image, template), None)

    run.__name__ = run.__qualname__ = search.__name__
    run.__doc__ = search.__doc__
    return run


#: the searches, name -> ``fn(image, template, method, seed, cycles) -> (x, y, loss, nfev, unique, seed)``;
#: the names are :data:`microcal.choices.MATCH_METHODS`
METHODS = {"sea": _exact(_search_sea), "exhaustive": _exact(_search_exhaustive), "pyramid": _exact(_search_pyramid),
           "pso": _search_swarm, "pso-ramp": _search_swarm, "dpso": _search_swarm, "ncc": _exact(_search_ncc)}


# --------------------------------------------------------------------- entry
def match_stacks(template: np.ndarray, image: np.ndarray, method: str = DEFAULT_METHOD, *,
                 seed: int | np.random.Generator | None = None, channel: str = "",
                 cycles: int | None = None, subpixel: bool = True, check: bool = True) -> MatchResult:
    """Search channel stacks (see :func:`microcal.images.channel_stack`) with ``method``.

    Parameters
    ----------
    template, image : ndarray, shape (h, w, C) and (H, W, C)
    method : str
        One of :data:`METHODS`.
    seed : int or Generator, optional
        For the swarm searches.
    channel : str
        Recorded in the result.
    cycles : int, optional
        Swarm cycles (default: the paper's I_max = 5000); the ``pso-ramp`` schedule
        spans them.
    subpixel : bool
        End with the sub-pixel refinement (:func:`microcal.subpixel.refine_position`).
    check : bool
        A swarm search's best is checked against the exact search (``sea``) on the same input;
        a worse one is replaced by the exact position and ``note`` says so. False keeps the
        swarm's own answer (the paper's Table 4 counts them).

    Returns
    -------
    MatchResult
        ``time_s`` covers the search, the check and the refinement.

    Examples
    --------
    >>> img = np.random.default_rng(2).random((30, 40, 1))
    >>> r = match_stacks(img[4:16, 9:25], img)
    >>> (r.x, r.y), tuple(round(v, 2) for v in r.position)
    ((9, 4), (9.0, 4.0))
    """
    search = choose(METHODS, method)
    _check_sizes(image, template)
    if cycles is not None and (not float(cycles).is_integer() or cycles < 2):
        raise UserInputError(f"cycles: expected an integer of at least 2, got {cycles!r}", parameter="cycles")
    start = time.perf_counter()
    x, y, loss, nfev, unique, run_seed = search(image, template, method, seed, cycles)
    note = ""
    if check and method in _SWARMS:
        x, y, loss, note = _exact_check(image, template, method, x, y, loss)
    position = se = None
    if subpixel:
        refined = refine_position(image, template, x, y)
        position, note = (refined.x, refined.y), "; ".join(v for v in (note, refined.note) if v)
        se = None if refined.se_x is None else (refined.se_x, refined.se_y)
    elapsed = time.perf_counter() - start
    if method != "ncc":
        loss /= template.size
    return MatchResult(x=int(x), y=int(y), loss=float(loss), nfev=int(nfev), time_s=elapsed,
                       method=method, channel=channel, seed=run_seed, unique_positions=int(unique),
                       position=position, position_se=se, note=note)


def _exact_check(image, template, method: str, x: int, y: int, loss: float):
    """The exact SAD search on the same input; its position where the swarm's best is worse."""
    ex, ey, exact, _, _ = _search_sea(image, template)
    if exact < loss - 1e-9 * template.size:
        n = template.size
        return ex, ey, exact, (f"{method}: its best ({x}, {y}), loss {loss / n:.5g}, is worse than the exact "
                               f"search's ({ex}, {ey}), loss {exact / n:.5g}: the exact position is reported")
    return x, y, loss, ""


def match_template(template: np.ndarray, image: np.ndarray, *, method: str = DEFAULT_METHOD,
                   channel: str = "value", seed: int | np.random.Generator | None = None,
                   cycles: int | None = None, subpixel: bool = True, check: bool = True) -> MatchResult:
    """Find ``template`` in ``image`` (float images in ``[0, 1]``, grey or RGB).

    Parameters
    ----------
    template, image : ndarray
        Grey ``(h, w)`` / ``(H, W)`` or RGB ``(..., 3)``, both of the same kind.
    method : str
        One of :data:`METHODS` (default ``"sea"``, the exact SAD minimiser).
    channel : {"hue", "saturation", "value", "hsv", "grey"}
        What the loss compares (default ``value``, the paper's lightness).
    seed : int or Generator, optional
        For the swarm searches.
    cycles : int, optional
        Swarm cycles (default 5000, the paper's I_max).
    subpixel, check : bool
        As :func:`match_stacks`.

    Returns
    -------
    MatchResult
        ``x``, ``y`` on whole pixels, ``position`` sub-pixel with ``position_se``; ``time_s``
        excludes the colour conversion.

    Raises
    ------
    UserInputError
        Unknown method or channel, a template larger than the image, grey and colour mixed.
    """
    t, i = np.asarray(template), np.asarray(image)
    if (t.ndim == 3) != (i.ndim == 3):
        raise UserInputError(f"template has {1 if t.ndim == 2 else t.shape[2]} channels, "
                             f"image has {1 if i.ndim == 2 else i.shape[2]}")
    return match_stacks(channel_stack(t, channel, "template"), channel_stack(i, channel, "image"),
                        method, seed=seed, channel=channel, cycles=cycles, subpixel=subpixel, check=check)


def repeat_match(template: np.ndarray, image: np.ndarray, method: str = DEFAULT_METHOD, runs: int = 10, *,
                 seed: int | None = 0, channel: str = "", cycles: int | None = None,
                 execution: Execution | None = None, checkpoint: Any = None) -> list[MatchResult]:
    """The search repeated over ``runs`` derived seeds (:func:`swarmfit.rng.spawn_seeds`), each run a
    unit of :func:`swarmfit.runner.run_units` (the exact searches give one answer, timed anew).

    Parameters
    ----------
    template, image, method, channel, cycles
        As :func:`match_stacks` (channel stacks).
    runs : int
    seed : int or None
        Study seed (None: 0).
    execution : swarmfit.execution.Execution, optional
        Where the runs go: executor, workers, scheduler, progress bar.
    checkpoint : swarmfit.runner.Checkpoint, optional
        Saves each finished run.

    Returns
    -------
    list of MatchResult
        In run order; a swarm search's ``seed`` is its run's seed.

    Examples
    --------
    >>> img = np.random.default_rng(0).random((40, 50, 1))
    >>> rs = repeat_match(img[5:15, 7:19], img, "pso", runs=2, seed=1, cycles=20)
    >>> len(rs), rs[0].seed != rs[1].seed
    (2, True)
    """
    execution = execution_from_legacy("microcal.matching.repeat_match", execution)
    choose(METHODS, method)
    per_run = [(template, image, method, s, channel, cycles) for s in spawn_seeds(0 if seed is None else seed, runs)]
    return run_seeded(_match_run, per_run, execution, checkpoint, desc="match runs")


def _match_run(template, image, method: str, seed, channel: str, cycles) -> MatchResult:
    """One seeded search (a unit of the runner: module-level, its own seed)."""
    return match_stacks(template, image, method, seed=seed, channel=channel, cycles=cycles)

def table4(template: np.ndarray, image: np.ndarray, truth: tuple[int, int], *, runs: int = 10,
           seed: int = 0, channel: str = "value", cycles: int | None = None):
    """The paper's Table 4: seeded PSO runs with c2 fixed against c2 variable.

    Microscope paper, section 4.3.1, Table 4 (experiment 1: 10 runs, ground truth
    (258, 112), about 365 ms per run). Run ``k`` of both searches uses the same seed.

    Parameters
    ----------
    template, image : ndarray
        Float images (grey or RGB).
    truth : (int, int)
        The template's true top-left ``(x, y)``.
    runs : int
        Seeded runs per search.
    seed : int
        Study seed; run seeds derive from it (:func:`swarmfit.rng.spawn_seeds`).
    channel : str
        The loss's channel (default value, the paper's lightness).
    cycles : int, optional
        Swarm cycles (default 5000, the paper's I_max).

    Returns
    -------
    pandas.DataFrame
        One row per run: ``run``, ``seed``, ``fixed_x``, ``fixed_y``, ``fixed_ms``,
        ``variable_x``, ``variable_y``, ``variable_ms``, ``fixed_exact``, ``variable_exact``.
    """
    import pandas as pd  # heavy; only the table needs it

    t, i = channel_stack(template, channel, "template"), channel_stack(image, channel, "image")
    rows = []
    for k, s in enumerate(spawn_seeds(seed, runs), start=1):
        fixed = match_stacks(t, i, "pso", seed=s, channel=channel, cycles=cycles, subpixel=False, check=False)
        ramp = match_stacks(t, i, "pso-ramp", seed=s, channel=channel, cycles=cycles, subpixel=False,
                            check=False)
        rows.append({"run": k, "seed": s, "fixed_x": fixed.x, "fixed_y": fixed.y,
                     "fixed_ms": fixed.time_s * 1e3, "variable_x": ramp.x, "variable_y": ramp.y,
                     "variable_ms": ramp.time_s * 1e3,
                     "fixed_exact": (fixed.x, fixed.y) == tuple(truth),
                     "variable_exact": (ramp.x, ramp.y) == tuple(truth)})
    return pd.DataFrame(rows)
