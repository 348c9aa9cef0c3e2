"""Player studies on synthetic players (issue 5, "What it must show").

Fast fits (varpro point fit + Laplace feature covariance) keep these quick; the full CLI
with posteriors runs once in test_cli_study.py.
"""
import json

import numpy as np
import pytest
from _synthcache import shared_once

from puttstat.attribution.evaluation import classification_metrics
from puttstat.columns import library_names
from puttstat.signature import OUTLIER_FEATURES, calibrated_outliers, paper_outliers
from puttstat.study import run_study
from puttstat.synth.study import SEVENTH, synth_test_strokes, write_synth_study
from puttstat.trials import FIT_EXECUTION, discover_study, featurize_files
from swarmfit.errors import InputFileNotFound, UserInputError

#: the trial fits in this process, and in two worker processes
ONE, TWO = FIT_EXECUTION.replace(workers=1), FIT_EXECUTION.replace(workers=2)


def _features(records):
    ok = [r for r in records if r.ok]
    return np.array([r.features for r in ok]), np.array([r.feature_cov for r in ok]), ok


def make_study10(root):
    data = write_synth_study(root / "data", n_trials=30, variation=0.10, seed=2024)
    res = run_study(data, root / "model", seed=1, posterior=False, execution=TWO, figures=False)
    tests = synth_test_strokes(root / "test", n_per_player=10, variation=0.10, seed=77)
    seventh = synth_test_strokes(root / "seventh", players=[SEVENTH], n_per_player=20, variation=0.10, seed=78)
    rec_t = featurize_files([p for p, _ in tests], seed=5)
    rec_7 = featurize_files([p for p, _ in seventh], seed=6)
    return {"root": root, "res": res, "tests": tests, "rec_t": rec_t, "rec_7": rec_7}


@pytest.fixture(scope="module")
def study10(tmp_path_factory):
    """One 6 x 30 study (10 % variation) and fresh strokes, built once for every worker."""
    return shared_once(tmp_path_factory, "study10", make_study10)


@pytest.fixture(scope="module")
def fresh10(study10):
    model = study10["res"].model
    X, S, ok = _features(study10["rec_t"])
    labels = {str(p): name for p, name in study10["tests"]}
    y = np.searchsorted(model.classes, [labels[r.file] for r in ok])
    return ok, classification_metrics(model.predict_proba(X, S), y, model.classes)


@pytest.mark.slow
def test_study_10pct_fresh_strokes_are_fitted(study10, fresh10):
    assert len(fresh10[0]) >= 0.95 * len(study10["tests"])


@pytest.mark.slow
def test_study_10pct_fresh_strokes_accuracy(fresh10):
    assert fresh10[1]["accuracy"] >= 0.90, fresh10[1]


@pytest.mark.slow
def test_study_10pct_fresh_strokes_log_loss(fresh10):
    assert fresh10[1]["log_loss"] <= 0.30, fresh10[1]


@pytest.mark.slow
def test_study_10pct_known_players_rarely_flagged_unknown(study10):
    X, S, _ = _features(study10["rec_t"])
    assert study10["res"].model.is_unknown(X, S).mean() <= 0.10


@pytest.mark.slow
def test_study_10pct_seventh_player_flagged_unknown(study10):
    X7, S7, ok7 = _features(study10["rec_7"])
    assert len(ok7) >= 15
    assert study10["res"].model.is_unknown(X7, S7).mean() >= 0.8


@pytest.fixture(scope="module")
def outputs10(study10):
    import pandas as pd

    out = study10["root"] / "model"
    return (library_names(pd.read_csv(out / "fits.csv")), json.loads((out / "evaluation.json").read_text()),
            library_names(pd.read_csv(out / "signatures.csv")).set_index("player"))


@pytest.mark.slow
def test_study_10pct_fits_csv_has_every_trial(outputs10):
    assert len(outputs10[0]) == 180


@pytest.mark.slow
def test_study_10pct_paper_flags_are_the_paper_rule_on_the_written_parameters(outputs10):
    for _, g in outputs10[0].groupby("player"):
        params = g[[f"{p}{k}" for k in (1, 2, 3) for p in "abc"]].to_numpy()
        assert paper_outliers(params).outlier.tolist() == g["outlier_paper"].tolist()


