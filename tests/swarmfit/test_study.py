"""swarmfit.repeat: table schema, common random numbers, executors agree, clear errors."""
import json

import numpy as np
import pandas as pd
import pytest

import swarmfit
from swarmfit.benchmarks import rastrigin, rosenbrock, sphere
from swarmfit.errors import UserInputError
from swarmfit.execution import Execution
from swarmfit.problem import Problem
from swarmfit.rng import spawn_seeds
from swarmfit.study import TABLE_COLUMNS, TRACE_COLUMNS, ProblemSpec


def _two_random_settings():
    # one method under two labels: the study treats them as two methods
    return {"random": "random", "random-big": "random"}, {"random": {"batch": 10}, "random-big": {"batch": 50}}


def _study(executor="serial", **kw):
    methods, options = _two_random_settings()
    return swarmfit.repeat(methods, [sphere(3), ("ros", rosenbrock, {"dim": 2})], runs=3, seed=11,
                           max_evals=300, options=options, execution=Execution(executor=executor), **kw)


def _comparable(table):
    t = table.drop(columns=["time_s"]).copy()
    t["x"] = t["x"].map(tuple)
    return t


def test_table_schema_one_row_per_run_and_sorted():
    s = _study()
    t = s.table
    assert list(t.columns) == TABLE_COLUMNS and len(t) == 2 * 2 * 3
    assert t[["method", "problem", "run"]].values.tolist() == [
        [m, p, r] for m in ("random", "random-big") for p in ("sphere-3", "ros") for r in range(3)]
    assert (t["nfev"] == 300).all() and set(t["stop_reason"]) == {"max_evals"}
    assert all(len(x) == (3 if p == "sphere-3" else 2) for x, p in zip(t["x"], t["problem"]))
    # each row's fun is the objective at its x
    for _, row in t.iterrows():
        p = sphere(3) if row["problem"] == "sphere-3" else rosenbrock(2)
        assert p.fun(np.array([row["x"]]))[0] == row["fun"]
    assert list(s.traces.columns) == TRACE_COLUMNS
    last = s.traces.groupby(["method", "problem", "run"], sort=False).tail(1)
    assert np.array_equal(last["best"].to_numpy(), t["fun"].to_numpy())


def test_common_random_numbers_and_seed_derivation():
    s = _study()
    t = s.table
    by_method = {m: g["seed"].tolist() for m, g in t.groupby("method")}
    assert by_method["random"] == by_method["random-big"]  # same seed per (problem, run)
    problem_seeds = spawn_seeds(11, 2)
    assert t[t["method"] == "random"]["seed"].tolist() == spawn_seeds(problem_seeds[0], 3) + spawn_seeds(problem_seeds[1], 3)
    assert len(set(by_method["random"])) == 6
    # a run is reproducible alone from its recorded seed
    row = t.iloc[4]
    r = swarmfit.minimize(rosenbrock(2), method="random", seed=int(row["seed"]), max_evals=300,
                          options={"batch": 10})
    assert r.fun == row["fun"]
    # more runs keep the first runs' seeds; another study seed changes them
    more = swarmfit.repeat("random", sphere(3), runs=5, seed=11, max_evals=50)
    assert more.table["seed"].tolist()[:3] == t["seed"].tolist()[:3]
    other = swarmfit.repeat("random", sphere(3), runs=3, seed=12, max_evals=50)
    assert not set(other.table["seed"]) & set(t["seed"])


def _swarm_study(**execution):
    return swarmfit.repeat({"random": "random", "pso": "pso", "dpso": "dpso"},
                           [rastrigin(4), ("ros", rosenbrock, {"dim": 3})], runs=3, seed=2, max_evals=600,
                           options={"pso": {"particles": 12}}, execution=Execution(**execution))


def test_same_table_serial_processes_and_dask():
    serial = _comparable(_swarm_study().table)
    assert set(serial["method"]) == {"random", "pso", "dpso"}
    reports = {"processes": [], "dask": []}
    processes = _comparable(_swarm_study(executor="processes", workers=2,
                                         progress=lambda *a: reports["processes"].append(a)).table)
    pd.testing.assert_frame_equal(serial, processes)
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            dask = _swarm_study(executor="dask", scheduler=client, progress=lambda *a: reports["dask"].append(a))
        by_address = _swarm_study(executor="dask", scheduler=cluster.scheduler_address)  # an address string
    pd.testing.assert_frame_equal(serial, _comparable(dask.table))
    pd.testing.assert_frame_equal(serial, _comparable(by_address.table))
    assert dask.executor == "dask"
    n_runs = len(serial)
    for calls in reports.values():  # one report per finished chunk, counting up to every run
        done = [d for d, _ in calls]
        assert len(calls) > 1 and {t for _, t in calls} == {n_runs}
        assert done == sorted(set(done)) and done[-1] == n_runs


