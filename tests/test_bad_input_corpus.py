"""The bad-input corpus (issue 15): malformed inputs for every command of ``swarmfit``,
``puttstat`` and ``microcal``.

Each case builds its inputs in a fresh folder, runs the real command line ``main(argv)``
in-process and checks what the house rules promise for a user's mistake: exit code 2, exactly
one line on stderr of the form ``PROG: error: ...`` (``PROG SUBCOMMAND: error: ...`` for an
option the parser refuses) naming the file or option and what is wrong, no traceback, nothing on
stdout, and the folder exactly as it was before the run (no partial output). A few cases run the
installed programs as subprocesses, to check the same through the real entry points.

Every input is made here (no committed binaries); no case runs a real fit on real data, so the
whole corpus takes a few seconds.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from microcal.cli import main as microcal_main
from puttstat.cli import main as puttstat_main
from swarmfit.cli import main as swarmfit_main

MAINS = {"swarmfit": swarmfit_main, "puttstat": puttstat_main, "microcal": microcal_main}

#: detection settings of a red marker (detect refuses to guess them)
MARKER = ["--roi", "0,0,16,16", "--rgb-min", "150,0,0", "--rgb-max", "255,90,90", "--px-per-cm", "10"]
GOOD_CLOUD = "frame,x_cm\n" + "".join(f"{i},{np.sin(i / 20):.4f}\n" for i in range(60))


# ---------------------------------------------------------------- input builders
def _with_x(frame: int, value: str) -> str:
    """GOOD_CLOUD with x_cm of ``frame`` replaced by ``value``."""
    return "".join(f"{frame},{value}\n" if line.startswith(f"{frame},") else line + "\n"
                   for line in GOOD_CLOUD.splitlines())


def _cloud(tmp: Path, text: str | bytes, name: str = "stroke.csv") -> Path:
    path = tmp / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def _a_file(tmp: Path, name: str = "afile.txt") -> Path:
    """A regular file, used as the parent of an output path (unwritable even for root)."""
    path = tmp / name
    path.write_text("not a folder\n")
    return path


def _png_garbage(tmp: Path, name: str) -> Path:
    path = tmp / name
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00garbage" * 8)
    return path


def _png(tmp: Path, name: str, shape=(24, 32, 3), seed: int = 0) -> Path:
    import imageio.v3 as iio

    img = np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)
    iio.imwrite(tmp / name, img)
    return tmp / name


def _points(tmp: Path, name: str, text: str) -> Path:
    path = tmp / name
    path.write_text(text)
    return path


GOOD_POINTS = "x,y\n" + "".join(f"{np.cos(k):.3f},{np.sin(2 * k):.3f}\n" for k in range(12))
GOOD_PATCHES = "patch,r,g,b\n" + "".join(f"{k},{20 + 9 * k},{200 - 7 * k},{50 + 5 * (k % 7)}\n"
                                         for k in range(1, 25))


def _distinct_cloud(j: int) -> str:
    """Trial ``j`` of a study: a clean stroke, its amplitude and tempo changed with ``j`` (a study
    refuses byte-identical trials and players without distinct strokes)."""
    return "frame,x_cm\n" + "".join(f"{i},{-(8 + 0.3 * j) * np.sin(np.pi * i / (100 + 2 * j)):.4f}\n"
                                     for i in range(150))


def _study_dir(tmp: Path, bad_text: str | None, n: int = 4) -> Path:
    """Two players of ``n`` clean clouds; bob's trial_01 replaced by ``bad_text`` (None: removed)."""
    data = tmp / "study"
    for p, player in enumerate(("ann", "bob")):
        (data / player).mkdir(parents=True)
        for k in range(n):
            (data / player / f"trial_{k:02d}.csv").write_text(_distinct_cloud(p * n + k))
    if bad_text is None:
        (data / "bob" / "trial_01.csv").unlink()
    else:
        (data / "bob" / "trial_01.csv").write_text(bad_text)
    return data


def _model_dir(tmp: Path, obj) -> Path:
    model = tmp / "model"
    model.mkdir()
    text = obj if isinstance(obj, str) else json.dumps(obj)
    (model / "model.json").write_text(text)
    return model


def _distortion_model(tmp: Path, **change) -> Path:
    """An identity distortion model file (no distortion), with ``change`` applied."""
    params = {n: 0.0 for n in ("h11", "h12", "h13", "h21", "h22", "h23", "h31", "h32", "h33",
                               "k1", "k2", "k3", "k4", "ox", "oy")}
    params.update(h11=1.0, h22=1.0, h33=1.0)
    doc = {"format": "microcal-distortion-model", "version": 1, "image_size": [64, 48],
           "norm_radius": 40.0, "params": params}
    doc.update(change)
    path = tmp / "dist model.json"
    path.write_text(json.dumps(doc))
    return path


