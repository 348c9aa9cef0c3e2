"""The putting pipeline end to end on synthetic data with known truth (``make demo``).

1. a synthetic study of the six players of the golf paper's Table 2 (:data:`DEMO_PLAYERS`),
   ``trials`` each, written as clouds (:func:`puttstat.synth.study.write_synth_study`);
2. a few of those trials rendered instead as 480x360 @ 210 fps h264 videos (one video per
   player of ``video_players``, its last ``strokes_per_video`` trials in a row) and found
   again by ``puttstat detect --split``: the detected clouds replace the written ones;
3. ``puttstat study``: fits (with posteriors), both outlier rules, signatures (Table 2) and
   the attribution model with its cross-validated evaluation;
4. a held-out recording (strokes of ``recording_players``, not in the study) rendered,
   detected, fitted with posteriors (``puttstat fit --posterior``) and attributed
   (``puttstat attribute``);
5. the optimiser comparison (:func:`puttstat.optimiser_comparison.compare_optimisers`) and the model
   comparison (:func:`puttstat.model_selection.compare_stroke_models`) on a few of the
   study's strokes, saved beside the study as ``compare_optimisers.json`` and
   ``compare_models.json``; side by side when the optimiser comparison has worker processes
   (:data:`FULL`): the model comparison runs in a thread of the main process, which otherwise
   only waits on them, and its line is printed after the optimiser comparison's as before;
6. the study's report (:mod:`puttstat.report`) as HTML and PDF.

Commands run in-process; their output goes to ``OUT/logs/`` and their command lines to
``OUT/commands.txt``; the terminal gets one line per step and a short summary table. Every
step's seed is ``seed`` or a named child of it (:func:`swarmfit.rng.child_seed`: the held-out
recording's is ``child_seed(seed, "held-out recording")``, never ``seed + 1``), and every run of
the optimiser comparison ends on evaluations, never on the clock: the same seed gives the same
numbers (only the times differ). :data:`FULL` and :data:`QUICK` size the steps.

It orchestrates commands (it runs ``puttstat detect``, ``study``, ``fit`` and ``attribute``
in-process), so it lives with the command line; the recordings it renders come from
:mod:`puttstat.synth.recording`.

Examples
--------
>>> from puttstat.cli.demo_run import FULL, QUICK
>>> QUICK.trials < FULL.trials
True
"""
from __future__ import annotations

import json
import shutil
import sys
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from reports import write_report
from swarmfit.cli.steps import StepLog, text_table
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution
from swarmfit.io import atomic_path, write_json_atomic, write_text_atomic
from swarmfit.outputs import claim_folder, record_entries
from swarmfit.rng import child_seed, make_rng

from ..cloud import read_cloud
from ..columns import library_names
from ..model import param_names
from ..model_selection import compare_stroke_models
from ..optimiser_comparison import PAPER_METHODS, compare_optimisers
from ..report import MODELS_FILE, OPTIMISERS_FILE, build_report
from ..synth.players import sample_player_params
from ..synth.recording import PX_PER_CM, REFERENCE_MM, strokes_trajectory
from ..synth.study import SEVENTH, synth_test_strokes, write_synth_study
from ..synth.video import render_video
from . import main

#: what the demo writes into its folder (recorded in the folder's manifest before it is written)
DEMO_ENTRIES = ("attribution.jsonl", "commands.txt", "compare", "fits.jsonl", "logs", "model", "recording.mp4",
                "recording_strokes", "recording_truth.csv", "study_data", "summary.txt", "unknown_data", "videos")

__all__ = ["DemoSize", "FULL", "QUICK", "DEMO_PLAYERS", "DemoResult", "write_demo_study", "run_demo"]

#: the study's players: Table 2's six (a seventh, puttstat.synth.study.SEVENTH, can be added)
DEMO_PLAYERS = ("P1", "P2", "P3", "P4", "P5", "P6")


