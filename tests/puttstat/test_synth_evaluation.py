"""The attribution evaluation on fresh synthetic strokes (issue 10, part 5), on a small set."""
from puttstat.synth.evaluation import summarise


def test_summary_skips_missing_metrics():
    s = summarise([{"models": {"qda": {"log_loss": 0.1, "unknown_flag_rate": None}}},
                   {"models": {"qda": {"log_loss": 0.3, "unknown_flag_rate": None}}}])
    assert "unknown_flag_rate" not in s["qda"] and s["qda"]["log_loss"]["n"] == 2
