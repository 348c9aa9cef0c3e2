"""Player studies on synthetic players (issue 5, "What it must show").

Fast fits (varpro point fit + Laplace feature covariance) keep these quick; the full CLI
with posteriors runs once in test_cli_study.py.
"""
import json

import numpy as np
import pytest

from puttstat.attribution.evaluation import classification_metrics
from puttstat.signature import OUTLIER_FEATURES, calibrated_outliers, paper_outliers
from puttstat.study import run_study
from puttstat.synth.study import SEVENTH, synth_test_strokes, write_synth_study
from puttstat.trials import discover_study, featurize_files
from swarmfit.errors import InputFileNotFound, UserInputError


def _features(records):
    ok = [r for r in records if r.ok]
    return np.array([r.features for r in ok]), np.array([r.feature_cov for r in ok]), ok


def make_study10(root):
    data = write_synth_study(root / "data", n_trials=30, variation=0.10, seed=2024)
    res = run_study(data, root / "model", seed=1, posterior=False, workers=2, figures=False)
    tests = synth_test_strokes(root / "test", n_per_player=10, variation=0.10, seed=77)
    seventh = synth_test_strokes(root / "seventh", players=[SEVENTH], n_per_player=20, variation=0.10, seed=78)
    rec_t = featurize_files([p for p, _ in tests], seed=5)
    rec_7 = featurize_files([p for p, _ in seventh], seed=6)
    return {"root": root, "res": res, "tests": tests, "rec_t": rec_t, "rec_7": rec_7}


@pytest.mark.slow
def test_study_10pct(tmp_path):
    """One 6 x 30 study (10 % variation) and fresh strokes, checked three ways (a single
    test so that parallel workers do not each build it)."""
    study10 = make_study10(tmp_path)
    check_fresh_strokes_accuracy_and_log_loss(study10)
    check_seventh_player_flagged_unknown_known_players_rarely(study10)
    check_study_outputs_follow_the_paper_rule(study10)


def check_fresh_strokes_accuracy_and_log_loss(study10):
    model = study10["res"].model
    X, S, ok = _features(study10["rec_t"])
    labels = {str(p): name for p, name in study10["tests"]}
    y = np.searchsorted(model.classes, [labels[r.file] for r in ok])
    assert len(ok) >= 0.95 * len(study10["tests"])
    met = classification_metrics(model.predict_proba(X, S), y, model.classes)
    assert met["accuracy"] >= 0.90, met
    assert met["log_loss"] <= 0.30, met


def check_seventh_player_flagged_unknown_known_players_rarely(study10):
    model = study10["res"].model
    X, S, _ = _features(study10["rec_t"])
    known_rate = model.is_unknown(X, S).mean()
    X7, S7, ok7 = _features(study10["rec_7"])
    assert len(ok7) >= 15
    unknown_rate = model.is_unknown(X7, S7).mean()
    assert known_rate <= 0.10, known_rate
    assert unknown_rate >= 0.8, unknown_rate


def check_study_outputs_follow_the_paper_rule(study10):
    res = study10["res"]
    out = study10["root"] / "model"
    import pandas as pd

    fits = pd.read_csv(out / "fits.csv")
    assert len(fits) == 180
    ev = json.loads((out / "evaluation.json").read_text())
    for player, g in fits.groupby("player"):
        params = g[[f"{p}{k}" for k in (1, 2, 3) for p in "abc"]].to_numpy()
        assert paper_outliers(params).outlier.tolist() == g["outlier_paper"].tolist()
        counts = ev["players"][player]
        phases = {k: g[k].to_numpy() for k in OUTLIER_FEATURES}
        assert counts["calibrated_cutoff"] == calibrated_outliers(phases).cutoff
        assert g["outlier_calibrated"].tolist() == (g["robust_d2"] > counts["calibrated_cutoff"]).tolist()
        assert g["outlier"].tolist() == g["outlier_calibrated"].tolist()  # the default rule
        assert counts["n_outliers"] == counts["n_outliers_calibrated"] == g["outlier_calibrated"].sum()
        assert counts["n_outliers_paper"] == g["outlier_paper"].sum()
    # the paper's rule flags many clean trials, the calibrated one few (issue 10, part 4)
    assert fits["outlier_paper"].mean() > 0.3 and fits["outlier_calibrated"].mean() < 0.15
    sig = pd.read_csv(out / "signatures.csv").set_index("player")
    assert (sig["n_inliers"] + sig["n_outliers"] == 30).all() and set(sig["outlier_rule"]) == {"calibrated"}
    # the signature's quantities sit near the inlier trials' median (not a broken average)
    for player, g in fits[~fits["outlier"]].groupby("player"):
        for name in ("neg_amplitude", "backswing_frames", "pos_amplitude"):
            med, sd = g[name].median(), g[name].std()
            assert abs(sig.loc[player, name] - med) <= 1.5 * sd + 1e-9, (player, name)
    assert ev["models"]["signature"]["accuracy"] >= 0.9
    assert res.model.info["trained_on"].startswith("all usable trials")


