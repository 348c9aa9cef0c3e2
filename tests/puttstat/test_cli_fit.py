import json

import numpy as np
import pytest
from _synthcache import assert_bad_cloud_exits_2

from puttstat.cli import main
from puttstat.cloud import write_cloud
from puttstat.phases import PHASE_NAMES, PHASE_OUTPUT_NAMES, phases_from_output
from puttstat.synth.players import player_params, synth_stroke
from swarmfit.cli.vocabulary import JSON_SCHEMA_VERSION


@pytest.fixture(scope="module")
def clouds(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("clouds")
    paths = []
    for i, name in enumerate(("P2", "P6")):
        c, _ = synth_stroke(player_params(name), np.random.default_rng(i))
        paths.append(str(write_cloud(tmp_path / f"s{i}.csv", c)))
    return paths


@pytest.fixture(scope="module")
def fit_json(clouds, cli_run):
    """``puttstat fit A B --json``: the exit code and one parsed object per output line."""
    code, out, _ = cli_run(main, ["fit", *clouds, "--json", "--seed", "3"])
    return code, [json.loads(line) for line in out.strip().splitlines()]


def test_fit_json_is_one_object_per_cloud(fit_json, clouds):
    code, objs = fit_json
    assert code == 0 and [d["file"] for d in objs] == clouds


@pytest.mark.parametrize("i", [0, 1])
def test_fit_json_fields(fit_json, i):
    d = fit_json[1][i]
    assert set(d) == {"schema_version", "file", "method", "components", "params", "mse", "nfev", "fit_time_s",
                      "phases", "mirrored", "frame_shift", "seed"}
    assert d["schema_version"] == JSON_SCHEMA_VERSION and d["seed"] == 3
    assert d["method"] == "varpro" and d["components"] == 3
    assert len(d["params"]) == 3 and set(d["params"][0]) == {"a", "b", "c"}
    assert set(d["phases"]) == {PHASE_OUTPUT_NAMES[k] for k in PHASE_NAMES}
    assert {"putt_duration_s", "impact_speed_m_s", "neg_amplitude_cm"} <= set(d["phases"])
    assert set(phases_from_output(d["phases"])) == set(PHASE_NAMES)        # read back by the library's names


@pytest.mark.parametrize("i", [0, 1])
def test_fit_json_mse_is_the_noise_level(fit_json, i):
    assert 0.2 < fit_json[1][i]["mse"] < 1.5


def test_fit_text_and_options(clouds, capsys, tmp_path):
    bare = tmp_path / "bare.csv"                  # another tool's cloud: no '# fps:' line, --fps says it
    bare.write_text("".join(open(clouds[0]).readlines()[1:]))
    assert main(["fit", str(bare), "--components", "2", "--method", "varpro", "--seed", "1", "--fps", "200"]) == 0
    captured = capsys.readouterr()
    assert "a2" in captured.out and "a3" not in captured.out and "impact_speed" in captured.out
    assert captured.err == ""                     # the rate was given: nothing assumed


def test_fit_takes_the_frame_rate_from_the_file(clouds, capsys, tmp_path):
    """Issue 19: a cloud's '# fps:' line comes before any default; a --fps that is not the file's is refused,
    naming both; a cloud without the line is fitted at 210 fps with a note."""
    assert main(["fit", clouds[0], "--seed", "1", "--json", "--fps", "210"]) == 0     # agrees with the file
    capsys.readouterr()
    assert main(["fit", clouds[0], "--seed", "1", "--fps", "200"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and clouds[0] in err and "210 fps" in err and "fps = 200" in err
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(open(clouds[0]).readlines()[1:]))
    assert main(["fit", str(bare), "--seed", "1", "--json"]) == 0
    captured = capsys.readouterr()
    assert captured.err == f"puttstat: note: {bare}: no '# fps:' line; assuming 210 fps (use --fps)\n"
    assert main(["fit", clouds[0], "--seed", "1", "--json"]) == 0
    bare_fit, file_fit = json.loads(captured.out), json.loads(capsys.readouterr().out)
    assert bare_fit["params"] == file_fit["params"] and bare_fit["phases"] == file_fit["phases"]  # 210 either way


def test_fit_posterior_json_and_text_give_the_same_intervals(clouds, capsys):
    assert main(["fit", clouds[0], "--posterior", "--json", "--seed", "2"]) == 0
    d = json.loads(capsys.readouterr().out)
    names = [f"{p}{k}" for k in (1, 2, 3) for p in "abc"] + list(PHASE_NAMES)
    assert {"sigma", "tau", "converged", "posterior", "prior_support", "search_box",
            "outside_search_box"} <= set(d) and set(d["posterior"]) == set(names)
    assert 0.3 < d["sigma"] < 1.5 and d["tau"] > 0 and isinstance(d["converged"], bool)
    for q in d["posterior"].values():
        assert q["lo"] <= q["median"] <= q["hi"]
    assert main(["fit", clouds[0], "--posterior", "--seed", "2"]) == 0
    text = capsys.readouterr().out
    assert "posterior: sigma" in text
    for name, q in d["posterior"].items():     # same seed, same draws: a step budget, no clock
        line = next(ln for ln in text.splitlines() if ln.startswith(f"    {name} "))
        assert f"[{q['lo']:.6g}, {q['hi']:.6g}]" in line, name


def test_fit_posterior_budget_options(clouds, capsys):
    """--max-steps bounds the chain (a short one is reported as not converged, the same
    numbers on every run); --max-time is passed on only when given; bad values exit 2."""
    runs = []
    for _ in range(2):
        assert main(["fit", clouds[1], "--posterior", "--json", "--seed", "1", "--max-steps", "60"]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0]["converged"] is False and runs[0]["posterior"] == runs[1]["posterior"]
    assert main(["fit", clouds[1], "--posterior", "--seed", "1", "--max-time", "1e-6"]) == 0
    assert "NOT converged" in capsys.readouterr().out
    for bad in (["--max-steps", "0"], ["--max-time", "0"], ["--max-time", "nan"]):
        assert main(["fit", clouds[1], "--posterior", *bad]) == 2
        err = capsys.readouterr().err
        assert bad[0] in err and len(err.strip().splitlines()) == 1


def _marked(text):
    """Parameter names the text output marks as leaving the fit's search box."""
    return {ln.split()[0] for ln in text.splitlines()
            if ln.startswith("    ") and "* outside the fit's search box" in ln}


def test_fit_posterior_states_its_support_and_marks_intervals_outside_the_box(tmp_path, capsys):
    """A stroke whose fit sits on the bounds (a2 on 35 cm, b3 on 0.05): with the wide
    support the JSON lists the parameters whose interval leaves the search box (checked
    against its own search_box and intervals) and the text marks exactly those; with the
    paper's support the intervals stay inside and nothing is marked."""
    x = player_params("P6").copy()
    x[3] = 38.0
    c, _ = synth_stroke(x, np.random.default_rng(100))
    path = str(write_cloud(tmp_path / "onbound.csv", c))
    for support in ("wide", "paper"):
        extra = [] if support == "wide" else ["--prior-support", "paper"]
        assert main(["fit", path, "--posterior", "--json", "--seed", "0", *extra]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["prior_support"]["name"] == support
        expected = sorted(n for n, (lo, hi) in d["search_box"].items()
                          if d["posterior"][n]["lo"] < lo - 1e-9 or d["posterior"][n]["hi"] > hi + 1e-9)
        assert sorted(d["outside_search_box"]) == expected
        assert main(["fit", path, "--posterior", "--seed", "0", *extra]) == 0
        text = capsys.readouterr().out
        assert f"prior support: {support} (" in text
        assert _marked(text) == set(expected)
        if support == "wide":
            assert "a2" in expected          # the fit's a2 is on 35 cm: the interval reaches beyond
        else:
            assert expected == []


@pytest.mark.parametrize("body,msg", [
    ("frame,x_cm\n" + "".join(f"{i},{-0.1 * i}\n" for i in range(5)), "need at least 10 points"),
    ("frame,x_cm\n0,\n1,\n2,\n", "all frames missing"),
    ("frame,x_cm\n0,0\n1,abc\n", "row 2"),
    ("frame,x_cm\n0,0\n0,1\n", "duplicate frame"),
    ("frame,x_cm\n0,0\n3,1\n2,1\n", "decreasing frame"),
    ("frame,x_cm\n0,0\n1,inf\n", "not finite"),
    ("frame,x_cm\n0,0\n1,nan\n", "row 2"),
])
def test_fit_bad_input_exit_2(tmp_path, capsys, body, msg):
    assert_bad_cloud_exits_2(tmp_path, capsys, body, msg, "fit")


def test_fit_bad_arguments_exit_2(clouds, capsys):
    assert main(["fit", clouds[0], "--components", "7"]) == 2
    assert main(["fit", clouds[0], "--method", "annealing"]) == 2
    assert main(["fit", "/no/such/file.csv"]) == 2
    err = capsys.readouterr().err
    assert "components" in err and "annealing" in err and "file.csv" in err


@pytest.fixture(scope="module")
def other_tools(tmp_path_factory):
    """One stroke as other tools write it: starting at frame 118, mirrored, in millimetres."""
    tmp_path = tmp_path_factory.mktemp("other_tools")
    c, _ = synth_stroke(player_params("P4"), np.random.default_rng(8))
    return {"late": str(write_cloud(tmp_path / "late.csv", c.frame + 118, x_cm=c.x_cm)),
            "mirrored": str(write_cloud(tmp_path / "mirrored.csv", c.frame, x_cm=-c.x_cm)),
            "mm": str(write_cloud(tmp_path / "mm.csv", c.frame, x_cm=10 * c.x_cm))}


def test_fit_refuses_a_cloud_not_starting_at_the_address_and_names_start_auto(other_tools, capsys):
    assert main(["fit", other_tools["late"]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "late.csv" in err and "frame 0 must be the address" in err
    assert "--start auto" in err


def test_fit_start_auto_shifts_the_frames_and_says_so(other_tools, capsys):
    assert main(["fit", other_tools["late"], "--start", "auto", "--seed", "1"]) == 0
    assert "note: frames shifted by -118 (--start auto)" in capsys.readouterr().out
    assert main(["fit", other_tools["late"], "--start", "auto", "--seed", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frame_shift"] == 118


def test_fit_a_mirrored_cloud_says_so_and_keeps_its_sign(other_tools, capsys):
    assert main(["fit", other_tools["mirrored"], "--seed", "1"]) == 0
    assert "note: mirrored" in capsys.readouterr().out
    assert main(["fit", other_tools["mirrored"], "--seed", "1", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["mirrored"] is True and d["phases"]["neg_amplitude_cm"] < 0


def test_fit_refuses_a_cloud_in_millimetres(other_tools, capsys):
    assert main(["fit", other_tools["mm"]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mm.csv" in err and "millimetres" in err


# --max-time 600 never binds: the target and the evaluation budget stop every run, so the
# tables are the same on a loaded machine
@pytest.fixture(scope="module")
def compare_json(clouds, cli_run):
    code, out, _ = cli_run(main, ["compare-optimisers", clouds[0], "--methods", "varpro,nelder-mead",
                                  "--runs", "2", "--max-time", "600", "--max-evals", "1000", "--json"])
    return code, json.loads(out)


def test_compare_optimisers_json_paper_table1(compare_json):
    code, d = compare_json
    table1 = d["paper"]["table1"]
    assert code == 0
    assert {r["method"] for r in table1} == {"varpro", "nelder-mead"}
    assert set(table1[0]) == {"stroke", "method", "iterations", "running_time_s", "mse"}
    assert {r["stroke"] for r in table1} == {"s0.csv"}


def test_compare_optimisers_json_paper_summary_reaches_the_target(compare_json):
    paper = compare_json[1]["paper"]
    s = {r["method"]: r for r in paper["summary"]}
    assert s["varpro"]["target_rate"] == 1.0 and paper["target"] == 0.75


def test_compare_optimisers_json_fair_table_keeps_the_budget(compare_json):
    fair = compare_json[1]["fair"]
    f = {r["method"]: r for r in fair["summary"]}
    assert f["varpro"]["success_rate"] == 1.0 and fair["max_evals"] == 1000
    assert all(r["nfev"] <= 1000 for r in fair["runs"])


def test_compare_optimisers_json_has_every_run_of_both_tables(compare_json):
    d = compare_json[1]
    assert len(d["paper"]["runs"]) == len(d["fair"]["runs"]) == 4


@pytest.mark.parametrize("argv", [["--runs", "0"], ["--target", "x"]])
def test_compare_optimisers_bad_arguments_exit_2(clouds, argv):
    assert main(["compare-optimisers", clouds[0], *argv]) == 2


def test_compare_optimisers_text_prints_file_names_and_both_tables(tmp_path, clouds, capsys):
    deep = tmp_path / "a-rather-long-folder-name" / "and-another-one-below-it"
    deep.mkdir(parents=True)
    path = deep / "stroke_P2.csv"
    path.write_text(open(clouds[0]).read())
    assert main(["compare-optimisers", str(path), "--methods", "varpro", "--runs", "1",
                 "--max-time", "1"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("stroke_P2.csv ")]
    assert len(rows) == 2                               # one per table, the file name whole
    assert "Paper's stop rule" in out and "Fair comparison" in out and "a stage" in out
    assert int(rows[0].split()[2]) >= 1                 # varpro's iterations


def test_fit_fps_scales_the_frequency_bounds(tmp_path, capsys):
    from puttstat.model import curve

    c, truth = synth_stroke(player_params("P5"), np.random.default_rng(3), fps=120.0)
    path = str(write_cloud(tmp_path / "s120.csv", c))
    assert open(path).readline() == "# fps: 120\n"
    assert main(["fit", path, "--seed", "2", "--json"]) == 0           # the file's rate, no --fps needed
    d = json.loads(capsys.readouterr().out)
    b = [p["b"] for p in d["params"]]
    assert max(b) > 0.05 and max(b) <= 0.05 * 210 / 120 + 1e-12
    assert d["mse"] <= np.mean((curve(truth["params"], c.frame) - c.x_cm) ** 2) + 1e-6
    assert d["phases"]["putt_duration_s"] == pytest.approx(truth["phases"]["time_s"], abs=3 / 120)


# ---- long work (issue 15): -o DIR keeps every run; resume, refusal, executors
CMP = ["--methods", "pso,dpso", "--runs", "4", "--max-evals", "6000", "--max-time", "1000", "--target", "none",
       "--seed", "2"]


def _no_times(obj):
    """The comparison without its clock readings (they are the only part that may differ)."""
    if isinstance(obj, dict):
        return {k: _no_times(v) for k, v in obj.items() if "time" not in k}
    if isinstance(obj, list):
        return [_no_times(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def cmp_reference(tmp_path_factory):
    root = tmp_path_factory.mktemp("cmp")
    paths = []
    for i, name in enumerate(("P2", "P6")):
        c, _ = synth_stroke(player_params(name), np.random.default_rng(i))
        paths.append(str(write_cloud(root / f"s{i}.csv", c)))
    out = root / "ref"
    assert main(["compare-optimisers", *paths, *CMP, "-o", str(out), "--quiet"]) == 0
    return paths, json.loads((out / "compare_optimisers.json").read_text())


def test_compare_optimisers_save_writes_what_json_prints_and_the_runs(cmp_reference, tmp_path, capsys):
    paths, ref = cmp_reference
    out = tmp_path / "cmp"
    assert main(["compare-optimisers", *paths, *CMP, "-o", str(out), "--json"]) == 0
    printed = capsys.readouterr().out
    assert json.loads((out / "compare_optimisers.json").read_text()) == json.loads(printed)
    assert _no_times(json.loads(printed)) == _no_times(ref)
    assert ref["paper"] is None and len(ref["fair"]["runs"]) == 16
    assert sorted(p.name for p in out.iterdir()) == ["compare_optimisers.json", "compare_optimisers.runs",
                                                         "swarmfit-manifest.json"]
    assert len(list((out / "compare_optimisers.runs" / "fair" / "units").glob("*.pkl"))) == 16


@pytest.mark.parametrize("where", ["processes", "dask"])
def test_compare_optimisers_same_runs_on_every_executor(cmp_reference, tmp_path, capsys, where, dask_scheduler):
    paths, ref = cmp_reference
    extra = ["--scheduler", dask_scheduler] if where == "dask" else ["--executor", "processes", "--workers", "2"]
    assert main(["compare-optimisers", *paths, *CMP, *extra, "--json"]) == 0
    assert _no_times(json.loads(capsys.readouterr().out)) == _no_times(ref)


def test_compare_optimisers_other_settings_refused_unless_force(cmp_reference, tmp_path, capsys):
    paths, _ = cmp_reference
    out = tmp_path / "cmp"
    small = ["--methods", "pso", "--max-evals", "2000", "--target", "none", "--max-time", "1000"]
    assert main(["compare-optimisers", paths[0], *small, "--runs", "2", "-o", str(out), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["compare-optimisers", paths[0], *small, "--runs", "3", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (f"puttstat: error: {out / 'compare_optimisers.runs' / 'fair'}: holds 2 saved unit(s) of "
                   f"another run (runs: 2 in the folder, 3 now); rerun with --force to discard them and start "
                   f"over, or choose another folder\n")
    assert main(["compare-optimisers", paths[0], *small, "--runs", "3", "-o", str(out), "--force", "--quiet"]) == 0
    assert len(json.loads((out / "compare_optimisers.json").read_text())["fair"]["runs"]) == 3


@pytest.mark.slow
def test_compare_optimisers_interrupted_then_rerun_resumes(cmp_reference, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    paths, ref = cmp_reference
    out = tmp_path / "cmp"
    units = out / "compare_optimisers.runs" / "fair" / "units"
    cmd = [sys.executable, "-m", "puttstat", "compare-optimisers", *paths, *CMP, "-o", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.monotonic()
    while len(list(units.glob("*.pkl")) if units.is_dir() else []) < 3:
        assert proc.poll() is None and time.monotonic() - t0 < 120, proc.communicate()
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    saved = {p.name: p.stat().st_mtime_ns for p in units.glob("*.pkl")}
    assert proc.returncode == 130 and 3 <= len(saved) < 16 and not (out / "compare_optimisers.json").exists()
    assert err == (f"puttstat: interrupted: {len(saved)} of 16 runs saved in {out / 'compare_optimisers.runs'}; "
                   f"run the same command again to resume\n")
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = {p.name: p.stat().st_mtime_ns for p in units.glob("*.pkl")}
    assert len(after) == 16 and {k: after[k] for k in saved} == saved
    assert _no_times(json.loads((out / "compare_optimisers.json").read_text())) == _no_times(ref)


def test_fit_report_and_the_posterior_json_diagnostics(clouds, capsys):
    """--report: the fit's plain-text report (values, standard errors, correlations) and the
    posterior's; --json posteriors carry ArviZ's r_hat, ess_bulk and ess_tail (issue 25 item 4)."""
    assert main(["fit", clouds[0], "--report", "--seed", "2"]) == 0
    text = capsys.readouterr().out
    assert "[[Fit]]" in text and "[[Variables]]" in text and "C(" in text and "+/- " in text
    assert "[[Posterior]]" not in text
    assert main(["fit", clouds[1], "--posterior", "--json", "--seed", "1", "--max-steps", "400"]) == 0
    d = json.loads(capsys.readouterr().out)
    for q in d["posterior"].values():
        assert {"r_hat", "ess_bulk", "ess_tail"} <= set(q)
    assert d["posterior"]["a1"]["r_hat"] > 0.9 and d["posterior"]["a1"]["ess_bulk"] > 0
    assert main(["fit", clouds[1], "--posterior", "--report", "--seed", "1", "--max-steps", "400"]) == 0
    text = capsys.readouterr().out
    assert "[[Posterior]]" in text and "r_hat max" in text and "phase_status" not in text
    assert main(["fit", clouds[1], "--report", "--json"]) == 2
    assert "--report: give --json or --report, not both" in capsys.readouterr().err
