"""python -m puttstat.cli.evaluation: the attribution evaluation on fresh synthetic strokes (issue 10, part 5),
on a small set."""
import json

import pytest

from puttstat.cli.evaluation import main


@pytest.fixture(scope="module")
def small_evaluation(tmp_path_factory, cli_run):
    """One seed of the evaluation at 10 % variation: 6 players x 8 training trials, 3 test
    trials each and 4 strokes of unknown players. (exit code, stdout, the saved JSON)."""
    out = tmp_path_factory.mktemp("evaluation") / "evaluation.json"
    code, printed, err = cli_run(main, ["--variation", "0.1", "--seeds", "3", "--trials", "8", "--test", "3",
                                        "--unknown", "4", "--workers", "1", "-o", out])
    assert code == 0, err
    return printed, json.loads(out.read_text())


def _run(small_evaluation):
    return small_evaluation[1]["variations"]["0.1"]["runs"][0]


@pytest.mark.slow
def test_small_evaluation_counts_every_stroke_once(small_evaluation):
    run = _run(small_evaluation)
    assert run["n_train"] + run["n_failed"] == 48
    assert run["n_test_known"] + run["n_test_unknown"] + run["n_failed"] == 22


@pytest.mark.slow
def test_small_evaluation_scores_ours_and_every_baseline(small_evaluation):
    models = _run(small_evaluation)["models"]
    assert set(models) == {"signature", "qda", "lda", "gaussian_nb", "logistic"}
    assert _run(small_evaluation)["vs_best_baseline"]["baseline"] in models


@pytest.mark.slow
@pytest.mark.parametrize("name", ["signature", "lda"])
def test_small_evaluation_flags_unknown_players(small_evaluation, name):
    m = _run(small_evaluation)["models"][name]
    assert 0 <= m["false_flag_rate"] <= 1 and m["unknown_flag_rate"] >= 0.5


@pytest.mark.slow
def test_small_evaluation_qda_has_no_unknown_rule(small_evaluation):
    assert _run(small_evaluation)["models"]["qda"]["unknown_flag_rate"] is None


@pytest.mark.slow
def test_small_evaluation_ours_is_accurate(small_evaluation):
    assert _run(small_evaluation)["models"]["signature"]["accuracy"] >= 0.8


@pytest.mark.slow
def test_small_evaluation_summary_of_one_seed_is_its_run(small_evaluation):
    summary = small_evaluation[1]["variations"]["0.1"]["summary"]["signature"]
    assert summary["log_loss"]["mean"] == pytest.approx(_run(small_evaluation)["models"]["signature"]["log_loss"])
    assert summary["log_loss"]["se"] is None  # one seed


@pytest.mark.slow
def test_small_evaluation_prints_the_models(small_evaluation):
    assert "signature" in small_evaluation[0]


def test_a_users_mistake_is_one_line_exit_2(cli_run, tmp_path):
    code, _, err = cli_run(main, ["--variation", "0.1", "--seeds", "3", "--trials", "0", "--workers", "1"])
    assert code == 2 and err.count("\n") == 1 and err.startswith("puttstat evaluation: error: "), err


@pytest.mark.parametrize("args, word", [(["--populations", "0"], "--populations"),
                                        (["--populations", "2", "--players", "3", "1"], "--players"),
                                        (["--populations", "2", "--trials", "2"], "--trials")])