@pytest.mark.slow
def test_15pct_variation_log_loss_vs_baselines_and_calibration(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=30, variation=0.15, seed=99)
    res = run_study(data, None, seed=4, posterior=False, workers=2, figures=False)
    models = res.evaluation["models"]
    ours = models["signature"]
    cmp = res.evaluation["vs_best_baseline"]
    # "no worse than the best baseline": the paired per-stroke log-loss difference over the
    # same held-out strokes is not significantly positive (2 standard errors)
    assert cmp["log_loss_difference"] <= 2 * cmp["standard_error"], (cmp, {k: v["log_loss"] for k, v in models.items()})
    assert ours["ece"] <= 0.10


def test_run_study_is_executor_independent(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=4, variation=0.10, seed=3, players=["P1", "P5"])
    a = run_study(data, None, seed=8, posterior=False, workers=1, baselines=False)
    b = run_study(data, None, seed=8, posterior=False, workers=2, baselines=False)
    assert [r.params for r in a.fits] == [r.params for r in b.fits]
    assert np.array_equal(a.model.means, b.model.means)


def test_discover_study_errors(tmp_path):
    with pytest.raises(InputFileNotFound):
        discover_study(tmp_path / "nope")
    (tmp_path / "P1").mkdir()
    with pytest.raises(UserInputError, match="empty study folder"):
        discover_study(tmp_path)
    f = tmp_path / "file.csv"
    f.write_text("")
    with pytest.raises(UserInputError, match="not a folder"):
        discover_study(f)


def _blas_threads(job=None) -> int:
    from threadpoolctl import threadpool_info

    return max((i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"), default=1)


def test_study_checks_clouds_from_other_tools(tmp_path):
    """The fit's cloud checks in a study: a track in mm is excluded naming the unit, a late
    start is excluded (or shifted with ``"start": "auto"``), a mirrored trial is fitted
    mirrored and recorded in fits.csv."""
    from puttstat.cloud import read_cloud, write_cloud
    from puttstat.trials import load_config

    data = write_synth_study(tmp_path / "data", n_trials=5, variation=0.10, seed=4, players=["P1", "P5"])
    files = sorted((data / "P1").glob("*.csv"))
    for f, change in zip(files, ("mm", "late", "mirror")):
        c = read_cloud(f)
        frames = c.frame + 118 if change == "late" else c.frame
        x = {"mm": 10 * c.x_cm, "mirror": -c.x_cm}.get(change, c.x_cm)
        write_cloud(f, frames, x_cm=x)
    res = run_study(data, None, seed=2, posterior=False, workers=1, baselines=False)
    reasons = {e["file"]: e["reason"] for e in res.excluded}
    assert set(reasons) == {str(files[0]), str(files[1])}
    assert "millimetres" in reasons[str(files[0])]
    assert "starts at frame 118" in reasons[str(files[1])] and "--start auto" in reasons[str(files[1])]
    row = {r.file: r for r in res.fits}
    assert row[str(files[2])].mirrored is True and row[str(files[2])].phases["neg_amplitude"] < 0
    assert sum(r.mirrored for r in res.fits) == 1
    auto = run_study(data, None, seed=2, posterior=False, workers=1, baselines=False, config={"start": "auto"})
    assert [e["file"] for e in auto.excluded] == [str(files[0])]
    assert {r.file: r for r in auto.fits}[str(files[1])].frame_shift == 118
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"start": "later"}))
    with pytest.raises(UserInputError, match="start"):
        load_config(cfg)


def test_study_trials_at_another_frame_rate_get_its_bounds(tmp_path):
    from puttstat import model
    from puttstat.cloud import write_cloud
    from puttstat.synth.players import player_params, synth_stroke
    from puttstat.trials import TrialJob, fit_trial

    for i, name in enumerate(("P3", "P5")):
        cloud, truth = synth_stroke(player_params(name), np.random.default_rng(i), fps=120.0)
        path = write_cloud(tmp_path / f"{name}.csv", cloud)
        out = fit_trial(TrialJob(name, name, str(path), seed=i, posterior=False, config={"fps": 120}))
        assert out.ok, out.error
        mse_truth = np.mean((model.curve(truth["params"], cloud.frame) - cloud.x_cm) ** 2)
        assert out.fps == 120.0 and out.mse <= mse_truth * (1 + 1e-6)
        assert max(out.params[1::3]) > 0.05                  # beyond the paper's 210 fps cap


