"""examples/reanalysis.py (quoted in docs/api.md) runs and shows what docs/api.md says it shows."""
import importlib.util
import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from puttstat.cloud import read_cloud
from puttstat.synth.study import synth_test_strokes

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "reanalysis.py"


@pytest.fixture(scope="module")
def reanalysis():
    spec = importlib.util.spec_from_file_location("reanalysis", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def strokes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("strokes")
    synth_test_strokes(folder, players=["P2", "P5"], n_per_player=1, seed=3)
    return folder


def test_fit_folder_fits_every_stroke(reanalysis, strokes):
    rows = reanalysis.fit_folder(strokes)
    assert [r["stroke"] for r in rows] == ["P2_test001", "P5_test001"]
    for r in rows:  # synthetic noise sd 0.6-1.0 cm: the optimum's MSE is near sd^2
        assert 0.2 < r["mse"] < 1.5 and r["backswing_frames"] > 0 and r["downswing_frames"] > 0


def test_compare_runs_every_seed_at_the_budget_and_never_beats_the_optimum(reanalysis, strokes):
    optimum = reanalysis.fit_folder(strokes)[0]["mse"]
    cmp = reanalysis.compare(strokes, runs=20, max_evals=500)
    runs = cmp.fair_runs
    assert sorted(runs["method"].unique()) == ["dpso", "pso"]
    assert (runs.groupby("method").size() == 20).all()
    assert runs.groupby("method")["seed"].nunique().eq(20).all()
    assert (runs["nfev"] <= 500).all()
    assert (runs["mse"] >= optimum * (1 - 1e-9)).all()


def test_main_prints_the_fits_and_writes_the_figure(reanalysis, strokes, tmp_path, capsys):
    out = tmp_path / "r.png"
    assert reanalysis.main([str(strokes), "-o", str(out), "--runs", "3", "--max-evals", "300"]) == 0
    text = capsys.readouterr().out
    assert "P2_test001" in text and "P5_test001" in text and "median_mse" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert np.ptp(matplotlib.image.imread(out)) > 0  # not a blank image


def test_the_api_doc_quotes_the_script_as_it_is():
    doc = (EXAMPLE.parents[1] / "docs" / "api.md").read_text(encoding="utf-8")
    block = doc.split("<!-- reanalysis:start")[1].split("<!-- reanalysis:end")[0]
    code = block.split("```python\n")[1].split("```")[0]
    assert code.strip() and code.strip() in EXAMPLE.read_text(encoding="utf-8")


def test_make_inputs_writes_every_input_of_the_tour(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("make_inputs", EXAMPLE.parent / "make_inputs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main([str(tmp_path / "tour")]) == 0
    tour = tmp_path / "tour"
    expected = {"a.csv", "b.csv", "cal.csv", "chart.png", "detected.csv", "grid.png", "image.png", "measured.csv",
                "recording.json", "recording.mp4", "recording_truth.csv", "reference.csv", "reference_points.csv",
                "ruler.csv", "stack.tif", "strokes", "study", "template.png", "tile0.png", "tile1.png", "tile2.png"}
    assert {p.name for p in tour.iterdir()} == expected
    settings = json.loads((tour / "recording.json").read_text())
    assert "--roi " + settings["roi"] in capsys.readouterr().out and len(settings["true_starts"]) == 2
    assert len(read_cloud(tour / "study" / "P1" / "trial01.csv")) > 50
    assert sorted(p.name for p in (tour / "study").iterdir()) == ["P1", "P2", "P3", "P4", "P5", "P6", "truth.csv"]
