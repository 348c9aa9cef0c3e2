"""microcal.report: the calibration report's document, built from results saved by the real
commands (tests/microcal/conftest.py) without refitting."""
import json

import numpy as np
import pandas as pd
import pytest

from microcal.distortion import apply_model
from microcal.report import SECTION_TITLES, build_report, load_folders, summary_table
from microcal.report_sections import RUN_METRICS
from microcal.results import load_results
from reports import Figure, Note, Paragraph, Table
from reports.document import agree
from swarmfit.errors import InputFileNotFound, UserInputError


@pytest.fixture(scope="module")
def doc(saved_results):
    return build_report([saved_results])


def _section(doc, title):
    return next(s for s in doc.sections if s.title == title)


def _blocks(section, kind):
    return [b for b in section.blocks if isinstance(b, kind)]


def test_every_task_has_its_section(doc):
    assert [s.title for s in doc.sections] == [*SECTION_TITLES.values(), "Appendix: run metadata"]
    assert doc.summary.title == "Summary" and not doc.metadata  # metadata only in the appendix


def test_nothing_is_absent(doc):
    assert doc.count(Note) == 0


def test_run_metadata_names_every_task_run(doc):
    overview, meta = _blocks(_section(doc, "Appendix: run metadata"), Table)
    assert {"report by", "results saved by", "saved", "seeds", "tasks"} <= set(overview.frame["field"])
    meta = meta.frame
    assert len(meta) == len(SECTION_TITLES) and set(meta.columns) >= {"created", "microcal", "seed", "command"}


def test_run_metadata_lists_each_command_line_below_the_table(doc):
    meta = _blocks(_section(doc, "Appendix: run metadata"), Table)[1].frame
    lines = [p.text for p in _blocks(_section(doc, "Appendix: run metadata"), Paragraph)]
    assert [line.split(": ", 1)[0] for line in lines] == list(meta["command"])
    assert all(line.split(": ", 1)[1].startswith("microcal ") for line in lines)


def test_every_figure_and_table_has_a_caption_naming_its_data(doc):
    blocks = [b for _, b in doc.walk() if isinstance(b, (Figure, Table))]
    assert doc.count(Figure) >= 10  # runs that all agree are a sentence, not a figure
    for b in blocks:
        assert len(b.caption) > 40 and "from" in b.caption, b.caption


def test_stitching_draws_the_saved_mosaic(doc):
    stitch = _blocks(_section(doc, "Stitching"), Figure)[0]
    assert "the saved mosaic (mosaic.png" in stitch.caption and "<image" in stitch.svg


TASKS_WITH_RUNS = ("focus-fit", "colour", "match", "register-points", "distortion")


def _runs(saved_results, task):
    runs = load_results(saved_results)[task].table("runs")
    if task == "match":  # distance of each run's position from the lowest-loss run's
        best = runs.loc[runs["loss"].idxmin()]
        runs["position_error_px"] = np.hypot(runs["x"] - best["x"], runs["y"] - best["y"])
    return runs


@pytest.mark.parametrize("task", TASKS_WITH_RUNS)
def test_runs_are_compared_by_box_plots_and_ecdfs_or_said_to_agree(doc, saved_results, task):
    """A metric whose runs differ is drawn; one whose runs all agree is a sentence (value, spread 0)."""
    section, runs = _section(doc, SECTION_TITLES[task]), _runs(saved_results, task)
    drawn = " ".join(f.caption for f in _blocks(section, Figure) if "box plots" in f.caption
                     and "empirical CDFs" in f.caption)
    said = " ".join(p.text for p in _blocks(section, Paragraph) if "runs that all agree" in p.text)
    for col, label in RUN_METRICS[task]:
        values = runs[col].to_numpy(float)
        if agree(values):
            assert f"{label}: all {len(values)} run(s)" in said and f"{values[0]:.4g} (spread 0)" in said, said
            assert f"of {label}" not in drawn and f", {label}" not in drawn
        else:
            assert label in drawn, (label, drawn)


def test_runs_that_agree_are_not_drawn():
    from microcal.report_sections import runs_comparison

    frames = {"a": pd.DataFrame({"loss": [1.8458882, 1.8458882 + 1e-9, 1.8458882], "rms": [1.0, 2.0, 3.0]})}
    blocks = runs_comparison(frames, [("loss", "loss"), ("rms", "rms")], "Test")
    fig = next(b for b in blocks if isinstance(b, Figure))
    assert "distribution of rms across" in fig.caption
    assert any(isinstance(b, Paragraph) and "loss: all 3 run(s) of a give 1.846 (spread 0)" in b.text for b in blocks)
    only_same = runs_comparison({"a": frames["a"][["loss"]]}, [("loss", "loss")], "Test")
    assert not any(isinstance(b, Figure) for b in only_same)


