"""Synthetic study folders (6 Table 2 players x N trials) and the seventh player."""
import csv

import numpy as np
import pytest

from puttstat.cloud import read_cloud
from puttstat.phases import phases_batch
from puttstat.study import discover_study
from puttstat.synth.study import (
    SEVENTH,
    player_names,
    seventh_player_params,
    synth_test_strokes,
    write_synth_study,
)
from swarmfit.errors import UserInputError


def read_truth(folder):
    with open(folder / "truth.csv") as fh:
        return list(csv.DictReader(fh))


def test_study_folder_layout_and_truth(tmp_path):
    d = write_synth_study(tmp_path / "s", n_trials=4, variation=0.10, seed=5)
    players = discover_study(d)
    assert list(players) == player_names() == ["P1", "P2", "P3", "P4", "P5", "P6"]
    assert all(len(v) == 4 for v in players.values())
    truth = read_truth(d)
    assert len(truth) == 24
    row = truth[0]
    for col in ("player", "trial", "file", "a1", "b1", "c1", "a3", "b3", "c3", "neg_amplitude",
                "impact_frame", "sigma"):
        assert col in row, col
    # the truth's parameters give the truth's phases; the cloud follows the truth's curve
    from puttstat.model import curve

    for r in truth[:6]:
        x = np.array([float(r[f"{p}{k}"]) for k in (1, 2, 3) for p in "abc"])
        cloud = read_cloud(r["file"])
        ph = phases_batch(x, t_max=float(cloud.frame[-1]))
        assert float(r["neg_amplitude"]) == pytest.approx(float(ph["neg_amplitude"][0]), abs=1e-6)
        resid = cloud.x_cm - curve(x, cloud.frame.astype(float))
        assert np.std(resid) == pytest.approx(float(r["sigma"]), rel=0.35)


def test_same_seed_same_study(tmp_path):
    a = write_synth_study(tmp_path / "a", n_trials=2, seed=9, players=["P2", "P6"])
    b = write_synth_study(tmp_path / "b", n_trials=2, seed=9, players=["P2", "P6"])
    c = write_synth_study(tmp_path / "c", n_trials=2, seed=10, players=["P2", "P6"])
    fa, fb, fc = (sorted(p.rglob("trial*.csv")) for p in (a, b, c))
    assert [f.read_text() for f in fa] == [f.read_text() for f in fb]
    assert [f.read_text() for f in fa] != [f.read_text() for f in fc]


def test_variation_controls_the_spread(tmp_path):
    sds = {}
    for v in (0.05, 0.15):
        d = write_synth_study(tmp_path / f"v{v}", n_trials=25, variation=v, seed=1, players=["P3"])
        amp = np.array([float(r["neg_amplitude"]) for r in read_truth(d)])
        sds[v] = np.std(amp / amp.mean())
    assert sds[0.15] > 1.3 * sds[0.05]


def test_seventh_player_is_unlike_the_six(tmp_path):
    from puttstat.synth.players import players

    six = [p.table2 for p in players()]
    rng = np.random.default_rng(0)
    X = np.array([seventh_player_params(rng, 0.10) for _ in range(200)])
    ph = phases_batch(X, t_max=400.0)
    assert ph["valid"].mean() > 0.9  # the rest: the renderer redraws them
    ok = ph["valid"]
    # downswing and follow-through longer than every Table 2 player's, most of the time
    max_down = max(float(r["downswing_frames"]) for r in six)
    max_ft = max(float(r["follow_through_frames"]) for r in six)
    assert np.mean(ph["downswing_frames"][ok] > max_down) > 0.8
    assert np.mean(ph["follow_through_frames"][ok] > max_ft) > 0.8
    out = synth_test_strokes(tmp_path / "q", players=[SEVENTH], n_per_player=3, seed=2)
    assert [name for _, name in out] == [SEVENTH] * 3 and all(p.is_file() for p, _ in out)


def test_bad_arguments(tmp_path):
    with pytest.raises(UserInputError, match="variation"):
        write_synth_study(tmp_path / "x", n_trials=2, variation=1.5)
    with pytest.raises(UserInputError, match="n_trials"):
        write_synth_study(tmp_path / "x", n_trials=0)
    with pytest.raises(UserInputError, match="unknown synthetic player"):
        write_synth_study(tmp_path / "x", n_trials=1, players=["P9"])