@dataclass(frozen=True)
class DemoSize:
    """How much the demo does.

    Attributes
    ----------
    trials : int
        Trials per player of the study.
    video_players : tuple of str
        Players with one rendered video each.
    strokes_per_video : int
        Their last trials, rendered one after the other in that video.
    posterior : bool
        Posteriors for the study's trial fits (else Laplace uncertainty).
    compare_strokes : int
        Strokes of the optimiser and model comparisons (first trials of the first players).
    compare_methods : tuple of str
        Labels of :data:`puttstat.optimiser_comparison.METHODS`.
    compare_runs : int
        Seeded runs per method, stroke and protocol.
    compare_evals : int
        Evaluations per run, both protocols.
    compare_workers : int
        Worker processes of the optimiser comparison (1: serial; the results are the same).
    unknown_strokes : int
        Strokes of a seventh player the study never trains on (``puttstat study --unknown``):
        evaluation.json's flagged and false-flag rates, ours against the Mahalanobis baseline.
    """

    trials: int
    video_players: tuple[str, ...]
    strokes_per_video: int
    posterior: bool
    compare_strokes: int
    compare_methods: tuple[str, ...]
    compare_runs: int
    compare_evals: int
    compare_workers: int = 1
    unknown_strokes: int = 10


#: ``make demo``: the paper's 6 x 30 study, three two-stroke videos, Table 1's five methods and two
#: anchors on three strokes with the command line's default budget (20000 evaluations)
FULL = DemoSize(trials=30, video_players=("P1", "P2", "P3"), strokes_per_video=2, posterior=True,
                compare_strokes=3, compare_methods=(*PAPER_METHODS, "lsq-multistart", "varpro"),
                compare_runs=3, compare_evals=20_000, compare_workers=2)
#: ``make demo QUICK=1``: the same steps with less data
QUICK = DemoSize(trials=8, video_players=("P1", "P4"), strokes_per_video=1, posterior=False,
                 compare_strokes=1, compare_methods=("nelder-mead", "pso", "dpso", "varpro"),
                 compare_runs=2, compare_evals=2000, unknown_strokes=5)
#: trials per player of ``puttstat demo --quick`` (kept for callers)
QUICK_TRIALS = QUICK.trials
#: seconds per run of the optimiser comparison: a safety net, runs end on evaluations first
COMPARE_MAX_TIME = 120.0
#: the target MSE of the paper's stop rule sits this far above the study's fit of each stroke
TARGET_MARGIN = 1.05


def _detect_argv(video, out: Path) -> list[str]:
    """``puttstat detect VIDEO --split`` with the rendered scene's colour box and scale."""
    return ["detect", str(video.path), "--roi", ",".join(str(v) for v in video.roi),
            "--rgb-min", ",".join(str(v) for v in video.rgb_min),
            "--rgb-max", ",".join(str(v) for v in video.rgb_max),
            "--reference-px", str(PX_PER_CM * REFERENCE_MM / 10), "--reference-mm", str(REFERENCE_MM),
            "--split", "--json", "-o", str(out)]


def _render_and_detect(log: StepLog, name: str, params: Sequence[np.ndarray], folder: Path, seed: int):
    """Render the strokes as ``folder/NAME.mp4``, detect them into ``folder/NAME_strokes/``;
    returns the detected cloud paths and ``(true start, detected start)`` per stroke found."""
    x_px, starts = strokes_trajectory(params)
    video = render_video(folder / f"{name}.mp4", x_px, seed=seed)
    out = json.loads(log.run(main, _detect_argv(video, folder / f"{name}_strokes"), f"detect_{name}"))
    found = [s["start_frame"] for s in out["strokes"]]
    pairs = [(t, min(found, key=lambda f: abs(f - t))) if found else (t, None) for t in starts]
    return [Path(p) for p in out["output"]], pairs


def write_demo_study(folder: str | Path, size: DemoSize = FULL, *, seed: int = 0,
                     players: Sequence[str] = DEMO_PLAYERS, log: StepLog | None = None) -> pd.DataFrame:
    """Write the demo's study folder: clouds for every trial, except that the last
    ``size.strokes_per_video`` trials of each of ``size.video_players`` are rendered as one
    video (``folder/../videos/PLAYER.mp4``) and detected; their detected clouds replace the
    written ones under the same names (``truth.csv`` keeps the true parameters of all).

    Parameters
    ----------
    folder : path
        The study folder (one sub-folder per player, ``truth.csv``).
    size : DemoSize
    seed : int
    players : sequence of str
        The study's players (:data:`DEMO_PLAYERS`, optionally with a seventh).
    log : StepLog, optional
        Where the detect commands are logged (default: beside ``folder``, silent).

    Returns
    -------
    DataFrame
        One row per rendered trial: ``player, trial, video, true_start, detected_start``
        (``detected_start`` NaN when the stroke was not found; its written cloud is kept).
    """
    folder = Path(folder)
    log = log or StepLog(folder.parent, "puttstat", stream=None)
    write_synth_study(folder, n_trials=size.trials, variation=0.10, seed=seed, players=list(players))
    truth = pd.read_csv(folder / "truth.csv", dtype={"player": str, "trial": str})
    videos = folder.parent / "videos"
    videos.mkdir(parents=True, exist_ok=True)
    rows = []
    for player in (p for p in size.video_players if p in players):
        mine = truth[truth["player"] == player].tail(size.strokes_per_video)
        params = list(mine[_param_columns(mine)].to_numpy(float))
        clouds, pairs = _render_and_detect(log, player, params, videos, child_seed(seed, f"video {player}"))
        for (_, trial), (true, found), cloud in zip(mine.iterrows(), pairs, clouds):
            if found is not None:
                shutil.copyfile(cloud, folder / player / f"{trial['trial']}.csv")
            rows.append({"player": player, "trial": trial["trial"], "video": str(videos / f"{player}.mp4"),
                         "true_start": true, "detected_start": np.nan if found is None else found})
    table = pd.DataFrame(rows, columns=["player", "trial", "video", "true_start", "detected_start"])
    with atomic_path(videos / "videos.csv") as tmp:
        table.to_csv(tmp, index=False)
    return table