def test_population_harness_bad_sizes_are_one_line_exit_2(cli_run, args, word):
    code, _, err = cli_run(main, args)
    assert code == 2 and word in err and len(err.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def tiny_populations(tmp_path_factory, cli_run):
    """The population harness on two tiny populations (2-3 known players x 5 trials, 3 fresh strokes
    each, two unseen players x 3 strokes): (stdout, the saved JSON)."""
    out = tmp_path_factory.mktemp("populations") / "populations.json"
    code, printed, err = cli_run(main, ["--populations", "2", "--seed", "4", "--players", "2", "3", "--trials", "5",
                                        "--test", "3", "--unknown", "3", "--workers", "1", "-o", out])
    assert code == 0, err
    return printed, json.loads(out.read_text())


@pytest.mark.slow
def test_population_harness_counts_every_stroke_of_every_population(tiny_populations):
    pops = tiny_populations[1]["populations"]
    assert len(pops) == 2 and tiny_populations[1]["summary"]["n_populations"] == 2
    for p in pops:
        known = [n for n in p["players"] if n not in ("U1", "U2")]
        assert p["n_known_players"] == len(known) and 2 <= len(known) <= 3 and len(p["players"]) == len(known) + 2
    assert pops[0]["players"] != pops[1]["players"]       # each population draws its own players


@pytest.mark.slow
def test_population_harness_players_lie_inside_table2_and_the_variation_range(tiny_populations):
    from puttstat.synth.populations import FREE_PHASES, VARIATION_RANGE, table2_ranges

    ranges = table2_ranges()
    for p in tiny_populations[1]["populations"]:
        for player in p["players"].values():
            assert VARIATION_RANGE[0] <= player["variation"] <= VARIATION_RANGE[1]
            assert all(ranges[k][0] <= player[k] <= ranges[k][1] for k in FREE_PHASES)


@pytest.mark.slow
def test_population_harness_compares_ours_with_the_best_fresh_baseline(tiny_populations):
    for p in tiny_populations[1]["populations"]:
        fresh = p["fresh"]
        best = min(("qda", "lda", "gaussian_nb", "logistic"), key=lambda n: fresh[n]["log_loss"])
        assert p["best_baseline"] == best and p["chosen"] in p["cv_log_loss"]
        assert p["log_loss_vs_best_baseline"] == pytest.approx(fresh["ours"]["log_loss"] - fresh[best]["log_loss"])
        assert p["goals"]["log_loss"] == (p["log_loss_vs_best_baseline"] <= 0.005)
        cv, pick = p["cv_log_loss"], p["cv_best_baseline"]
        assert pick == min(("qda", "lda", "gaussian_nb", "logistic"), key=lambda n: cv[n])
        assert p["goals"]["log_loss_in_cv"] == (cv[p["chosen"]] - cv[pick] <= 0.005)
        assert p["goals"]["log_loss_vs_cv_pick"] == (p["log_loss_vs_cv_best_baseline"] <= 0.005)
        assert p["unseen"] == p["rules"][p["chosen_rule"]]


@pytest.mark.slow
def test_population_harness_prints_the_distributions_and_goal_shares(tiny_populations):
    printed, res = tiny_populations
    assert printed.startswith("2 populations (seed 4") and "ours - best baseline, log loss" in printed
    share = res["summary"]["goal_share"]["unseen"]
    assert f"false flags in {100 * share:.0f}%" in printed
    assert "calls best (the best cross-validated one): on fresh strokes in" in printed


@pytest.mark.slow
def test_oracles_only_draws_the_harness_populations(tiny_populations, cli_run, tmp_path):
    out = tmp_path / "separability.json"
    code, printed, err = cli_run(main, ["--populations", "2", "--seed", "4", "--players", "2", "3", "--oracles-only",
                                        "--workers", "1", "-o", out])
    assert code == 0, err
    alone = json.loads(out.read_text())["populations"]
    for a, full in zip(alone, tiny_populations[1]["populations"]):
        assert a["n_known_players"] == full["n_known_players"]
        for name in ("density", "lr", "population"):
            assert a["oracle"][name]["power"] == pytest.approx(full["oracle"][name]["power"], abs=1e-12)
    assert "unseen flagged, population oracle" in printed and "population oracle in" in printed


def test_oracles_only_needs_populations(cli_run):
    code, _, err = cli_run(main, ["--oracles-only"])
    assert code == 2 and "--oracles-only" in err and len(err.strip().splitlines()) == 1