@pytest.mark.slow
def test_study_10pct_calibrated_flags_are_the_rule_s_cutoff(outputs10):
    fits, ev, _ = outputs10
    for player, g in fits.groupby("player"):
        counts = ev["players"][player]
        phases = {k: g[k].to_numpy() for k in OUTLIER_FEATURES}
        assert counts["calibrated_cutoff"] == calibrated_outliers(phases).cutoff
        assert g["outlier_calibrated"].tolist() == (g["robust_d2"] > counts["calibrated_cutoff"]).tolist()
        assert g["outlier"].tolist() == g["outlier_calibrated"].tolist()  # the default rule


@pytest.mark.slow
def test_study_10pct_evaluation_counts_both_rules(outputs10):
    fits, ev, _ = outputs10
    for player, g in fits.groupby("player"):
        counts = ev["players"][player]
        assert counts["n_outliers"] == counts["n_outliers_calibrated"] == g["outlier_calibrated"].sum()
        assert counts["n_outliers_paper"] == g["outlier_paper"].sum()


@pytest.mark.slow
def test_study_10pct_paper_rule_flags_many_the_calibrated_few(outputs10):
    # issue 10, part 4
    fits = outputs10[0]
    assert fits["outlier_paper"].mean() > 0.3 and fits["outlier_calibrated"].mean() < 0.15


@pytest.mark.slow
def test_study_10pct_signatures_count_every_trial(outputs10):
    sig = outputs10[2]
    assert (sig["n_inliers"] + sig["n_outliers"] == 30).all() and set(sig["outlier_rule"]) == {"calibrated"}


@pytest.mark.slow
def test_study_10pct_signature_sits_near_the_inliers_median(outputs10):
    # the signature's quantities sit near the inlier trials' median (not a broken average)
    fits, _, sig = outputs10
    for player, g in fits[~fits["outlier"]].groupby("player"):
        for name in ("neg_amplitude", "backswing_frames", "pos_amplitude"):
            med, sd = g[name].median(), g[name].std()
            assert abs(sig.loc[player, name] - med) <= 1.5 * sd + 1e-9, (player, name)


@pytest.mark.slow
def test_study_10pct_cross_validated_accuracy(outputs10):
    assert outputs10[1]["models"]["signature"]["accuracy"] >= 0.9


@pytest.mark.slow
def test_study_10pct_model_trained_on_every_usable_trial(study10):
    assert study10["res"].model.info["trained_on"].startswith("all usable trials")


@pytest.fixture(scope="module")
def study15(tmp_path_factory):
    def build(root):
        data = write_synth_study(root / "data", n_trials=30, variation=0.15, seed=99)
        return run_study(data, None, seed=4, posterior=False, execution=TWO, figures=False).evaluation

    return shared_once(tmp_path_factory, "study15", build)


@pytest.mark.slow
def test_15pct_variation_log_loss_no_worse_than_the_best_baseline(study15):
    # the paired per-stroke log-loss difference over the same held-out strokes is not
    # significantly positive (2 standard errors)
    cmp = study15["vs_best_baseline"]
    assert cmp["log_loss_difference"] <= 2 * cmp["standard_error"], (
        cmp, {k: v["log_loss"] for k, v in study15["models"].items()})


@pytest.mark.slow
def test_15pct_variation_calibration(study15):
    assert study15["models"]["signature"]["ece"] <= 0.10


def test_run_study_is_executor_independent(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=4, variation=0.10, seed=3, players=["P1", "P5"])
    a = run_study(data, None, seed=8, posterior=False, execution=ONE, baselines=False)
    b = run_study(data, None, seed=8, posterior=False, execution=TWO, baselines=False)
    assert [r.params for r in a.fits] == [r.params for r in b.fits]
    assert np.array_equal(a.model.means, b.model.means)


def test_discover_study_missing_folder(tmp_path):
    with pytest.raises(InputFileNotFound):
        discover_study(tmp_path / "nope")


def test_discover_study_empty_folder(tmp_path):
    (tmp_path / "P1").mkdir()
    with pytest.raises(UserInputError, match="empty study folder"):
        discover_study(tmp_path)


def test_discover_study_file_is_not_a_folder(tmp_path):
    f = tmp_path / "file.csv"
    f.write_text("")
    with pytest.raises(UserInputError, match="not a folder"):
        discover_study(f)


