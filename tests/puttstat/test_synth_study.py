"""Synthetic study folders (6 Table 2 players x N trials) and the seventh player."""
import csv

import numpy as np
import pytest

from puttstat.cloud import read_cloud
from puttstat.model import curve
from puttstat.phases import phases_batch
from puttstat.synth.study import (
    SEVENTH,
    player_names,
    seventh_player_params,
    synth_test_strokes,
    write_synth_study,
)
from puttstat.trials import discover_study
from swarmfit.errors import UserInputError


def read_truth(folder):
    with open(folder / "truth.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A 6 x 4 synthetic study at 10 % variation: (its folder, truth.csv's rows)."""
    d = write_synth_study(tmp_path_factory.mktemp("synthstudy") / "s", n_trials=4, variation=0.10, seed=5)
    return d, read_truth(d)


def test_study_folder_has_the_six_players_with_their_trials(study):
    players = discover_study(study[0])
    assert list(players) == player_names() == ["P1", "P2", "P3", "P4", "P5", "P6"]
    assert all(len(v) == 4 for v in players.values())


def test_truth_has_a_row_per_trial_with_parameters_and_phases(study):
    truth = study[1]
    assert len(truth) == 24
    for col in ("player", "trial", "file", "a1", "b1", "c1", "a3", "b3", "c3", "neg_amplitude",
                "impact_frame", "sigma"):
        assert col in truth[0], col


def _truth_x(r):
    return np.array([float(r[f"{p}{k}"]) for k in (1, 2, 3) for p in "abc"])


@pytest.mark.parametrize("i", range(6))
def test_truth_parameters_give_the_truth_phases(study, i):
    r = study[1][i]
    cloud = read_cloud(r["file"])
    ph = phases_batch(_truth_x(r), t_max=float(cloud.frame[-1]))
    assert float(r["neg_amplitude"]) == pytest.approx(float(ph["neg_amplitude"][0]), abs=1e-6)


@pytest.mark.parametrize("i", range(6))
def test_cloud_follows_the_truth_curve_with_the_truth_noise(study, i):
    r = study[1][i]
    cloud = read_cloud(r["file"])
    resid = cloud.x_cm - curve(_truth_x(r), cloud.frame.astype(float))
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