def _param_columns(frame: pd.DataFrame) -> list[str]:
    """The ``a1, b1, c1, ...`` columns of ``truth.csv``."""
    k = 1
    while f"a{k}" in frame.columns:
        k += 1
    return param_names(k - 1)


@dataclass
class DemoResult:
    """What :func:`run_demo` made.

    Attributes
    ----------
    folder : Path
    html, pdf : Path
        The study's report.
    summary : str
        The printed summary tables.
    rows : list of (str, str)
        The summary's (part, result) rows.
    """

    folder: Path
    html: Path
    pdf: Path
    summary: str
    rows: list


def _study(log: StepLog, data: Path, model: Path, size: DemoSize, seed: int, unknown: Path) -> dict:
    # --force: the demo owns its folder and rewrites its data; a study saved there by another
    # demo (--quick, another seed) is started over instead of refused
    argv = ["study", str(data), "-o", str(model), "--seed", str(seed), "--json", "--force", "--unknown", str(unknown),
            *([] if size.posterior else ["--no-posterior"])]
    n = len([p for p in data.iterdir() if p.is_dir()])
    what = "posteriors" if size.posterior else "Laplace"
    return json.loads(log.run(main, argv, "study", label=f"puttstat study: {n} players x {size.trials} "
                                                          f"trials ({what}), signatures, attribution"))


def _recording(log: StepLog, out: Path, players: Sequence[str], seed: int) -> list[dict]:
    """The held-out recording: render, detect, fit with posteriors, attribute (``seed`` seeds the
    fits; its children ``"players"`` and ``"video"`` the strokes drawn and the rendering)."""
    _, rng = make_rng(child_seed(seed, "players"))
    params = [sample_player_params(name, rng) for name in players]
    with log.step(f"held-out recording ({', '.join(players)}): render, detect, fit --posterior, attribute"):
        clouds, _ = _render_and_detect(log, "recording", params, out, child_seed(seed, "video"))
        names = [str(c) for c in clouds]
        write_text_atomic(out / "fits.jsonl", log.run(main, ["fit", *names, "--posterior", "--seed", str(seed),
                                                             "--json"], "fit"))
        text = log.run(main, ["attribute", *names, "--model", str(out / "model"), "--json"], "attribute")
        write_text_atomic(out / "attribution.jsonl", text)
    rows = [json.loads(line) for line in text.splitlines() if line.strip()]
    return [dict(r, truth=players[i] if i < len(players) else "?") for i, r in enumerate(rows)]


def _compare_strokes(data: Path, size: DemoSize, players: Sequence[str], folder: Path) -> list[Path]:
    """The first trial of the first ``compare_strokes`` players in the order 1, 3, 5, 2, 4, 6,
    copied to ``folder/PLAYER_TRIAL.csv`` (the comparisons label strokes by file name)."""
    order = list(players[0::2]) + list(players[1::2])
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for p in order[:size.compare_strokes]:
        trial = sorted((data / p).glob("*.csv"))[0]
        out.append(Path(shutil.copyfile(trial, folder / f"{p}_{trial.name}")))
    return out


