"""puttstat.report: the document of a saved study (real `puttstat study` output), notes for
absent parts, one-line errors for missing or unreadable folders."""
import json
import shutil

import numpy as np
import pandas as pd
import pytest
from _reportstudy import HEADINGS, saved_study

from puttstat.columns import library_names
from puttstat.report import build_report, load_study
from puttstat.report_figures import curve_band
from puttstat.signature import model_curve
from puttstat.study_archive import read_trial_arrays
from reports import Figure, Note, Paragraph, Table
from swarmfit.errors import UserInputError


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return saved_study(tmp_path_factory.mktemp("ptreport"))


@pytest.fixture(scope="module")
def doc(model_dir):
    return build_report(model_dir)


def _section(doc, title):
    return next(s for s in doc.sections if s.title == title)


def _blocks(section, kind):
    return [b for b in section.blocks if isinstance(b, kind)]


def test_every_section_is_there(doc):
    assert [s.title for s in doc.sections] == list(HEADINGS)


def test_nothing_is_absent(doc):
    assert doc.count(Note) == 0, [b.text for _, b in doc.walk() if isinstance(b, Note)]


@pytest.mark.parametrize("title, figures", [("Trial fits", 2), ("Outliers", 3), ("Average trajectories", 1),
                                            ("Posterior diagnostics", 2), ("Attribution", 2),
                                            ("Appendix: every trial", 3), ("Optimiser comparison", 4)])
def test_section_has_its_figures(doc, title, figures):
    assert len(_blocks(_section(doc, title), Figure)) == figures


def test_optimiser_comparison_has_its_tables(doc):
    assert len(_blocks(_section(doc, "Optimiser comparison"), Table)) >= 3


def test_every_caption_says_what_and_from_what_data(doc):
    sources = ("fits.csv", "signatures.csv", "evaluation.json", "trials.npz", "compare_optimisers.json",
               "compare_models.json", "run.json", "saved study")
    for _, b in doc.walk():
        if isinstance(b, (Figure, Table)):
            assert len(b.caption) > 40 and any(s in b.caption for s in sources), b.caption


def test_attribution_table_carries_the_saved_metrics(doc, model_dir):
    ev = json.loads((model_dir / "evaluation.json").read_text())
    metrics = _blocks(_section(doc, "Attribution"), Table)[0].frame
    ours = metrics.set_index("model").loc["signature (ours)"]
    assert ours["log_loss"] == ev["models"]["signature"]["log_loss"]
    assert ours["brier"] == ev["models"]["signature"]["brier"]
    assert set(metrics["model"]) == {"signature (ours)"} | (set(ev["models"]) - {"signature"})


def test_unknown_players_section_shows_ours_against_mahalanobis(doc, model_dir):
    u = json.loads((model_dir / "evaluation.json").read_text())["unknown_players"]
    tables = _blocks(_section(doc, "Unknown players"), Table)
    overall = tables[0].frame
    assert len(overall) == len(u["leave_one_player_out"]["overall"])
    assert f"{u['chosen']} (chosen)" in set(overall["rule"]) and "leave-one-player-out" in tables[0].caption
    per_player = tables[1].frame
    said = " ".join(b.text for b in _blocks(_section(doc, "Attribution"), Paragraph))
    assert f"attribute applies the rule chosen by leave-one-player-out: {u['chosen']}" in said
    assert per_player["held-out player"].tolist() == list(u["leave_one_player_out"]["per_player"][u["chosen"]])


def test_table2_carries_the_saved_signatures(doc, model_dir):
    sig = pd.read_csv(model_dir / "signatures.csv")
    table2 = _blocks(_section(doc, "Signatures"), Table)[0].frame
    assert table2["player"].tolist() == sig["player"].tolist()
    first = table2.iloc[0][[c for c in table2.columns if c.startswith("backswing")][0]]
    assert first.startswith(f"{sig['backswing_frames'][0]:.3g} ± ")


def test_model_comparison_table_marks_the_best_of_each_stroke(doc):
    models = _blocks(_section(doc, "Model comparison"), Table)[0].frame
    assert len(models) == 6 and (models["best"] == "yes").sum() == 2


