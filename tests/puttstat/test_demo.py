"""``puttstat demo --quick`` from a normal (non-editable) install, run once per test run: the wheel
ships puttstat's data (Table 2 and the solved players, read with importlib.resources) and the demo
runs from another folder; then its summary, its saved parts and its two reports (Chromium and
pypdf checks of the reports package), and that the seeded parts give the same numbers again."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from skimage.io import imread

from puttstat.cli import main
from puttstat.cli.demo_run import COMPARE_MAX_TIME, QUICK
from puttstat.optimiser_comparison import compare_optimisers
from reports.checks import open_in_chromium, read_pdf

ROOT = Path(__file__).resolve().parents[2]
PARTS = ("videos", "study", "attribution", "unknown", "recording", "optimisers", "models")
HEADINGS = ("Data", "Trial fits", "Optimiser comparison", "Model comparison", "Outliers", "Signatures")


def _run(cmd, **kwargs):
    r = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    return r


def _build(folder: Path) -> None:
    wheels, target, elsewhere = folder / "wheels", folder / "site", folder / "elsewhere"
    elsewhere.mkdir()
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT), "-w", str(wheels)])
    wheel = next(wheels.glob("swarmfit_toolkit-*.whl"))
    _run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)])
    env = {**os.environ, "PYTHONPATH": str(target), "OPENBLAS_NUM_THREADS": "1"}
    where = _run([sys.executable, "-c", "import puttstat; print(puttstat.__file__)"], cwd=elsewhere, env=env)
    (folder / "where.txt").write_text(where.stdout.strip())
    r = _run([sys.executable, "-m", "puttstat", "demo", "--quick", "-o", str(folder / "putting")], cwd=elsewhere,
             env=env)
    (folder / "stdout.txt").write_text(r.stdout)


@pytest.fixture(scope="module")
def demo(once_per_run):
    return once_per_run("puttstat-quick-demo", _build)


@pytest.mark.slow
def test_the_installed_copy_ran_from_another_folder(demo):
    assert Path((demo / "where.txt").read_text()).is_relative_to(demo / "site")
    assert (demo / "site" / "puttstat" / "data" / "synth_players.json").is_file()


@pytest.mark.slow
def test_every_entry_of_the_demo_folder_is_recorded_as_the_toolkits(demo):
    # a rerun of the demo (or of its study with --force) may replace only what the manifests list
    from swarmfit.outputs import foreign_entries

    out = demo / "putting"
    assert foreign_entries(out) == []
    assert foreign_entries(out / "model") == []


@pytest.mark.slow
def test_summary_is_one_short_table_per_part_and_the_report_paths(demo):
    out = (demo / "stdout.txt").read_text()
    assert not [line for line in out.splitlines() if line.lstrip().startswith(("{\"", "[{", "[\""))]  # no JSON
    assert len(out.splitlines()) < 40
    for part in PARTS:
        assert f"\n  {part} " in out, part
    assert f"reports: {demo / 'putting.html'}" in out and str(demo / "putting.pdf") in out
    assert (demo / "putting" / "summary.txt").read_text().strip() in out
    for line in (demo / "putting" / "commands.txt").read_text().splitlines():
        assert line.startswith("puttstat "), line


@pytest.mark.slow
def test_rendered_trials_were_detected_and_the_held_out_strokes_attributed(demo):
    videos = pd.read_csv(demo / "putting" / "videos" / "videos.csv")
    assert len(videos) == len(QUICK.video_players) * QUICK.strokes_per_video
    assert (videos["detected_start"] - videos["true_start"]).abs().max() <= 3
    for _, v in videos.iterrows():   # the detected cloud is the study's trial
        path = demo / "putting" / "study_data" / v["player"] / f"{v['trial']}.csv"
        trial = pd.read_csv(path, comment="#")         # its first line: '# fps: 210', the recording's rate
        assert "x_cm" in trial and len(trial) > 100 and path.read_text().startswith("# fps: 210\n")
    rows = [json.loads(ln) for ln in (demo / "putting" / "attribution.jsonl").read_text().splitlines() if ln]
    assert [r["player"] for r in rows] == ["P1", "P3"]
    fits = pd.read_csv(demo / "putting" / "model" / "fits.csv")
    assert len(fits) == 6 * QUICK.trials


@pytest.mark.slow
def test_the_seventh_players_strokes_are_evaluated_as_unknown(demo):
    ev = json.loads((demo / "putting" / "model" / "evaluation.json").read_text())["unknown_players"]
    assert ev["players"] == {"P7": QUICK.unknown_strokes} and ev["n_unknown"] == QUICK.unknown_strokes
    for name in ("signature", "mahalanobis"):
        m = ev["models"][name]
        assert m["flagged_rate"] is None or 0 <= m["flagged_rate"] <= 1, name
    assert ev["models"]["signature"]["flagged_rate"] is not None


@pytest.mark.slow
def test_optimiser_comparison_gives_the_same_numbers_again(demo):
    model = demo / "putting" / "model"
    saved = json.loads((model / "compare_optimisers.json").read_text())
    models = [json.loads(ln) for ln in (model / "compare_models.json").read_text().splitlines() if ln]
    assert len(models) == QUICK.compare_strokes and all(m["best"] in (1, 2, 3, 4) for m in models)
    strokes = [m["file"] for m in models]
    again = compare_optimisers(strokes, methods=list(QUICK.compare_methods), runs=QUICK.compare_runs,
                               target=saved["paper"]["target"], max_time=COMPARE_MAX_TIME,
                               max_evals=QUICK.compare_evals, paper_max_evals=QUICK.compare_evals,
                               seed=saved["seed"]).to_json_dict()
    for protocol in ("paper", "fair"):
        a, b = pd.DataFrame(saved[protocol]["runs"]), pd.DataFrame(again[protocol]["runs"])
        assert (b["stop_reason"] != "max_time").all()
        for col in ("mse", "nfev", "nit", "seed"):
            np.testing.assert_array_equal(a[col].to_numpy(), b[col].to_numpy(), err_msg=f"{protocol} {col}")


@pytest.mark.slow
def test_html_report_opens_in_chromium_with_every_figure_drawn(demo, chromium, tmp_path):
    html = demo / "putting.html"
    check = open_in_chromium(html, chromium, screenshot=tmp_path / "page.png")
    assert check.console_errors == [] and check.requests == [] and check.failed_requests == []
    assert len(check.figure_sizes) >= 10
    assert all(w > 50 and h > 50 for w, h in check.figure_sizes), check.figure_sizes
    shot = imread(check.screenshot)[..., :3]
    assert shot.shape[0] > 5000 and shot.std() > 10
    text = html.read_text()
    for heading in HEADINGS:
        assert heading in text, heading
    assert "No optimiser comparison" not in text and "No model comparison" not in text


@pytest.mark.slow
def test_pdf_report_parses_embeds_its_fonts_and_renders(demo, pdftoppm):
    check = read_pdf(demo / "putting.pdf", pdftoppm=pdftoppm, dpi=30)
    assert check.pages >= 5
    text = " ".join(check.text.split())
    for heading in HEADINGS:
        assert heading in text, heading
    assert check.fonts and all(check.fonts.values()), check.fonts
    assert len(check.page_images) == check.pages
    for page in check.page_images[:3]:
        assert np.asarray(imread(page))[..., :3].std() > 5


def test_quick_demo_option_is_listed(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = capsys.readouterr().out
    assert "--quick" in out and "--report" in out


@pytest.mark.parametrize("argv", [["--trials", "3"], ["--seed", "-1"]])
def test_bad_demo_options_are_one_line_exit_2(tmp_path, capsys, argv):
    try:
        code = main(["demo", "-o", str(tmp_path / "d"), *argv])
    except SystemExit as exc:  # a usage error, from the parser
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "error" in err
    assert not (tmp_path / "d").exists()