# ---------------------------------------------------------------- the corpus
# (id, program, build(tmp) -> argv, words the error line must contain)
CASES = [
    # ---- swarmfit
    ("swarmfit-demo-runs-zero", "swarmfit",
     lambda t: ["demo", "--runs", "0", "-o", str(t / "out")], ["--runs"]),
    ("swarmfit-demo-dim-one", "swarmfit",
     lambda t: ["demo", "--dim", "1", "--runs", "1", "-o", str(t / "out")], ["--dim"]),
    ("swarmfit-demo-output-under-a-file", "swarmfit",
     lambda t: ["demo", "--runs", "1", "--max-evals", "50", "--dim", "2",
                "-o", str(_a_file(t) / "out")], ["afile.txt"]),
    ("swarmfit-demo-huge-max-evals", "swarmfit",
     lambda t: ["demo", "--max-evals", "1e400", "-o", str(t / "out")], ["--max-evals"]),
    ("swarmfit-bench-rastrigin-unknown-method", "swarmfit",
     lambda t: ["bench", "rastrigin", "--methods", "no-such-method", "--trials", "1",
                "-o", str(t / "out")], ["no-such-method"]),
    ("swarmfit-bench-coco-bad-functions", "swarmfit",
     lambda t: ["bench", "coco", "--methods", "pso", "--functions", "30-40",
                "-o", str(t / "out")], ["30"]),
    ("swarmfit-bench-coco-executor-nonsense", "swarmfit",
     lambda t: ["bench", "coco", "--methods", "pso", "--executor", "carrier-pigeon",
                "-o", str(t / "out")], ["carrier-pigeon"]),

    # ---- puttstat fit / compare-models / compare-optimisers: the cloud CSV
    ("puttstat-fit-empty-file", "puttstat",
     lambda t: ["fit", str(_cloud(t, ""))], ["stroke.csv"]),
    ("puttstat-fit-header-only", "puttstat",
     lambda t: ["fit", str(_cloud(t, "frame,x_cm\n"))], ["stroke.csv"]),
    ("puttstat-fit-truncated-row", "puttstat",
     lambda t: ["fit", str(_cloud(t, GOOD_CLOUD[:-30] + "\n41,0.3,7,8,9\n42"))], ["stroke.csv"]),
    ("puttstat-fit-wrong-columns", "puttstat",
     lambda t: ["fit", str(_cloud(t, "time,position\n0,1\n1,2\n"))], ["stroke.csv", "missing column 'frame'"]),
    ("puttstat-fit-text-in-x", "puttstat",
     lambda t: ["fit", str(_cloud(t, _with_x(10, "abc")))],
     ["stroke.csv", "row"]),
    ("puttstat-fit-nan-x", "puttstat",
     lambda t: ["fit", str(_cloud(t, _with_x(10, "nan")))],
     ["stroke.csv"]),
    ("puttstat-fit-inf-x", "puttstat",
     lambda t: ["fit", str(_cloud(t, "frame,x_cm\n" + "".join(f"{i},{'inf' if i == 7 else i}\n"
                                                               for i in range(30))))], ["stroke.csv"]),
    ("puttstat-fit-huge-x", "puttstat",
     lambda t: ["fit", str(_cloud(t, "frame,x_cm\n" + "".join(f"{i},{'1e308' if i == 7 else i}\n"
                                                               for i in range(30))))], ["stroke.csv"]),
    ("puttstat-fit-fractional-frames", "puttstat",
     lambda t: ["fit", str(_cloud(t, "frame,x_cm\n" + "".join(f"{i / 3:.3f},{i}\n" for i in range(30))))],
     ["stroke.csv", "frame"]),
    ("puttstat-fit-utf16", "puttstat",
     lambda t: ["fit", str(_cloud(t, GOOD_CLOUD.encode("utf-16")))], ["stroke.csv"]),
    ("puttstat-fit-latin1-header", "puttstat",
     lambda t: ["fit", str(_cloud(t, ("frame,x_cm,rem\n" + "0,0,caf\xe9\n1,1,d\xe9j\xe0\n")
                                  .encode("latin-1")))], ["stroke.csv"]),
    ("puttstat-fit-binary-garbage", "puttstat",
     lambda t: ["fit", str(_cloud(t, bytes(range(256)) * 4))], ["stroke.csv"]),
    ("puttstat-fit-missing-file", "puttstat",
     lambda t: ["fit", str(t / "no such stroke.csv")], ["no such stroke.csv"]),
    ("puttstat-fit-directory", "puttstat",
     lambda t: ["fit", str((t / "a folder").mkdir() or t / "a folder")], ["a folder"]),
    ("puttstat-fit-hostile-name", "puttstat",
     lambda t: ["fit", str(_cloud(t, "frame,x_cm\n", name="tir  ñ — 🏌️ stroke.csv"))],
     ["tir  ñ — 🏌️ stroke.csv"]),
    ("puttstat-fit-components-zero", "puttstat",
     lambda t: ["fit", "--components", "0", str(_cloud(t, GOOD_CLOUD))], ["components", "1..4"]),
    ("puttstat-compare-models-nan", "puttstat",
     lambda t: ["compare-models", str(_cloud(t, _with_x(10, "NaN")))], ["stroke.csv"]),
    ("puttstat-compare-models-max-components", "puttstat",
     lambda t: ["compare-models", "--max-components", "9", str(_cloud(t, GOOD_CLOUD))],
     ["--max-components"]),
    ("puttstat-compare-optimisers-unknown-method", "puttstat",
     lambda t: ["compare-optimisers", str(_cloud(t, GOOD_CLOUD)), "--methods", "telepathy", "--runs",
                "1"], ["telepathy"]),
    ("puttstat-compare-optimisers-empty", "puttstat",
     lambda t: ["compare-optimisers", str(_cloud(t, "")), "--runs", "1", "--methods", "varpro"],
     ["stroke.csv"]),

    # ---- puttstat detect
    ("puttstat-detect-corrupt-video", "puttstat",
     lambda t: ["detect", str(_cloud(t, b"\x00\x00\x00\x18ftypmp42" + os.urandom(2000), "rec.mp4")),
                *MARKER, "-o", str(t / "out.csv")], ["rec.mp4"]),
    ("puttstat-detect-missing-video", "puttstat",
     lambda t: ["detect", str(t / "missing.mp4"), *MARKER, "-o", str(t / "out.csv")], ["missing.mp4"]),
    ("puttstat-detect-empty-image-folder", "puttstat",
     lambda t: ["detect", str((t / "frames").mkdir() or t / "frames"), *MARKER, "-o", str(t / "out.csv")],
     ["frames"]),
    ("puttstat-detect-corrupt-frame", "puttstat",
     lambda t: ["detect", str(_detect_frames(t)), "--fps", "210", *MARKER, "-o", str(t / "out.csv")],
     ["frame_0001.png"]),
    ("puttstat-detect-output-under-a-file", "puttstat",
     lambda t: ["detect", str(_detect_frames(t, corrupt=False)), "--fps", "210",
                *MARKER, "-o", str(_a_file(t) / "out.csv")], ["afile.txt"]),
    ("puttstat-detect-bad-roi", "puttstat",
     lambda t: ["detect", str(_detect_frames(t, corrupt=False)), "--roi", "10,10,5",
                *MARKER[2:], "-o", str(t / "out.csv")], ["roi", "four integers"]),

    # ---- puttstat study / attribute / demo
    ("puttstat-study-missing-folder", "puttstat",
     lambda t: ["study", str(t / "nowhere"), "-o", str(t / "model")], ["nowhere"]),
    ("puttstat-study-data-is-a-file", "puttstat",
     lambda t: ["study", str(_cloud(t, GOOD_CLOUD)), "-o", str(t / "model")], ["stroke.csv"]),
    ("puttstat-study-empty-folder", "puttstat",
     lambda t: ["study", str((t / "study").mkdir() or t / "study"), "-o", str(t / "model")], ["study"]),
    ("puttstat-study-player-with-too-few-trials", "puttstat",
     lambda t: ["study", str(_study_dir(t, None)), "--no-posterior",
                "--no-figures", "--workers", "1", "-o", str(t / "model")], ["bob", "usable trial"]),
    ("puttstat-study-three-trials-each", "puttstat",  # was an internal error in the baselines' nested CV
     lambda t: ["study", str(_study_dir(t, GOOD_CLOUD, n=3)), "--no-posterior", "--no-figures",
                "--workers", "1", "-o", str(t / "model")], ["study/ann", "3 usable trial(s)"]),
    ("puttstat-study-config-truncated", "puttstat",
     lambda t: ["study", str(_study_dir(t, GOOD_CLOUD)), "--config",
                str(_cloud(t, '{"px_per_cm": 3.', "config.json")), "-o", str(t / "model")], ["config.json"]),
    ("puttstat-study-output-under-a-file", "puttstat",
     lambda t: ["study", str(_study_dir(t, GOOD_CLOUD)), "-o", str(_a_file(t) / "model")], ["afile.txt"]),
    ("puttstat-attribute-model-other-version", "puttstat",
     lambda t: ["attribute", "--model", str(_model_dir(t, {"schema_version": 99, "players": ["a"]})),
                str(_cloud(t, GOOD_CLOUD))], ["model.json", "version"]),
    ("puttstat-attribute-model-truncated-json", "puttstat",
     lambda t: ["attribute", "--model", str(_model_dir(t, '{"schema_version": 1, "play')),
                str(_cloud(t, GOOD_CLOUD))], ["model.json"]),
    ("puttstat-attribute-model-folder-empty", "puttstat",
     lambda t: ["attribute", "--model", str((t / "model").mkdir() or t / "model"),
                str(_cloud(t, GOOD_CLOUD))], ["model"]),
    ("puttstat-demo-output-under-a-file", "puttstat",
     lambda t: ["demo", "--trials", "2", "-o", str(_a_file(t) / "demo")], ["afile.txt"]),
    ("puttstat-demo-trials-negative", "puttstat",
     lambda t: ["demo", "--trials", "-3", "-o", str(t / "demo")], ["--trials"]),

    # ---- microcal focus
    ("microcal-focus-stack-corrupt-tiff", "microcal",
     lambda t: ["focus-stack", str(_cloud(t, b"II*\x00" + b"\x07" * 40, "stack.tif"))], ["stack.tif"]),
    ("microcal-focus-stack-text-as-png", "microcal",
     lambda t: ["focus-stack", str(_stack_with_fake_png(t))], ["img_02.png"]),
    ("microcal-focus-stack-missing", "microcal",
     lambda t: ["focus-stack", str(t / "no stack")], ["no stack"]),
    ("microcal-focus-fit-inf", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, "height_mm,focus_steps\n" + "".join(
         f"{h},{'inf' if h == 5 else 100 + 10 * h}\n" for h in range(20)), "cal.csv")),
         "-o", str(t / "cal.json")], ["cal.csv"]),
    ("microcal-focus-fit-utf16", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, ("height_mm,focus_steps\n" + "".join(
         f"{h},{100 + 10 * h}\n" for h in range(20))).encode("utf-16"), "cal.csv")),
         "-o", str(t / "cal.json")], ["cal.csv"]),
    ("microcal-focus-fit-output-under-a-file", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, "height_mm,focus_steps\n" + "".join(
         f"{h},{100 + 10 * h + 0.1 * h * h}\n" for h in range(20)), "cal.csv")),
         "-o", str(_a_file(t) / "cal.json")], ["afile.txt"]),
    ("microcal-height-truncated-json", "microcal",
     lambda t: ["height", str(_cloud(t, '{"order": 4, "coeff', "cal.json")), "--focus-steps", "10"],
     ["cal.json"]),
    ("microcal-height-not-a-calibration", "microcal",
     lambda t: ["height", str(_cloud(t, '[1, 2, 3]', "cal.json")), "--focus-steps", "10"], ["cal.json"]),
    ("microcal-height-focus-steps-nan", "microcal",
     lambda t: ["height", str(_focus_calibration(t)), "--focus-steps", "nan"], ["--focus-steps"]),

    # ---- microcal colour
    ("microcal-colour-wrong-columns", "microcal",
     lambda t: ["colour", str(_points(t, "measured.csv", "patch,red,green,blue\n1,2,3,4\n")),
                str(_points(t, "reference.csv", GOOD_PATCHES))], ["measured.csv", "'r'"]),
    ("microcal-colour-latin1", "microcal",
     lambda t: ["colour", str(_cloud(t, GOOD_PATCHES.replace("patch", "patch\xe9").encode("latin-1"),
                                     "measured.csv")),
                str(_points(t, "reference.csv", GOOD_PATCHES))], ["measured.csv"]),
    ("microcal-colour-patches-disagree", "microcal",
     lambda t: ["colour", str(_points(t, "measured.csv", GOOD_PATCHES)),
                str(_points(t, "reference.csv", GOOD_PATCHES.replace("\n24,", "\n99,")))],
     ["different patch numbers"]),
    ("microcal-colour-output-under-a-file", "microcal",
     lambda t: ["colour", str(_points(t, "measured.csv", GOOD_PATCHES)),
                str(_points(t, "reference.csv", GOOD_PATCHES)), "-o", str(_a_file(t) / "ccm.json")],
     ["afile.txt"]),
    ("microcal-colour-apply-corrupt-image", "microcal",
     lambda t: ["colour-apply", str(_png_garbage(t, "photo.png")), "--ccm", str(_ccm(t)),
                "-o", str(t / "out.png")], ["photo.png"]),
    ("microcal-colour-apply-ccm-wrong-shape", "microcal",
     lambda t: ["colour-apply", str(_png(t, "photo.png")),
                "--ccm", str(_cloud(t, json.dumps({"ccm": [[1, 0], [0, 1]], "encoding": "srgb8"}),
                                    "ccm.json")),
                "-o", str(t / "out.png")], ["ccm.json"]),

    # ---- microcal match / stitch
    ("microcal-match-corrupt-image", "microcal",
     lambda t: ["match", str(_png(t, "tile.png", (8, 8, 3))), str(_png_garbage(t, "board.png"))],
     ["board.png"]),
    ("microcal-match-template-larger", "microcal",
     lambda t: ["match", str(_png(t, "tile.png", (40, 40, 3))), str(_png(t, "board.png", (20, 20, 3)))],
     ["tile.png"]),
    ("microcal-match-image-is-directory", "microcal",
     lambda t: ["match", str(_png(t, "tile.png", (8, 8, 3))), str((t / "board.png").mkdir() or t / "board.png")],
     ["board.png"]),
    ("microcal-stitch-one-corrupt", "microcal",
     lambda t: ["stitch", str(_png(t, "left.png")), str(_png_garbage(t, "right é.png")),
                "-o", str(t / "mosaic.png")], ["right é.png"]),
    ("microcal-stitch-output-extension", "microcal",
     lambda t: ["stitch", str(_png(t, "left.png")), str(_png(t, "right.png", seed=1)),
                "-o", str(t / "mosaic.docx")], ["mosaic.docx"]),

    # ---- microcal register-points
    ("microcal-register-points-empty", "microcal",
     lambda t: ["register-points", str(_points(t, "a.csv", "")), str(_points(t, "b.csv", GOOD_POINTS))],
     ["a.csv"]),
    ("microcal-register-points-nan", "microcal",
     lambda t: ["register-points", str(_points(t, "a.csv", GOOD_POINTS)),
                str(_points(t, "b.csv", GOOD_POINTS.replace("\n", "\nnan,1\n", 1)))], ["b.csv"]),
    ("microcal-register-points-huge", "microcal",
     lambda t: ["register-points", str(_points(t, "a.csv", GOOD_POINTS + "1e300,1e300\n")),
                str(_points(t, "b.csv", GOOD_POINTS))], ["a.csv"]),

    # ---- microcal distortion / undistort / measure
    ("microcal-distortion-corrupt-grid-image", "microcal",
     lambda t: ["distortion", str(_png_garbage(t, "grid.png")), "--grid", "5x5",
                "-o", str(t / "model.json")], ["grid.png"]),
    ("microcal-distortion-bad-grid-option", "microcal",
     lambda t: ["distortion", str(_png(t, "grid.png")), "--grid", "five-by-five",
                "-o", str(t / "model.json")], ["--grid"]),
    ("microcal-distortion-points-wrong-types", "microcal",
     lambda t: ["distortion", "--points", str(_points(t, "det.csv", "x,y\n1,2\n3,four\n5,6\n")),
                "--reference", str(_points(t, "ref.csv", GOOD_POINTS)), "--size", "64x48",
                "-o", str(t / "model.json")], ["det.csv"]),
    ("microcal-undistort-model-other-version", "microcal",
     lambda t: ["undistort", "--points", str(_points(t, "p.csv", GOOD_POINTS)),
                "--model", str(_distortion_model(t, version=7)), "-o", str(t / "out.csv")],
     ["dist model.json", "version"]),
    ("microcal-undistort-missing-model", "microcal",
     lambda t: ["undistort", "--points", str(_points(t, "p.csv", GOOD_POINTS)),
                "--model", str(t / "nomodel.json"), "-o", str(t / "out.csv")], ["nomodel.json"]),
    ("microcal-measure-wrong-columns", "microcal",
     lambda t: ["measure", str(_points(t, "ruler.csv", GOOD_POINTS)),
                "--model", str(_distortion_model(t, version=7))], ["ruler.csv"]),

    # ---- second round: options out of range, damaged companions, outputs that are folders
    ("puttstat-fit-too-few-points", "puttstat",
     lambda t: ["fit", str(_cloud(t, "frame,x_cm\n0,0\n1,0.1\n2,0.3\n"))], ["stroke.csv"]),
    ("puttstat-fit-duplicate-frames", "puttstat",
     lambda t: ["fit", str(_cloud(t, GOOD_CLOUD + "59,0.1\n"))], ["stroke.csv", "frame"]),
    ("puttstat-fit-fps-zero", "puttstat",
     lambda t: ["fit", "--fps", "0", str(_cloud(t, GOOD_CLOUD))], ["fps"]),
    ("puttstat-fit-fps-nan", "puttstat",
     lambda t: ["fit", "--fps", "nan", str(_cloud(t, GOOD_CLOUD))], ["fps"]),
    ("puttstat-fit-unknown-method", "puttstat",
     lambda t: ["fit", "--method", "nlopt:NO_SUCH", str(_cloud(t, GOOD_CLOUD))], ["NO_SUCH"]),
    ("puttstat-compare-optimisers-target-text", "puttstat",
     lambda t: ["compare-optimisers", "--target", "low", "--runs", "1", str(_cloud(t, GOOD_CLOUD))],
     ["target"]),
    ("puttstat-compare-optimisers-budget-zero", "puttstat",
     lambda t: ["compare-optimisers", "--max-evals", "0", "--runs", "1", str(_cloud(t, GOOD_CLOUD))],
     ["--max-evals"]),
    ("puttstat-compare-optimisers-max-time-negative", "puttstat",
     lambda t: ["compare-optimisers", "--max-time", "-1", "--runs", "1", str(_cloud(t, GOOD_CLOUD))],
     ["max-time"]),
    ("puttstat-detect-rgb-out-of-range", "puttstat",
     lambda t: ["detect", str(_detect_frames(t, corrupt=False)), "--fps", "210", *MARKER[:2],
                "--rgb-min", "300,0,0", "--rgb-max", "255,90,90", "--px-per-cm", "10",
                "-o", str(t / "out.csv")], ["rgb"]),
    ("puttstat-detect-preview-past-the-end", "puttstat",
     lambda t: ["detect", str(_detect_frames(t, corrupt=False)), "--fps", "210", *MARKER,
                "--preview", "999", "-o", str(t / "preview.png")], ["999"]),
    ("puttstat-detect-px-per-cm-negative", "puttstat",
     lambda t: ["detect", str(_detect_frames(t, corrupt=False)), "--fps", "210", *MARKER[:6],
                "--px-per-cm", "-4", "-o", str(t / "out.csv")], ["px-per-cm"]),
    ("puttstat-study-config-wrong-types", "puttstat",
     lambda t: ["study", str(_study_dir(t, GOOD_CLOUD)), "--config",
                str(_cloud(t, '{"px_per_cm": "lots", "fps": [1]}', "config.json")), "-o", str(t / "model")],
     ["config.json"]),
    ("puttstat-attribute-model-missing-fields", "puttstat",
     lambda t: ["attribute", "--model", str(_model_dir(t, {"schema_version": "puttstat.attribution/1"})),
                str(_cloud(t, GOOD_CLOUD))], ["model.json"]),
    ("microcal-focus-stack-roi-outside", "microcal",
     lambda t: ["focus-stack", str(_stack_with_fake_png(t, fake=False)), "--roi", "100,100,200,200"],
     ["region 100,100,200,200", "exceeds"]),
    ("microcal-focus-fit-order-seven", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, "height_mm,focus_steps\n" + "".join(
         f"{h},{100 + 10 * h}\n" for h in range(20)), "cal.csv")), "--order", "7",
                "-o", str(t / "cal.json")], ["order"]),
    ("microcal-focus-fit-step-zero", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, "height_mm,focus_steps\n" + "".join(
         f"{h},{100 + 10 * h}\n" for h in range(20)), "cal.csv")), "--step", "0", "-o", str(t / "cal.json")],
     ["step"]),
    ("microcal-focus-fit-output-is-a-folder", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, "height_mm,focus_steps\n" + "".join(
         f"{h},{100 + 10 * h + 0.1 * h * h}\n" for h in range(20)), "cal.csv")),
         "-o", str((t / "out").mkdir() or t / "out")], ["out"]),
    ("microcal-focus-fit-save-under-a-file", "microcal",
     lambda t: ["focus-fit", str(_cloud(t, "height_mm,focus_steps\n" + "".join(
         f"{h},{100 + 10 * h + 0.1 * h * h}\n" for h in range(20)), "cal.csv")),
         "-o", str(t / "cal.json"), "--save", str(_a_file(t) / "res")], ["afile.txt"]),
    ("microcal-colour-too-many-outliers", "microcal",
     lambda t: ["colour", str(_points(t, "measured.csv", GOOD_PATCHES)),
                str(_points(t, "reference.csv", GOOD_PATCHES)), "--outliers", "30"], ["outliers"]),
    ("microcal-colour-srgb8-out-of-range", "microcal",
     lambda t: ["colour", str(_points(t, "measured.csv", GOOD_PATCHES.replace("\n3,47,", "\n3,1e9,"))),
                str(_points(t, "reference.csv", GOOD_PATCHES))], ["measured.csv"]),
    ("microcal-colour-apply-ccm-is-distortion-model", "microcal",
     lambda t: ["colour-apply", str(_png(t, "photo.png")), "--ccm", str(_distortion_model(t)),
                "-o", str(t / "out.png")], ["dist model.json"]),
    ("microcal-colour-apply-output-under-a-file", "microcal",
     lambda t: ["colour-apply", str(_png(t, "photo.png")), "--ccm", str(_ccm(t)),
                "-o", str(_a_file(t) / "out.png")], ["afile.txt"]),
    ("microcal-match-cycles-zero", "microcal",
     lambda t: ["match", str(_png(t, "tile.png", (8, 8, 3))), str(_png(t, "board.png")), "--method", "pso",
                "--max-iter", "0"], ["--max-iter"]),
    ("microcal-stitch-save-is-a-file", "microcal",
     lambda t: ["stitch", str(_png(t, "left.png")), str(_png(t, "right.png", seed=1)),
                "-o", str(t / "mosaic.png"), "--save", str(_a_file(t))], ["afile.txt"]),
    ("microcal-register-points-one-column", "microcal",
     lambda t: ["register-points", str(_points(t, "a.csv", "x\n1\n2\n3\n")),
                str(_points(t, "b.csv", GOOD_POINTS))], ["a.csv", "y"]),
    ("microcal-distortion-points-count-mismatch", "microcal",
     lambda t: ["distortion", "--points", str(_points(t, "det.csv", GOOD_POINTS)),
                "--reference", str(_points(t, "ref.csv", "x,y\n1,2\n3,4\n5,7\n")), "--size", "64x48",
                "-o", str(t / "model.json")], ["det.csv"]),
    ("microcal-distortion-bad-size", "microcal",
     lambda t: ["distortion", "--points", str(_points(t, "det.csv", GOOD_POINTS)),
                "--reference", str(_points(t, "ref.csv", GOOD_POINTS)), "--size", "wide",
                "-o", str(t / "model.json")], ["--size"]),
    ("microcal-distortion-image-without-grid", "microcal",
     lambda t: ["distortion", str(_png(t, "grid.png")), "-o", str(t / "model.json")], ["--grid"]),
    ("microcal-undistort-nothing-to-correct", "microcal",
     lambda t: ["undistort", "--model", str(_distortion_model(t)), "-o", str(t / "out.csv")], ["IMAGE"]),
    ("microcal-undistort-model-damaged-params", "microcal",
     lambda t: ["undistort", "--points", str(_points(t, "p.csv", GOOD_POINTS)),
                "--model", str(_distortion_model(t, params={"k1": "x"})), "-o", str(t / "out.csv")],
     ["dist model.json"]),
    ("microcal-measure-mm-per-px-negative", "microcal",
     lambda t: ["measure", str(_points(t, "ruler.csv", "x1,y1,x2,y2\n0,0,10,0\n")),
                "--model", str(_distortion_model(t)), "--mm-per-px", "-2"], ["mm-per-px"]),
    ("swarmfit-bench-rastrigin-dim-zero", "swarmfit",
     lambda t: ["bench", "rastrigin", "--dim", "0", "--trials", "1", "-o", str(t / "out")], ["dim"]),
    ("swarmfit-bench-rastrigin-output-under-a-file", "swarmfit",
     lambda t: ["bench", "rastrigin", "--trials", "1", "--slow-trials", "1", "--iterations", "2",
                "--particles", "4", "--dim", "2", "--methods", "pso", "--executor", "serial",
                "-o", str(_a_file(t) / "out")], ["afile.txt"]),
    ("swarmfit-bench-coco-output-is-a-file", "swarmfit",
     lambda t: ["bench", "coco", "--methods", "pso", "--functions", "1", "--dims", "2", "--instances", "1",
                "--max-evals-per-dim", "10", "--executor", "serial", "-o", str(_a_file(t))], ["afile.txt"]),

    ("puttstat-detect-split-corrupt-frame", "puttstat",
     lambda t: ["detect", str(_detect_frames(t)), "--fps", "210", *MARKER, "--split",
                "-o", str(t / "strokes")], ["frame_0001.png"]),
    ("puttstat-detect-split-output-is-a-file", "puttstat",
     lambda t: ["detect", str(_detect_frames(t, corrupt=False)), "--fps", "210", *MARKER, "--split",
                "-o", str(_a_file(t))], ["afile.txt"]),
    ("microcal-colour-apply-output-extension", "microcal",
     lambda t: ["colour-apply", str(_png(t, "photo.png")), "--ccm", str(_ccm(t)),
                "-o", str(t / "out.docx")], ["out.docx"]),
    ("microcal-undistort-image-output-is-a-folder", "microcal",
     lambda t: ["undistort", str(_png(t, "photo.png", (48, 64, 3))), "--model", str(_distortion_model(t)),
                "-o", str((t / "out").mkdir() or t / "out")], ["out"]),
]


