"""HTML rendering (reports.html), checked in headless Chromium."""
import re

import pytest
from _reports_sample import HOSTILE, sample_document

from reports import Paragraph, Section, write_report
from reports.checks import open_in_chromium
from reports.html import render_html


@pytest.fixture(scope="module")
def page(tmp_path_factory, chromium):
    path = tmp_path_factory.mktemp("html") / "report.html"
    write_report(sample_document(n_figures=2), path)
    return path, open_in_chromium(path, chromium)


def test_page_opens_without_console_errors_or_requests(page):
    _, check = page
    assert check.console_errors == [] and check.failed_requests == [] and check.requests == []


def test_every_figure_has_a_nonzero_size_on_a_phone(page):
    _, check = page
    assert len(check.figure_sizes) == 2
    assert all(w > 100 and h > 50 for w, h in check.figure_sizes)
    assert all(w <= 390 for w, _ in check.figure_sizes)  # fits the phone's width


def test_screenshot_is_not_blank(page):
    _, check = page
    assert check.screenshot.stat().st_size > 10_000 and check.distinct_colours > 20


def test_self_contained_no_script_no_external_reference(page):
    html = page[0].read_text()
    assert "<script" not in html and "<link" not in html and "@import" not in html
    assert not re.search(r"(src|href)=\"(https?:)?//", html)
    assert not re.search(r"url\((?!#)", html)  # only references inside the page (clip paths)
    assert not re.search(r"https?://(?!www\.w3\.org/)", html)  # XML namespaces only


def test_text_is_escaped_and_toc_links_every_section():
    html = render_html(sample_document(n_figures=1))
    assert "<b>bold</b>" not in html and "&lt;b&gt;bold&lt;/b&gt;" in html
    assert "漢" in html and "Figure 1." in html and "Table 1." in html
    anchors = re.findall(r'<a href="#([^"]+)">', html)
    assert anchors == ["data-summary", "details", "nested-part", "appendix-report-metadata"]
    assert all(f'id="{a}"' in html for a in anchors)


def test_bad_extension_is_refused(tmp_path):
    with pytest.raises(ValueError, match=".html or .pdf"):
        write_report(sample_document(n_figures=0), tmp_path / "r.docx")
    assert list(tmp_path.iterdir()) == []
    assert HOSTILE


def test_summary_comes_before_the_contents_and_metadata_last():
    doc = sample_document(n_figures=0)
    doc.summary = Section("Summary", [Paragraph("The answer.")])
    html = render_html(doc)
    first = re.search(r"<section id=\"([^\"]+)\">", html).group(1)
    assert first == "summary" and html.index("The answer.") < html.index('<nav class="toc"')
    assert html.index("Appendix: report metadata") > html.index("Nested part")
    assert "<dl class=\"meta\">" not in html


def test_text_columns_left_numbers_right():
    html = render_html(sample_document(n_figures=0))
    # the sample table: name (text), value (numbers), missing (all missing: numbers)
    assert '<th scope="col" class="t">name</th><th scope="col">value</th>' in html
    assert '<td class="t">row 1</td><td>0.333</td>' in html
