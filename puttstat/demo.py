"""The putting pipeline end to end on synthetic data with known truth (``make demo``).

1. a synthetic study of six players modelled on the golf paper's Table 2 (6 x 30 trials);
2. ``puttstat study``: fits with posteriors, outlier rules (calibrated; the paper's), signatures and the
   attribution model with its cross-validated evaluation;
3. a rendered 480x360 @ 210 fps h264 recording holding two strokes of two of the players;
4. ``puttstat detect --split``: the strokes as point clouds in cm;
5. ``puttstat fit --posterior``: phases with 90% credible intervals;
6. ``puttstat attribute``: who made each stroke of the recording.

Every step runs the real command line in-process, printing the command first.

Examples
--------
>>> from puttstat.demo import recording_trajectory
>>> x_px, starts = recording_trajectory(["P1", "P3"], seed=0)
>>> len(starts), bool(x_px.min() > 0 and x_px.max() < 480)
(2, True)
"""
from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np

from swarmfit.io import write_text_atomic
from swarmfit.rng import make_rng

from .cli import main

#: pixels per cm of the rendered recording, and the paper's reference length (585 mm)
PX_PER_CM = 5.0
REFERENCE_MM = 585.0
ADDRESS_PX = 200.0


def _stroke_cm(params: np.ndarray, rest_frames: int, return_frames: int) -> np.ndarray:
    """Rest at address, the model stroke, a smooth return to address, rest again."""
    from . import model
    from .synth.players import stroke_window

    tail = 15
    end = int(stroke_window(params, tail_frames=tail)) - tail  # the follow-through's peak
    stroke = model.curve(params, np.arange(end + 1, dtype=float))
    peak = float(stroke[-1])
    back = peak * 0.5 * (1 + np.cos(np.linspace(0, np.pi, return_frames)))
    # the last rest frame is the model's t = 0 (x(0) = 0, the fit's frame 0), as in
    # puttstat.synth.video.session_trajectory: stroke[0] is not repeated after the rest
    return np.concatenate([np.zeros(rest_frames), stroke[1:], back, np.zeros(rest_frames)])


def recording_trajectory(players: list[str], seed=0, *, rest_frames: int = 90,
                         return_frames: int = 80) -> tuple[np.ndarray, list[int]]:
    """Marker x in pixels for a recording of one stroke per player, and the true start frames."""
    from .synth.players import sample_player_params

    _, rng = make_rng(seed)
    pieces, starts, offset = [], [], 0
    for name in players:
        cm = _stroke_cm(sample_player_params(name, rng), rest_frames, return_frames)
        starts.append(offset + rest_frames - 1)  # last address frame before the backswing
        pieces.append(cm)
        offset += cm.size
    return ADDRESS_PX + PX_PER_CM * np.concatenate(pieces), starts


def _run(argv: list[str], capture: Path | None = None) -> int:
    """Run one ``puttstat`` command in-process, echoing it; stdout optionally kept."""
    print(f"\n$ puttstat {shlex.join(argv)}", flush=True)
    if capture is None:
        code = main(argv)
    else:
        import contextlib
        import io

        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = main(argv)
        write_text_atomic(capture, buf.getvalue())
        print(buf.getvalue(), end="")
    if code != 0:
        raise SystemExit(f"demo: step failed with exit code {code}")
    return code


#: trials per player of ``puttstat demo --quick``
QUICK_TRIALS = 8


def run_demo(out: str | Path = "demo-output/putting", *, seed: int = 0, n_trials: int | None = None,
             players: tuple[str, str] = ("P1", "P3"), quick: bool = False) -> Path:
    """Run the whole pipeline into ``out``; returns the folder.

    Parameters
    ----------
    out : str or Path
        Output folder.
    seed : int
        Seed of every step.
    n_trials : int, optional
        Trials per player of the synthetic study (default 30, :data:`QUICK_TRIALS` with
        ``quick``).
    players : tuple of str
        The players of the rendered recording.
    quick : bool
        The same steps with less data and computation, in well under a minute: fewer
        trials, and the study's trial fits without posteriors (``--no-posterior``; the
        recording's strokes still get theirs).

    Returns
    -------
    Path
    """
    from .synth.study import write_synth_study
    from .synth.video import render_video

    if n_trials is None:
        n_trials = QUICK_TRIALS if quick else 30
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = out / "study_data"
    print(f"Writing a synthetic study: 6 players x {n_trials} trials (10% variation) -> {data}")
    write_synth_study(data, n_trials=n_trials, variation=0.10, seed=seed)
    _run(["study", str(data), "-o", str(out / "model"), "--seed", str(seed), "--json",
          *(["--no-posterior"] if quick else [])])

    x_px, starts = recording_trajectory(list(players), seed=seed + 1)
    video = render_video(out / "recording.mp4", x_px, seed=seed)
    print(f"\nRendered {video.path} ({x_px.size} frames, strokes of {', '.join(players)} "
          f"starting at frames {starts})")
    roi = ",".join(str(v) for v in video.roi)
    rgb_min = ",".join(str(v) for v in video.rgb_min)
    rgb_max = ",".join(str(v) for v in video.rgb_max)
    _run(["detect", str(video.path), "--roi", roi, "--rgb-min", rgb_min, "--rgb-max", rgb_max,
          "--reference-px", str(PX_PER_CM * REFERENCE_MM / 10), "--reference-mm", str(REFERENCE_MM),
          "--split", "--json", "-o", str(out / "strokes")])
    clouds = sorted(str(p) for p in (out / "strokes").glob("stroke_*.csv"))
    _run(["fit", *clouds, "--posterior", "--seed", str(seed), "--json"], capture=out / "fits.jsonl")
    _run(["attribute", *clouds, "--model", str(out / "model"), "--json"], capture=out / "attribution.jsonl")
    _print_verdict(out / "attribution.jsonl", list(players))
    return out


def _print_verdict(path: Path, truth: list[str]) -> None:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    print("\nstroke  true  attributed  P(attributed)  unknown")
    for row, who in zip(rows, truth):
        p = row["probabilities"][row["player"]]
        print(f"{Path(row['file']).stem:>7}  {who:>4}  {row['player']:>10}  {p:13.3f}  {row['unknown']}")


if __name__ == "__main__":
    run_demo()
