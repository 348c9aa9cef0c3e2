"""Tests of puttstat.inputs: the same file twice, copied trials, dangling links, players without
distinct strokes (issue 24)."""
from __future__ import annotations

import numpy as np
import pytest

from puttstat.inputs import (
    DISTINCT_TOL,
    check_distinct_strokes,
    check_no_duplicate_trials,
    check_unknown_apart,
    dangling_links,
)
from puttstat.trials import TrialRecord, discover_study
from swarmfit.errors import UserInputError


def _file(path, text="frame,x_cm\n0,0\n"):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_byte_identical_trials_are_refused_naming_both(tmp_path):
    a = _file(tmp_path / "P1" / "t1.csv", "frame,x_cm\n0,0\n1,-1\n")
    b = _file(tmp_path / "P2" / "t7.csv", "frame,x_cm\n0,0\n1,-1\n")
    c = _file(tmp_path / "P2" / "t8.csv", "frame,x_cm\n0,0\n1,-2\n")  # same size, other bytes
    check_no_duplicate_trials([a, c])
    with pytest.raises(UserInputError) as e:
        check_no_duplicate_trials([a, c, b])
    msg = str(e.value)
    assert msg.startswith(f"{b}: the same trial as {a} (byte-identical")


def test_a_link_to_another_trial_is_the_same_trial(tmp_path):
    a = _file(tmp_path / "P1" / "t1.csv")
    (tmp_path / "P1" / "t2.csv").symlink_to(a)
    with pytest.raises(UserInputError, match="the same file as"):
        check_no_duplicate_trials(sorted((tmp_path / "P1").iterdir()))


def test_dangling_links_of_trials_and_player_folders(tmp_path):
    _file(tmp_path / "P1" / "t1.csv")
    (tmp_path / "P1" / "t2.csv").symlink_to(tmp_path / "gone.csv")
    (tmp_path / "P1" / "notes.txt").symlink_to(tmp_path / "gone.txt")   # not a trial: ignored
    (tmp_path / "P1" / ".t3.csv").symlink_to(tmp_path / "gone.csv")     # hidden: ignored
    (tmp_path / "P9").symlink_to(tmp_path / "no-such-folder")
    (tmp_path / "truth.csv").symlink_to(tmp_path / "gone.csv")          # a file beside the folders
    found = dangling_links(tmp_path)
    assert [(r.player, r.trial, r.ok) for r in found] == [("P1", "t2", False), ("P9", "", False)]
    assert found[0].error == f"dangling link to {tmp_path / 'gone.csv'}"
    assert found[1].error == f"player folder: dangling link to {tmp_path / 'no-such-folder'}"
    assert found[0].exclusion() == {"player": "P1", "trial": "t2", "file": str(tmp_path / "P1" / "t2.csv"),
                                    "reason": found[0].error}
    assert [f.name for f in discover_study(tmp_path)["P1"]] == ["t1.csv"]  # discovery does not see them
    assert dangling_links(tmp_path, exclude=[tmp_path / "P1"]) == found[1:]


def test_a_link_loop_is_excluded_as_one(tmp_path):
    (tmp_path / "P1").mkdir()
    (tmp_path / "P1" / "t1.csv").symlink_to("t1.csv")
    (tmp_path / "P2").symlink_to("P2")
    assert [(r.player, r.error) for r in dangling_links(tmp_path)] == [
        ("P1", "link loop (to t1.csv)"), ("P2", "player folder: link loop (to P2)")]


def test_dangling_links_of_an_unknown_folder_count_its_own(tmp_path):
    (tmp_path / "P7").mkdir()
    (tmp_path / "P7" / "s1.csv").symlink_to(tmp_path / "gone.csv")
    assert [(r.player, r.trial) for r in dangling_links(tmp_path / "P7", unknown=True)] == [("P7", "s1")]
    assert dangling_links(tmp_path / "P7") == []


