"""``puttstat study`` and ``puttstat attribute``: one small end-to-end study, bad input."""
import json
import subprocess
import sys

import pytest
from _interrupted_runs import finished_units, same_study

from puttstat.cli import main
from puttstat.columns import library_names

PY = [sys.executable, "-c", "import sys; from puttstat.cli import main; sys.exit(main())"]


def run_cli(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def make_small_study(root):
    """6 players x 4 trials, run once through the CLI (posteriors included)."""
    from puttstat.synth.study import synth_test_strokes, write_synth_study

    data = root / "study"
    write_synth_study(data, n_trials=4, variation=0.10, seed=11)
    out = root / "model"
    proc = subprocess.run(PY + ["study", str(data), "-o", str(out), "--seed", "3", "--json",
                                "--outlier-rule", "paper"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    queries = synth_test_strokes(root / "queries", players=["P1", "P4"], n_per_player=1, seed=5)
    return {"data": data, "out": out, "summary": json.loads(proc.stdout), "queries": queries}


@pytest.mark.slow
def test_study_and_attribute_cli_end_to_end(tmp_path, capsys):
    """The full ``study`` CLI once (posteriors), then every ``attribute`` check on its
    model (a single test so that parallel workers do not each run the study)."""
    small_study = make_small_study(tmp_path / "e2e")
    check_study_writes_every_output(small_study)
    check_attribute_json_lines(small_study, capsys)
    check_attribute_import_path_is_lean(small_study)
    check_attribute_bad_inputs_exit_2(small_study, tmp_path / "bad", capsys)
    check_attribute_checks_clouds_from_other_tools(small_study, tmp_path / "other", capsys)
    check_attribute_refuses_other_version_and_corrupted_models(small_study, tmp_path / "ver", capsys)
    check_study_player_with_too_few_usable_trials_exit_2(small_study, tmp_path / "few", capsys)


def check_study_writes_every_output(small_study):
    out = small_study["out"]
    for name in ("fits.csv", "signatures.csv", "evaluation.json", "model.json",
                 "figures/ellipses_sinusoid1.png", "figures/ellipses_sinusoid3.png",
                 "figures/average_trajectories.png"):
        assert (out / name).is_file(), name
    import pandas as pd

    fits = pd.read_csv(out / "fits.csv")
    assert len(fits) == 24 and set(fits["player"]) == {f"P{i}" for i in range(1, 7)}
    for col in ("player", "trial", "a1_cm", "b1_rad_per_frame", "c1_rad", "c3_rad", "mse_cm2", "backswing_frames",
                "impact_speed_m_s", "putt_duration_s", "outlier", "n_outside", "outlier_paper", "outlier_calibrated",
                "robust_d2"):
        assert col in fits.columns, col                   # units in the names (issue 25 item 6)
    assert not {"a1", "b1", "impact_speed", "time_s", "mse"} & set(fits.columns)
    fits = library_names(fits)
    # --outlier-rule paper: the applied outlier flag is the paper's rule on the written parameters
    from puttstat.signature import paper_outliers

    for _, g in fits.groupby("player"):
        params = g[["a1", "b1", "c1", "a2", "b2", "c2", "a3", "b3", "c3"]].to_numpy()
        assert paper_outliers(params).outlier.tolist() == g["outlier"].tolist() == g["outlier_paper"].tolist()
    sig = pd.read_csv(out / "signatures.csv")
    assert len(sig) == 6 and "neg_amplitude_cm_sd" in sig.columns and set(sig["outlier_rule"]) == {"paper"}
    assert {"putt_duration_s", "impact_speed_m_s", "pos_amplitude_cm", "backswing_frames"} <= set(sig.columns)
    ev = json.loads((out / "evaluation.json").read_text())
    assert ev["outlier_rule"]["applied"] == "paper"
    for p, g in fits.groupby("player"):
        assert ev["players"][p]["n_outliers_paper"] == g["outlier_paper"].sum() == ev["players"][p]["n_outliers"]
        assert ev["players"][p]["n_outliers_calibrated"] == g["outlier_calibrated"].sum()
    assert {"signature", "qda", "lda", "gaussian_nb", "logistic", "logistic_log", "qda_log"} <= set(ev["models"])
    lowest = min(ev["models"], key=lambda n: ev["models"][n]["log_loss"])
    # the lowest, or the preferred candidate (the stack) when the lowest beats it only within the noise
    assert ev["chosen"] in (lowest, ev["model_choice"]["preferred"]) and ev["model_choice"]["lowest"] == lowest
    model = json.loads((out / "model.json").read_text())
    assert model["schema_version"].startswith("puttstat.attribution/")
    assert small_study["summary"]["signature"]["accuracy"] >= 0.7
    assert fits["converged"].mean() >= 0.9  # posterior chains longer than 50 tau


def check_attribute_json_lines(small_study, capsys):
    files = [str(p) for p, _ in small_study["queries"]]
    code, out, err = run_cli(["attribute", *files, "--model", str(small_study["out"]), "--json"], capsys)
    assert code == 0, err
    lines = [json.loads(line) for line in out.splitlines()]
    assert [r["file"] for r in lines] == files
    for r in lines:
        assert set(r) >= {"file", "probabilities", "player", "unknown", "model", "unknown_rule"}
        ev = json.loads((small_study["out"] / "evaluation.json").read_text())
        assert r["model"] == ev["chosen"] and r["unknown_rule"] == ev["unknown_players"]["chosen"]
        assert sum(r["probabilities"].values()) == pytest.approx(1.0)
        assert r["player"] == max(r["probabilities"], key=r["probabilities"].get)
        assert isinstance(r["unknown"], bool)
    code, out, _ = run_cli(["attribute", files[0], "--model", str(small_study["out"])], capsys)
    assert code == 0 and "p =" in out


def check_attribute_import_path_is_lean(small_study):
    code = ("import sys; from puttstat.cli import main; main(sys.argv[1:]); "
            "bad = sorted({m.split('.')[0] for m in sys.modules} & "
            "{'pandas', 'matplotlib', 'sklearn', 'arviz', 'emcee', 'dask'}); print('HEAVY', bad)")
    q = str(small_study["queries"][0][0])
    proc = subprocess.run([sys.executable, "-c", code, "attribute", q, "--model", str(small_study["out"]),
                           "--json"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "HEAVY []"


def check_attribute_bad_inputs_exit_2(small_study, tmp_path, capsys):
    tmp_path.mkdir(parents=True, exist_ok=True)
    model = small_study["out"]
    bad = tmp_path / "bad.csv"
    bad.write_text("frame,x_cm\n0,abc\n")
    good = str(small_study["queries"][0][0])
    code, out, err = run_cli(["attribute", good, str(bad), "--model", str(model), "--json"], capsys)
    assert code == 2 and len(out.splitlines()) == 1
    assert err.count("\n") == 1 and "bad.csv" in err and "Traceback" not in err
    flat = tmp_path / "flat.csv"
    flat.write_text("frame,x_cm\n" + "".join(f"{i},1.0\n" for i in range(60)))
    code, _, err = run_cli(["attribute", str(flat), "--model", str(model)], capsys)
    assert code == 2 and "flat.csv" in err and err.count("\n") == 1


def check_attribute_checks_clouds_from_other_tools(small_study, tmp_path, capsys):
    """The fit's cloud checks (puttstat.fit.prepare_cloud) in attribute: late start, mirror, unit."""
    from puttstat.cloud import read_cloud, write_cloud

    tmp_path.mkdir(parents=True, exist_ok=True)
    model = str(small_study["out"])
    query = small_study["queries"][0][0]
    c = read_cloud(query)
    late = str(write_cloud(tmp_path / "late.csv", c.frame + 118, x_cm=c.x_cm))
    mirrored = str(write_cloud(tmp_path / "mirrored.csv", c.frame, x_cm=-c.x_cm))
    mm = str(write_cloud(tmp_path / "mm.csv", c.frame, x_cm=10 * c.x_cm))
    code, out, err = run_cli(["attribute", late, mm, "--model", model], capsys)
    assert code == 2 and out == "" and err.count("\n") == 2
    assert "late.csv" in err and "frame 0 must be the address" in err and "millimetres" in err
    code, out, err = run_cli(["attribute", str(query), late, mirrored, "--model", model, "--json",
                              "--start", "auto"], capsys)
    assert code == 0, err
    plain, shifted, mirror = (json.loads(line) for line in out.splitlines())
    assert (plain["frame_shift"], shifted["frame_shift"], mirror["frame_shift"]) == (0, 118, 0)
    assert (plain["mirrored"], shifted["mirrored"], mirror["mirrored"]) == (False, False, True)
    assert shifted["player"] == mirror["player"] == plain["player"]
    code, out, _ = run_cli(["attribute", mirrored, "--model", model], capsys)
    assert code == 0 and "note: mirrored" in out


def check_attribute_refuses_other_version_and_corrupted_models(small_study, tmp_path, capsys):
    tmp_path.mkdir(parents=True, exist_ok=True)
    obj = json.loads((small_study["out"] / "model.json").read_text())
    q = str(small_study["queries"][0][0])
    other = tmp_path / "other"
    other.mkdir()
    (other / "model.json").write_text(json.dumps(dict(obj, schema_version="puttstat.attribution/99")))
    code, out, err = run_cli(["attribute", q, "--model", str(other)], capsys)
    assert code == 2 and out == "" and "schema version" in err and err.count("\n") == 1
    (other / "model.json").write_text("{\"schema_version\": ")
    code, _, err = run_cli(["attribute", q, "--model", str(other)], capsys)
    assert code == 2 and "corrupted" in err and err.count("\n") == 1
    code, _, err = run_cli(["attribute", q, "--model", str(tmp_path / "nowhere")], capsys)
    assert code == 2 and err.count("\n") == 1


def test_study_bad_folders_exit_2(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = run_cli(["study", str(empty), "-o", str(tmp_path / "m1")], capsys)
    assert code == 2 and "empty study folder" in err and err.count("\n") == 1
    assert not (tmp_path / "m1").exists()
    code, _, err = run_cli(["study", str(tmp_path / "missing"), "-o", str(tmp_path / "m2")], capsys)
    assert code == 2 and err.count("\n") == 1


def check_study_player_with_too_few_usable_trials_exit_2(small_study, tmp_path, capsys):
    tmp_path.mkdir(parents=True, exist_ok=True)
    import shutil

    data = tmp_path / "study"
    for p in ("P1", "P2"):
        shutil.copytree(small_study["data"] / p, data / p)
    few = data / "P3"
    few.mkdir()
    shutil.copy(next((small_study["data"] / "P3").glob("*.csv")), few / "t1.csv")
    (few / "t2.csv").write_text("frame,x_cm\n0,nan\n")
    code, out, err = run_cli(["study", str(data), "-o", str(tmp_path / "m"), "--no-posterior",
                              "--no-figures"], capsys)
    assert code == 2 and "P3" in err and "only 1 usable trial" in err
    assert "Traceback" not in err and not (tmp_path / "m").exists()
    # the unusable trial is named on its own line before the error
    assert "t2.csv" in err


# ---- long work (issue 15): each trial fit saved in MODEL_DIR as it finishes; resume, refusal
FAST = ["--no-posterior", "--no-figures", "--seed", "5"]


@pytest.fixture(scope="module")
def resume_study(tmp_path_factory):
    """2 players x 6 trials and its uninterrupted study (fits in this process)."""
    from puttstat.synth.study import write_synth_study

    root = tmp_path_factory.mktemp("resume")
    data = write_synth_study(root / "study", n_trials=6, variation=0.10, seed=12, players=["P1", "P5"])
    ref = root / "ref"
    assert main(["study", str(data), "-o", str(ref), *FAST, "--workers", "1", "--quiet"]) == 0
    return data, ref


@pytest.mark.slow
@pytest.mark.parametrize("how, workers", [("SIGINT", "2"), ("SIGKILL", "1")])
def test_study_killed_part_way_resumes_and_ends_identical(resume_study, tmp_path, how, workers):
    import os
    import signal
    import time

    data, ref = resume_study
    out = tmp_path / "model"
    cmd = PY + ["study", str(data), "-o", str(out), *FAST, "--workers", workers]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.monotonic()
    while len(finished_units(out)) < 3:
        assert proc.poll() is None and time.monotonic() - t0 < 120, proc.communicate()
        time.sleep(0.01)
    if how == "SIGINT":
        os.killpg(proc.pid, signal.SIGINT)       # Ctrl-C: the whole process group
    else:
        proc.kill()
    _, err = proc.communicate(timeout=60)
    saved = finished_units(out)
    assert 3 <= len(saved) < 12
    assert not (out / "fits.csv").exists() and not [p for p in (out / "units").iterdir() if p.name.startswith(".")]
    if how == "SIGINT":
        assert proc.returncode == 130
        assert err == (f"puttstat: interrupted: {len(saved)} of 12 units saved in {out}; run the same command "
                       f"again to resume\n")      # piped: no progress bar
    else:
        assert proc.returncode == -signal.SIGKILL
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr == f"puttstat study: note: resuming: {len(saved)} of 12 trial fits already saved in {out}\n"
    after = finished_units(out)
    assert len(after) == 12 and {k: after[k] for k in saved} == saved   # finished fits not redone
    same_study(out, ref)


def test_study_rerun_with_other_data_or_settings_refused_unless_force(resume_study, tmp_path, capsys):
    import shutil

    data, ref = resume_study
    out = tmp_path / "model"
    shutil.copytree(ref, out)
    code, _, err = run_cli(["study", str(data), "-o", str(out), *FAST, "--method", "dpso"], capsys)
    assert code == 2 and err == (f"puttstat: error: {out}: holds 12 saved unit(s) of another run (method: "
                                 f"\"varpro\" in the folder, \"dpso\" now); rerun with --force to discard them "
                                 f"and start over, or choose another folder\n")
    other = tmp_path / "study"
    shutil.copytree(data, other)
    trial = other / "P1" / "trial01.csv"
    trial.write_text(trial.read_text().replace("\n0,", "\n0,", 1) + "\n")     # one byte more
    code, _, err = run_cli(["study", str(other), "-o", str(out), *FAST], capsys)
    assert code == 2 and "(trials.P1/trial01.csv: " in err and err.count("\n") == 1
    same_study(out, ref)                                                     # nothing touched
    code, _, err = run_cli(["study", str(data), "-o", str(out), *FAST, "--seed", "6", "--force", "--quiet"],
                           capsys)
    assert code == 0 and err == ""
    assert (out / "fits.csv").read_bytes() != (ref / "fits.csv").read_bytes()


@pytest.mark.slow
def test_study_on_dask_gives_thesame_study(resume_study, tmp_path, capsys, dask_scheduler):
    data, ref = resume_study
    out = tmp_path / "model"
    code, _, err = run_cli(["study", str(data), "-o", str(out), *FAST, "--scheduler", dask_scheduler], capsys)
    assert code == 0 and err == ""
    same_study(out, ref)


def test_compare_optimisers_saved_into_a_study_folder_for_the_report(resume_study, tmp_path, capsys):
    """``compare-optimisers -o MODEL_DIR`` writes what the report reads, beside the study's
    own saved fits (which still resume)."""
    import shutil

    from puttstat.report import load_study

    data, ref = resume_study
    out = tmp_path / "model"
    shutil.copytree(ref, out)
    stroke = str(next((data / "P1").glob("*.csv")))
    argv = ["compare-optimisers", stroke, "--methods", "pso", "--runs", "2", "--max-evals", "2000", "--max-time", "100",
            "--target", "none", "-o", str(out), "--json"]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    assert load_study(out).optimisers == printed
    code, _, err = run_cli(["study", str(data), "-o", str(out), *FAST], capsys)
    assert code == 0 and err == f"puttstat study: note: resuming: 12 of 12 trial fits already saved in {out}\n"


@pytest.fixture(scope="module")
def unknown_cli(tmp_path_factory):
    """``puttstat study --unknown DIR`` once (3 players x 5 trials, 4 strokes of the seventh)."""
    from puttstat.synth.study import SEVENTH, write_synth_study

    root = tmp_path_factory.mktemp("unknown_cli")
    data = write_synth_study(root / "data", n_trials=5, variation=0.10, seed=8, players=["P1", "P3", "P5"])
    write_synth_study(root / "new", n_trials=4, variation=0.10, seed=9, players=[SEVENTH])
    args = ["study", str(data), "-o", str(root / "model"), "--unknown", str(root / "new"), "--no-posterior",
            "--no-figures", "--workers", "1"]
    return {"root": root, "json": subprocess.run(PY + args + ["--json"], capture_output=True, text=True),
            "args": args}


def test_study_unknown_json_summary_has_both_rules(unknown_cli):
    proc = unknown_cli["json"]
    assert proc.returncode == 0, proc.stderr
    u = json.loads(proc.stdout)["unknown_players"]
    assert u["players"] == {"P7": 4} and set(u["models"]) == {"signature", "mahalanobis", "mahalanobis_log"}
    assert u["chosen"] in u["models"] and u["rate"] == 0.05


def test_study_unknown_written_to_evaluation_json(unknown_cli):
    ev = json.loads((unknown_cli["root"] / "model" / "evaluation.json").read_text())
    assert len(ev["unknown_players"]["strokes"]) == 4


def test_study_unknown_text_prints_flagged_and_false_flag_rates(unknown_cli, capsys):
    code, out, _ = run_cli(unknown_cli["args"][:3] + [str(unknown_cli["root"] / "model2")] + unknown_cli["args"][4:],
                           capsys)
    assert code == 0
    assert "4 strokes of P7 (never trained on): flagged / false flags" in out and "mahalanobis" in out
    assert "(chosen)" in out and "chosen model (attribute uses it):" in out


def test_study_unknown_folder_missing_is_exit_2(unknown_cli, tmp_path, capsys):
    code, _, err = run_cli(["study", str(unknown_cli["root"] / "data"), "-o", str(tmp_path / "m"),
                            "--unknown", str(tmp_path / "nowhere"), "--no-posterior"], capsys)
    assert code == 2 and "nowhere" in err and len(err.strip().splitlines()) == 1
