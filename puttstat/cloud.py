"""Point clouds of one putting stroke: CSV read/write, pixels -> cm, origin at address
(the strokes of a whole track: :mod:`puttstat.segmentation`).

A *cloud* is what the golf paper (Sect. 4, Fig. 4) calls the point cloud: the putter's
horizontal position per frame, with gaps where the marker was not found. Frames are
integers (frame 0 is the last address frame before the backswing); ``source_frame`` is
the frame index in the original recording.

CSV format (written by :func:`write_cloud`, read by :func:`read_cloud`)::

    # fps: 210                    <- the frame rate travels with the data (first line)
    frame,source_frame,x_px,y_px,x_cm
    0,118,241.532100,180.112000,0.000000
    1,119,,,                      <- marker not found: empty cells, never interpolated

Only ``frame`` and ``x_cm`` are required to read a cloud; other columns are ignored
(``source_frame`` is kept when present). Lines starting with ``#`` before the header are
comments (``pandas.read_csv(path, comment="#")`` reads the file as it is); the comment
``# fps: F`` gives the recording's frame rate. Every reader takes the frame rate from the file
first: an explicit ``fps`` that disagrees with the file's is an error naming both, and a file
without the comment (another tool's cloud) is read at ``default_fps`` (210, the paper's camera),
which :attr:`Cloud.fps_note` says.
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from swarmfit.csvio import LARGEST_MAGNITUDE, check_magnitude, check_unique_columns
from swarmfit.errors import InputFileNotFound, UserInputError
from swarmfit.io import atomic_path, is_stream, read_text_input, stream_name

from .model import DEFAULT_FPS, check_fps, positive_number

__all__ = [
    "Cloud",
    "read_cloud",
    "write_cloud",
    "CLOUD_COLUMNS",
    "DEFAULT_FPS",
    "FPS_COMMENT",
    "agree_fps",
    "MAX_FRAME",
    "PX_PER_CM_RANGE",
    "px_per_cm_from_reference",
    "check_px_per_cm",
]

#: columns written by :func:`write_cloud`, in order
CLOUD_COLUMNS = ("frame", "source_frame", "x_px", "y_px", "x_cm")

#: the header comment that carries a cloud's frame rate (the first line of every cloud file)
FPS_COMMENT = "# fps:"

#: the largest ``frame`` of a cloud: frames count from the stroke's address and a stroke
#: lasts about a second (200-400 frames at 210 fps); 100000 frames is 8 minutes at 210 fps.
#: Beyond, a frame number cannot be a stroke's, and the fit's phase search (a grid of 4 points
#: per frame up to the last frame) would not fit in memory or overflow int64
MAX_FRAME = 100_000

#: the largest ``source_frame`` (a frame of the recording): every integer up to it is exact
#: in a float and in int64
_MAX_SOURCE_FRAME = 2.0 ** 53

#: image scales accepted (pixels per cm in the stroke plane): a putt (+-30 cm) spans a few
#: pixels at 0.01 px/cm (1 m per pixel) and no camera's frame holds it at 10000 px/cm (1 um per
#: pixel); outside, the positions in cm overflow or round to 0 (a typo such as 2e-30 is named)
PX_PER_CM_RANGE = (0.01, 10_000.0)


@dataclass
class Cloud:
    """One stroke's point cloud: ``x_cm`` (relative to address) at integer ``frame``.

    Only frames where the marker was detected are held; missing frames are simply
    absent (gaps in ``frame``).

    Examples
    --------
    >>> c = Cloud(frame=np.array([0, 1, 3]), x_cm=np.array([0.0, -0.5, -1.5]))
    >>> len(c), bool(c.t[-1] == 3 / 210)
    (3, True)

    Attributes
    ----------
    frame : ndarray of int
        Frames with a detection (0 = address).
    x_cm : ndarray
        Positions relative to address, cm (backswing negative).
    source_frame : ndarray of int or None
        The frames in the recording, when known.
    fps : float
        Frame rate.
    fps_source : str
        Where ``fps`` came from: ``"file"`` (its ``# fps:`` line), ``"given"`` (the caller's
        ``fps``, the file having none), ``"default"`` (neither) or ``""`` (made in memory).
    path : Path or None
        The CSV it was read from.
    name : str
        Label for messages.
    meta : dict
        More details (the detection's settings, for instance).
    """

    frame: np.ndarray
    x_cm: np.ndarray
    source_frame: np.ndarray | None = None
    fps: float = DEFAULT_FPS
    path: Path | None = None
    name: str = ""
    meta: dict = field(default_factory=dict)
    fps_source: str = ""

    def __post_init__(self) -> None:
        self.frame = np.asarray(self.frame, dtype=np.int64)
        self.x_cm = np.asarray(self.x_cm, dtype=float)
        if self.source_frame is not None:
            self.source_frame = np.asarray(self.source_frame, dtype=np.int64)
        if self.frame.shape != self.x_cm.shape or self.frame.ndim != 1:
            raise ValueError("Cloud: frame and x_cm must be 1-D arrays of the same length")
        if not self.name and self.path is not None:
            self.name = Path(self.path).stem

    def __len__(self) -> int:
        return int(self.frame.size)

    @property
    def fps_note(self) -> str:
        """The note for a cloud read without a ``# fps:`` line at the default rate, else ``""``."""
        if self.fps_source != "default":
            return ""
        return f"{self.path or self.name}: no '{FPS_COMMENT}' line; assuming {self.fps:g} fps (use --fps)"

    @property
    def t(self) -> np.ndarray:
        """Time in seconds, ``frame / fps``."""
        return self.frame / float(self.fps)


# --------------------------------------------------------------------------- reading
def _parse_number(text: str, *, where: str, column: str, integer: bool, largest: float = LARGEST_MAGNITUDE,
                  path: Path | None = None, row: int = 0) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UserInputError(f"{where}: {column} is not a number: {text!r}") from None
    if not math.isfinite(value):
        raise UserInputError(f"{where}: {column} is not finite: {text!r}")
    check_magnitude([value], str(path) if path is not None else where, [column], largest=largest, first_row=row)
    if integer and value != int(value):
        raise UserInputError(f"{where}: {column} is not an integer: {text!r}")
    return value


def _open_rows(path: Path, stream=None) -> tuple[list[str], list[list[str]]]:
    """The leading ``#`` comment lines and the CSV rows after them (of ``stream`` when given)."""
    if stream is not None:
        return _split_rows(read_text_input(stream, "CSV file", encoding="utf-8-sig")[1])
    if path.is_symlink() and not path.exists():
        raise InputFileNotFound(f"{path}: dangling link to {os.readlink(path)}")
    if not path.exists():
        raise InputFileNotFound(f"{path}: no such file")
    if path.is_dir():
        raise UserInputError(f"{path}: is a folder, expected a CSV file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise UserInputError(f"{path}: not a text CSV file") from None
    return _split_rows(text)


def _split_rows(text: str) -> tuple[list[str], list[list[str]]]:
    lines = text.splitlines()
    n = 0
    while n < len(lines) and lines[n].lstrip().startswith("#"):
        n += 1
    return lines[:n], list(csv.reader(lines[n:]))


def _fps_in_comments(comments: list[str], path: Path) -> float | None:
    """The frame rate of a ``# fps: F`` line among ``comments`` (None without one)."""
    found = None
    for line_no, line in enumerate(comments, start=1):
        key, sep, value = line.lstrip().lstrip("#").partition(":")
        if not sep or key.strip().lower() != "fps":
            continue
        fps = check_fps(value.strip(), f"{path}: line {line_no}: {FPS_COMMENT}")
        if found is not None and fps != found:
            raise UserInputError(f"{path}: line {line_no}: a second {FPS_COMMENT} line ({fps:g}, "
                                 f"the first says {found:g})")
        found = fps
    return found


def agree_fps(file_fps: float, fps: float | None, where: str) -> float:
    """The frame rate a file records, checked against an explicit ``fps``.

    Parameters
    ----------
    file_fps : float
        The file's frame rate (its ``# fps:`` line).
    fps : float or None
        The caller's frame rate, or None.
    where : str
        The file, for the message.

    Returns
    -------
    float
        ``file_fps``.

    Raises
    ------
    UserInputError
        ``fps`` is not a frame rate (:func:`puttstat.model.check_fps`), or not the file's.

    Examples
    --------
    >>> agree_fps(120.0, None, "s.csv"), agree_fps(120.0, "120", "s.csv")
    (120.0, 120.0)
    >>> agree_fps(120.0, 210, "s.csv")
    Traceback (most recent call last):
    ...
    swarmfit.errors.UserInputError: s.csv: recorded at 120 fps ('# fps: 120'), but fps = 210 was given; ...
    """
    if fps is None:
        return float(file_fps)
    given = check_fps(fps)
    if not math.isclose(given, file_fps, rel_tol=1e-9):
        raise UserInputError(f"{where}: recorded at {file_fps:g} fps ('{FPS_COMMENT} {file_fps:g}'), but "
                             f"fps = {given:g} was given; give no fps or the file's")
    return float(file_fps)


def _frame_rate(comments: list[str], path: Path, fps, default_fps) -> tuple[float, str]:
    """(frame rate, source): the file's first, else the caller's ``fps``, else ``default_fps``."""
    file_fps = _fps_in_comments(comments, path)
    if file_fps is not None:
        return agree_fps(file_fps, fps, str(path)), "file"
    if fps is not None:
        return check_fps(fps), "given"
    return check_fps(default_fps, "default_fps"), "default"


def read_cloud(path, *, fps: float | None = None, default_fps: float = DEFAULT_FPS) -> Cloud:
    """Read a point-cloud CSV with at least the columns ``frame`` and ``x_cm``.

    Rows with an empty ``x_cm`` (marker not found) are skipped; other columns are
    ignored except ``source_frame``, which is kept when present and complete. The frame rate
    is the file's (its ``# fps:`` line), else ``fps``, else ``default_fps`` (``Cloud.fps_source``
    says which; ``Cloud.fps_note`` is the note to show for the default).

    Raises :class:`~swarmfit.errors.UserInputError` naming the file and row (data rows
    count from 1; line = row + 1 + the comment lines above the header) for: a bad ``# fps:``
    value (naming the file and line), an ``fps`` that is not the file's, a missing or repeated column, a
    non-numeric, NaN or infinite value, a value too large to compute with (``x_cm`` beyond
    :data:`swarmfit.csvio.LARGEST_MAGNITUDE`, ``frame`` beyond :data:`MAX_FRAME`), a
    non-integer frame, duplicate or decreasing frames, or no row with an ``x_cm`` at all.

    Parameters
    ----------
    path : str, os.PathLike or file object
        The CSV file, or an open file (``sys.stdin``, ``io.StringIO``: messages name its ``name``).
    fps : float, optional
        The recording's frame rate: it must agree with the file's ``# fps:`` line, if any.
    default_fps : float
        The frame rate of a file without a ``# fps:`` line when ``fps`` is not given.

    Returns
    -------
    Cloud

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "s.csv")
    >>> _ = open(p, "w").write("frame,x_cm\\n0,0.0\\n1,\\n2,-0.4\\n")
    >>> c = read_cloud(p)
    >>> c.frame.tolist(), c.x_cm.tolist(), c.name, c.fps, c.fps_source
    ([0, 2], [0.0, -0.4], 's', 210.0, 'default')
    >>> _ = open(p, "w").write("# fps: 120\\nframe,x_cm\\n0,0.0\\n1,-0.4\\n")
    >>> read_cloud(p).fps, read_cloud(p).fps_source
    (120.0, 'file')
    >>> import io
    >>> read_cloud(io.StringIO("frame,x_cm\\n0,0.5\\n")).x_cm.tolist()
    [0.5]
    """
    stream = path if is_stream(path) else None
    path = Path(stream_name(stream)) if stream is not None else Path(path)
    comments, rows = _open_rows(path, stream)
    fps, fps_source = _frame_rate(comments, path, fps, default_fps)
    if not rows:
        raise UserInputError(f"{path}: empty file, expected a header with frame,x_cm")
    header = [h.strip() for h in rows[0]]
    for col in ("frame", "x_cm"):
        if col not in header:
            raise UserInputError(f"{path}: missing column {col!r} (header: {','.join(header)})")
    check_unique_columns(header, ("frame", "x_cm", "source_frame"), str(path))
    i_frame, i_x = header.index("frame"), header.index("x_cm")
    i_src = header.index("source_frame") if "source_frame" in header else None

    frames, xs, srcs = [], [], []
    last_frame = None
    for r, row in enumerate(rows[1:], start=1):
        if not row or all(not c.strip() for c in row):
            continue  # blank line
        where = f"{path}: row {r} (line {r + 1 + len(comments)})"
        cells = [c.strip() for c in row] + [""] * (len(header) - len(row))
        if not cells[i_frame]:
            raise UserInputError(f"{where}: frame is empty")
        frame = int(_parse_number(cells[i_frame], where=where, column="frame", integer=True, largest=MAX_FRAME,
                                  path=path, row=r))
        if last_frame is not None and frame <= last_frame:
            kind = "duplicate" if frame == last_frame else "decreasing"
            raise UserInputError(f"{where}: {kind} frame {frame} (previous row has {last_frame})")
        last_frame = frame
        if not cells[i_x]:
            continue  # marker not found in this frame
        xs.append(_parse_number(cells[i_x], where=where, column="x_cm", integer=False, path=path, row=r))
        frames.append(frame)
        if i_src is not None:
            s = cells[i_src]
            srcs.append(int(_parse_number(s, where=where, column="source_frame", integer=True,
                                          largest=_MAX_SOURCE_FRAME, path=path, row=r)) if s else None)
    if not frames:
        raise UserInputError(f"{path}: no row has a value in x_cm (all frames missing)")
    source = None
    if i_src is not None and all(s is not None for s in srcs):
        source = np.asarray(srcs, dtype=np.int64)
    return Cloud(frame=np.asarray(frames, dtype=np.int64), x_cm=np.asarray(xs, dtype=float),
                 source_frame=source, fps=fps, path=path, fps_source=fps_source)


# --------------------------------------------------------------------------- writing
def _cell(v: float, digits: int) -> str:
    return "" if not np.isfinite(v) else f"{v:.{digits}f}"


def _fps_text(fps: float) -> str:
    """``fps`` written short (``210``) unless that loses digits (``29.97002997002997``)."""
    short = f"{fps:g}"
    return short if float(short) == fps else repr(fps)


def write_cloud(path: str | os.PathLike, frame, *, source_frame=None, x_px=None, y_px=None,
                x_cm=None, fps: float | None = None) -> Path:
    """Write a cloud CSV atomically: the line ``# fps: F``, then the columns
    ``frame, source_frame, x_px, y_px, x_cm``.

    ``frame`` may be an integer array (one row per frame, missing frames included with
    NaN values) or a :class:`Cloud`. NaN values are written as empty cells; a column not
    given is written empty. Pixels and cm are written with 6 decimals.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (replaced atomically).
    frame : ndarray of int or Cloud
        Frame numbers, or a whole cloud.
    source_frame, x_px, y_px, x_cm : array_like, optional
        The other columns, one value per frame (NaN: an empty cell).
    fps : float, optional
        The recording's frame rate (default: the cloud's, else 210).

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "s.csv")
    >>> _ = write_cloud(p, np.arange(3), x_cm=np.array([0.0, np.nan, 1.25]))
    >>> print(open(p).read().strip())
    # fps: 210
    frame,source_frame,x_px,y_px,x_cm
    0,,,,0.000000
    1,,,,
    2,,,,1.250000
    """
    if isinstance(frame, Cloud):
        cloud = frame
        frame, x_cm = cloud.frame, cloud.x_cm
        source_frame = cloud.source_frame if source_frame is None else source_frame
        fps = cloud.fps if fps is None else fps
    fps = check_fps(DEFAULT_FPS if fps is None else fps)
    frame = np.asarray(frame, dtype=np.int64)
    n = frame.size

    def column(a):
        if a is None:
            return np.full(n, np.nan)
        a = np.asarray(a, dtype=float)
        if a.shape != (n,):
            raise ValueError(f"write_cloud: column of shape {a.shape}, expected ({n},)")
        return a

    src, xp, yp, xc = column(source_frame), column(x_px), column(y_px), column(x_cm)
    lines = [f"{FPS_COMMENT} {_fps_text(fps)}", ",".join(CLOUD_COLUMNS)]
    for i in range(n):
        s = "" if not np.isfinite(src[i]) else str(int(src[i]))
        lines.append(f"{int(frame[i])},{s},{_cell(xp[i], 6)},{_cell(yp[i], 6)},{_cell(xc[i], 6)}")
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return Path(path)


# --------------------------------------------------------------------------- scale
def check_px_per_cm(px_per_cm: float, name: str = "px_per_cm") -> float:
    """Validate a scale in pixels per centimetre (positive, within :data:`PX_PER_CM_RANGE`).

    Parameters
    ----------
    px_per_cm : float
        The option's value.
    name : str
        The option or field named by the error.

    Returns
    -------
    float

    Raises
    ------
    UserInputError
        Not a positive finite number, or outside :data:`PX_PER_CM_RANGE`.

    Examples
    --------
    >>> check_px_per_cm(12.5)
    12.5
    """
    return positive_number(px_per_cm, name, within=PX_PER_CM_RANGE)


def px_per_cm_from_reference(reference_px: float, reference_mm: float) -> float:
    """Scale from a reference length lying in the plane of the stroke.

    The golf paper (Sect. 4, step 4) uses the putter's metallic part, 585 mm long,
    because the depth of field makes a reference in the same plane necessary.

    Parameters
    ----------
    reference_px : float
        The reference's length in the image, pixels.
    reference_mm : float
        Its true length, mm (585 for the paper's putter).

    Returns
    -------
    float
        Pixels per centimetre.

    Raises
    ------
    UserInputError
        Either length not a positive finite number, or a scale outside :data:`PX_PER_CM_RANGE`.

    Examples
    --------
    >>> round(px_per_cm_from_reference(117, 585), 6)
    2.0
    """
    px, mm = positive_number(reference_px, "reference_px"), positive_number(reference_mm, "reference_mm")
    return check_px_per_cm(px / (mm / 10.0), f"reference_px / reference_mm ({px:g} px per {mm:g} mm)")