def _records(player, F):
    return [TrialRecord(player, f"t{i + 1}", f"{player}/t{i + 1}.csv", ok=True, features=list(map(float, f)))
            for i, f in enumerate(F)]


def _study(seed=0, n=5):
    rng = np.random.default_rng(seed)
    return {p: _records(p, rng.normal(m, [5.0, 1.0, 0.2], size=(n, 3))) for p, m in (("P1", 60.0), ("P2", 80.0))}


def test_distinct_players_pass():
    check_distinct_strokes(_study(), "study", min_trials=4)


@pytest.mark.parametrize("jitter, n_distinct", [(0.0, 1), (1e-4, 1), (5e-3 * DISTINCT_TOL, 1)])
def test_a_player_of_copies_is_refused_naming_it(jitter, n_distinct):
    usable = _study()
    base = np.array(usable["P2"][0].features)
    rng = np.random.default_rng(1)
    usable["P2"] = _records("P2", base * (1 + jitter * rng.standard_normal((5, 3))))
    with pytest.raises(UserInputError) as e:
        check_distinct_strokes(usable, "study", min_trials=4)
    msg = str(e.value)
    assert msg.startswith("study/P2: its 5 usable trials are only 1 distinct stroke(s)")
    assert "t1 and t2 fit to the same features" in msg and "at least 4" in msg


def test_fewer_distinct_strokes_than_needed_is_refused():
    usable = _study()
    F = np.array([r.features for r in usable["P1"]])
    usable["P1"] = _records("P1", np.vstack([F[:3], F[:2]]))  # 5 trials, 3 distinct
    with pytest.raises(UserInputError, match="only 3 distinct stroke"):
        check_distinct_strokes(usable, "study", min_trials=4)
    check_distinct_strokes(usable, "study", min_trials=3)


def test_the_test_does_not_depend_on_the_units():
    usable = _study()
    scaled = {p: _records(p, np.array([r.features for r in rows]) * [1e-6, 1e6, 1.0]) for p, rows in usable.items()}
    check_distinct_strokes(scaled, "study", min_trials=4)
    scaled["P1"] = _records("P1", [scaled["P1"][0].features] * 5)
    with pytest.raises(UserInputError, match="study/P1"):
        check_distinct_strokes(scaled, "study", min_trials=4)


def test_a_consistent_player_is_not_refused():
    """A player whose strokes vary 20 times less than the others' is still distinct."""
    usable = _study(n=30)
    rng = np.random.default_rng(3)
    usable["P3"] = _records("P3", rng.normal(70.0, [0.25, 0.05, 0.01], size=(30, 3)))
    check_distinct_strokes(usable, "study", min_trials=4)


def test_an_unknown_folder_holding_the_study_is_refused(tmp_path):
    study = tmp_path / "study"
    (study / "P7").mkdir(parents=True)
    check_unknown_apart(study, study / "P7")          # a player folder left out of the training
    check_unknown_apart(study, tmp_path / "others")
    for folder, what in ((study, "is the study folder"), (tmp_path, "holds the study folder")):
        with pytest.raises(UserInputError, match=f"unknown {folder}: {what}"):
            check_unknown_apart(study, folder)


def test_a_study_at_two_frame_rates_is_refused_naming_both(tmp_path):
    from puttstat.inputs import study_frame_rate
    from puttstat.trials import TrialRecord

    a = TrialRecord("P1", "t1", "P1/t1.csv", ok=True, fps=210.0)
    b = TrialRecord("P2", "t1", "P2/t1.csv", ok=True, fps=120.0)
    assert study_frame_rate({"P1": [a], "P2": [a]}, tmp_path) == 210.0
    with pytest.raises(UserInputError) as err:
        study_frame_rate({"P1": [a], "P2": [b]}, tmp_path)
    msg = str(err.value)
    assert "\n" not in msg and str(tmp_path) in msg and "P1/t1.csv: 210 fps" in msg and "P2/t1.csv: 120 fps" in msg
