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
