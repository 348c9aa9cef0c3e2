import numpy as np
import pytest

from puttstat.optimisers import METHODS, PAPER_METHODS, compare_optimisers
from puttstat.synth.players import player_params, synth_stroke
from swarmfit.errors import UserInputError
from swarmfit.optimizers import resolve


def test_method_table_covers_paper_and_anchors():
    assert PAPER_METHODS == ("gradient", "pattern", "nelder-mead", "pso", "dpso")
    assert METHODS["pso"] == ("pso", {"preset": "golf"})
    for label, (method, _) in METHODS.items():
        resolve(method)
    assert METHODS["lsq-multistart"][0] == "scipy:least_squares-multistart"
    assert METHODS["mlsl-lbfgs"][0] == "nlopt:G_MLSL_LDS+LD_LBFGS"


def test_comparison_columns_success_and_paper_stop_rule():
    cloud, _ = synth_stroke(player_params("P3"), np.random.default_rng(4))
    res = compare_optimisers([cloud, cloud], methods=["varpro", "nelder-mead"], runs=2, seed=1,
                             target=0.75, max_time=2.0)
    assert len(res.runs) == 2 * 2 * 2
    assert set(res.table1.columns) == {"stroke", "method", "iterations", "running_time_s", "mse"}
    # the paper's rule: a run stops once MSE <= 0.75
    v = res.runs[res.runs["method"] == "varpro"]
    assert (v["stop_reason"].isin(["target", "converged"])).all()
    assert (v["mse"] <= 0.75).all() == v["target_reached"].all()
    # no target: success against the best any run found
    res2 = compare_optimisers([cloud], methods=["varpro", "random"], runs=2, seed=1, target=None,
                              max_time=2.0, max_evals={"random": 200})
    s = res2.summary.set_index("method")
    assert s.loc["varpro", "success_rate"] == 1.0
    assert s.loc["random", "success_rate"] == 0.0
    assert np.isfinite(s.loc["varpro", "median_nfev_to_best"])
    assert s.loc["varpro", "best_mse"] == pytest.approx(res2.runs["mse"].min())
    d = res2.to_json_dict()
    assert d["target"] is None and len(d["summary"]) == 2


def test_bad_arguments():
    cloud, _ = synth_stroke(player_params("P3"), np.random.default_rng(4))
    with pytest.raises(UserInputError, match="runs"):
        compare_optimisers([cloud], runs=0)
    with pytest.raises(UserInputError, match="unknown method"):
        compare_optimisers([cloud], methods=["annealing"])
    with pytest.raises(UserInputError, match="max_evals"):
        compare_optimisers([cloud], methods=["varpro"], max_evals={"pso": 3})


def test_time_to_best_is_each_runs_first_trace_point_within_tol():
    import pandas as pd

    from puttstat.optimisers import _runs_table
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
    out = _runs_table(study, {"s1": 1.0, "s2": 2.0}, target=None, tol=1e-3)
    np.testing.assert_array_equal(out["nfev_to_best"], [5.0, np.nan, 7.0, np.nan, 3.0])
    np.testing.assert_array_equal(out["time_to_best"], [0.05, np.nan, 0.07, np.nan, 0.03])
    assert out["success"].tolist() == [True, False, True, True, True]
    assert not out["target_reached"].any()