def test_curves_best_at_and_summary():
    s = swarmfit.repeat("random", [sphere(2)], runs=5, seed=0, max_evals=1000, options={"batch": 100})
    c = s.curves([50, 100, 500, 1000])
    assert c["nfev"].tolist() == [50, 100, 500, 1000]
    assert np.isnan(c["median"].iloc[0]) and c["n"].tolist() == [0, 5, 5, 5]
    assert np.all(np.diff(c["median"].to_numpy()[1:]) <= 0)
    assert np.all(c["lo"].to_numpy()[1:] <= c["median"].to_numpy()[1:])
    b = s.best_at(1000)
    assert np.array_equal(b["best"].to_numpy(), s.table["fun"].to_numpy())
    at100 = s.best_at(100)["best"].to_numpy()
    assert np.all(at100 >= s.table["fun"].to_numpy())
    summ = s.summary(threshold=np.median(s.table["fun"]))
    row = summ.iloc[0]
    assert row["runs"] == 5 and row["median"] == pytest.approx(np.median(s.table["fun"]))
    assert row["iqr"] == pytest.approx(np.subtract(*np.quantile(s.table["fun"], [0.75, 0.25])))
    assert row["success_rate"] == 0.6  # the median and the two runs below it
    assert s.summary(at=100).iloc[0]["median"] == pytest.approx(np.median(at100))


def test_targets_and_budgets_per_problem_and_early_stops_are_carried_forward():
    s = swarmfit.repeat("random", [sphere(2), rastrigin(2)], runs=2, seed=3,
                        max_evals={"sphere-2": 400, "rastrigin-2": 200},
                        target=lambda p: 0.5 if p.name == "sphere-2" else None)
    t = s.table.set_index(["problem", "run"])
    assert (t.loc["rastrigin-2", "nfev"] == 200).all()
    assert set(t.loc["sphere-2", "stop_reason"]) == {"target"}
    curve = s.curves([1000])
    assert curve.set_index("problem").loc["sphere-2", "median"] <= 0.5


def test_objective_errors_are_recorded_not_fatal():
    s = swarmfit.repeat("random", Problem(_nan_after_origin, [(-1, 1)] * 2, name="nan"), runs=2,
                        max_evals=500)
    assert set(s.table["stop_reason"]) == {"error"} and s.table["message"].str.contains("NaN").all()
    assert s.summary().iloc[0]["errors"] == 2


def _nan_after_origin(X):
    F = (X ** 2).sum(axis=1)
    F[X[:, 0] > 0.9] = np.nan
    return F


def test_bad_arguments_give_clear_errors():
    with pytest.raises(UserInputError, match="unknown method 'nope'"):
        swarmfit.repeat(["random", "nope"], sphere(2), runs=2)
    with pytest.raises(UserInputError, match="runs"):
        swarmfit.repeat("random", sphere(2), runs=0)
    with pytest.raises(UserInputError, match="unique"):
        swarmfit.repeat("random", [sphere(2), sphere(2)], runs=1)
    with pytest.raises(UserInputError, match="executor"):
        swarmfit.repeat("random", sphere(2), runs=1, max_evals=10, execution={"executor": "threads"})
    with pytest.raises(UserInputError, match="options: random does not take 'nope'"):
        swarmfit.repeat("random", sphere(2), runs=1, max_evals=10, options={"nope": 1})
    with pytest.raises(UserInputError, match="factory returned"):
        swarmfit.repeat("random", ("bad", dict, {}), runs=1)
    with pytest.raises(UserInputError, match="problems"):
        swarmfit.repeat("random", [42], runs=1)


def test_unpicklable_problem_is_refused_for_processes_but_fine_serially():
    local = Problem(lambda X: (X ** 2).sum(axis=1), [(-1, 1)] * 2, name="lambda")
    with pytest.raises(UserInputError, match="'lambda' cannot be sent to worker processes"):
        swarmfit.repeat("random", local, runs=2, max_evals=10, execution={"executor": "processes"})
    assert len(swarmfit.repeat("random", local, runs=2, max_evals=10).table) == 2


def test_keep_traces_false_and_spec_problems():
    s = swarmfit.repeat("random", ProblemSpec("s", sphere, {"dim": 2}), runs=2, max_evals=20, keep_traces=False)
    assert s.traces.empty and list(s.traces.columns) == TRACE_COLUMNS and len(s.table) == 2
    with pytest.raises(UserInputError, match="keep_traces"):
        s.curves()


def test_best_at_a_budget_equals_a_run_stopped_there():
    # the Rastrigin bench reads "best after k iterations" of a fixed-size swarm off a longer
    # run: same seed, same trajectory, so the prefix of the trace is the shorter run
    opts = {"preset": "golf", "particles": 20}
    long = swarmfit.repeat("pso", rastrigin(5), runs=3, seed=5, max_evals=400, options=opts)
    short = swarmfit.repeat("pso", rastrigin(5), runs=3, seed=5, options={**opts, "max_iter": 7})
    assert (short.table["nfev"] == 140).all()
    assert np.array_equal(long.best_at(140)["best"].to_numpy(), short.table["fun"].to_numpy())