def _detect_frames(tmp: Path, corrupt: bool = True) -> Path:
    folder = tmp / "frames"
    folder.mkdir(exist_ok=True)
    for k in range(3):
        _png(folder, f"frame_{k:04d}.png", (16, 16, 3), seed=k)
    if corrupt:
        _png_garbage(folder, "frame_0001.png")
    return folder


def _stack_with_fake_png(tmp: Path, fake: bool = True, n: int = 4) -> Path:
    folder = tmp / "stack"
    folder.mkdir()
    for k in range(n):
        _png(folder, f"img_{k:02d}.png", (16, 16), seed=k)
    if fake:
        (folder / "img_02.png").write_text("this is not an image\n")
    return folder


def _study_dir_with_video(tmp: Path) -> Path:
    data = _study_dir(tmp, GOOD_CLOUD)
    (data / "bob" / "trial_03.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + bytes(300))
    return data


def _ccm(tmp: Path) -> Path:
    """A real CCM.json, written by ``microcal colour`` itself (outside the listed folder)."""
    src = tmp.parent / f"{tmp.name}-ccm"
    src.mkdir()
    (src / "m.csv").write_text(GOOD_PATCHES)
    (src / "r.csv").write_text(GOOD_PATCHES)
    code = microcal_main(["colour", str(src / "m.csv"), str(src / "r.csv"), "--method", "pinv",
                          "-o", str(src / "ccm.json")])
    assert code == 0
    return src / "ccm.json"


def _focus_calibration(tmp: Path) -> Path:
    """A real CAL.json, written by ``microcal focus-fit`` itself (outside the listed folder)."""
    src = tmp.parent / f"{tmp.name}-cal"
    src.mkdir()
    (src / "cal.csv").write_text("height_mm,focus_steps\n" + "".join(
        f"{h / 2},{100 + 10 * h + 0.1 * h * h}\n" for h in range(30)))
    code = microcal_main(["focus-fit", str(src / "cal.csv"), "--order", "3", "--method", "lstsq",
                          "--step", "0.5", "-o", str(src / "cal.json")])
    assert code == 0
    return src / "cal.json"


def _listing(root: Path) -> list[tuple[str, int]]:
    return sorted((str(p.relative_to(root)), p.stat().st_size if p.is_file() else -1)
                  for p in root.rglob("*"))


def _assert_one_line_error(prog: str, err: str, words) -> None:
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), f"expected one line on stderr, got {err!r}"
    line = lines[0]
    head, sep, message = line.partition(": error: ")
    assert sep and (head == prog or head.startswith(prog + " ")), line
    assert message.strip(), line
    for word in words:
        assert word in message, f"{word!r} not named in {line!r}"


