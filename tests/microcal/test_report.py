"""microcal.report: the calibration report's document, built from results saved by the real
commands (tests/microcal/conftest.py) without refitting."""
import json

import numpy as np
import pandas as pd
import pytest

from microcal.distortion import apply_model
from microcal.report import SECTION_TITLES, build_report, load_folders, summary_table
from microcal.results import load_results
from reports import Figure, Note, Paragraph, Table
from swarmfit.errors import InputFileNotFound, UserInputError


@pytest.fixture(scope="module")
def doc(saved_results):
    return build_report([saved_results])


def _section(doc, title):
    return next(s for s in doc.sections if s.title == title)


def _blocks(section, kind):
    return [b for b in section.blocks if isinstance(b, kind)]


def test_every_task_has_its_section(doc):
    assert [s.title for s in doc.sections] == ["Run metadata", *SECTION_TITLES.values()]


def test_nothing_is_absent(doc):
    assert doc.count(Note) == 0


def test_run_metadata_names_every_task_run(doc):
    assert {"report by", "results saved by", "saved", "seeds", "tasks"} <= set(doc.metadata)
    meta = _blocks(_section(doc, "Run metadata"), Table)[0].frame
    assert len(meta) == len(SECTION_TITLES) and set(meta.columns) >= {"created", "microcal", "seed", "command"}


def test_run_metadata_lists_each_command_line_below_the_table(doc):
    meta = _blocks(_section(doc, "Run metadata"), Table)[0].frame
    lines = [p.text for p in _blocks(_section(doc, "Run metadata"), Paragraph)]
    assert [line.split(": ", 1)[0] for line in lines] == list(meta["command"])
    assert all(line.split(": ", 1)[1].startswith("microcal ") for line in lines)


def test_every_figure_and_table_has_a_caption_naming_its_data(doc):
    blocks = [b for _, b in doc.walk() if isinstance(b, (Figure, Table))]
    assert doc.count(Figure) >= 11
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
def test_runs_are_compared_by_box_plots_and_ecdfs(doc, task):
    section = _section(doc, SECTION_TITLES[task])
    assert any("box plots" in f.caption and "empirical CDFs" in f.caption for f in _blocks(section, Figure))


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
    assert [s.title for s in doc.sections] == ["Run metadata", "Colour correction", "Point-cloud registration",
                                               "Absent sections"]
    notes = [n.text for n in _blocks(doc.sections[-1], Note)]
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