@pytest.fixture(scope="module")
def saved_trials(model_dir):
    return library_names(pd.read_csv(model_dir / "fits.csv", dtype={"trial": str})), read_trial_arrays(model_dir / "trials.npz")


def test_saved_trials_are_the_rows_of_fits_csv(saved_trials):
    fits, trials = saved_trials
    assert [(t["player"], t["trial"]) for t in trials] == list(zip(fits["player"], fits["trial"]))


def test_saved_trials_are_the_fitted_points(saved_trials):
    fits, trials = saved_trials
    for t, (_, row) in zip(trials, fits.iterrows()):
        assert len(t["frames"]) == row["n_points"]
        params = row[[f"{p}{k}" for k in (1, 2, 3) for p in "abc"]].to_numpy(float)
        resid = t["x_cm"] - model_curve(params.reshape(3, 3), t["frames"])
        assert np.mean(resid ** 2) == pytest.approx(row["mse"], rel=1e-6)


def test_saved_trials_carry_thinned_finite_draws(saved_trials):
    for t in saved_trials[1]:
        assert t["draws"].shape == (200, 9) and np.isfinite(t["draws"]).all()


def test_run_json_records_the_settings_versions_and_machine(model_dir):
    run = json.loads((model_dir / "run.json").read_text())
    assert run["settings"]["seed"] == 3 and run["versions"]["puttstat"] and run["machine"]["cpus"] >= 1


def test_band_holds_the_central_share_of_the_draw_curves():
    rng = np.random.default_rng(4)
    draws = np.column_stack([rng.normal(10, 1, 400), np.full(400, 0.02), np.zeros(400)])
    t = np.array([np.pi / 2 / 0.02])  # sin = 1: the curve equals the amplitude
    curve, lo, hi = curve_band([10.0, 0.02, 0.0], draws, t)
    assert curve[0] == pytest.approx(10.0)
    assert lo[0] == pytest.approx(np.quantile(draws[:, 0], 0.05)) and hi[0] == pytest.approx(np.quantile(draws[:, 0], 0.95))
    assert curve_band([10.0, 0.02, 0.0], None, t)[1] is None


@pytest.fixture(scope="module")
def bare_doc(model_dir, tmp_path_factory):
    """The report of the saved study without trials.npz, run.json and the comparisons."""
    bare = tmp_path_factory.mktemp("bare") / "model"
    shutil.copytree(model_dir, bare)
    for name in ("trials.npz", "run.json", "compare_optimisers.json", "compare_models.json"):
        (bare / name).unlink()
    return build_report(bare)


def test_without_the_optional_files_every_section_is_still_there(bare_doc):
    assert [s.title for s in bare_doc.sections] == list(HEADINGS)


@pytest.mark.parametrize("title, word", [("Trial fits", "trials.npz"), ("Optimiser comparison", "compare-optimisers"),
                                         ("Model comparison", "compare-models"), ("Appendix: run metadata", "run.json"),
                                         ("Appendix: every trial", "trials.npz")])
def test_absent_parts_are_notes_saying_why(bare_doc, title, word):
    notes = _blocks(_section(bare_doc, title), Note)
    assert notes and word in notes[0].text


def test_outliers_are_drawn_from_fits_csv_alone(bare_doc):
    assert len(_blocks(_section(bare_doc, "Outliers"), Figure)) == 3


def test_a_missing_folder_is_a_one_line_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no-such: no such model folder"):
        load_study(tmp_path / "no-such")


@pytest.mark.parametrize("name, content, message", [
    ("fits.csv", None, "missing fits.csv"),
    ("evaluation.json", "{not json", "evaluation.json"),
    ("trials.npz", "garbage", "trials.npz: unreadable"),
    ("compare_optimisers.json", '{"a": 1}', "compare_optimisers.json: expected the output"),
    ("compare_models.json", "[1, 2]", "compare_models.json: expected the output"),
])
def test_a_missing_or_unreadable_file_is_a_one_line_error(model_dir, tmp_path, name, content, message):
    bad = tmp_path / "bad"
    shutil.copytree(model_dir, bad)
    if content is None:
        (bad / name).unlink()
    else:
        (bad / name).write_text(content)
    with pytest.raises(UserInputError) as err:
        load_study(bad)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_trials_not_matching_fits_csv_are_refused(model_dir, tmp_path):
    other = tmp_path / "other-trials"
    shutil.copytree(model_dir, other)
    fits = pd.read_csv(other / "fits.csv").iloc[:-1]
    fits.to_csv(other / "fits.csv", index=False)
    with pytest.raises(UserInputError, match="do not match"):
        load_study(other)


