"""``microcal match`` and ``microcal stitch`` (microscope paper, section 4).

``microcal match TEMPLATE IMAGE [--method M] [--channel C] [--seed S] [--runs N] [--max-iter K] [--json | --report]
[--save DIR]``
    Where the template lies in the image (:func:`microcal.matching.match_template`). JSON
    keys ``x``, ``y`` (top-left of the template in the image, whole pixels), ``position``
    (``[x, y]`` sub-pixel) and ``position_se`` (their standard errors, or null), ``loss``,
    ``nfev``, ``fit_time_s`` (the search, the check and the refinement), ``method``, ``channel``,
    ``seed``, ``note`` (what the refinement or the exact check did; also on stderr), and with
    ``--runs`` a ``runs`` list (per seed: ``seed``, ``x``, ``y``, ``position``, ``position_se``,
    ``loss``, ``nfev``, ``fit_time_s``); the top-level fields are then the run with the lowest loss.
    ``--report`` prints that position's report (:func:`swarmfit.fit_report.fit_report`) instead.

``microcal stitch TILES... [--grid RxC] [--overlap F] -o MOSAIC [--channel C] [--json] [--save DIR]``
    Overlapping images placed and blended into one PNG or TIFF mosaic
    (:func:`microcal.stitching.stitch`), as deep as its shallowest input (8 or 16 bits, or
    float32 in a TIFF). With ``--grid RxC`` the tiles are a grid in row-major order and only
    neighbours are matched, about ``--overlap`` (default 0.15). JSON keys ``offsets`` (per
    input: ``file``, ``x``, ``y`` of its top-left corner in the mosaic, whole pixels;
    ``position`` ``[x, y]`` sub-pixel; ``residual_px``, the RMS disagreement of its pairs with
    the placement; ``pairs``, how many it has), ``pairs`` (``i``, ``j``, ``dx``, ``dy``,
    ``score``, ``se``, ``weight``, ``residual_px``; ``dropped`` pairs below the correlation
    threshold), ``width``, ``height``, ``mosaic``, ``residual_px`` (the largest residual of a
    pair kept), ``rms_residual_px``.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from swarmfit.cli.execution_options import add_execution_options
from swarmfit.cli.framework import declare_paths, examples, note
from swarmfit.cli.vocabulary import SEED_DEFAULT, add_deprecated_alias, add_report_option, check_report, print_json
from swarmfit.errors import UserInputError
from swarmfit.inputs import check_distinct_files
from swarmfit.io import check_writable

from ..choices import IMAGE_CHANNELS, MATCH_DEFAULT_METHOD, MATCH_METHODS
from .runs import run_options

_STOCHASTIC = ("pso", "pso-ramp", "dpso")


def register(subparsers) -> None:
    """Add ``match`` and ``stitch`` to the ``microcal`` parser.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``microcal`` sub-commands.
    """
    p = subparsers.add_parser(
        "match", help="find a template in an image (template matching, paper section 4)",
        description="Find TEMPLATE in IMAGE: the top-left position (x, y) minimising the mean "
                    "absolute difference of the chosen HSV channel(s) or grey level (or maximising "
                    "the normalised cross-correlation with --method ncc).",
        epilog=examples("microcal match template.png image.png",
                        "microcal match template.png image.png --method pso --max-iter 300 --runs 3 --seed 1 --json"))
    p.add_argument("template", metavar="TEMPLATE")
    p.add_argument("image", metavar="IMAGE")
    p.add_argument("--method", default=MATCH_DEFAULT_METHOD, choices=MATCH_METHODS,
                   help=f"search (default {MATCH_DEFAULT_METHOD}: exact SAD minimum by successive elimination)")
    p.add_argument("--channel", default="value", choices=IMAGE_CHANNELS,
                   help="what the loss compares (default value, the paper's lightness)")
    p.add_argument("--seed", type=int, default=SEED_DEFAULT, help="seed of the swarm searches (default %(default)s)")
    p.add_argument("--runs", type=int, default=1,
                   help="repeated seeded runs (default 1), sent to --executor; with --save DIR each finished run "
                        "is kept in DIR/match.runs at once, and the same command resumes an interrupted run")
    p.add_argument("--max-iter", dest="cycles", type=int, default=None, metavar="N",
                   help="swarm cycles (default 5000, the paper's I_max)")
    add_deprecated_alias(p, "--cycles", "--max-iter")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_report_option(p, "the position found (sub-pixel, with its standard errors)")
    p.add_argument("--save", metavar="DIR", default=None, help="save inputs, settings and runs for the report")
    add_execution_options(p)
    p.set_defaults(func=run_match)
    declare_paths(p, inputs=["template", "image"], folders=["save"])

    q = subparsers.add_parser(
        "stitch", help="stitch overlapping images into a mosaic",
        description="Place two or more overlapping images by pairwise normalised cross-correlation "
                    "refined to sub-pixel, a global least-squares placement that cuts and down-weights "
                    "pairs that disagree, and blend them with feathered seams.",
        epilog=examples("microcal stitch tile0.png tile1.png -o mosaic.png",
                        "microcal stitch tile0.png tile1.png -o mosaic.tif --json --save results",
                        "microcal stitch t00.png t01.png t02.png t10.png t11.png t12.png --grid 2x3 "
                        "--overlap 0.15 -o mosaic.png --json"))
    q.add_argument("images", nargs="+", metavar="TILE")
    q.add_argument("--grid", default=None, metavar="RxC",
                   help="the tiles are a grid of R rows and C columns in row-major order: only neighbours "
                        "are matched")
    q.add_argument("--overlap", type=float, default=None, metavar="F",
                   help="with --grid: the fraction of a tile's side shared with its neighbour (default 0.15; "
                        "the search allows 35 %% of it either way)")
    q.add_argument("-o", "--output", required=True, metavar="MOSAIC", help="output .png or .tif")
    q.add_argument("--channel", default="grey", choices=IMAGE_CHANNELS,
                   help="what the matching compares (default grey)")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.add_argument("--save", metavar="DIR", default=None, help="save the result for the report")
    q.set_defaults(func=run_stitch)
    declare_paths(q, inputs=["images"], files=["output"], folders=["save"])


def _check_runs(runs: int, seed: int | None) -> None:
    if runs < 1:
        raise UserInputError(f"--runs: expected a positive integer, got {runs}")
    if seed is not None and seed < 0:
        raise UserInputError(f"--seed: expected a non-negative integer, got {seed}")


def _read_pair(template_path: str, image_path: str, channel: str):
    from ..images import channel_stack, read_image
    from ..matching import check_detail

    template, image = read_image(template_path), read_image(image_path)
    if template.ndim != image.ndim:
        def kind(a):
            return "grey" if a.ndim == 2 else "colour"
        raise UserInputError(f"{template_path}: a {kind(template)} template for a {kind(image)} image "
                             f"{image_path} (both must have the same channels)")
    if template.shape[0] > image.shape[0] or template.shape[1] > image.shape[1]:
        raise UserInputError(f"{template_path}: template ({template.shape[1]}x{template.shape[0]} px) is "
                             f"larger than the image {image_path} ({image.shape[1]}x{image.shape[0]} px)")
    stacks = channel_stack(template, channel, template_path), channel_stack(image, channel, image_path)
    for stack, path in zip(stacks, (template_path, image_path)):
        check_detail(stack, path, channel)
    return stacks


def run_match(args: argparse.Namespace) -> int:
    """``microcal match``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal match``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    import numpy as np  # lazy: numpy only when a command runs; --help stays fast

    from swarmfit.rng import make_rng

    from ..matching import match_stacks, repeat_match
    from ..results import check_save_dir, save_task

    _check_runs(args.runs, args.seed)
    check_report(args)
    check_save_dir(args.save)
    template, image = _read_pair(args.template, args.image, args.channel)
    stochastic = args.method in _STOCHASTIC
    seed, _ = make_rng(args.seed) if stochastic else (args.seed, None)
    if args.runs == 1:
        results = [match_stacks(template, image, args.method, seed=seed, channel=args.channel, cycles=args.cycles)]
    else:
        with run_options(args, "match", inputs={"template": args.template, "image": args.image}, seed=seed,
                         settings={"method": args.method, "channel": args.channel, "runs": args.runs,
                                   "cycles": args.cycles}, checkpoint=stochastic) as runner:
            results = repeat_match(template, image, args.method, args.runs, seed=seed, channel=args.channel,
                                   cycles=args.cycles, **runner.keywords())
    runs = [{"seed": r.seed, "x": r.x, "y": r.y, "position": r.position, "position_se": r.position_se,
             "loss": r.loss, "nfev": r.nfev, "fit_time_s": r.time_s} for r in results]
    for said in dict.fromkeys(r.note for r in results if r.note):     # once each, not per run; none with -q
        note(args, f"{args.template}: {said}")
    best = results[int(np.argmin([r.loss for r in results]))]
    out = {"template": args.template, "image": args.image, **best.to_json_dict()}
    if args.runs > 1:
        out["runs"] = runs
    if args.save:
        import pandas as pd  # heavy; only for the saved runs table

        save_task(args.save, "match", result=out, inputs={"template": args.template, "image": args.image},
                  settings={"method": args.method, "channel": args.channel, "runs": args.runs,
                            "cycles": args.cycles}, seed=seed, tables={"runs": pd.DataFrame(runs)},
                  command=args.command_line)
    if args.report:
        from swarmfit.fit_report import fit_report

        print(fit_report(best.estimate()))
        return 0
    if args.json:
        print_json(args, out, allow_nan=False)
        return 0
    print(f"{Path(args.template).name} found at x={best.x}, y={best.y}{_subpixel_text(best)} in "
          f"{Path(args.image).name} "
          f"(method {best.method}, channel {best.channel}, loss {best.loss:.5g}, {best.nfev} evaluations, "
          f"{best.time_s * 1000:.1f} ms)")
    if args.runs > 1:
        print(f"{'run':>4} {'seed':>20} {'x':>6} {'y':>6} {'loss':>10} {'nfev':>8} {'ms':>8}")
        for k, r in enumerate(runs, start=1):
            print(f"{k:>4} {str(r['seed']):>20} {r['x']:>6} {r['y']:>6} {r['loss']:10.5g} {r['nfev']:>8} "
                  f"{r['fit_time_s'] * 1000:8.1f}")
    return 0


