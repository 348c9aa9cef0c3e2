"""``puttstat attribute INPUT... --model MODEL_DIR [--json]``: who made this stroke?

Each INPUT (a cloud CSV, or a video detected with the model's stored config) is fitted
quickly (the model's fit method, Laplace uncertainty from the Jacobian) and attributed:
probabilities per player (calibrated, summing to 1), the most probable player, and
``unknown`` when the stroke is unlike every known player. Inputs are processed in order;
one that cannot be read or fitted gives one error line on stderr and exit code 2 at the
end (the others are still reported).

Import cost is kept low for a fast start-up: numpy and our own modules only (no pandas,
matplotlib, scikit-learn or the samplers).
"""
from __future__ import annotations

import argparse
import sys

from swarmfit.cli.framework import declare_paths, examples
from swarmfit.cli.vocabulary import print_json
from swarmfit.errors import UserInputError
from swarmfit.extras import require
from swarmfit.inputs import check_distinct_files

from .fit import add_start_option


def register(subparsers) -> None:
    """Add ``attribute`` to the ``puttstat`` sub-commands.

    Parameters
    ----------
    subparsers : argparse subparsers action
        The ``puttstat`` sub-commands.
    """
    p = subparsers.add_parser(
        "attribute", help="probability that a stroke belongs to each known player",
        description="Attribute strokes (cloud CSVs or videos) to the players of a study model "
                    "(puttstat study): calibrated probabilities and an unknown-player flag.",
        epilog=examples("puttstat attribute stroke.csv --model model",
                        "puttstat attribute stroke.csv stroke2.csv --model model --json"))
    p.add_argument("inputs", metavar="INPUT", nargs="+", help="cloud CSV (frame, x_cm) or video")
    p.add_argument("--model", metavar="MODEL_DIR", required=True, help="folder with model.json (or the file)")
    p.add_argument("--json", action="store_true", help="one JSON object per input, one per line")
    p.add_argument("--seed", type=int, default=0, help="seed for the fit (default 0)")
    add_start_option(p, default=None, default_text="as in the study (error unless it used auto)")
    p.set_defaults(func=run)
    declare_paths(p, inputs=["inputs", "model"])


def attribute_file(path: str, model, *, seed: int = 0, start: str | None = None) -> dict:
    """Fit and attribute one input; returns the JSON-ready record (with ``mirrored`` and
    ``frame_shift`` from :func:`puttstat.fit.prepare_cloud`; ``start`` None: the study's).

    Parameters
    ----------
    path : str
        A cloud CSV or a video.
    model : puttstat.attribution.model.AttributionModel
        The study's model (``load_model(MODEL_DIR)``).
    seed : int
        Seed of the stroke fit.
    start : {"error", "auto"} or None
        A cloud not starting at frame 0 (:func:`puttstat.fit.prepare_cloud`); None: as the study did.

    Returns
    -------
    dict
        ``file, probabilities, player, unknown, distance2, model, unknown_rule, unknown_score,
        mirrored, frame_shift``: ``model`` names the classifier that answered (the study's chosen
        one) and ``unknown_rule`` the unknown-player rule applied.
    """
    from ..attribution.features import stroke_features  # lazy: the library imports numpy; --help stays fast
    from ..fit import fit_stroke
    from ..model import DEFAULT_FPS
    from ..trials import load_trial

    fit_cfg = model.info.get("fit", {})
    config = dict(model.info.get("detect_config") or {})
    cloud = load_trial(path, config, default_fps=fit_cfg.get("fps", DEFAULT_FPS))
    fit = fit_stroke(cloud, method=fit_cfg.get("method", "varpro"),
                     components=int(fit_cfg.get("components", 3)), seed=seed,
                     start=start or config.get("start", "error"))
    x, cov = stroke_features(fit, seed=seed, names=model.feature_names)
    res = model.attribute(x, cov)[0]
    return {"file": str(path), "probabilities": res["probabilities"], "player": res["player"],
            "unknown": res["unknown"], "distance2": res["distance2"], "model": res["model"],
            "unknown_rule": res["unknown_rule"], "unknown_score": res["unknown_score"],
            "mirrored": bool(fit.mirrored), "frame_shift": int(fit.frame_shift)}


def run(args: argparse.Namespace) -> int:
    """Run ``puttstat attribute`` on the parsed command line.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line of ``puttstat attribute``.

    Returns
    -------
    int
        The exit code, 0 (a user's error raises :class:`swarmfit.errors.UserInputError`: exit code 2).
    """
    require(["sklearn"], 'puttstat attribute (the attribution models)')
    from ..attribution.model import load_model  # lazy: the library imports numpy; --help stays fast
    from ..fit import prepared_notes
    from ..model import DEFAULT_FPS, check_fps

    check_distinct_files(args.inputs, "inputs")
    model = load_model(args.model)
    check_fps(model.info.get("fit", {}).get("fps", DEFAULT_FPS), f"{args.model}: fit: fps")  # not the stroke's fault
    status = 0
    for path in args.inputs:
        try:
            rec = attribute_file(path, model, seed=args.seed, start=args.start)
        except (UserInputError, FileNotFoundError) as exc:
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            if path not in msg:
                msg = f"{path}: {msg}"
            print(f"puttstat attribute: error: {msg}", file=sys.stderr)
            status = 2
            continue
        if args.json:
            print_json(args, rec)
        else:
            best = rec["probabilities"][rec["player"]]
            flag = "  UNKNOWN player (unlike every known player)" if rec["unknown"] else ""
            others = ", ".join(f"{k} {v:.2f}" for k, v in sorted(rec["probabilities"].items(),
                                                                 key=lambda kv: -kv[1])[1:3])
            print(f"{rec['file']}: {rec['player']} (p = {best:.2f}; next: {others}; model {rec['model']}, "
                  f"unknown rule {rec['unknown_rule']}){flag}", flush=True)
            for note in prepared_notes(rec["mirrored"], rec["frame_shift"]):
                print(f"  note: {note}", flush=True)
    return status