@pytest.fixture(scope="module")
def other_tools(tmp_path_factory):
    """The fit's cloud checks in a study: P1's first three trials changed to a track in mm, a
    late start and a mirrored track; the study run as it is and with ``"start": "auto"``."""
    from puttstat.cloud import read_cloud, write_cloud

    data = write_synth_study(tmp_path_factory.mktemp("other") / "data", n_trials=5, variation=0.10, seed=4,
                             players=["P1", "P5"])
    files = [str(f) for f in sorted((data / "P1").glob("*.csv"))]
    for f, change in zip(files, ("mm", "late", "mirror")):
        c = read_cloud(f)
        frames = c.frame + 118 if change == "late" else c.frame
        x = {"mm": 10 * c.x_cm, "mirror": -c.x_cm}.get(change, c.x_cm)
        write_cloud(f, frames, x_cm=x)
    opts = dict(seed=2, posterior=False, execution=ONE, baselines=False)
    res = run_study(data, None, **opts)
    auto = run_study(data, None, config={"start": "auto"}, **opts)
    return files, res, auto, {e["file"]: e["reason"] for e in res.excluded}


def test_other_tools_mm_and_late_trials_are_excluded(other_tools):
    files, _, _, reasons = other_tools
    assert set(reasons) == {files[0], files[1]}


def test_other_tools_mm_track_names_the_unit(other_tools):
    assert "millimetres" in other_tools[3][other_tools[0][0]]


def test_other_tools_late_start_names_the_frame_and_the_option(other_tools):
    reason = other_tools[3][other_tools[0][1]]
    assert "starts at frame 118" in reason and "--start auto" in reason


def test_other_tools_mirrored_trial_is_fitted_mirrored(other_tools):
    row = {r.file: r for r in other_tools[1].fits}[other_tools[0][2]]
    assert row.mirrored is True and row.phases["neg_amplitude"] < 0


def test_other_tools_only_the_mirrored_trial_is_mirrored(other_tools):
    assert sum(r.mirrored for r in other_tools[1].fits) == 1


def test_other_tools_start_auto_keeps_the_late_trial(other_tools):
    files, _, auto, _ = other_tools
    assert [e["file"] for e in auto.excluded] == [files[0]]


def test_other_tools_start_auto_records_the_shift(other_tools):
    files, _, auto, _ = other_tools
    assert {r.file: r for r in auto.fits}[files[1]].frame_shift == 118


def test_config_with_an_unknown_start_mode_is_refused(tmp_path):
    from puttstat.trials import load_config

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
        alone = fit_trial(TrialJob(name, name, str(path), seed=i, posterior=False))   # no config: the file's rate
        assert alone.ok and alone.fps == 120.0 and alone.params == out.params
        wrong = fit_trial(TrialJob(name, name, str(path), seed=i, posterior=False, config={"fps": 210}))
        assert not wrong.ok and "recorded at 120 fps" in wrong.error and "fps = 210" in wrong.error


def test_a_cloud_without_its_frame_rate_takes_the_config_s_then_the_default(tmp_path):
    from puttstat.cloud import write_cloud
    from puttstat.trials import load_trial

    path = write_cloud(tmp_path / "a.csv", np.arange(3), x_cm=np.array([0.0, -1.0, 0.5]))
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(path.read_text().splitlines(keepends=True)[1:]))
    assert load_trial(bare).fps == 210.0 and load_trial(bare).fps_source == "default"
    assert load_trial(bare, {"fps": 120}).fps == 120.0
    assert load_trial(bare, default_fps=100).fps == 100.0                   # attribute: the study's rate
    assert load_trial(path, default_fps=100).fps == 210.0                   # the file's first


# ------------------------------------------------ unknown players (issue 10, part 5): --unknown DIR

@pytest.fixture(scope="module")
def unknown_study(tmp_path_factory):
    """Three players x 5 trials and 5 strokes of the seventh player in a folder beside the
    study, run with and without ``unknown`` (Laplace fits, no baselines: quick)."""
    root = tmp_path_factory.mktemp("unknown")
    data = write_synth_study(root / "data", n_trials=5, variation=0.10, seed=6, players=["P1", "P3", "P5"])
    strangers = write_synth_study(root / "strangers", n_trials=5, variation=0.10, seed=7, players=[SEVENTH])
    opts = dict(seed=2, posterior=False, execution=ONE, baselines=False, figures=False)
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
    assert set(ev["models"]) == {"signature", "mahalanobis", "mahalanobis_log"}
    assert ev["chosen"] in ev["models"] and set(ev["leave_one_player_out"]["per_player"]["signature"]) == {
        "P1", "P3", "P5"}
    for m in ev["models"].values():
        assert 0 <= m["flagged_rate"] <= 1 and 0 <= m["false_flag_rate"] <= 1 and m["rule"]


