"""Small saved results for the report tests, made by running the real microcal commands on
synthetic inputs (microcal.synth): every task, with repeated runs where a command has them."""
from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import tifffile

from microcal.cli import main
from microcal.images import write_image
from microcal.synth.camera import render_chessboard, synthetic_views
from microcal.synth.colour import colour_chart, patch_frame
from microcal.synth.distortion import synthetic_grid, synthetic_ruler
from microcal.synth.focus import calibration_table, render_stack
from microcal.synth.matching import template_case, tiles_case
from microcal.synth.points import registration_case
from swarmfit.csvio import write_columns


def _ok(argv: list[str]) -> None:
    code = main([*argv, "--json"])
    assert code == 0, f"microcal {' '.join(argv)} exited {code}"


def make_inputs(d: Path) -> dict[str, Path]:
    """The synthetic input files of every command."""
    tifffile.imwrite(d / "stack.tif", np.stack(render_stack(9, 4.3, seed=1, size=48)))
    calibration_table(80, seed=5, n_outliers=3).table.to_csv(d / "cal.csv", index=False)
    chart = colour_chart(seed=3, glare=1)
    patch_frame(chart.measured).to_csv(d / "measured.csv", index=False)
    patch_frame(chart.reference).to_csv(d / "reference.csv", index=False)
    case = template_case("rocket", size=(160, 90), template_size=(26, 40), position=(61, 23), seed=2)
    write_image(d / "template.png", case.template)
    write_image(d / "image.png", case.image)
    for k, tile in enumerate(tiles_case("coffee", n=2, seed=4)[0]):
        write_image(d / f"tile{k}.png", tile)
    clouds = registration_case(n=40, n_extra=10, seed=11)
    write_columns(d / "a.csv", ["x", "y"], clouds.a)
    write_columns(d / "b.csv", ["x", "y"], clouds.b)
    g = synthetic_grid(7, 7, 120.0, seed=33)
    write_columns(d / "det.csv", ["x", "y"], g.detected)
    write_columns(d / "ref.csv", ["x", "y"], g.reference)
    write_columns(d / "ruler.csv", ["x1", "y1", "x2", "y2"], synthetic_ruler(g.params, g.size, n=4, seed=34)["distorted"])
    for k, view in enumerate(synthetic_views(n_views=3, seed=5, noise_px=0.0)):
        iio.imwrite(d / f"board{k}.png", render_chessboard(view, supersample=1, seed=k))
    return {"grid": g}


def make_results(d: Path, *, partial: bool = False) -> Path:
    """Run the commands with ``--save d/res`` (``partial``: colour and register-points only)."""
    make_inputs(d)
    res = str(d / "res")
    f = lambda name: str(d / name)  # noqa: E731
    _ok(["colour", f("measured.csv"), f("reference.csv"), "--outliers", "1", "--method", "pso", "--runs", "3",
         "--seed", "2", "--posterior", "--save", res])
    _ok(["register-points", f("a.csv"), f("b.csv"), "--method", "pso", "--max-iter", "60", "--runs", "3",
         "--seed", "4", "--save", res])
    if partial:
        return Path(res)
    _ok(["focus-stack", f("stack.tif"), "--save", res])
    _ok(["focus-map", f("stack.tif"), "-o", f("focus_map"), "--save", res])
    _ok(["focus-fit", f("cal.csv"), "--order", "3", "--method", "nlopt:LN_BOBYQA", "--runs", "3", "--step", "0.1",
         "--posterior", "-o", f("cal.json"), "--save", res])
    _ok(["match", f("template.png"), f("image.png"), "--method", "pso", "--runs", "3", "--max-iter", "300",
         "--seed", "1", "--save", res])
    _ok(["stitch", f("tile0.png"), f("tile1.png"), "-o", f("mosaic.png"), "--save", res])
    _ok(["distortion", "--points", f("det.csv"), "--reference", f("ref.csv"), "--size", "1920x1080", "--runs", "2", "--seed", "3",
         "--posterior", "--max-time", "2", "-o", f("model.json"), "--save", res])
    _ok(["measure", f("ruler.csv"), "--model", f("model.json"), "--save", res])
    _ok(["calibrate", *(f(f"board{k}.png") for k in range(3)), "--grid", "6x9", "-o", f("camera.json"), "--save", res])
    return Path(res)
