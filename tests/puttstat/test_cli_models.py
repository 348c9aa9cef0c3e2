"""``puttstat compare-models``: JSON schema, text table, bad input exits 2."""
from __future__ import annotations

import json

import numpy as np
import pytest
from _synthcache import assert_bad_cloud_exits_2

from puttstat.cli import main
from puttstat.model import curve


def _write_stroke(folder):
    """One noisy sinusoid of 160 frames, every ninth frame missing."""
    rng = np.random.default_rng(0)
    t = np.arange(0, 160)
    y = curve(np.array([12.0, np.pi / 100, -np.pi]), t.astype(float)) + 0.7 * rng.standard_normal(t.size)
    lines = ["frame,x_cm"] + [f"{f},{v:.6f}" if f % 9 else f"{f}," for f, v in zip(t, y)]
    p = folder / "stroke.csv"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.fixture()
def cloud_csv(tmp_path):
    return _write_stroke(tmp_path)


@pytest.fixture(scope="module")
def models_json(tmp_path_factory, cli_run):
    """``compare-models --max-components 2 --json`` on one stroke: (exit code, output lines, path)."""
    path = _write_stroke(tmp_path_factory.mktemp("models"))
    code, out, _ = cli_run(main, ["compare-models", path, "--max-components", "2", "--seed", "3", "--json"])
    return code, out.strip().splitlines(), path


def _models(models_json):
    code, lines, _ = models_json
    assert code == 0 and len(lines) == 1
    return json.loads(lines[0])


def test_json_is_one_object_naming_the_file_seed_and_criterion(models_json):
    d = _models(models_json)
    assert d["file"] == str(models_json[2]) and d["seed"] == 3 and d["criterion"] == "loo"


def test_json_has_a_row_per_model_and_the_best(models_json):
    d = _models(models_json)
    assert [r["components"] for r in d["models"]] == [1, 2] and d["best"] in (1, 2)


@pytest.mark.parametrize("key", ["components", "mse", "loglik", "aic", "aicc", "bic", "elpd_loo", "weight"])
def test_json_rows_have_every_criterion(models_json, key):
    assert all(r.get(key) is not None for r in _models(models_json)["models"])


def test_json_weights_sum_to_one(models_json):
    assert abs(sum(r["weight"] for r in _models(models_json)["models"]) - 1) < 1e-6


def test_text_table_with_bic(cloud_csv, capsys):
    rc = main(["compare-models", str(cloud_csv), "--max-components", "2", "--seed", "1",
               "--criterion", "bic"])
    out = capsys.readouterr().out
    assert rc == 0 and "best: K = " in out and "criterion bic" in out


@pytest.mark.parametrize("content,needle", [
    ("frame,x_cm\n0,0.0\n1,abc\n", "row 2"),
    ("frame,x_cm\n0,\n1,\n", "all frames missing"),
    ("frame,x_cm\n0,0.0\n0,1.0\n", "duplicate"),
    ("frame,x_cm\n0,0.0\n1,inf\n", "not finite"),
    ("frame,x_cm\n0,0.0\n1,0.5\n2,0.2\n", "too few"),
])
def test_bad_input_exits_2(tmp_path, capsys, content, needle):
    assert_bad_cloud_exits_2(tmp_path, capsys, content, needle, "compare-models", "--criterion", "bic")


def test_missing_file_and_bad_options(tmp_path, capsys):
    assert main(["compare-models", str(tmp_path / "nope.csv")]) == 2
    assert "nope.csv" in capsys.readouterr().err
    p = tmp_path / "s.csv"
    p.write_text("frame,x_cm\n0,0\n1,1\n")
    assert main(["compare-models", str(p), "--max-components", "7"]) == 2
    assert "max-components" in capsys.readouterr().err
    for bad in ("0", "nan"):
        assert main(["compare-models", str(p), "--max-time", bad]) == 2
        assert "--max-time" in capsys.readouterr().err


def test_the_same_seed_gives_the_same_numbers(models_json, cli_run):
    """The posteriors run on a step budget (no clock unless --max-time): the same command
    prints the same JSON, whatever the machine's load."""
    code, out, _ = cli_run(main, ["compare-models", models_json[2], "--max-components", "2", "--seed", "3",
                                  "--json"])
    assert code == 0 and out.strip().splitlines() == models_json[1]


def test_a_cloud_that_does_not_start_at_address(cloud_csv, capsys):
    late = cloud_csv.with_name("late.csv")
    rows = cloud_csv.read_text().splitlines()
    late.write_text("\n".join([rows[0]] + [f"{int(r.split(',')[0]) + 118},{r.split(',')[1]}" for r in rows[1:]]) + "\n")
    assert main(["compare-models", str(late), "--max-components", "2", "--criterion", "bic"]) == 2
    err = capsys.readouterr().err
    assert "late.csv" in err and "starts at frame 119" in err and err.count("\n") == 1
    assert main(["compare-models", str(late), "--max-components", "2", "--criterion", "bic",
                 "--start", "auto", "--seed", "1"]) == 0
    assert "best: K = " in capsys.readouterr().out
