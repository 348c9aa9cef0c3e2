"""Write the synthetic inputs that the command tour (docs/tour.md) runs on (every file has a known truth).

    python examples/make_inputs.py tour          # about 20 s; prints what it wrote

``tour/study/``: a putting study (6 players x 8 trials, cloud CSVs and ``truth.csv``);
``tour/recording.mp4``: a 210 fps recording with two strokes (P1, P3) and the detection settings
in ``tour/recording.json``; microcal's inputs: a focus stack, a height calibration table, a colour
chart's measured and reference patches, a template and the image it was cut from, two overlapping
tiles, two point clouds, a dot-grid image with its detected and reference points and a ruler.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import tifffile

from microcal.colour import encode
from microcal.images import write_image
from microcal.synth.colour import colour_chart, patch_frame
from microcal.synth.distortion import render_grid_image, synthetic_grid, synthetic_ruler
from microcal.synth.focus import calibration_table, render_stack
from microcal.synth.matching import template_case, tiles_case
from microcal.synth.points import registration_case
from puttstat.synth.recording import PX_PER_CM, REFERENCE_MM, recording_trajectory
from puttstat.synth.study import synth_test_strokes, write_synth_study
from puttstat.synth.video import render_video
from swarmfit.csvio import write_columns
from swarmfit.rng import child_seed


def putting_inputs(out: Path, *, n_trials: int = 8, seed: int = 0) -> dict:
    """A study folder, fresh strokes to attribute, a recording and its detection settings."""
    write_synth_study(out / "study", n_trials=n_trials, seed=seed)
    synth_test_strokes(out / "strokes", players=["P2", "P5"], n_per_player=1, seed=child_seed(seed, "fresh strokes"))
    x_px, starts = recording_trajectory(["P1", "P3"], seed=child_seed(seed, "recording"))
    video = render_video(out / "recording.mp4", x_px, seed=seed)
    settings = {"roi": ",".join(map(str, video.roi)), "rgb_min": ",".join(map(str, video.rgb_min)),
                "rgb_max": ",".join(map(str, video.rgb_max)), "reference_px": PX_PER_CM * REFERENCE_MM / 10,
                "reference_mm": REFERENCE_MM, "true_starts": starts, "frames": int(x_px.size)}
    (out / "recording.json").write_text(json.dumps(settings, indent=1) + "\n")
    return settings


def microcal_inputs(out: Path, *, seed: int = 0) -> None:
    """One input set per microcal command, from :mod:`microcal.synth`."""
    tifffile.imwrite(out / "stack.tif", np.stack(render_stack(15, 7.3, seed=child_seed(seed, "focus stack"))))
    calibration = calibration_table(260, seed=child_seed(seed, "focus calibration table"), n_outliers=5)
    calibration.table.to_csv(out / "cal.csv", index=False)
    chart = colour_chart(seed=child_seed(seed, "colour chart"), glare=1)
    patch_frame(chart.measured).to_csv(out / "measured.csv", index=False)
    patch_frame(chart.reference).to_csv(out / "reference.csv", index=False)
    rows = len(chart.measured) // 6  # the chart as the camera saw it: 6 patches a row, 16 px each
    patches = encode(chart.measured[: rows * 6], "srgb").reshape(rows, 6, 3)   # srgb8, as colour decodes it
    write_image(out / "chart.png", np.repeat(np.repeat(patches, 16, axis=0), 16, axis=1))
    case = template_case("rocket", seed=child_seed(seed, "template case"))
    write_image(out / "template.png", case.template)
    write_image(out / "image.png", case.image)
    for k, tile in enumerate(tiles_case("coffee", n=3, seed=child_seed(seed, "tiles case"))[0]):
        write_image(out / f"tile{k}.png", tile)
    clouds = registration_case(n=100, seed=child_seed(seed, "registration case"))
    write_columns(out / "a.csv", ["x", "y"], clouds.a)
    write_columns(out / "b.csv", ["x", "y"], clouds.b)
    grid = synthetic_grid(19, 19, 50.0, seed=child_seed(seed, "dot grid"))
    write_image(out / "grid.png", render_grid_image(grid, seed=child_seed(seed, "dot grid image")) / 255.0)
    write_columns(out / "detected.csv", ["x", "y"], grid.detected)
    write_columns(out / "reference_points.csv", ["x", "y"], grid.reference)
    ruler = synthetic_ruler(grid.params, grid.size, n=6, seed=child_seed(seed, "ruler"))["distorted"]
    write_columns(out / "ruler.csv", ["x1", "y1", "x2", "y2"], ruler)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path, help="folder to write (created)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    args.output.mkdir(parents=True, exist_ok=True)
    settings = putting_inputs(args.output, seed=args.seed)
    microcal_inputs(args.output, seed=args.seed)
    print(f"wrote {args.output}/: " + ", ".join(sorted(p.name for p in args.output.iterdir())))
    print(f"detect settings: --roi {settings['roi']} --rgb-min {settings['rgb_min']} --rgb-max {settings['rgb_max']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