def test_a_repeated_column_of_fits_csv_is_named(model_dir, tmp_path):
    """pandas renames a repeated column (player.1) and would use the first silently (issue 24)."""
    other = tmp_path / "repeated"
    shutil.copytree(model_dir, other)
    lines = (other / "fits.csv").read_text().splitlines()
    (other / "fits.csv").write_text("\n".join(f"{ln},{ln.split(',')[0]}" for ln in lines) + "\n")
    with pytest.raises(UserInputError, match=r"fits.csv: column 'player' appears twice \(columns 1 and \d+\)"):
        load_study(other)


def test_corner_trial_can_be_chosen_and_a_wrong_one_is_refused(model_dir):
    fits = pd.read_csv(model_dir / "fits.csv", dtype={"trial": str})
    study = load_study(model_dir)
    from puttstat.report_sections import posterior_section
    from reports.style import style

    with style():
        sec = posterior_section(study, f"{fits['player'][1]}/{fits['trial'][1]}")
        assert f"{fits['player'][1]} {fits['trial'][1]} (chosen" in _blocks(sec, Figure)[-1].caption
        with pytest.raises(UserInputError, match="^trial: .P9/none. is not a PLAYER/TRIAL"):
            posterior_section(study, "P9/none")


def test_the_summary_judges_every_part_from_the_saved_numbers(doc, model_dir):
    ev = json.loads((model_dir / "evaluation.json").read_text())
    table = _blocks(doc.summary, Table)[0].frame.set_index("part")
    assert doc.summary.title == "Summary" and list(table.index) == [
        "who putted", "unknown players", "trial fits", "posteriors", "optimisers", "sinusoids K"]
    acc = ev["models"][ev["chosen"]]["accuracy"]
    assert f"accuracy {acc:.3f}" in table.loc["who putted", "result"]
    assert ev["best_baseline"] in table.loc["who putted", "compared with"]
    assert "Mahalanobis" in table.loc["unknown players", "compared with"]
    med = load_study(model_dir).fits["mse"].median()
    assert f"median MSE {med:.3g}" in table.loc["trial fits", "result"]
    expected = "pass" if acc >= 0.9 else "fail"
    assert table.loc["who putted", "verdict"] == expected
    assert set(table["verdict"]) <= {"pass", "fail", "not judged"}


def test_a_tolerance_flips_a_verdict(model_dir):
    med = float(load_study(model_dir).fits["mse"].median())
    verdict = {tol: _blocks(build_report(model_dir, tolerances={"fits": tol}).summary, Table)[0].frame
               .set_index("part").loc["trial fits", "verdict"] for tol in (med * 1.01, med * 0.99)}
    assert verdict == {med * 1.01: "pass", med * 0.99: "fail"}


def test_an_optimiser_comparison_saved_before_schema_3_gives_the_same_section(doc, model_dir, tmp_path):
    """compare_optimisers.json whose runs call the compute time ``time_s`` (before schema version 3)."""
    old = tmp_path / "model"
    shutil.copytree(model_dir, old)
    saved = json.loads((old / "compare_optimisers.json").read_text())
    for protocol in ("paper", "fair"):
        assert all("fit_time_s" in r and "time_s" not in r for r in saved[protocol]["runs"])
        saved[protocol]["runs"] = [{("time_s" if k == "fit_time_s" else k): v for k, v in r.items()}
                                   for r in saved[protocol]["runs"]]
    (old / "compare_optimisers.json").write_text(json.dumps(saved))
    new_s, old_s = (_section(d, "Optimiser comparison") for d in (doc, build_report(old)))
    assert len(_blocks(old_s, Figure)) == len(_blocks(new_s, Figure)) and not _blocks(old_s, Note)
    for a, b in zip(_blocks(new_s, Table), _blocks(old_s, Table), strict=True):
        pd.testing.assert_frame_equal(a.frame, b.frame)