def test_runs_per_method_share_the_seeds_of_their_first_runs():
    s = swarmfit.repeat({"a": "random", "b": "random"}, sphere(2), runs={"a": 4, "b": 2}, seed=8,
                        max_evals=30, options={"b": {"batch": 7}})
    t = s.table
    assert t.groupby("method").size().to_dict() == {"a": 4, "b": 2}
    assert t[t["method"] == "b"]["seed"].tolist() == t[t["method"] == "a"]["seed"].tolist()[:2]
    with pytest.raises(UserInputError, match="no number of runs for method"):
        swarmfit.repeat({"a": "random", "b": "random"}, sphere(2), runs={"a": 2}, max_evals=10)
    with pytest.raises(UserInputError, match="runs\\['a'\\]"):
        swarmfit.repeat({"a": "random"}, sphere(2), runs={"a": 0}, max_evals=10)


def test_a_bad_option_fails_fast_in_worker_processes():
    with pytest.raises(UserInputError, match="does not take 'nope'"):
        swarmfit.repeat("random", sphere(2), runs=40, max_evals=10, options={"nope": 1},
                        execution=Execution(executor="processes", workers=2))


class _CtrlCAfter:
    """An objective that raises KeyboardInterrupt (as Ctrl-C does) on its ``n``-th batch."""

    def __init__(self, n: int):
        self.n = n

    def __call__(self, X):
        self.n -= 1
        if self.n == 0:
            raise KeyboardInterrupt
        return (X ** 2).sum(axis=1)


def test_ctrl_c_in_a_run_stops_the_study_instead_of_saving_a_cut_run(tmp_path):
    """minimize() returns a result cut short on Ctrl-C; a study must not keep it as a finished run
    (a checkpoint would resume from it): the interrupt reaches the runner, no run is saved for it."""
    from swarmfit.errors import Interrupted
    from swarmfit.runner import Checkpoint

    assert swarmfit.minimize(_CtrlCAfter(3), [(-1, 1)] * 2, method="random", seed=1,
                             max_evals=2000).stop_reason == "interrupted"
    checkpoint = Checkpoint(tmp_path / "ck", {"test": 1})
    with pytest.raises((KeyboardInterrupt, Interrupted)):
        swarmfit.repeat("random", Problem(_CtrlCAfter(3), [(-1, 1)] * 2, name="ctrl-c"), runs=2,
                        max_evals=2000, checkpoint=checkpoint)
    assert checkpoint.keys() == []


def test_the_old_execution_keywords_still_work_and_warn():
    new = swarmfit.repeat("random", sphere(2), runs=2, seed=4, max_evals=20,
                          execution=Execution(executor="processes", workers=2))
    with pytest.warns(DeprecationWarning, match=r"swarmfit.repeat: n_workers= is deprecated; "
                                                r"pass execution=Execution\(workers="):
        old = swarmfit.repeat("random", sphere(2), runs=2, seed=4, max_evals=20, executor="processes", n_workers=2)
    pd.testing.assert_frame_equal(_comparable(new.table), _comparable(old.table))
    assert old.executor == "processes"


def test_execution_checkpoint_with_a_signature_saves_the_runs(tmp_path):
    ex = Execution(checkpoint=tmp_path / "ck")
    first = swarmfit.repeat("random", sphere(2), runs=3, seed=4, max_evals=20, execution=ex, signature={"v": 1})
    assert len(list((tmp_path / "ck" / "units").iterdir())) == 3
    again = swarmfit.repeat("random", sphere(2), runs=3, seed=4, max_evals=20, execution=ex, signature={"v": 1})
    pd.testing.assert_frame_equal(_comparable(first.table), _comparable(again.table))


def test_csv_table_has_one_column_per_parameter_and_reads_back(tmp_path):
    """Issue 25 item 6: ``x`` split into ``x_<name>`` columns (no JSON text in a cell); old files still read."""
    from swarmfit.benchmarks import make_problem
    from swarmfit.study import table_from_csv

    study = swarmfit.repeat("random", {"sphere-3": make_problem("sphere", 3), "sphere-2": make_problem("sphere", 2)},
                            runs=2, seed=1, max_evals=30)
    study.to_csv(tmp_path / "runs.csv")
    frame = pd.read_csv(tmp_path / "runs.csv")
    assert "x" not in frame and [c for c in frame if c.startswith("x_")] == ["x_0", "x_1", "x_2"]
    assert frame.loc[frame["problem"] == "sphere-2", "x_2"].isna().all()
    assert frame[["x_0", "x_1"]].notna().all().all()
    back = table_from_csv(frame)
    for got, want in zip(back["x"], study.table["x"]):
        assert got == pytest.approx(list(want), rel=1e-12)
    old = frame.drop(columns=["x_0", "x_1", "x_2"]).assign(x=[json.dumps(list(map(float, x))) for x in study.table["x"]])
    assert [list(x) for x in table_from_csv(old)["x"]] == [list(map(float, x)) for x in study.table["x"]]