# ------------------------------------------------ unknown players (issue 10, part 5): --unknown DIR

@pytest.fixture(scope="module")
def unknown_study(tmp_path_factory):
    """Three players x 5 trials and 5 strokes of the seventh player in a folder beside the
    study, run with and without ``unknown`` (Laplace fits, no baselines: quick)."""
    root = tmp_path_factory.mktemp("unknown")
    data = write_synth_study(root / "data", n_trials=5, variation=0.10, seed=6, players=["P1", "P3", "P5"])
    strangers = write_synth_study(root / "strangers", n_trials=5, variation=0.10, seed=7, players=[SEVENTH])
    opts = dict(seed=2, posterior=False, workers=1, baselines=False, figures=False)
    return {"data": data, "strangers": strangers, "with": run_study(data, root / "model", unknown=strangers / SEVENTH,
                                                                      **opts),
            "without": run_study(data, None, **opts), "model_dir": root / "model"}


def test_unknown_players_leave_the_known_trials_and_model_unchanged(unknown_study):
    a, b = unknown_study["with"], unknown_study["without"]
    assert [r.params for r in a.fits] == [r.params for r in b.fits]
    assert np.array_equal(a.model.means, b.model.means) and a.model.unknown_threshold == b.model.unknown_threshold


def test_unknown_players_in_evaluation_json(unknown_study):
    ev = json.loads((unknown_study["model_dir"] / "evaluation.json").read_text())["unknown_players"]
    assert ev["players"] == {SEVENTH: 5} and ev["n_unknown"] == 5 and ev["n_known"] == 15
    assert set(ev["models"]) == {"signature", "mahalanobis"}
    for m in ev["models"].values():
        assert 0 <= m["flagged_rate"] <= 1 and 0 <= m["false_flag_rate"] <= 1 and m["rule"]


def test_unknown_players_seventh_player_is_flagged(unknown_study):
    # the seventh player is far from the three (95-frame phases, 26 cm either side)
    models = unknown_study["with"].evaluation["unknown_players"]["models"]
    assert models["signature"]["flagged_rate"] >= 0.8 and models["mahalanobis"]["flagged_rate"] >= 0.8


def test_unknown_players_rates_are_the_per_stroke_flags(unknown_study):
    u = unknown_study["with"].evaluation["unknown_players"]
    for name, key in (("signature", "flagged"), ("mahalanobis", "mahalanobis_flagged")):
        assert u["models"][name]["flagged_rate"] == np.mean([s[key] for s in u["strokes"]])
    thr = unknown_study["with"].model.unknown_threshold
    assert [s["flagged"] for s in u["strokes"]] == [s["distance2"] > thr for s in u["strokes"]]


def test_unknown_false_flags_are_the_cross_validated_rate(unknown_study):
    # ours on held-out known strokes: the same folds and models as the evaluation's unknown_rate_known
    ev = unknown_study["with"].evaluation
    assert ev["unknown_players"]["models"]["signature"]["false_flag_rate"] == ev["unknown_rate_known"]


def test_unknown_player_folder_inside_the_study_is_left_out_of_training(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=4, variation=0.10, seed=3, players=["P1", "P5", SEVENTH])
    res = run_study(data, None, seed=1, posterior=False, workers=1, baselines=False, unknown=data / SEVENTH)
    assert res.model.classes == ["P1", "P5"] and {r.player for r in res.fits} == {"P1", "P5"}
    assert res.evaluation["unknown_players"]["players"] == {SEVENTH: 4}
    # 4 trials of 2 players in 6 features: the plain pooled covariance is singular in the folds
    assert res.evaluation["unknown_players"]["models"]["mahalanobis"]["flagged_rate"] is None


def test_unknown_folder_without_strokes_is_refused(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=3, variation=0.10, seed=3, players=["P1", "P5"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserInputError, match="no stroke files of unknown players"):
        run_study(data, None, posterior=False, workers=1, baselines=False, unknown=tmp_path / "empty")
    with pytest.raises(InputFileNotFound):
        run_study(data, None, posterior=False, workers=1, baselines=False, unknown=tmp_path / "nowhere")