def _compare_optimisers(log: StepLog, model: Path, strokes: list[Path], size: DemoSize, seed: int):
    """Table 1 and the fair comparison on ``strokes``, saved as ``MODEL/compare_optimisers.json``.

    The paper's target (MSE 0.75) is in the units of its recordings; here it is
    :data:`TARGET_MARGIN` times the worst of the study's fits of these strokes, so that
    reaching it means reaching (nearly) the optimum on every stroke.
    """
    fits = library_names(pd.read_csv(model / "fits.csv", dtype={"player": str, "trial": str}))
    keys = {tuple(s.stem.split("_", 1)) for s in strokes}
    mse = fits[[(p, t) in keys for p, t in zip(fits["player"], fits["trial"])]]["mse"]
    target = round(TARGET_MARGIN * float(mse.max()), 4)
    clouds = [read_cloud(s) for s in strokes]
    label = (f"optimiser comparison: {len(strokes)} stroke(s) x {len(size.compare_methods)} methods x "
             f"{size.compare_runs} runs x 2 protocols")
    with log.step(label):
        res = compare_optimisers(clouds, methods=list(size.compare_methods), runs=size.compare_runs,
                                 target=target, max_time=COMPARE_MAX_TIME, max_evals=size.compare_evals,
                                 paper_max_evals=size.compare_evals, seed=seed,
                                 execution=Execution(executor="processes" if size.compare_workers > 1 else "serial",
                                                     workers=size.compare_workers))
        record_entries(model, [OPTIMISERS_FILE])
        write_json_atomic(model / OPTIMISERS_FILE, res.to_json_dict())
    return res


def _models_label(strokes: list[Path]) -> str:
    return f"model comparison: K = 1..4 sinusoids on {len(strokes)} stroke(s), PSIS-LOO"


