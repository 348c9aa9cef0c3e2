"""``puttstat report``: both formats from a real saved study, checked in headless Chromium
(no console errors, no requests, every figure drawn, not blank) and read back from the PDF
(every heading, fonts embedded, pages rendered); bad folders and outputs exit 2."""
import numpy as np
import pytest
from _reportstudy import HEADINGS, saved_study

from puttstat.cli import main
from puttstat.report import load_study
from reports.checks import open_in_chromium, read_pdf


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return saved_study(tmp_path_factory.mktemp("ptreport-cli"))


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ HTML, once for the module
@pytest.fixture(scope="module")
def html_report(model_dir, tmp_path_factory, cli_run):
    """``puttstat report MODEL_DIR -o study.html``: (exit code, stdout, stderr, path)."""
    out = tmp_path_factory.mktemp("html") / "study.html"
    return (*cli_run(main, ["report", model_dir, "-o", out]), out)


@pytest.fixture(scope="module")
def html_check(html_report, chromium):
    out = html_report[3]
    return open_in_chromium(out, chromium, width=390, screenshot=out.parent / "page.png")


def test_html_report_is_written(html_report):
    code, stdout, err, out = html_report
    assert code == 0, err
    assert "report written to" in stdout and out.is_file()


@pytest.mark.parametrize("heading", HEADINGS)
def test_html_report_has_the_heading(html_report, heading):
    assert heading in html_report[3].read_text()


def test_html_report_opens_without_console_errors_or_requests(html_check):
    assert html_check.console_errors == [] and html_check.requests == [] and html_check.failed_requests == []


def test_html_report_draws_every_figure(html_report, html_check):
    n_figures = html_report[3].read_text().count('<div class="svg">')
    assert len(html_check.figure_sizes) >= 15 and len(html_check.figure_sizes) <= n_figures
    assert all(w > 50 and h > 30 for w, h in html_check.figure_sizes), html_check.figure_sizes


def test_html_report_is_in_colour_not_blank(html_check):
    assert html_check.distinct_colours > 50


# ------------------------------------------------------------------- PDF, once for the module
@pytest.fixture(scope="module")
def pdf_report(model_dir, tmp_path_factory, cli_run, pdftoppm):
    """(exit code, stderr, the PDF read back with its pages rendered at 30 dpi, its path)."""
    out = tmp_path_factory.mktemp("pdf") / "study.pdf"
    code, _, err = cli_run(main, ["report", model_dir, "-o", out])
    return code, err, (read_pdf(out, pdftoppm=pdftoppm, dpi=30) if code == 0 else None), out


def _pdf_text(pdf_report):
    code, err, pdf, _ = pdf_report
    assert code == 0, err
    return " ".join(pdf.text.split())


@pytest.mark.parametrize("heading", HEADINGS)
def test_pdf_report_has_the_heading(pdf_report, heading):
    assert heading in _pdf_text(pdf_report)


def test_pdf_report_names_the_papers_tables(pdf_report):
    text = _pdf_text(pdf_report)
    assert "Table 1 columns" in text and "golf paper Table 2" in text


def test_pdf_report_embeds_its_fonts(pdf_report):
    _pdf_text(pdf_report)
    fonts = pdf_report[2].fonts
    assert fonts and all(fonts.values()), fonts


def test_pdf_report_renders_every_page_with_ink(pdf_report):
    from skimage.io import imread

    _pdf_text(pdf_report)
    pdf = pdf_report[2]
    assert len(pdf.page_images) == pdf.pages >= 8
    inked = [np.mean(imread(p)[..., :3] < 200) for p in pdf.page_images]
    assert min(inked) > 0.005, inked


def test_html_report_opens_with_the_summary(html_report):
    import re

    html = html_report[3].read_text()
    assert re.search(r'<section id="([^"]+)">', html).group(1) == "summary"
    assert html.index("judged parts pass") < html.index('<nav class="toc"') < html.index(">Attribution</h2>")


def test_pdf_page_one_is_the_summary(pdf_report):
    import subprocess

    _pdf_text(pdf_report)
    page1 = subprocess.run(["pdftotext", "-l", "1", "-layout", str(pdf_report[3]), "-"], capture_output=True,
                           text=True, check=True).stdout
    assert "Summary" in page1 and "judged parts pass" in page1 and "who putted" in page1
    assert "Contents" not in page1 and "puttstat (report)" not in page1


def test_tolerance_flips_a_verdict_and_bad_ones_exit_2(model_dir, tmp_path, capsys):
    import re
    import subprocess

    med = float(load_study(model_dir).fits["mse"].median())
    pages = {}
    for tol in (med * 1.01, med * 0.99):
        out = tmp_path / f"r{tol:.6f}.pdf"
        assert run(["report", str(model_dir), "-o", str(out), "--tolerance", f"fits={tol:.6f}"], capsys)[0] == 0
        pages[tol] = subprocess.run(["pdftotext", "-l", "1", str(out), "-"], capture_output=True, text=True,
                                    check=True).stdout
    failing = {tol: re.findall(r"\(([^)]*) fail\)", " ".join(text.split())) for tol, text in pages.items()}
    failing = {tol: ", ".join(f).split(", ") for tol, f in failing.items()}
    assert "trial fits" not in failing[med * 1.01] and "trial fits" in failing[med * 0.99]
    for bad, words in (("fits", "expected PART=VALUE"), ("speed=1", "unknown part 'speed'"),
                       ("fits=-1", "must be above 0"), ("attribution=2", "at most 1")):
        code, out, err = run(["report", str(model_dir), "-o", str(tmp_path / "bad.pdf"), "--tolerance", bad], capsys)
        assert code == 2 and out == "" and err.count("\n") == 1 and "--tolerance: " in err and words in err, err
    assert not (tmp_path / "bad.pdf").exists()


def test_help_states_the_default_tolerances():
    from puttstat.cli.report import _TOLERANCE_HELP
    from puttstat.report_summary import CRITERIA

    said = [c.text(c.default).replace("≤", "<=").replace("≥", ">=") for c in CRITERIA.values()]
    assert _TOLERANCE_HELP == "; ".join(f"{k}: {t}" for k, t in zip(CRITERIA, said))


@pytest.mark.parametrize("case", ["no-folder", "no-fits", "docx", "no-parent"])
def test_missing_or_unreadable_folders_and_bad_outputs_exit_2(model_dir, tmp_path, capsys, case):
    args, message = {
        "no-folder": ([str(tmp_path / "nope"), "-o", str(tmp_path / "r.html")], "no such model folder"),
        "no-fits": ([str((tmp_path / "empty").mkdir() or tmp_path / "empty"), "-o", str(tmp_path / "r.html")],
                    "missing fits.csv"),
        "docx": ([str(model_dir), "-o", str(tmp_path / "r.docx")], "must end in .html or .pdf"),
        "no-parent": ([str(model_dir), "-o", str(tmp_path / "no-dir" / "r.pdf")], "does not exist"),
    }[case]
    code, out, err = run(["report", *args], capsys)
    assert code == 2 and out == "" and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "r.html").exists()