def test_unknown_players_seventh_player_is_flagged(unknown_study):
    # the seventh player is far from the three (95-frame phases, 26 cm either side)
    u = unknown_study["with"].evaluation["unknown_players"]
    assert u["models"]["signature"]["flagged_rate"] >= 0.8 and u["models"]["mahalanobis"]["flagged_rate"] >= 0.8
    assert u["models"][u["chosen"]]["flagged_rate"] >= 0.8


def test_unknown_players_rates_are_the_per_stroke_flags(unknown_study):
    u = unknown_study["with"].evaluation["unknown_players"]
    for name in u["models"]:
        assert u["models"][name]["flagged_rate"] == np.mean([s["flagged"][name] for s in u["strokes"]])
    rule = unknown_study["with"].model.unknown_rule
    assert rule.name == u["chosen"]
    assert [s["flagged"][rule.name] for s in u["strokes"]] == [s["scores"][rule.name] > rule.threshold
                                                                for s in u["strokes"]]


def test_unknown_players_without_a_folder_are_left_one_out(unknown_study):
    # without --unknown the rates are leave-one-player-out's, and the same rule is chosen and applied
    a, b = unknown_study["with"].evaluation["unknown_players"], unknown_study["without"].evaluation["unknown_players"]
    assert a["chosen"] == b["chosen"] == unknown_study["without"].model.rule_name
    for name, m in b["models"].items():
        assert m["flagged_rate"] == b["leave_one_player_out"]["overall"][name]["flagged_rate"]


def test_unknown_player_folder_inside_the_study_is_left_out_of_training(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=4, variation=0.10, seed=3, players=["P1", "P5", SEVENTH])
    res = run_study(data, None, seed=1, posterior=False, execution=ONE, baselines=False, unknown=data / SEVENTH)
    assert res.model.classes == ["P1", "P5"] and {r.player for r in res.fits} == {"P1", "P5"}
    assert res.evaluation["unknown_players"]["players"] == {SEVENTH: 4}
    # 4 trials of 2 players in 6 features: the plain pooled covariance is singular in the folds
    assert res.evaluation["unknown_players"]["models"]["mahalanobis"]["flagged_rate"] is None


def test_unknown_folder_without_strokes_is_refused(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=3, variation=0.10, seed=3, players=["P1", "P5"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserInputError, match="no stroke files of unknown players"):
        run_study(data, None, posterior=False, execution=ONE, baselines=False, unknown=tmp_path / "empty")
    with pytest.raises(InputFileNotFound):
        run_study(data, None, posterior=False, execution=ONE, baselines=False, unknown=tmp_path / "nowhere")


def test_the_old_class_name_warns_and_names_the_new_one():
    import puttstat.study

    with pytest.warns(DeprecationWarning, match="StudyResult is deprecated.*puttstat.study.PuttingStudy"):
        from puttstat.study import StudyResult
    assert StudyResult is puttstat.study.PuttingStudy
    with pytest.raises(AttributeError, match="no attribute 'NoSuchName'"):
        puttstat.study.NoSuchName


def test_the_old_execution_keywords_of_run_study_still_work_and_warn(tmp_path):
    data = write_synth_study(tmp_path / "data", n_trials=4, variation=0.10, seed=3, players=["P1", "P5"])
    with pytest.warns(DeprecationWarning, match=r"run_study: workers= is deprecated; pass execution=Execution"):
        res = run_study(data, None, seed=8, posterior=False, workers=1, baselines=False)
    assert res.settings["workers"] == 1
    with pytest.raises(TypeError, match="unexpected keyword argument 'n_splitz'"):
        run_study(data, None, n_splitz=3)
    with pytest.raises(UserInputError, match="execution.checkpoint must be None or out_dir"):
        run_study(data, tmp_path / "model", execution={"checkpoint": tmp_path / "elsewhere"})
