"""The attribution evaluation on fresh synthetic strokes (issue 10, part 5), on a small set."""
from puttstat.synth.evaluation import summarise


def test_summary_skips_missing_metrics():
    s = summarise([{"models": {"qda": {"log_loss": 0.1, "unknown_flag_rate": None}}},
                   {"models": {"qda": {"log_loss": 0.3, "unknown_flag_rate": None}}}])
    assert "unknown_flag_rate" not in s["qda"] and s["qda"]["log_loss"]["n"] == 2


def _population(diff, flagged, false, chosen="signature", rule="mahalanobis"):
    return {"log_loss_vs_best_baseline": diff, "chosen": chosen, "chosen_rule": rule,
            "unseen": {"flagged_rate": flagged, "false_flag_rate": false},
            "rules": {"mahalanobis": {"flagged_rate": flagged}},
            "goals": {"log_loss": diff <= 0.005, "accuracy": True, "unseen": flagged >= 0.9 and false <= 0.05}}


def test_population_summary_counts_the_goals_and_spreads():
    from puttstat.synth.evaluation import population_summary

    evs = [_population(-0.02, 1.0, 0.03), _population(0.01, 0.8, 0.04, chosen="logistic_log"),
           _population(0.004, 0.95, 0.06, rule="signature"), _population(-0.001, 0.9, 0.05)]
    s = population_summary(evs)
    assert s["n_populations"] == 4
    assert s["goal_share"] == {"log_loss": 0.75, "accuracy": 1.0, "unseen": 0.5}
    d = s["log_loss_vs_best_baseline"]
    assert d["min"] == -0.02 and d["max"] == 0.01 and d["median"] == (-0.001 + 0.004) / 2
    assert s["chosen_models"] == {"signature": 3, "logistic_log": 1} and s["chosen_rules"]["signature"] == 1


def test_population_count_must_be_positive():
    import pytest

    from puttstat.synth.evaluation import run_populations
    from swarmfit.errors import UserInputError

    with pytest.raises(UserInputError, match="n_populations"):
        run_populations(0)
