"""``puttstat detect``: a putting video -> point clouds (golf paper, Sect. 4).

::

    puttstat detect VIDEO [--roi X0,Y0,X1,Y1 --rgb-min R,G,B --rgb-max R,G,B | --marker-colour NAME|R,G,B]
                    [--min-area 8] [--axis x|y|auto|DEGREES]
                    [--px-per-cm F | --reference-px N --reference-mm MM]
                    [--fps F] [--split] [--min-rest SECONDS] [--json] -o OUT
    puttstat detect VIDEO --preview FRAME [--roi ... --rgb-min ... --rgb-max ...] -o preview.png

Without ``--roi``/``--rgb-min``/``--rgb-max`` the marker is found on its own
(:func:`puttstat.autodetect.find_marker`: a small saturated blob moving along a line in a still
scene; ``--marker-colour`` as a hint), one note on stderr says what was chosen (and the options
that choose it by hand), and the stroke axis is the detected track's principal axis unless
``--axis`` is given (with the options given by hand the axis is x unless ``--axis`` says otherwise).
The cloud's ``x_px``, ``y_px`` are the marker's image position; strokes are found, and ``x_cm``
measured, along the axis.

Without ``--split`` the recording must hold at most one stroke and OUT is one CSV
(``frame, source_frame, x_px, y_px, x_cm``; empty cells where the marker is missing,
``x_cm`` empty without a scale). With ``--split`` OUT is a folder of ``stroke_01.csv``,
... Each stroke's cloud runs from its last address frame (frame 0) through the
follow-through (its peak inside, the return to address left out); ``x_cm`` is relative
to the address with the backswing negative (see :func:`puttstat.segmentation.find_strokes`).
Strokes are found by their shape after an address rest of at least ``--min-rest``
seconds (default 0.08; the JSON summary records the value used as ``min_rest_s``).
A recording without any stroke is written whole (origin at the first detection, a note
on stderr) unless ``--split`` is given, which then fails.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

from swarmfit.cli.framework import declare_paths, examples, note
from swarmfit.cli.vocabulary import print_json
from swarmfit.errors import UserInputError
from swarmfit.io import atomic_dir, atomic_path, check_writable

from ..defaults import MIN_REST_S

if TYPE_CHECKING:  # annotations only: the library imports numpy and scipy
    import numpy as np

    from ..detect import DetectorSettings
    from ..segmentation import Stroke


def register(subparsers) -> None:
    """Add ``detect`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "detect", help="find the putter's marker in a video; write point clouds",
        description="Detect the marker per frame (ROI, RGB range, blobs of at least "
                    "--min-area pixels; golf paper Sect. 4), convert to cm relative to the "
                    "address position and split the recording into strokes. Without --roi and "
                    "--rgb-min/--rgb-max the marker is found on its own (a small saturated blob "
                    "moving along a line in a still scene).",
        epilog=examples("puttstat detect putt.mp4 --split -o found",
                        "puttstat detect putt.mp4 --preview 0 --roi 0,0,480,100 --rgb-min 150,0,0 "
                        "--rgb-max 255,100,100 -o preview.png",
                        "puttstat detect putt.mp4 --roi 0,0,480,100 --rgb-min 150,0,0 --rgb-max 255,100,100 "
                        "--px-per-cm 5 --split -o strokes --json"))
    p.add_argument("video", metavar="VIDEO", help="video file (mp4, mov, avi) or folder of images")
    p.add_argument("--roi", metavar="X0,Y0,X1,Y1", help="region of interest in pixels (X1, Y1 exclusive)")
    p.add_argument("--rgb-min", metavar="R,G,B", help="lowest marker colour (inclusive)")
    p.add_argument("--rgb-max", metavar="R,G,B", help="highest marker colour (inclusive)")
    p.add_argument("--marker-colour", metavar="NAME|R,G,B",
                   help="the marker's colour, a hint for the search when --roi/--rgb-* are not given "
                        "(red, orange, yellow, green, cyan, blue, purple, magenta, pink, or R,G,B)")
    p.add_argument("--axis", metavar="x|y|auto|DEGREES",
                   help="stroke axis in the image: x, y, an angle (0 = x, 90 = y) or auto (the track's "
                        "principal axis; the default when the marker is found on its own, else x)")
    p.add_argument("--min-area", type=int, default=8, metavar="N",
                   help="smallest blob in pixels (default 8, as in the paper)")
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--px-per-cm", type=float, metavar="F", help="image scale in the stroke plane")
    scale.add_argument("--reference-px", type=float, metavar="N",
                       help="length in pixels of a reference in the stroke plane")
    p.add_argument("--reference-mm", type=float, metavar="MM",
                   help="true length of that reference (the paper: putter metallic part, 585)")
    p.add_argument("--fps", type=float, metavar="F", help="frame rate (overrides the file; "
                   "image folders default to 210)")
    p.add_argument("--split", action="store_true", help="OUT is a folder of stroke_NN.csv")
    p.add_argument("--min-rest", type=float, default=MIN_REST_S, metavar="SECONDS",
                   help=f"shortest address rest before a stroke (default {MIN_REST_S:g} s)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.add_argument("--preview", type=int, metavar="FRAME",
                   help="write FRAME as a PNG with ROI, in-range pixels and the chosen blob")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output CSV, folder or PNG")
    p.set_defaults(func=run)
    declare_paths(p, inputs=["video"], either=["output"])


# --------------------------------------------------------------------------- arguments
def _scale(args) -> float | None:
    from ..cloud import check_px_per_cm, px_per_cm_from_reference

    if args.px_per_cm is not None:
        if args.reference_mm is not None:
            raise UserInputError("--reference-mm goes with --reference-px, not --px-per-cm")
        return check_px_per_cm(args.px_per_cm)
    if (args.reference_px is None) != (args.reference_mm is None):
        raise UserInputError("--reference-px and --reference-mm must be given together")
    if args.reference_px is not None:
        return px_per_cm_from_reference(args.reference_px, args.reference_mm)
    return None


def _settings(args) -> DetectorSettings | None:
    """The settings given by hand; None when the marker is to be found (no --roi, --rgb-*)."""
    from ..detect import DetectorSettings, parse_roi, parse_triplet

    given = [a for a in ("roi", "rgb_min", "rgb_max") if getattr(args, a) is not None]
    if not given:
        return None
    missing = [f"--{a.replace('_', '-')}" for a in ("roi", "rgb_min", "rgb_max") if getattr(args, a) is None]
    if missing:
        raise UserInputError(f"missing {', '.join(missing)} (give all three, or none to find the marker "
                             "on its own)")
    if args.marker_colour is not None:
        raise UserInputError("--marker-colour is a hint for finding the marker; with --roi, --rgb-min and "
                             "--rgb-max it is not used: give one or the other")
    return DetectorSettings(roi=parse_roi(args.roi), rgb_min=parse_triplet(args.rgb_min, "rgb-min"),
                            rgb_max=parse_triplet(args.rgb_max, "rgb-max"), min_area=args.min_area)


def _found_settings(args, video) -> tuple[DetectorSettings, dict]:
    """Find the marker (one note says what was chosen): its settings and the choice as JSON."""
    from ..autodetect import MarkerNotFound, find_marker, parse_colour

    try:
        hint = None if args.marker_colour is None else parse_colour(args.marker_colour)
    except UserInputError as exc:
        raise UserInputError(str(exc).replace("marker_colour:", "--marker-colour:", 1)) from None
    try:
        choice = find_marker(video, colour=hint, min_area=args.min_area)
    except MarkerNotFound as exc:
        raise UserInputError(f"{exc.where}: {exc.what}; give --marker-colour NAME|R,G,B, or --roi, "
                             "--rgb-min and --rgb-max (look at a frame with --preview FRAME)") from None
    note(args, choice.describe(), prog="puttstat")
    return choice.settings(), choice.to_json()


def _check_output(out: Path, *, folder: bool) -> None:
    check_writable(out)
    if folder and out.exists() and not out.is_dir():
        raise UserInputError(f"{out}: exists and is not a folder (--split writes a folder)")
    if not folder and out.is_dir():
        raise UserInputError(f"{out}: is a folder; give a file name (or use --split)")


# --------------------------------------------------------------------------- run
def run(args) -> int:
    """Run ``puttstat detect`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat detect``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..autodetect import along_axis, track_axis
    from ..detect import detect_video  # lazy: the library imports numpy and scipy; --help stays fast
    from ..model import check_fps
    from ..segmentation import check_min_rest, find_strokes
    from ..video import open_video

    out = Path(args.output)
    if args.preview is not None:
        return _run_preview(args, out)
    if args.fps is not None:
        check_fps(args.fps, "--fps")
    settings = _settings(args)
    axis = _axis(args.axis)
    px_per_cm = _scale(args)
    min_rest = check_min_rest(args.min_rest)
    _check_output(out, folder=args.split)
    video = open_video(args.video, fps=args.fps)
    if video.info.note:
        note(args, video.info.note, prog="puttstat")
    marker = None
    if settings is None:
        settings, marker = _found_settings(args, video)
    track = detect_video(video, settings)
    if axis is None:
        axis = track_axis(track.x_px, track.y_px) if marker is not None else 0.0
    along = along_axis(track.x_px, track.y_px, axis)
    strokes = find_strokes(along, fps=track.fps, min_rest_s=min_rest)
    written = _write_outputs(out, track, along, strokes, px_per_cm, split=args.split, video=args.video,
                             min_rest=min_rest, quiet=getattr(args, "quiet", False), force=args.force)
    summary = {
        "video": str(args.video),
        "frames": track.n_frames,
        "detected": int(track.detected.sum()),
        "missing": int((~track.detected).sum()),
        "fps": track.fps,
        "frames_per_s": round(float(track.frames_per_s), 1),
        "px_per_cm": px_per_cm,
        "min_rest_s": min_rest,
        "axis_deg": round(float(axis), 2),
        "marker": marker,
        "strokes": [s.to_json() for s in strokes],
        "output": [str(p) for p in written],
    }
    if args.json:
        print_json(args, summary, indent=2, allow_nan=False)
    else:
        print(f"{args.video}: {summary['frames']} frames, {summary['detected']} detected, "
              f"{summary['missing']} missing, {len(strokes)} stroke(s) -> {out}")
    return 0


