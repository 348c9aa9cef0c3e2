"""``microcal register-points``."""
import json

import numpy as np
import pytest

from microcal.cli import main
from microcal.points import rms_against
from microcal.results import load_results
from microcal.synth.points import registration_case
from swarmfit.csvio import write_columns


@pytest.fixture
def clouds(tmp_path):
    case = registration_case(seed=11)
    write_columns(tmp_path / "a.csv", ["x", "y"], case.a)
    write_columns(tmp_path / "b.csv", ["x", "y"], case.b)
    return tmp_path, case


def test_json_keys_and_the_transform(clouds, capsys):
    d, case = clouds
    assert main(["register-points", str(d / "a.csv"), str(d / "b.csv"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"theta_deg", "tx", "ty", "rms", "inliers", "fit_time_s"} <= set(out)
    assert rms_against(case, out["theta_deg"], (out["tx"], out["ty"]), case.a) < 2.0
    assert out["inliers"] >= 60


def test_pso_runs_and_save(clouds, capsys):
    d, case = clouds
    assert main(["register-points", str(d / "a.csv"), str(d / "b.csv"), "--method", "pso", "--max-iter", "100",
                 "--runs", "2", "--seed", "4", "--json", "--save", str(d / "res")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["runs"]) == 2 and out["runs"][0]["seed"] != out["runs"][1]["seed"]
    saved = load_results(d / "res")["register-points"]
    assert saved.result["theta_deg"] == out["theta_deg"] and len(saved.table("runs")) == 2


def test_text_output(clouds, capsys):
    d, _ = clouds
    assert main(["register-points", str(d / "a.csv"), str(d / "b.csv")]) == 0
    assert "inliers" in capsys.readouterr().out


@pytest.mark.parametrize("case, message", [("few", "at least 3"), ("columns", "missing column 'y'"),
                                           ("missing", "no such point cloud")])
def test_bad_input_is_one_line_exit_2_and_nothing_written(clouds, capsys, case, message):
    d, _ = clouds
    bad = d / "bad.csv"
    if case == "few":
        write_columns(bad, ["x", "y"], np.ones((2, 2)))
    elif case == "columns":
        bad.write_text("x,z\n1,2\n3,4\n5,6\n")
    assert main(["register-points", str(d / "a.csv"), str(bad), "--save", str(d / "res")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and str(bad) in err
    assert not (d / "res").exists()
