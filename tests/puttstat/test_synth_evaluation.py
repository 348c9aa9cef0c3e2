"""The attribution evaluation on fresh synthetic strokes (issue 10, part 5), on a small set."""
from puttstat.synth.evaluation import summarise


def test_summary_skips_missing_metrics():
    s = summarise([{"models": {"qda": {"log_loss": 0.1, "unknown_flag_rate": None}}},
                   {"models": {"qda": {"log_loss": 0.3, "unknown_flag_rate": None}}}])
    assert "unknown_flag_rate" not in s["qda"] and s["qda"]["log_loss"]["n"] == 2


def _population(diff, flagged, false, chosen="signature", rule="mahalanobis", power=0.95):
    fresh = {"stack": {"log_loss": 0.1 + diff / 2}, "lda": {"log_loss": 0.1}}
    oracle = {"density": {"power": power, "false_flag_rate": 0.05}, "lr": {"power": 1.0}}
    return {"log_loss_vs_best_baseline": diff, "log_loss_vs_cv_best_baseline": diff - 0.01,
            "best_baseline_optimism": 0.01, "chosen": chosen, "chosen_rule": rule, "best_baseline": "lda",
            "fresh": fresh, "unseen": {"flagged_rate": flagged, "false_flag_rate": false},
            "rules": {"mahalanobis": {"flagged_rate": flagged}}, "oracle": oracle,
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


def test_population_summary_separates_the_causes():
    from puttstat.synth.evaluation import population_summary

    evs = [_population(0.02, 1.0, 0.03, chosen="lda", power=0.5), _population(0.0, 0.8, 0.04, power=0.99)]
    s = population_summary(evs)
    assert s["chosen_is_baseline"]["n"] == 1 and s["chosen_is_baseline"]["log_loss_vs_best_baseline"]["max"] == 0.02
    assert s["log_loss_vs_cv_best_baseline"]["min"] == -0.01 and s["best_baseline_optimism"]["mean"] == 0.01
    assert abs(s["stack_vs_best_baseline"]["max"] - 0.01) < 1e-12 and s["stack_goal_share"] == 0.5
    assert s["oracle_density_power"]["min"] == 0.5 and s["oracle_lr_power"]["max"] == 1.0


def test_population_count_must_be_positive():
    import pytest

    from puttstat.synth.evaluation import run_populations
    from swarmfit.errors import UserInputError

    with pytest.raises(UserInputError, match="n_populations"):
        run_populations(0)


def test_separability_population_count_must_be_positive():
    import pytest

    from puttstat.synth.evaluation import run_separability
    from swarmfit.errors import UserInputError

    with pytest.raises(UserInputError, match="n_populations"):
        run_separability(0)