@pytest.mark.parametrize("prog, build, words", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(prog, build, words, tmp_path, capsys, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # a command writing to a default folder writes it here
    argv = build(work)
    before = _listing(work)
    capsys.readouterr()
    try:
        code = MAINS[prog](argv)
    except SystemExit as exc:  # argparse refusing an option
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2, f"exit {code}; stderr: {err!r}"
    _assert_one_line_error(prog, err, words)
    assert out == ""
    assert _listing(work) == before


SUBPROCESS_CASES = [
    ("puttstat", lambda t: ["fit", str(_cloud(t, GOOD_CLOUD.encode("utf-16")))], ["stroke.csv"]),
    ("microcal", lambda t: ["match", str(_png(t, "tile.png", (8, 8, 3))), str(_png_garbage(t, "board.png"))],
     ["board.png"]),
    ("microcal", lambda t: ["focus-stack", str(_cloud(t, b"II*\x00" + b"\x07" * 40, "stack.tif"))],
     ["stack.tif", "TIFF"]),
    ("swarmfit", lambda t: ["demo", "--runs", "1", "--dim", "2", "-o", str(_a_file(t) / "out")], ["afile.txt"]),
]


@pytest.mark.parametrize("prog, build, words", SUBPROCESS_CASES,
                         ids=[f"{c[0]}-{k}" for k, c in enumerate(SUBPROCESS_CASES)])
def test_bad_input_through_the_installed_program(prog, build, words, tmp_path):
    argv = build(tmp_path)
    before = _listing(tmp_path)
    proc = subprocess.run([sys.executable, "-m", prog, *argv], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 2, proc.stderr
    _assert_one_line_error(prog, proc.stderr, words)
    assert proc.stdout == ""
    assert _listing(tmp_path) == before
