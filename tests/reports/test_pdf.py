"""PDF rendering (reports.pdf): parsed back with pypdf, rendered with pdftoppm."""
import subprocess
import time

import numpy as np
import pandas as pd
import pytest
from _reports_sample import sample_document
from skimage.io import imread

from reports import Document, Paragraph, Section, Table, write_report
from reports.checks import read_pdf
from reports.pdf import to_typst


@pytest.fixture(scope="module")
def pdf(tmp_path_factory, pdftoppm):
    path = tmp_path_factory.mktemp("pdf") / "report.pdf"
    write_report(sample_document(n_figures=2), path)
    return path, read_pdf(path, pdftoppm=pdftoppm)


def test_every_heading_and_caption_is_in_the_text(pdf):
    _, check = pdf
    text = " ".join(check.text.split())
    for words in ("Contents", "Data summary", "Details", "Nested part", "Table 1", "Figure 2",
                  "A table of thirds", "Absent: nothing was saved"):
        assert words in text, words


def test_hostile_text_comes_out_literally(pdf):
    text = " ".join(pdf[1].text.split())
    for piece in ('"x"', "#1", "$x$", "<b>bold</b>", "[a]", "é"):
        assert piece in text, piece


def test_fonts_are_embedded(pdf):
    fonts = pdf[1].fonts
    assert fonts and all(fonts.values()), fonts


def test_pages_render_to_images_that_are_not_blank(pdf):
    pages = pdf[1].page_images
    assert len(pages) == pdf[1].pages >= 1
    first = imread(pages[0])
    assert first.ndim == 3 and len(np.unique(first.reshape(-1, first.shape[-1]), axis=0)) > 5


def test_page_numbers_on_a_multi_page_document(tmp_path, pdftoppm):
    big = Table(pd.DataFrame({"trial": range(300), "mse": np.linspace(0.4, 0.6, 300)}), "All 300 trials.")
    path = write_report(Document("Long", sections=[Section("Appendix", [big])]), tmp_path / "long.pdf")
    check = read_pdf(path)
    assert check.pages >= 3
    assert f"1 / {check.pages}" in check.text and f"{check.pages} / {check.pages}" in check.text


def test_one_page_compiles_quickly(tmp_path):
    """A one-page PDF takes well under 5 s of this process's CPU (every thread of the
    compiler counted; about 0.1 s here): CPU time, not wall time, so a loaded machine
    does not make it fail."""
    doc = Document("One page", sections=[Section("Only", [])])
    write_report(doc, tmp_path / "warm.pdf")
    start = time.process_time()
    write_report(doc, tmp_path / "one.pdf")
    assert time.process_time() - start < 5.0


def test_markup_passes_text_as_string_literals():
    markup = to_typst(Document('a "b" #c', sections=[Section("S \\ x", [])]))
    assert '#"a \\"b\\" #c"' in markup or '"a \\"b\\" #c"' in markup
    assert '#heading(level: 1)[#"S \\\\ x"]' in markup


def test_page_one_is_the_summary_and_metadata_is_at_the_end(tmp_path):
    doc = sample_document(n_figures=1)
    doc.summary = Section("Summary", [Paragraph("Verdict: 3 of 3 pass.")])
    path = write_report(doc, tmp_path / "s.pdf")
    out = subprocess.run(["pdftotext", "-layout", str(path), "-"], capture_output=True, text=True, check=True).stdout
    pages = out.split("\f")
    assert "Summary" in pages[0] and "Verdict: 3 of 3 pass." in pages[0] and "Contents" not in pages[0]
    assert "0.1.0" not in pages[0] and "Appendix: report metadata" in pages[-2 if not pages[-1].strip() else -1]


def test_table_alignment_follows_the_column():
    markup = to_typst(sample_document(n_figures=0))
    assert "align: (left, right, right,)" in markup


def test_a_table_caption_stays_on_the_page_of_its_table(tmp_path):
    # paragraphs push the table down the page line by line: one of these counts left the caption
    # alone at the foot of a page, its table on the next (seen on page 21 of the 180-trial putting.pdf)
    frame = pd.DataFrame({"field": ["firstrow"] + [f"r{i}" for i in range(30)], "v": range(31)})
    for k in range(28, 37):
        doc = Document("T", sections=[Section("S", [Paragraph(f"line {i}.") for i in range(k)]
                                              + [Table(frame, "The caption of the table.")])])
        path = write_report(doc, tmp_path / f"t{k}.pdf")
        out = subprocess.run(["pdftotext", str(path), "-"], capture_output=True, text=True, check=True).stdout
        page = next(pg for pg in out.split("\f") if "caption of the table" in pg)
        assert "firstrow" in page, k
