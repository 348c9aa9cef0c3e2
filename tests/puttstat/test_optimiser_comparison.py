import numpy as np
import pytest

from puttstat.optimiser_comparison import ITERATIONS, METHODS, PAPER_METHODS, compare_optimisers
from puttstat.synth.players import player_params, synth_stroke
from swarmfit.errors import UserInputError
from swarmfit.optimisers import resolve


def test_method_table_covers_paper_and_anchors():
    assert PAPER_METHODS == ("gradient", "pattern", "nelder-mead", "pso", "dpso")
    assert METHODS["pso"] == ("pso", {"preset": "golf"})
    for label, (method, _) in METHODS.items():
        resolve(method)
    assert METHODS["lsq-multistart"][0] == "scipy:least_squares-multistart"
    assert METHODS["mlsl-lbfgs"][0] == "nlopt:G_MLSL_LDS+LD_LBFGS"


@pytest.fixture(scope="module")
def p3_cloud():
    return synth_stroke(player_params("P3"), np.random.default_rng(4))[0]


# No time budgets below: the evaluation budgets decide, so the runs are the same on a loaded machine.
@pytest.fixture(scope="module")
def paper_and_fair(p3_cloud):
    """Both tables on two unnamed copies of one stroke: the paper's stop rule and the fair one."""
    return compare_optimisers([p3_cloud, p3_cloud], methods=["varpro", "nelder-mead"], runs=2, seed=1,
                              target=0.75, max_time=None, max_evals=3000)


def test_both_tables_have_a_row_per_stroke_method_and_run(paper_and_fair):
    res = paper_and_fair
    assert len(res.runs) == len(res.fair_runs) == 2 * 2 * 2
    assert set(res.table1.columns) == {"stroke", "method", "iterations", "running_time_s", "mse"}
    assert list(res.table1["stroke"].unique()) == ["stroke1", "stroke2"]     # unnamed clouds


def test_paper_rule_stops_each_run_once_mse_reaches_the_target(paper_and_fair):
    v = paper_and_fair.runs[paper_and_fair.runs["method"] == "varpro"]
    assert (v["stop_reason"] == "target").all() and (v["mse"] <= 0.75).all()
    assert v["target_reached"].all() and (v["nit"] >= 1).all()


def test_paper_rule_counts_evaluations_and_time_to_the_target(paper_and_fair):
    v = paper_and_fair.runs[paper_and_fair.runs["method"] == "varpro"]
    assert (v["nfev_to_target"] <= v["nfev"]).all() and (v["time_to_target"] <= v["time_s"]).all()


def test_paper_summary_reports_the_target_rate_not_a_success_rate(paper_and_fair):
    s = paper_and_fair.summary.set_index(["stroke", "method"])
    assert s.loc[("stroke1", "varpro"), "target_rate"] == 1.0
    assert np.isfinite(s.loc[("stroke1", "varpro"), "median_nfev_to_target"])
    assert "success_rate" not in paper_and_fair.summary.columns


def test_fair_runs_have_no_target_and_keep_the_budget(paper_and_fair):
    f = paper_and_fair.fair_runs
    assert not (f["stop_reason"] == "target").any() and (f["nfev"] <= 3000).all()
    assert (f[f["method"] == "varpro"]["nit"] >= 3).all()


def test_fair_table_ours_reaches_the_best_optimum_every_run(paper_and_fair):
    res = paper_and_fair
    fs = res.fair_summary.set_index(["stroke", "method"])
    assert fs.loc[("stroke1", "varpro"), "success_rate"] == 1.0
    one = lambda df: df[df["stroke"] == "stroke1"]["mse"].min()  # noqa: E731
    assert fs.loc[("stroke1", "varpro"), "best_mse"] == min(one(res.runs), one(res.fair_runs))


def test_json_dict_carries_both_tables_and_the_iteration_meanings(paper_and_fair):
    d = paper_and_fair.to_json_dict()
    assert d["paper"]["target"] == 0.75 and d["fair"]["target"] is None and d["fair"]["max_evals"] == 3000
    assert len(d["paper"]["summary"]) == len(d["fair"]["summary"]) == 4
    assert set(d["iterations"]) == {"varpro", "nelder-mead"}


