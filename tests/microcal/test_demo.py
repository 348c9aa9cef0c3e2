"""``microcal demo --quick``, run once per test run: every task on its case against the truth,
the summary, the two reports (Chromium and pypdf checks of the reports package), and the same
numbers again from the logged commands."""
import contextlib
import io
import json
import shlex

import numpy as np
import pytest
from skimage.io import imread

from microcal.cli import main
from microcal.cli.demo_run import QUICK, STEPS
from microcal.report import SECTION_TITLES
from microcal.results import load_results
from reports.checks import open_in_chromium, read_pdf

TASKS = ("focus stack", "focus calibration", "colour correction", "template matching", "stitching",
         "point registration", "lens distortion")
#: fields that measure time, not results
TIMES = ("fit_time_s", "sampling_time_s", "map_time_s", "detect_time_s")


def _build(folder):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["demo", "--quick", "-o", str(folder / "calibration")]) == 0
    (folder / "stdout.txt").write_text(buf.getvalue())


@pytest.fixture(scope="module")
def demo(once_per_run):
    return once_per_run("microcal-quick-demo", _build)


def _without_times(obj):
    if isinstance(obj, dict):
        return {k: _without_times(v) for k, v in obj.items() if k not in TIMES}
    if isinstance(obj, list):
        return [_without_times(v) for v in obj]
    return obj


@pytest.mark.slow
def test_every_entry_of_the_demo_folder_is_recorded_as_the_toolkits(demo):
    # a rerun of the demo may replace only what the manifests list
    from swarmfit.outputs import foreign_entries

    out = demo / "calibration"
    assert [(p, foreign_entries(out / p)) for p in ("", "ours", "paper") if foreign_entries(out / p)] == []


@pytest.mark.slow
def test_summary_names_the_real_photographs_the_cases_are_made_from(demo):
    import skimage.data

    from microcal.cli.demo_run import PHOTOS

    lines = (demo / "stdout.txt").read_text().splitlines()
    for task, key in (("focus stack", "stack"), ("template matching", "template"), ("stitching", "tiles")):
        assert callable(getattr(skimage.data, PHOTOS[key]))       # a photograph scikit-image ships
        rows = [line for line in lines if line.startswith(f"  {task} ")]
        assert rows and all(f"skimage.data.{PHOTOS[key]}" in row for row in rows), (task, rows)


@pytest.mark.slow
def test_summary_has_every_task_ours_and_the_papers_and_the_report_paths(demo):
    out = (demo / "stdout.txt").read_text()
    assert not [line for line in out.splitlines() if line.lstrip().startswith(("{\"", "[{", "[\""))]
    assert f"[{STEPS}/{STEPS}]" in out and len(out.splitlines()) < 45
    for task in TASKS:
        assert f"\n  {task} " in out, task
    assert out.count("pso (paper)") == 5
    assert str(demo / "calibration.html") in out and str(demo / "calibration.pdf") in out


@pytest.mark.slow
def test_each_task_was_saved_with_its_repeated_runs(demo):
    ours, paper = load_results(demo / "calibration" / "ours"), load_results(demo / "calibration" / "paper")
    assert set(ours) == set(SECTION_TITLES)
    assert set(paper) == {"focus-fit", "colour", "match", "register-points", "distortion", "measure"}
    for saved in (*ours.values(), *paper.values()):
        if saved.task in ("focus-fit", "colour", "match", "register-points", "distortion"):
            assert len(saved.table("runs")) == QUICK.runs, saved.path


@pytest.mark.slow
def test_the_exact_methods_find_the_truth(demo):
    out = (demo / "stdout.txt").read_text()
    assert f"{QUICK.runs}/{QUICK.runs} runs at the true position" in out.split("sea (exact)")[1].splitlines()[0]
    assert "tile offsets within 0 px of the truth" in out
    ruler = json.loads((demo / "calibration" / "logs" / "measure.txt").read_text())
    corrected = np.array([r["corrected_px"] for r in ruler["lengths"]])
    raw = np.array([r["raw_px"] for r in ruler["lengths"]])
    assert np.abs(corrected - 500).max() < 0.1 < np.abs(raw - 500).max()


@pytest.mark.slow
def test_the_logged_swarm_commands_give_the_same_numbers_again(demo):
    lines = (demo / "calibration" / "commands.txt").read_text().splitlines()
    assert len(lines) == STEPS - 2
    for name, line in zip(("match_pso", "register-points_pso"),
                          [ln for ln in lines if "--method pso" in ln and ln.split()[1] in ("match", "register-points")]):
        argv = shlex.split(line)[1:]
        argv = [a for i, a in enumerate(argv) if a != "--save" and (i == 0 or argv[i - 1] != "--save")]
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(argv) == 0
        saved = json.loads((demo / "calibration" / "logs" / f"{name}.txt").read_text())
        assert _without_times(json.loads(buf.getvalue())) == _without_times(saved), name


@pytest.mark.slow
def test_html_report_opens_in_chromium_with_every_figure_drawn(demo, chromium, tmp_path):
    html = demo / "calibration.html"
    check = open_in_chromium(html, chromium, screenshot=tmp_path / "page.png")
    assert check.console_errors == [] and check.requests == [] and check.failed_requests == []
    assert len(check.figure_sizes) >= 15
    assert all(w > 50 and h > 50 for w, h in check.figure_sizes), check.figure_sizes
    shot = imread(check.screenshot)[..., :3]
    assert shot.shape[0] > 5000 and shot.std() > 10
    text = html.read_text()
    for heading in SECTION_TITLES.values():
        assert heading in text, heading
    assert "Absent sections" not in text


@pytest.mark.slow
def test_pdf_report_parses_embeds_its_fonts_and_renders(demo, pdftoppm):
    check = read_pdf(demo / "calibration.pdf", pdftoppm=pdftoppm, dpi=30)
    assert check.pages >= 5
    text = " ".join(check.text.split())
    for heading in [*SECTION_TITLES.values(), "microcal demo, seed 0"]:
        assert heading in text, heading
    assert check.fonts and all(check.fonts.values()), check.fonts
    assert len(check.page_images) == check.pages
    for page in check.page_images[:3]:
        assert np.asarray(imread(page))[..., :3].std() > 5


@pytest.mark.parametrize("argv", [["--runs", "0"], ["--seed", "-2"]])
def test_bad_demo_options_are_one_line_exit_2(tmp_path, capsys, argv):
    try:
        code = main(["demo", "-o", str(tmp_path / "d"), *argv])
    except SystemExit as exc:  # a usage error, from the parser
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "error" in err
    assert not (tmp_path / "d").exists()


def test_demo_is_listed_with_its_options(capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    out = capsys.readouterr().out
    assert "--quick" in out and "--runs" in out and "--report" in out
