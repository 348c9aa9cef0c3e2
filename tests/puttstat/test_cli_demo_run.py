"""``puttstat.cli.demo_run``'s comparisons step: side by side (the model comparison in a thread
beside the optimiser comparison's worker processes) it prints the same lines in the same order
and writes the same files as one after the other. The model comparison is a stand-in here (a
seeded draw after a pause; the real one takes seconds per stroke and is tested in test_model_selection)."""
import io
import json
import time
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

import puttstat.cli.demo_run as demo_run
from puttstat.cli.demo_run import QUICK, _comparisons
from puttstat.synth.players import player_params, synth_stroke
from swarmfit.cli.steps import StepLog


class _Models:
    def __init__(self, seed):
        self.seed = seed

    def to_json_dict(self):
        return {"best": int(np.random.default_rng(self.seed).integers(1, 5)), "seed": int(self.seed)}


@pytest.fixture
def stand_in(monkeypatch):
    def compare(cloud, k, seed):
        time.sleep(0.5)   # long enough to still run when the optimiser comparison has started
        return _Models(seed)
    monkeypatch.setattr(demo_run, "compare_stroke_models", compare)


def _folder(root):
    model, strokes = root / "model", root / "compare"
    model.mkdir(parents=True)
    strokes.mkdir()
    cloud = synth_stroke(player_params("P3"), np.random.default_rng(4))[0]
    path = strokes / "P3_trial01.csv"
    pd.DataFrame({"frame": cloud.frame, "x_cm": cloud.x_cm}).to_csv(path, index=False)
    pd.DataFrame({"player": ["P3"], "trial": ["trial01"], "mse": [1.0]}).to_csv(model / "fits.csv", index=False)
    return model, [path]


def _run(root, workers):
    model, strokes = _folder(root)
    size = replace(QUICK, compare_strokes=1, compare_methods=("varpro", "nelder-mead"), compare_runs=2,
                   compare_evals=300, compare_workers=workers)
    stream = io.StringIO()
    log = StepLog(root, "puttstat", total=6, stream=stream)
    log.count = 3
    optimisers, models = _comparisons(log, model, strokes, size, seed=5)
    lines = [line.rsplit(None, 2)[0] for line in stream.getvalue().splitlines()]   # without the seconds
    return optimisers, models, lines, model


def test_side_by_side_prints_and_writes_what_one_after_the_other_does(tmp_path, stand_in):
    opt1, models1, lines1, model1 = _run(tmp_path / "serial", 1)
    opt2, models2, lines2, model2 = _run(tmp_path / "beside", 2)
    assert len(lines2) == 2 and lines2 == lines1
    assert lines2[0].lstrip().startswith("[4/6] optimiser comparison")
    assert lines2[1].lstrip().startswith("[5/6] model comparison")
    strip = [{k: v for k, v in m.items() if k != "file"} for m in models1]
    assert [{k: v for k, v in m.items() if k != "file"} for m in models2] == strip
    read = [json.loads(ln) for ln in (model2 / "compare_models.json").read_text().splitlines()]
    assert [{k: v for k, v in m.items() if k != "file"} for m in read] == strip
    for name in ("runs", "fair_runs"):
        a, b = getattr(opt1, name), getattr(opt2, name)
        cols = [c for c in a.columns if "time" not in c]
        assert a[cols].equals(b[cols]), name
    manifest = [p.name for p in model2.iterdir()]
    assert "compare_models.json" in manifest and "compare_optimisers.json" in manifest