@pytest.mark.parametrize("task", TASKS_WITH_RUNS)
def test_runs_summary_is_the_saved_runs(doc, saved_results, task):
    section, runs = _section(doc, SECTION_TITLES[task]), _runs(saved_results, task)
    summary = next(t.frame for t in _blocks(section, Table) if "summary of each error" in t.caption)
    first = summary.iloc[0]
    values = runs[first["quantity"]].to_numpy(float)
    assert first["runs"] == len(runs) == 3 - (task == "distortion")
    assert np.isclose(first["mean"], values.mean()) and np.isclose(first["max"], values.max())


@pytest.mark.parametrize("task", TASKS_WITH_RUNS)
def test_every_seeded_run_has_its_row(doc, saved_results, task):
    section, runs = _section(doc, SECTION_TITLES[task]), _runs(saved_results, task)
    per_run = next(t.frame for t in _blocks(section, Table) if "every seeded run" in t.caption)
    assert list(per_run["run"]) == list(range(1, len(runs) + 1))


def test_distortion_points_saved_are_the_fit_residuals(saved_results):
    saved = load_results(saved_results)["distortion"]
    pts = saved.table("points")
    model = json.loads(saved.artefact("model.json").read_text())
    params = np.array(list(saved.result["params"].values()))
    corrected = apply_model(params, pts[["x", "y"]].to_numpy(), (1920, 1080))
    assert np.allclose(corrected, pts[["corrected_x", "corrected_y"]], atol=1e-9)
    assert np.isclose(pts["residual_px"].max(), saved.result["max_px_error"], rtol=1e-6)
    assert np.isclose(pts["residual_px"].mean(), saved.result["mean_px_error"], rtol=1e-6)
    assert "params" in model or model


def test_focus_points_saved_carry_residuals_and_outlier_rows(saved_results):
    saved = load_results(saved_results)["focus-fit"]
    pts = saved.table("points")
    fitted = np.polynomial.polynomial.polyval(pts["height_mm"], saved.result["coefficients"])
    assert np.allclose(pts["residual"], pts["focus_steps"] - fitted, atol=1e-6)
    assert list(pts.loc[pts["outlier"], "row"]) == saved.result["outliers"]
    assert len(saved.result["outliers"]) == 3


def test_colour_patches_carry_the_swatches_and_the_dropped_patch(saved_results):
    saved = load_results(saved_results)["colour"]
    patches = saved.table("patches")
    assert list(patches.loc[patches["dropped"], "patch"]) == saved.result["outliers"]
    for role in ("measured", "corrected", "reference"):
        rgb = patches[[f"{role}_r", f"{role}_g", f"{role}_b"]].to_numpy()
        assert rgb.min() >= 0 and rgb.max() <= 1


def test_colour_section_draws_the_swatches(doc):
    section = _section(doc, "Colour correction")
    assert any("measured, after the matrix and the reference" in f.caption for f in _blocks(section, Figure))


def _ccm_table(doc):
    return next(t for t in _blocks(_section(doc, "Colour correction"), Table) if "3x3" in t.caption)


def test_colour_matrix_table_is_the_saved_matrix(doc, saved_results):
    ccm = _ccm_table(doc)
    assert np.allclose(ccm.frame["value"].to_numpy().reshape(3, 3), load_results(saved_results)["colour"].result["ccm"])
    assert "90% intervals from the posterior and the bootstrap" in ccm.caption


@pytest.mark.parametrize("source", ["posterior", "bootstrap"])
def test_colour_matrix_intervals_are_the_saved_ones(doc, saved_results, source):
    ccm, saved = _ccm_table(doc), load_results(saved_results)["colour"]
    lo, hi = ccm.frame[f"{source} 90% lo"], ccm.frame[f"{source} 90% hi"]
    assert np.allclose(lo.to_numpy().reshape(3, 3), saved.result[source]["ccm_lo"]) and (lo < hi).all()


def test_focus_curve_shows_the_posterior_credible_band(doc):
    fig = _blocks(_section(doc, "Focus calibration"), Figure)[0]
    assert "90% credible band (posterior)" in fig.caption and "prediction band" in fig.caption


def test_partial_results_name_the_absent_sections(partial_results):
    doc = build_report([partial_results])
    assert [s.title for s in doc.sections] == ["Colour correction", "Point-cloud registration",
                                               "Absent sections", "Appendix: run metadata"]
    notes = [n.text for n in _blocks(doc.sections[-2], Note)]
    absent = [t for t in SECTION_TITLES if t not in ("colour", "register-points")]
    assert len(notes) == len(absent)
    for task, text in zip(absent, notes):
        assert SECTION_TITLES[task] in text and "not in the results folder" in text and "--save" in text