@pytest.fixture(scope="module")
def fair_only(p3_cloud):
    return compare_optimisers([p3_cloud], methods=["varpro", "random"], runs=2, seed=1, target=None,
                              max_time=None, max_evals={"random": 200})


def test_without_a_target_there_is_no_paper_table(fair_only):
    assert fair_only.runs is None and fair_only.table1 is None
    assert fair_only.to_json_dict()["paper"] is None


def test_without_a_target_the_fair_table_tells_ours_from_random_search(fair_only):
    s = fair_only.fair_summary.set_index("method")
    assert s.loc["varpro", "success_rate"] == 1.0
    assert s.loc["random", "success_rate"] == 0.0


def test_a_per_method_budget_is_spent_exactly(fair_only):
    assert (fair_only.fair_runs[fair_only.fair_runs["method"] == "random"]["nfev"] == 200).all()


def test_without_a_target_the_fair_table_cannot_be_turned_off(p3_cloud):
    with pytest.raises(UserInputError, match="fair"):
        compare_optimisers([p3_cloud], methods=["varpro"], target=None, fair=False)


def test_every_method_counts_its_iterations():
    # varpro stopped by the target in its grid screening used to report 0 iterations
    cloud, _ = synth_stroke(player_params("P1"), np.random.default_rng(0))
    res = compare_optimisers([cloud], methods=list(METHODS), runs=1, seed=0, target=None,
                             max_time=None, max_evals=1000)
    assert (res.fair_runs["nit"] >= 1).all(), res.fair_runs[["method", "nit"]]
    assert (res.fair_runs["nfev"] <= 1000).all()
    paper = compare_optimisers([cloud], methods=["varpro"], runs=1, seed=0, target=0.75, fair=False)
    assert paper.runs["stop_reason"].tolist() == ["target"] and paper.runs["nit"].tolist() == [1]
    assert set(res.iterations) == set(METHODS) == set(ITERATIONS)


def test_bad_arguments(p3_cloud):
    cloud = p3_cloud
    with pytest.raises(UserInputError, match="runs"):
        compare_optimisers([cloud], runs=0)
    with pytest.raises(UserInputError, match="unknown method"):
        compare_optimisers([cloud], methods=["annealing"])
    with pytest.raises(UserInputError, match="max_evals"):
        compare_optimisers([cloud], methods=["varpro"], max_evals={"pso": 3})


def test_times_to_target_and_best_are_each_runs_first_trace_point_there():
    import pandas as pd

    from puttstat.optimiser_comparison import runs_table
    from swarmfit.study import TABLE_COLUMNS, StudyResult

    rows = [("a", "s1", 0, 10, 1.0), ("a", "s1", 1, 11, 1.5), ("b", "s1", 0, 10, 1.0005),
            ("b", "s2", 0, 10, 2.0), ("a", "s2", 0, 10, 2.0)]
    table = pd.DataFrame([{"method": m, "problem": p, "run": r, "seed": s, "fun": f, "nfev": 9, "nit": 1,
                           "time_s": 0.1, "stop_reason": "max_evals", "message": "", "x": [0.0]}
                          for m, p, r, s, f in rows], columns=TABLE_COLUMNS)
    # run ("a", "s1", 0) reaches 1.0 at nfev 5 and again later; ("a", "s1", 1) never gets within
    # tol; ("b", "s1", 0) is within tol (1e-3) at nfev 7; ("b", "s2", 0) has no trace at all
    traces = pd.DataFrame(
        [("a", "s1", 0, 2, 0.02, 3.0), ("a", "s1", 0, 5, 0.05, 1.0), ("a", "s1", 0, 9, 0.09, 1.0),
         ("a", "s1", 1, 4, 0.04, 1.5), ("b", "s1", 0, 7, 0.07, 1.0005), ("a", "s2", 0, 3, 0.03, 2.0)],
        columns=["method", "problem", "run", "nfev", "time_s", "best"])
    study = StudyResult(table=table, traces=traces, seed=0, methods=["a", "b"], problems=["s1", "s2"],
                        runs=2, executor="serial")
    out = runs_table(study, {"s1": 1.0, "s2": 2.0}, target=None, tol=1e-3)
    np.testing.assert_array_equal(out["nfev_to_best"], [5.0, np.nan, 7.0, np.nan, 3.0])
    np.testing.assert_array_equal(out["time_to_best"], [0.05, np.nan, 0.07, np.nan, 0.03])
    assert out["success"].tolist() == [True, False, True, True, True]
    assert not out["target_reached"].any()
    # with a target of 2.5: ("a", "s1", 0) reaches it at nfev 5 (3.0 at nfev 2 is above it)
    out = runs_table(study, {"s1": 1.0, "s2": 2.0}, target=2.5, tol=1e-3)
    np.testing.assert_array_equal(out["nfev_to_target"], [5.0, 4.0, 7.0, np.nan, 3.0])
    assert out["target_reached"].tolist() == [True, True, True, False, True]


