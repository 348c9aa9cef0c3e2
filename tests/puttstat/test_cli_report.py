"""``puttstat report``: both formats from a real saved study, checked in headless Chromium
(no console errors, no requests, every figure drawn, not blank) and read back from the PDF
(every heading, fonts embedded, pages rendered); bad folders and outputs exit 2."""
import numpy as np
import pytest
from _reportstudy import HEADINGS, saved_study

from puttstat.cli import main
from reports.checks import open_in_chromium, read_pdf


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    return saved_study(tmp_path_factory.mktemp("ptreport-cli"))


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_html_report_opens_in_chromium_cleanly(model_dir, tmp_path, chromium, capsys):
    out = tmp_path / "study.html"
    code, stdout, err = run(["report", str(model_dir), "-o", str(out)], capsys)
    assert code == 0, err
    assert "report written to" in stdout and out.is_file()
    html = out.read_text()
    for h in HEADINGS:
        assert h in html, h
    check = open_in_chromium(out, chromium, width=390, screenshot=tmp_path / "page.png")
    assert check.console_errors == [] and check.requests == [] and check.failed_requests == []
    n_figures = html.count('<div class="svg">')
    assert len(check.figure_sizes) >= 15 and len(check.figure_sizes) <= n_figures
    assert all(w > 50 and h > 30 for w, h in check.figure_sizes), check.figure_sizes
    assert check.distinct_colours > 50  # plots in colour, not a blank page


def test_pdf_report_has_every_heading_embedded_fonts_and_renders(model_dir, tmp_path, pdftoppm, capsys):
    from skimage.io import imread

    out = tmp_path / "study.pdf"
    code, _, err = run(["report", str(model_dir), "-o", str(out)], capsys)
    assert code == 0, err
    pdf = read_pdf(out, pdftoppm=pdftoppm, dpi=30)
    text = " ".join(pdf.text.split())
    for h in HEADINGS:
        assert h in text, h
    assert "Table 1 columns" in text and "golf paper Table 2" in text
    assert pdf.fonts and all(pdf.fonts.values()), pdf.fonts
    assert len(pdf.page_images) == pdf.pages >= 8
    inked = [np.mean(imread(p)[..., :3] < 200) for p in pdf.page_images]
    assert min(inked) > 0.005, inked


def test_missing_or_unreadable_folders_and_bad_outputs_exit_2(model_dir, tmp_path, capsys):
    cases = [([str(tmp_path / "nope"), "-o", str(tmp_path / "r.html")], "no such model folder"),
             ([str(tmp_path), "-o", str(tmp_path / "r.html")], "missing fits.csv"),
             ([str(model_dir), "-o", str(tmp_path / "r.docx")], "must end in .html or .pdf"),
             ([str(model_dir), "-o", str(tmp_path / "no-dir" / "r.pdf")], "does not exist")]
    for args, message in cases:
        code, out, err = run(["report", *args], capsys)
        assert code == 2 and out == "" and message in err and err.count("\n") == 1, (args, err)
    assert not (tmp_path / "r.html").exists()