def _subpixel_text(result) -> str:
    """`` (sub-pixel x=..., y=... +- ...)`` for the text output, or nothing."""
    if result.position is None:
        return ""
    se = "" if result.position_se is None else f" +- {result.position_se[0]:.3f}, {result.position_se[1]:.3f}"
    return f" (sub-pixel x={result.position[0]:.3f}, y={result.position[1]:.3f}{se})"


def run_stitch(args: argparse.Namespace) -> int:
    """``microcal stitch``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``microcal stitch``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    from ..images import (  # lazy: numpy only when a command runs; --help stays fast
        check_output_format,
        read_image,
        write_image,
    )
    from ..results import check_save_dir, save_task
    from ..stitching import stitch

    output = Path(args.output)
    check_writable(output)
    check_save_dir(args.save)
    if len(args.images) < 2:
        raise UserInputError("stitch: need at least two images")
    grid = _parse_grid(args.grid, len(args.images), args.overlap)
    read = [read_image(p, with_bits=True) for p in args.images]
    images = [im for im, _ in read]
    channels = {1 if im.ndim == 2 else im.shape[2] for im in images}
    if len(channels) > 1:
        odd = next(p for p, im in zip(args.images, images) if im.ndim != images[0].ndim)
        raise UserInputError(f"{odd}: has different channels from {args.images[0]} (all inputs must match)")
    bits = min(b for _, b in read)               # as deep as the shallowest input: 8, 16 or 32 (float)
    check_output_format(output, bits)                  # before the placement and the blend
    check_distinct_files(args.images, "tiles of the mosaic")
    result = stitch(images, names=args.images, channel=args.channel, grid=grid, overlap=args.overlap)
    write_image(output, result.mosaic, bits=bits)
    out = _stitch_json(args.images, result, output)
    if args.save:
        save_task(args.save, "stitch", result=out, inputs={"images": list(args.images)},
                  settings={"channel": args.channel, "grid": args.grid, "overlap": args.overlap},
                  artefacts={output.name: output},
                  command=args.command_line)
    if args.json:
        print_json(args, out, allow_nan=False)
        return 0
    print(f"{output}: {result.width}x{result.height} px mosaic of {len(images)} images "
          f"({len(result.pairs)} pairs, {len(result.dropped)} dropped, RMS residual {out['rms_residual_px']:.3f} px)")
    for p, t in zip(args.images, result.tiles):
        print(f"  {Path(p).name}: x={t.x:.3f}, y={t.y:.3f} (residual {t.residual_px:.3f} px, {t.pairs} pairs)")
    return 0


def _parse_grid(grid: str | None, n: int, overlap: float | None) -> tuple[int, int] | None:
    """``"RxC"`` as ``(R, C)``, checked against the number of tiles."""
    if grid is None:
        if overlap is not None:
            raise UserInputError("--overlap: needs --grid (the overlap of neighbours in a grid)")
        return None
    parts = grid.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise UserInputError(f"--grid: expected ROWSxCOLS such as 3x3, got {grid!r}")
    rows, cols = int(parts[0]), int(parts[1])
    if rows < 1 or cols < 1 or rows * cols != n:
        raise UserInputError(f"--grid: {rows}x{cols} needs {rows * cols} tiles, got {n}")
    if overlap is not None and not 0.02 <= overlap <= 0.9:
        raise UserInputError(f"--overlap: expected a fraction between 0.02 and 0.9, got {overlap}")
    return rows, cols


def _stitch_json(files, result, output: Path) -> dict:
    """The ``--json`` object of ``microcal stitch``."""
    def pair(p, weight, residual):
        return {"i": p.i, "j": p.j, "dx": p.dx, "dy": p.dy, "score": p.score, "se": p.se, "weight": weight,
                "residual_px": residual}

    import numpy as np  # lazy: only when a command runs

    used = [t.residual_px for t in result.tiles if t.pairs]
    residuals = _pair_residuals(result)
    return {"offsets": [{"file": f, "x": o.x, "y": o.y, "position": [t.x, t.y], "residual_px": t.residual_px,
                         "pairs": t.pairs} for f, o, t in zip(files, result.offsets, result.tiles)],
            "pairs": [pair(p, w, r) for p, w, r in zip(result.pairs, result.weights, residuals)],
            "dropped": [pair(p, 0.0, None) for p in result.dropped],
            "width": result.width, "height": result.height, "mosaic": str(output),
            "residual_px": result.residual_px,
            "rms_residual_px": float(np.sqrt(np.mean(np.square(used)))) if used else 0.0}


def _pair_residuals(result) -> list[float]:
    pos = {k: (t.x, t.y) for k, t in enumerate(result.tiles)}
    return [float(((pos[p.j][0] - pos[p.i][0] - p.dx) ** 2 + (pos[p.j][1] - pos[p.i][1] - p.dy) ** 2) ** 0.5)
            for p in result.pairs]