def test_the_old_module_name_warns_and_names_the_new_one(monkeypatch):
    import importlib
    import sys

    monkeypatch.delitem(sys.modules, "puttstat.optimisers", raising=False)
    with pytest.warns(DeprecationWarning, match="puttstat.optimisers is deprecated.*puttstat.optimiser_comparison"):
        old = importlib.import_module("puttstat.optimisers")
    assert old.compare_optimisers is compare_optimisers


def _without_times(frame):
    return frame.drop(columns=[c for c in frame.columns if "time" in c]).reset_index(drop=True)


def test_one_pool_for_every_protocol_and_method_gives_the_serial_tables(p3_cloud, tmp_path):
    """All runs of both protocols go through one run_units (processes, two workers) and the
    tables equal the serial ones (seeded runs; only the times differ)."""
    import puttstat.optimiser_comparison as oc
    from swarmfit.execution import Execution

    calls = []
    real = oc.run_units

    def counting(fn, units, **kw):
        units = list(units)
        calls.append([u.key for u in units])
        return real(fn, units, **kw)

    budget = {"varpro": 400, "gradient": 40, "pso": 400}   # trust-constr: milliseconds per evaluation
    args = dict(methods=["varpro", "gradient", "pso"], runs=2, seed=3, target=0.8, max_time=None,
                max_evals=budget, paper_max_evals=budget)
    serial = compare_optimisers([p3_cloud], **args)
    oc.run_units = counting
    try:
        pooled = compare_optimisers([p3_cloud], **args, execution=Execution(executor="processes", workers=2),
                                    save=tmp_path / "cmp")
    finally:
        oc.run_units = real
    assert len(calls) == 1 and len(calls[0]) == 2 * 3 * 2          # protocols x methods x runs, one call
    assert calls[0][:2] == ["fair@gradient.stroke1.run0000", "fair@gradient.stroke1.run0001"]  # longest first
    for name in ("runs", "fair_runs", "table1", "summary", "fair_summary"):
        a, b = _without_times(getattr(serial, name)), _without_times(getattr(pooled, name))
        assert a.equals(b), name
    saved = sorted(p.name for p in (tmp_path / "cmp" / oc.RUNS_DIR).glob("*/units/*.pkl"))
    assert len(saved) == 12 and "gradient.stroke1.run0000.pkl" in saved   # each protocol's own keys


def test_a_saved_comparison_resumes_from_its_protocols_checkpoints(p3_cloud, tmp_path):
    """A rerun loads every run from the two checkpoints (nothing is computed again)."""
    import puttstat.optimiser_comparison as oc

    args = dict(methods=["varpro", "nelder-mead"], runs=2, seed=2, target=0.8, max_time=None, max_evals=300,
                paper_max_evals=300, save=tmp_path / "cmp")
    first = compare_optimisers([p3_cloud], **args)
    real = oc.run_task
    oc.run_task = None   # a run computed again would fail
    try:
        again = compare_optimisers([p3_cloud], **args)
    finally:
        oc.run_task = real
    assert again.runs.equals(first.runs) and again.fair_runs.equals(first.fair_runs)
