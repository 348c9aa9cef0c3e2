"""The ``swarmfit bench rastrigin`` and ``swarmfit demo`` commands (tiny settings)."""
import os

import pandas as pd
import pytest

from swarmfit.cli import main

TINY = ["--trials", "2", "--slow-trials", "1", "--iterations", "4", "--particles", "25",
        "--max-evals", "200", "--dim", "3", "--executor", "serial", "--quiet"]


@pytest.fixture(scope="module")
def rastrigin(tmp_path_factory, cli_run):
    """``swarmfit bench rastrigin`` with tiny settings: (exit code, stdout, output folder)."""
    out = tmp_path_factory.mktemp("bench") / "bench"
    code, printed, _ = cli_run(main, ["bench", "rastrigin", "-o", out, "--methods", "random", "pso", *TINY])
    return code, printed, out


def test_bench_rastrigin_writes_runs_summary_curves_and_figure(rastrigin):
    code, _, out = rastrigin
    assert code == 0
    assert sorted(os.listdir(out)) == ["rastrigin.png", "rastrigin.runs", "rastrigin_curves.csv",
                                       "rastrigin_runs.csv", "rastrigin_summary.csv", "swarmfit-manifest.json"]
    assert (out / "rastrigin.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_rastrigin_curves_run_to_the_budget(rastrigin):
    curves = pd.read_csv(rastrigin[2] / "rastrigin_curves.csv")
    assert set(curves["method"]) == {"random", "pso"} and curves["nfev"].max() == 200


def test_bench_rastrigin_runs_spend_the_budget(rastrigin):
    runs = pd.read_csv(rastrigin[2] / "rastrigin_runs.csv")
    assert len(runs) == 4 and set(runs["method"]) == {"random", "pso"} and (runs["nfev"] == 200).all()


def test_bench_rastrigin_methods_share_their_seeds(rastrigin):
    """Common random numbers: both methods used the same two seeds."""
    runs = pd.read_csv(rastrigin[2] / "rastrigin_runs.csv")
    assert runs.groupby("method")["seed"].apply(sorted).map(tuple).nunique() == 1


def test_bench_rastrigin_summary_is_the_runs_medians_at_both_budgets(rastrigin):
    runs = pd.read_csv(rastrigin[2] / "rastrigin_runs.csv")
    summary = pd.read_csv(rastrigin[2] / "rastrigin_summary.csv")
    assert summary["method"].tolist() == ["random", "pso"]
    assert (summary["paper_budget"] == 100).all() and (summary["final_budget"] == 200).all()
    med = runs[runs["method"] == "random"]["fun"].median()
    assert summary.set_index("method").loc["random", "median_final"] == pytest.approx(med)


def test_bench_rastrigin_prints_both_budgets(rastrigin):
    printed = rastrigin[1]
    assert "median@100" in printed and "median@200" in printed and "pso" in printed


@pytest.mark.parametrize("make_bad", ["missing_parent", "is_a_file"])
def test_bench_bad_output_path_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, make_bad):
    if make_bad == "missing_parent":
        out = tmp_path / "no" / "such" / "dir"
    else:
        out = tmp_path / "file.txt"
        out.write_text("keep me")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    code = main(["bench", "rastrigin", "-o", str(out), "--methods", "random", *TINY])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("swarmfit: error: ") and err.count("\n") == 1 and str(out) in err
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    if make_bad == "is_a_file":
        assert out.read_text() == "keep me"


def test_bench_unknown_method_and_bad_numbers_exit_2(tmp_path, capsys):
    code = main(["bench", "rastrigin", "-o", str(tmp_path / "o"), "--methods", "nope", *TINY])
    assert code == 2 and "unknown method 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(SystemExit) as exc:
        main(["bench", "rastrigin", "--trials", "0"])
    assert exc.value.code == 2


def test_failure_while_writing_leaves_no_partial_files(tmp_path, monkeypatch):
    from swarmfit.benchmarks import golf_rastrigin as gr

    e = gr.run_experiment(["random"], trials=2, dim=2, iterations=2, particles=10, max_evals=40,
                          execution={"executor": "serial"})
    out = tmp_path / "out"

    def broken_plot(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(gr, "plot_curves", broken_plot)
    with pytest.raises(RuntimeError):
        gr.write_outputs(e, out)
    assert not out.exists()  # neither the CSVs nor temporaries remain, nor the folder made for them


def test_demo_runs_and_writes(tmp_path, capsys, monkeypatch):
    from swarmfit.cli import demo

    monkeypatch.setattr(demo, "DEMO_METHODS", {"random": ("random", None), "pso (golf)": ("pso", {"preset": "golf"}),
                                               "not-installed": ("no-such-method", None)})
    out = tmp_path / "demo"
    code = main(["demo", "-o", str(out), "--runs", "2", "--max-evals", "300", "--dim", "3", "--executor", "serial"])
    assert code == 0
    assert sorted(os.listdir(out)) == ["demo_convergence.png", "demo_runs.csv", "demo_summary.csv",
                                   "swarmfit-manifest.json"]
    runs = pd.read_csv(out / "demo_runs.csv")
    assert len(runs) == 2 * 2 * 2 and set(runs["problem"]) == {"rastrigin-3", "rosenbrock-3"}
    assert set(runs["method"]) == {"random", "pso (golf)"}
    assert "rosenbrock-3" in capsys.readouterr().out


def test_bench_coco_writes_hits_ecdf_and_figure(tmp_path, capsys):
    out = tmp_path / "coco"
    code = main(["bench", "coco", "-o", str(out), "--methods", "random", "--functions", "1-2,8",
                 "--dims", "2", "--instances", "1", "--max-evals-per-dim", "50", "--executor", "serial"])
    assert code == 0
    assert sorted(os.listdir(out)) == ["coco_ecdf.csv", "coco_ecdf.png", "coco_hits.csv", "swarmfit-manifest.json"]
    hits = pd.read_csv(out / "coco_hits.csv")
    assert sorted(hits["function"].unique()) == [1, 2, 8] and len(hits) == 3 * 51
    ecdf = pd.read_csv(out / "coco_ecdf.csv")
    assert ecdf["fraction"].is_monotonic_increasing and ecdf["nfev"].max() == 100
    assert "fraction" in capsys.readouterr().out
    assert main(["bench", "coco", "-o", str(tmp_path / "x"), "--methods", "random", "--dims", "4"]) == 2
    assert "dimensions" in capsys.readouterr().err


def test_run_all_runs_every_benchmark_and_reports_failures(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "run_all.py"
    spec = importlib.util.spec_from_file_location("run_all_under_test", path)
    run_all = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run_all)
    (tmp_path / "bench_a_ok.py").write_text("def main(argv):\n    print('A', argv)\n    return 0\n")
    (tmp_path / "bench_b_raises.py").write_text("def main(argv):\n    raise RuntimeError('boom')\n")
    (tmp_path / "bench_c_missed.py").write_text("def main(argv):\n    return 1\n")
    (tmp_path / "bench_d_ok.py").write_text("def main(argv):\n    print('D')\n")
    assert run_all.main(["--dir", str(tmp_path), "--quick"]) == 1
    out = capsys.readouterr().out
    assert "A ['--quick']" in out and "D" in out  # kept going after the failures
    assert "FAILED: bench_b_raises, bench_c_missed" in out
    assert run_all.main(["--dir", str(tmp_path), "--only", "a_ok", "d_ok"]) == 0