def test_two_folders_put_the_same_task_side_by_side(partial_results):
    grouped = load_folders([partial_results, partial_results])
    assert len(grouped["colour"]) == 2 and grouped["colour"][0].label != grouped["colour"][1].label
    doc = build_report([partial_results, partial_results])
    summary = next(t.frame for t in _blocks(_section(doc, "Colour correction"), Table)
                   if "summary of each error" in t.caption)
    assert summary["method"].nunique() == 2


def test_summary_table_matches_numpy():
    rng = np.random.default_rng(3)
    f = pd.DataFrame({"m": np.repeat(["a", "b"], 7), "e": rng.normal(size=14)})
    s = summary_table(f, ["e"], "m")
    for m, row in zip("ab", s.itertuples()):
        v = f.loc[f["m"] == m, "e"].to_numpy()
        assert np.isclose(row.sd, v.std(ddof=1)) and np.isclose(row.median, np.median(v))


def test_missing_empty_and_corrupt_folders_are_one_line_errors(tmp_path, saved_results):
    with pytest.raises(InputFileNotFound, match="no such results folder"):
        build_report([tmp_path / "nope"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserInputError, match="no saved results"):
        build_report([tmp_path / "empty"])
    bad = tmp_path / "bad" / "match"
    bad.mkdir(parents=True)
    meta = json.loads((saved_results / "match" / "result.json").read_text())
    del meta["result"]["x"]
    (bad / "result.json").write_text(json.dumps(meta))
    with pytest.raises(UserInputError) as err:
        build_report([tmp_path / "bad"])
    assert str(bad) in str(err.value) and "\n" not in str(err.value)


def test_the_summary_has_a_row_per_saved_result_with_its_saved_value(doc, saved_results):
    rows = _blocks(doc.summary, Table)[0].frame
    saved = load_results(saved_results)
    judged = [t for t in SECTION_TITLES if t != "measure" or "lengths" in saved["measure"].tables()]
    assert len(rows) >= len(judged) - 1 and set(rows["verdict"]) <= {"pass", "fail", "not judged"}
    colour = rows[rows["part"].str.startswith("colour")].iloc[0]
    assert f"mean CIEDE2000 {saved['colour'].result['delta_e00']['mean']:.3g}" in colour["result"]
    assert colour["tolerance"] == "mean CIEDE2000 ≤ 3"


def test_a_tolerance_flips_the_colour_verdict(saved_results):
    mean = load_results(saved_results)["colour"].result["delta_e00"]["mean"]
    verdicts = [_blocks(build_report([saved_results], tolerances={"colour": t}).summary, Table)[0].frame
                .set_index("part").filter(like="colour", axis=0)["verdict"].iloc[0] for t in (mean * 1.01, mean * 0.99)]
    assert verdicts == ["pass", "fail"]


_NEW_TIMES = ("fit_time_s", "sampling_time_s", "map_time_s")


def _old_layout(obj):
    """A result as saved before JSON schema version 3: every compute time a bare ``time_s``."""
    if isinstance(obj, dict):
        return {("time_s" if k in _NEW_TIMES else k): _old_layout(v) for k, v in obj.items()}
    return [_old_layout(v) for v in obj] if isinstance(obj, list) else obj


def test_results_saved_before_schema_3_give_the_same_report(doc, saved_results, tmp_path):
    """Saved results whose compute times are the old bare ``time_s`` (in result.json, its runs and
    posterior, and runs.csv) read back under today's names: the same tables, time columns included."""
    import shutil

    old = tmp_path / "old"
    shutil.copytree(saved_results, old)
    renamed = 0
    for path in old.glob("*/result.json"):
        text = path.read_text()
        renamed += sum(text.count(f'"{k}"') for k in _NEW_TIMES)
        path.write_text(json.dumps(_old_layout(json.loads(text))))
    for path in old.glob("*/runs.csv"):
        runs = pd.read_csv(path)
        renamed += int("fit_time_s" in runs.columns)
        runs.rename(columns={"fit_time_s": "time_s"}).to_csv(path, index=False)
    assert renamed > 10 and '"fit_time_s"' not in (old / "match" / "result.json").read_text()
    saved = load_results(old)
    assert saved["match"].result["fit_time_s"] == load_results(saved_results)["match"].result["fit_time_s"]
    assert "fit_time_s" in saved["distortion"].table("runs").columns
    tables = [[b.frame for s in d.sections for b in s.blocks if isinstance(b, Table)]
              for d in (doc, build_report([old]))]
    assert len(tables[0]) == len(tables[1])
    for a, b in zip(*tables):
        pd.testing.assert_frame_equal(a, b)