def _axis(text: str | None) -> float | None:
    from ..autodetect import parse_axis

    try:
        return parse_axis(text)
    except UserInputError as exc:
        raise UserInputError(str(exc).replace("axis:", "--axis:", 1)) from None


def _whole_track_stroke(x: np.ndarray) -> Stroke:
    """No stroke found: the whole recording, origin at the first detection."""
    import numpy as np

    from ..segmentation import Stroke

    first = int(np.flatnonzero(np.isfinite(x))[0])
    return Stroke(start_frame=0, end_frame=x.size - 1, address_px=float(x[first]), direction=1)


def _write_stroke(path: Path, track, along, stroke: Stroke, px_per_cm) -> None:
    from ..cloud import write_cloud
    from ..segmentation import stroke_cloud

    d = stroke_cloud(along, stroke, px_per_cm, fps=track.fps)   # positions along the stroke axis
    src = d["source_frame"]
    write_cloud(path, d["frame"], source_frame=src, x_px=track.x_px[src], y_px=track.y_px[src], fps=track.fps,
                x_cm=d["x_cm"])


def _write_outputs(out: Path, track, along, strokes, px_per_cm, *, split: bool, video,
                   min_rest: float, quiet: bool = False, force: bool = False) -> list[Path]:
    if split:
        if not strokes:
            raise UserInputError(f"{video}: no stroke found (an address rest of at least {min_rest:g} s "
                                 "followed by a backswing, a downswing through the address and a "
                                 "follow-through); nothing written")
        with atomic_dir(out, force=force) as tmp:
            for i, s in enumerate(strokes, start=1):
                _write_stroke(tmp / f"stroke_{i:02d}.csv", track, along, s, px_per_cm)
        return [out / f"stroke_{i:02d}.csv" for i in range(1, len(strokes) + 1)]
    if len(strokes) > 1:
        starts = ", ".join(str(s.start_frame) for s in strokes)
        raise UserInputError(f"{video}: {len(strokes)} strokes found (start frames {starts}); "
                             "use --split to write one CSV per stroke")
    if not strokes and not quiet:
        print(f"puttstat: note: {video}: no stroke found; writing the whole recording with "
              "the origin at the first detection", file=sys.stderr)
    stroke = strokes[0] if strokes else _whole_track_stroke(along)
    _write_stroke(out, track, along, stroke, px_per_cm)
    return [out]


def _run_preview(args, out: Path) -> int:
    import imageio.v3 as iio
    import numpy as np

    from ..detect import check_roi, preview_image
    from ..video import open_video

    _check_output(out, folder=False)
    if out.suffix.lower() != ".png":
        raise UserInputError(f"{out}: the preview is a PNG; name it *.png")
    video = open_video(args.video, fps=args.fps)
    frame = video.frame(args.preview)
    settings = _settings(args)
    if settings is None:
        settings, _ = _found_settings(args, video)
    check_roi(settings.roi, frame.shape[1], frame.shape[0], where=f"{args.video}: roi")
    frame, (x, y, area) = preview_image(frame, settings)
    info = (f"marker at x={x:.2f}, y={y:.2f} ({area} px)" if np.isfinite(x)
            else "marker not found in this frame")
    with atomic_path(out) as tmp:
        iio.imwrite(tmp, frame, extension=".png")
    print(f"{args.video}: frame {args.preview} -> {out}" + (f"; {info}" if info else ""))
    return 0
