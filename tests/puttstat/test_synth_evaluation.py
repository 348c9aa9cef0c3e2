"""The attribution evaluation on fresh synthetic strokes (issue 10, part 5), on a small set."""
import json

import pytest

from puttstat.synth.evaluation import main, summarise


@pytest.mark.slow
def test_small_evaluation_end_to_end(tmp_path, capsys):
    out = tmp_path / "evaluation.json"
    rc = main(["--variation", "0.1", "--seeds", "3", "--trials", "8", "--test", "3", "--unknown", "4",
               "--workers", "1", "-o", str(out)])
    assert rc == 0
    res = json.loads(out.read_text())
    run = res["variations"]["0.1"]["runs"][0]
    assert run["n_train"] + run["n_failed"] == 48 and run["n_test_known"] + run["n_test_unknown"] + \
        run["n_failed"] == 22
    models = run["models"]
    assert set(models) == {"signature", "qda", "lda", "gaussian_nb", "logistic"}
    for name in ("signature", "lda"):
        assert 0 <= models[name]["false_flag_rate"] <= 1 and models[name]["unknown_flag_rate"] >= 0.5
    assert models["qda"]["unknown_flag_rate"] is None
    assert models["signature"]["accuracy"] >= 0.8
    assert run["vs_best_baseline"]["baseline"] in models
    summary = res["variations"]["0.1"]["summary"]["signature"]
    assert summary["log_loss"]["mean"] == pytest.approx(models["signature"]["log_loss"])
    assert summary["log_loss"]["se"] is None  # one seed
    assert "signature" in capsys.readouterr().out


def test_summary_skips_missing_metrics():
    s = summarise([{"models": {"qda": {"log_loss": 0.1, "unknown_flag_rate": None}}},
                   {"models": {"qda": {"log_loss": 0.3, "unknown_flag_rate": None}}}])
    assert "unknown_flag_rate" not in s["qda"] and s["qda"]["log_loss"]["n"] == 2