def _model_rows(model: Path, strokes: list[Path], seed: int) -> list[dict]:
    """K = 1..4 by PSIS-LOO on ``strokes``, written to ``MODEL/compare_models.json`` (JSON lines;
    the caller records the file in the folder's manifest)."""
    rows = []
    for s in strokes:
        out = compare_stroke_models(read_cloud(s), 4, seed=child_seed(seed, f"model comparison {s.stem}"))
        out = out.to_json_dict()
        out["file"] = str(s)
        rows.append(out)
    write_text_atomic(model / MODELS_FILE, "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows))
    return rows


def _compare_models(log: StepLog, model: Path, strokes: list[Path], seed: int) -> list[dict]:
    """The model comparison as a step of its own (:func:`_model_rows`)."""
    with log.step(_models_label(strokes)):
        record_entries(model, [MODELS_FILE])
        return _model_rows(model, strokes, seed)


def _models_beside(model: Path, strokes: list[Path], seed: int) -> Callable[[], tuple[list[dict], float]]:
    """Start :func:`_model_rows` in a thread; returns ``join() -> (rows, seconds)``, which
    re-raises its error. Beside an optimiser comparison in worker processes the main process only
    waits on them, so the thread has the interpreter to itself and a core the comparison's
    last, longest runs leave idle. A daemon thread: a Ctrl-C of the demo does not wait for it."""
    box: dict = {}

    def work() -> None:
        t0 = time.perf_counter()
        try:
            box["rows"] = _model_rows(model, strokes, seed)
        except BaseException as exc:   # handed to join(), in the main thread
            box["error"] = exc
        box["seconds"] = time.perf_counter() - t0

    record_entries(model, [MODELS_FILE])   # here, not in the thread: the manifest has one writer
    thread = threading.Thread(target=work, name="model comparison", daemon=True)
    thread.start()

    def join() -> tuple[list[dict], float]:
        thread.join()
        if "error" in box:
            raise box["error"]
        return box["rows"], box["seconds"]
    return join


def _comparisons(log: StepLog, model: Path, strokes: list[Path], size: DemoSize, seed: int):
    """The optimiser and the model comparisons (steps 4 and 5, their lines in that order): side
    by side when the optimiser comparison has worker processes, else one after the other (a
    thread beside a serial comparison would only share the interpreter's lock with it)."""
    if size.compare_workers <= 1:
        return _compare_optimisers(log, model, strokes, size, seed), _compare_models(log, model, strokes, seed)
    join = _models_beside(model, strokes, seed)
    optimisers = _compare_optimisers(log, model, strokes, size, seed)
    models, seconds = join()
    log.done(_models_label(strokes), seconds)
    return optimisers, models


def _reports(log: StepLog, model: Path, stem: Path) -> tuple[Path, Path]:
    with log.step("puttstat report: the study's document as HTML and PDF"):
        doc = build_report(model)
        html = write_report(doc, stem.with_name(stem.name + ".html"))
        pdf = write_report(doc, stem.with_name(stem.name + ".pdf"))
    return html, pdf


def _check_size(size: DemoSize, players: Sequence[str]) -> None:
    if size.trials < 4:
        raise UserInputError(f"trials: the study needs at least 4 trials per player, got {size.trials}")
    if size.strokes_per_video >= size.trials:
        raise UserInputError("strokes_per_video: must be fewer than the trials per player")
    if not 1 <= size.compare_strokes <= len(players):
        raise UserInputError(f"compare_strokes: expected 1..{len(players)}, got {size.compare_strokes}")


def run_demo(out: str | Path = "demo-output/putting", *, seed: int = 0, size: DemoSize | None = None,
             quick: bool = False, n_trials: int | None = None, players: Sequence[str] = DEMO_PLAYERS,
             recording_players: Sequence[str] = ("P1", "P3"), report: str | Path | None = None,
             stream=None, force: bool = False) -> DemoResult:
    """Run the whole pipeline into ``out`` and write the report; prints the summary.

    Parameters
    ----------
    out : str or Path
        Output folder.
    seed : int
        Seed of every step.
    size : DemoSize, optional
        Default :data:`QUICK` with ``quick``, else :data:`FULL`.
    quick : bool
    n_trials : int, optional
        Overrides ``size.trials``.
    players : sequence of str
        The study's players.
    recording_players : sequence of str
        Players of the held-out recording (one stroke each).
    report : path, optional
        Stem of the reports (``STEM.html``, ``STEM.pdf``); default ``out`` itself, i.e. the
        reports sit beside the folder (``demo-output/putting.html``).
    stream : text stream, optional
        Progress and summary (default ``sys.stdout``).
    force : bool
        Write into a folder holding files this toolkit did not write (they are kept).

    Returns
    -------
    DemoResult
    """
    size = size or (QUICK if quick else FULL)
    if n_trials is not None:
        size = replace(size, trials=int(n_trials))
    _check_size(size, players)
    out = claim_folder(out, force=force)   # new, empty, or a demo folder: never a user's folder
    out.mkdir(exist_ok=True)
    record_entries(out, DEMO_ENTRIES)
    stream = sys.stdout if stream is None else stream
    log = StepLog(out, "puttstat", total=6, stream=stream)
    log.say(f"puttstat demo (seed {seed}) -> {out}")
    data, model = out / "study_data", out / "model"
    with log.step(f"synthetic study: {len(players)} players x {size.trials} trials; "
                  f"{len(size.video_players)} video(s) rendered and detected"):
        videos = write_demo_study(data, size, seed=seed, players=players, log=log)
        # a seventh player's strokes, from a seed of their own: the study must flag them as unknown
        shutil.rmtree(out / "unknown_data", ignore_errors=True)   # no strokes left by another size
        synth_test_strokes(out / "unknown_data" / SEVENTH, players=[SEVENTH], n_per_player=size.unknown_strokes,
                           seed=child_seed(seed, "unknown player"))
    study = _study(log, data, model, size, seed, out / "unknown_data")
    attributed = _recording(log, out, list(recording_players), child_seed(seed, "held-out recording"))
    strokes = _compare_strokes(data, size, players, out / "compare")
    optimisers, models = _comparisons(log, model, strokes, size, seed)
    html, pdf = _reports(log, model, Path(report) if report is not None else out)
    rows = summary_rows(size, videos, study, attributed, optimisers, models)
    text = (f"\nPutting (seed {seed})\n" + text_table(rows, ["part", "result"], indent="  ") +
            "\n\n" + optimiser_table(optimisers) + f"\n\nreports: {html}\n         {pdf}")
    write_text_atomic(out / "summary.txt", text.lstrip("\n") + "\n")
    log.say(text)
    return DemoResult(out, html, pdf, text, rows)


def _video_row(videos: pd.DataFrame) -> str:
    found = videos["detected_start"].notna()
    err = (videos["detected_start"] - videos["true_start"]).abs()[found]
    worst = f"start frames within {int(err.max())} frame(s) of the truth" if found.any() else "none found"
    return (f"{int(found.sum())}/{len(videos)} strokes found in {videos['video'].nunique()} rendered "
            f"videos by puttstat detect --split; {worst}")


def _study_rows(study: dict) -> list[tuple[str, str]]:
    players = study["players"]
    n = sum(v["n_trials"] for v in players.values())
    cal = sum(v["n_outliers_calibrated"] for v in players.values())
    paper = sum(v["n_outliers_paper"] for v in players.values())
    sig, cv = study["signature"], study["cv"]
    best = study.get("best_baseline")
    base = study["baselines"].get(best) if best else None
    vs = f"; best baseline {best}: accuracy {base['accuracy']:.3f}, log loss {base['log_loss']:.3f}" if base else ""
    return [("study", f"{len(players)} players, {n} trials fitted, {study['excluded']} excluded; outliers: "
                      f"{cal} by the calibrated rule, {paper} by the paper's"),
            ("attribution", f"{cv['n_splits']}-fold CV: signature model accuracy {sig['accuracy']:.3f}, "
                            f"log loss {sig['log_loss']:.3f}{vs}; attribute uses {study.get('chosen')}"),
            ("unknown", _unknown_row(study.get("unknown_players")))]


def _unknown_row(u: dict | None) -> str:
    """The seventh player's strokes flagged by our chosen rule and by the Mahalanobis rule, and the
    false flags on held-out known strokes."""
    if u is None or u.get("folder") is None:
        return "no strokes of an unknown player"
    parts = []
    for name, label in ((u["chosen"], f"ours ({u['chosen']})"), ("mahalanobis", "Mahalanobis baseline")):
        m = u["models"][name]
        parts.append(f"{label} {m['note']}" if m["flagged_rate"] is None else
                     f"{label} {100 * m['flagged_rate']:.0f}% flagged at {100 * m['false_flag_rate']:.1f}% false flags")
    return f"{u['n_unknown']} strokes of {', '.join(u['players'])} (never trained on): " + "; ".join(parts)


def _recording_row(attributed: list[dict]) -> str:
    parts = []
    for r in attributed:
        p = r["probabilities"][r["player"]]
        flag = ", unknown" if r.get("unknown") else ""
        parts.append(f"{r['truth']} -> {r['player']} ({p:.3f}{flag})")
    right = sum(r["truth"] == r["player"] for r in attributed)
    return f"{right}/{len(attributed)} held-out strokes attributed right: " + ", ".join(parts)


def _models_row(models: list[dict]) -> str:
    best = [str(m["best"]) for m in models]
    return f"{len(models)} stroke(s): K = {', '.join(best)} sinusoids chosen by {models[0]['criterion']}"


def summary_rows(size: DemoSize, videos, study, attributed, optimisers, models) -> list[tuple[str, str]]:
    """The (part, result) rows of the printed summary; no timings (the same seed prints the
    same rows).

    Parameters
    ----------
    size : DemoSize
    videos : DataFrame
        :func:`write_demo_study`'s table of rendered trials.
    study : dict
        ``puttstat study --json``.
    attributed : list of dict
        ``puttstat attribute --json`` rows with the true player (``truth``).
    optimisers : OptimiserComparison
    models : list of dict
        ``compare-models`` objects.

    Returns
    -------
    list of (str, str)
    """
    fair = optimisers.fair_summary
    best = fair.groupby("method")["success_rate"].mean().sort_values(ascending=False, kind="stable")
    return [("videos", _video_row(videos)), *_study_rows(study), ("recording", _recording_row(attributed)),
            ("optimisers", f"{len(fair['stroke'].unique())} stroke(s), target MSE {optimisers.target:g}; most "
                           f"successful: {best.index[0]} ({best.iloc[0]:.2f} of runs at the best optimum)"),
            ("models", _models_row(models))]


def optimiser_table(res) -> str:
    """Per method over the strokes: share of runs reaching the paper-rule target, share of
    fair-comparison runs at the best optimum, median final MSE and evaluations.

    Parameters
    ----------
    res : OptimiserComparison

    Returns
    -------
    str
        A heading line and the table, best method first.
    """
    paper = res.summary.groupby("method", sort=False).agg(target=("target_rate", "mean"))
    fair = res.fair_summary.groupby("method", sort=False).agg(
        success=("success_rate", "mean"), mse=("median_mse", "median"), evals=("median_nfev", "median"))
    t = paper.join(fair).sort_values(["success", "target"], ascending=False, kind="stable")
    rows = [[m, f"{r.target:.2f}", f"{r.success:.2f}", f"{r.mse:.4f}", int(r.evals)] for m, r in t.iterrows()]
    head = (f"  Optimisers ({res.runs['run'].nunique()} runs per method and stroke, at most "
            f"{res.fair_max_evals} evaluations): share reaching MSE <= {res.target:g} (paper's rule), share at the "
            "best optimum (fair), median MSE and evaluations")
    return head + "\n" + text_table(rows, ["method", "target", "best", "MSE", "evals"], indent="  ")
