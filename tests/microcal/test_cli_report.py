"""``microcal report``: both formats from results saved by the real commands, checked in headless
Chromium (console, requests, figure sizes, screenshot) and read back from the PDF (pypdf text,
embedded fonts, pages rendered by pdftoppm)."""
import numpy as np
import pytest
from skimage.io import imread

from microcal.cli import main
from microcal.report import SECTION_TITLES
from reports.checks import open_in_chromium, read_pdf

HEADINGS = ["Summary", *SECTION_TITLES.values(), "Appendix: run metadata"]


@pytest.fixture(scope="module")
def html(saved_results, tmp_path_factory):
    path = tmp_path_factory.mktemp("mchtml") / "report.html"
    assert main(["report", str(saved_results), "-o", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def pdf(saved_results, tmp_path_factory):
    path = tmp_path_factory.mktemp("mcpdf") / "report.pdf"
    assert main(["report", str(saved_results), "-o", str(path), "--title", "Calibration of scope 7"]) == 0
    return path


@pytest.fixture(scope="module")
def html_check(html, chromium, tmp_path_factory):
    return open_in_chromium(html, chromium, screenshot=tmp_path_factory.mktemp("mcshot") / "page.png")


def test_html_opens_in_chromium_without_console_errors_or_requests(html_check):
    assert html_check.console_errors == [] and html_check.requests == [] and html_check.failed_requests == []


def test_html_draws_every_figure(html_check):
    assert len(html_check.figure_sizes) >= 10  # runs that all agree are a sentence, not a figure
    assert all(w > 50 and h > 50 for w, h in html_check.figure_sizes), html_check.figure_sizes


def test_html_is_in_colour_on_a_long_page_not_blank(html_check):
    assert html_check.distinct_colours > 50
    shot = imread(html_check.screenshot)[..., :3]
    assert shot.shape[0] > 5000 and shot.std() > 10


@pytest.mark.parametrize("heading", HEADINGS)
def test_html_has_the_heading(html, heading):
    assert heading in html.read_text()


def test_html_is_self_contained(html):
    text = html.read_text()
    for fetch in ("<script src", "<link", "http://", "@import", "url(http"):
        assert fetch not in text.replace('xmlns="http://www.w3.org/2000/svg"', "").replace(
            'xmlns:xlink="http://www.w3.org/1999/xlink"', "")


@pytest.fixture(scope="module")
def pdf_check(pdf, pdftoppm):
    return read_pdf(pdf, pdftoppm=pdftoppm, dpi=30)


@pytest.mark.parametrize("heading", [*HEADINGS, "Calibration of scope 7", "CIEDE2000", "prediction band"])
def test_pdf_has_the_heading(pdf_check, heading):
    assert heading in " ".join(pdf_check.text.split())


def test_pdf_embeds_its_fonts(pdf_check):
    assert pdf_check.fonts and all(pdf_check.fonts.values()), pdf_check.fonts


def test_pdf_renders_every_page_not_blank(pdf_check):
    assert pdf_check.pages >= 5 and len(pdf_check.page_images) == pdf_check.pages
    for page in pdf_check.page_images[:3]:
        assert np.asarray(imread(page))[..., :3].std() > 5


def test_partial_results_report_says_what_is_absent(partial_results, tmp_path, capsys):
    out = tmp_path / "partial.html"
    assert main(["report", str(partial_results), "-o", str(out), "--json"]) == 0
    text = out.read_text()
    assert "Absent sections" in text and text.count("not in the results folder") == len(SECTION_TITLES) - 2
    assert '"Absent sections"' in capsys.readouterr().out


@pytest.mark.parametrize("case", ["missing", "empty", "file", "extension"])
def test_bad_results_folder_is_one_line_exit_2_nothing_written(tmp_path, capsys, case, partial_results):
    target, out = tmp_path / "res", tmp_path / "r.pdf"
    if case == "empty":
        target.mkdir()
    elif case == "file":
        target.write_text("x")
    elif case == "extension":
        target, out = partial_results, tmp_path / "r.docx"
    assert main(["report", str(target), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and (str(target) in err or str(out) in err), err
    assert not out.exists() and list(tmp_path.iterdir()) == ([target] if case in ("empty", "file") else [])


def test_html_opens_with_the_summary(html):
    import re

    text = html.read_text()
    assert re.search(r'<section id="([^"]+)">', text).group(1) == "summary"
    assert text.index("judged parts pass") < text.index('<nav class="toc"')


def test_pdf_page_one_is_the_summary(pdf):
    import subprocess

    page1 = subprocess.run(["pdftotext", "-l", "1", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    assert "Summary" in page1 and "judged parts pass" in page1 and "mean CIEDE2000" in page1
    assert "Contents" not in page1 and "results saved by" not in page1


def test_tolerance_flips_a_verdict_and_a_bad_one_exits_2(partial_results, tmp_path, capsys):
    import subprocess

    out = tmp_path / "strict.pdf"
    assert main(["report", str(partial_results), "-o", str(out), "--tolerance", "colour=1e-6"]) == 0
    page1 = " ".join(subprocess.run(["pdftotext", "-l", "1", str(out), "-"], capture_output=True, text=True,
                                    check=True).stdout.split())
    assert "colour (" in page1 and "fail)" in page1 and "mean CIEDE2000 ≤ 1e-06 (default 3)" in page1
    capsys.readouterr()
    for bad, words in (("colour", "expected PART=VALUE"), ("color=1", "unknown part 'color'"),
                       ("colour=x", "'x' is not a number"), ("focus-map=2", "at most 1")):
        assert main(["report", str(partial_results), "-o", str(tmp_path / "bad.pdf"), "--tolerance", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--tolerance: " in err and words in err, err
    assert not (tmp_path / "bad.pdf").exists()


def test_help_states_the_default_tolerances():
    from microcal.cli.report import _TOLERANCE_HELP
    from microcal.report_summary import CRITERIA

    said = [c.text(c.default).replace("≤", "<=").replace("≥", ">=") for c in CRITERIA.values()]
    assert _TOLERANCE_HELP == "; ".join(f"{k}: {t}" for k, t in zip(CRITERIA, said))
