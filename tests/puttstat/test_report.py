"""puttstat.report: the document of a saved study (real `puttstat study` output), notes for
absent parts, one-line errors for missing or unreadable folders."""
import json
import shutil

import numpy as np
import pandas as pd
import pytest
from _reportstudy import HEADINGS, saved_study

from puttstat.report import build_report, load_study
from puttstat.report_figures import curve_band
from puttstat.signature import model_curve
from puttstat.study_archive import read_trial_arrays
from reports import Figure, Note, Table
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


def test_every_section_is_there_and_nothing_is_absent(doc):
    assert [s.title for s in doc.sections] == list(HEADINGS)
    assert doc.count(Note) == 0, [b.text for _, b in doc.walk() if isinstance(b, Note)]
    for title, figures in (("Trial fits", 2), ("Outliers", 3), ("Average trajectories", 1),
                           ("Posterior diagnostics", 2), ("Attribution", 2), ("Appendix: every trial", 3)):
        assert len(_blocks(_section(doc, title), Figure)) == figures, title
    opt = _section(doc, "Optimiser comparison")
    assert len(_blocks(opt, Figure)) == 4 and len(_blocks(opt, Table)) >= 3


def test_every_caption_says_what_and_from_what_data(doc):
    sources = ("fits.csv", "signatures.csv", "evaluation.json", "trials.npz", "compare_optimisers.json",
               "compare_models.json", "run.json", "saved study")
    for _, b in doc.walk():
        if isinstance(b, (Figure, Table)):
            assert len(b.caption) > 40 and any(s in b.caption for s in sources), b.caption


def test_tables_carry_the_saved_numbers(doc, model_dir):
    ev = json.loads((model_dir / "evaluation.json").read_text())
    metrics = _blocks(_section(doc, "Attribution"), Table)[0].frame
    ours = metrics.set_index("model").loc["signature (ours)"]
    assert ours["log_loss"] == ev["models"]["signature"]["log_loss"]
    assert ours["brier"] == ev["models"]["signature"]["brier"]
    assert set(metrics["model"]) == {"signature (ours)"} | (set(ev["models"]) - {"signature"})
    sig = pd.read_csv(model_dir / "signatures.csv")
    table2 = _blocks(_section(doc, "Signatures"), Table)[0].frame
    assert table2["player"].tolist() == sig["player"].tolist()
    first = table2.iloc[0][[c for c in table2.columns if c.startswith("backswing")][0]]
    assert first.startswith(f"{sig['backswing_frames'][0]:.3g} ± ")
    models = _blocks(_section(doc, "Model comparison"), Table)[0].frame
    assert len(models) == 6 and (models["best"] == "yes").sum() == 2


def test_saved_trials_are_the_fitted_points_and_draws(model_dir):
    fits = pd.read_csv(model_dir / "fits.csv", dtype={"trial": str})
    trials = read_trial_arrays(model_dir / "trials.npz")
    assert [(t["player"], t["trial"]) for t in trials] == list(zip(fits["player"], fits["trial"]))
    for t, (_, row) in zip(trials, fits.iterrows()):
        assert len(t["frames"]) == row["n_points"]
        params = row[[f"{p}{k}" for k in (1, 2, 3) for p in "abc"]].to_numpy(float)
        resid = t["x_cm"] - model_curve(params.reshape(3, 3), t["frames"])
        assert np.mean(resid ** 2) == pytest.approx(row["mse"], rel=1e-6)
        assert t["draws"].shape == (200, 9) and np.isfinite(t["draws"]).all()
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


def test_absent_parts_are_notes_saying_why(model_dir, tmp_path):
    bare = tmp_path / "bare"
    shutil.copytree(model_dir, bare)
    for name in ("trials.npz", "run.json", "compare_optimisers.json", "compare_models.json"):
        (bare / name).unlink()
    doc = build_report(bare)
    assert [s.title for s in doc.sections] == list(HEADINGS)
    for title, word in (("Trial fits", "trials.npz"), ("Optimiser comparison", "compare-optimisers"),
                        ("Model comparison", "compare-models"), ("Run metadata", "run.json"),
                        ("Appendix: every trial", "trials.npz")):
        notes = _blocks(_section(doc, title), Note)
        assert notes and word in notes[0].text, title
    assert len(_blocks(_section(doc, "Outliers"), Figure)) == 3  # from fits.csv alone


def test_missing_and_unreadable_folders_are_one_line_errors(model_dir, tmp_path):
    with pytest.raises(FileNotFoundError, match="no-such: no such model folder"):
        load_study(tmp_path / "no-such")
    cases = {"fits.csv": ("unlink", "missing fits.csv"),
             "evaluation.json": ("{not json", "evaluation.json"),
             "trials.npz": ("garbage", "trials.npz: unreadable"),
             "compare_optimisers.json": ('{"a": 1}', "compare_optimisers.json: expected the output"),
             "compare_models.json": ("[1, 2]", "compare_models.json: expected the output")}
    for name, (content, message) in cases.items():
        bad = tmp_path / f"bad-{name}"
        shutil.copytree(model_dir, bad)
        if content == "unlink":
            (bad / name).unlink()
        else:
            (bad / name).write_text(content)
        with pytest.raises(UserInputError) as err:
            load_study(bad)
        assert message in str(err.value) and "\n" not in str(err.value), name
    other = tmp_path / "other-trials"
    shutil.copytree(model_dir, other)
    fits = pd.read_csv(other / "fits.csv").iloc[:-1]
    fits.to_csv(other / "fits.csv", index=False)
    with pytest.raises(UserInputError, match="do not match"):
        load_study(other)


def test_corner_trial_can_be_chosen_and_a_wrong_one_is_refused(model_dir):
    fits = pd.read_csv(model_dir / "fits.csv", dtype={"trial": str})
    study = load_study(model_dir)
    from puttstat.report_sections import posterior_section
    from reports.style import style

    with style():
        sec = posterior_section(study, f"{fits['player'][1]}/{fits['trial'][1]}")
        assert f"{fits['player'][1]} {fits['trial'][1]} (chosen" in _blocks(sec, Figure)[-1].caption
        with pytest.raises(UserInputError, match="--trial"):
            posterior_section(study, "P9/none")
