"""The document model (reports.document) and the house style."""
import pandas as pd
import pytest
from _reports_sample import sample_document

from reports.document import Document, Figure, Note, Paragraph, Section, Table, format_cell, slug


def test_walk_counts_and_headings():
    doc = sample_document(n_figures=3)
    assert doc.count(Figure) == 3 and doc.count(Table) == 1 and doc.count(Note) == 1
    assert doc.headings() == [(1, "Data summary"), (1, "Details"), (2, "Nested part")]


def test_captions_are_required():
    with pytest.raises(ValueError, match="caption"):
        Table(pd.DataFrame({"a": [1]}), " ")
    with pytest.raises(ValueError, match="caption"):
        Figure("<svg></svg>", "")
    with pytest.raises(ValueError, match="<svg>"):
        Figure("not svg", "A caption.")


def test_figures_are_self_contained_svg_without_fonts_or_links():
    fig = sample_document(n_figures=1).sections[0].blocks[-1]
    assert fig.svg.startswith("<svg") and "<text" not in fig.svg  # glyphs as paths
    assert "http://" not in fig.svg.replace("http://www.w3.org", "") and "@font-face" not in fig.svg


def test_same_figure_gives_the_same_svg():
    a = sample_document(n_figures=1).sections[0].blocks[-1].svg
    b = sample_document(n_figures=1).sections[0].blocks[-1].svg
    assert a == b


def test_cells_and_slugs():
    assert format_cell(float("inf")) == "∞" and format_cell(1 / 3, 2) == "0.33"
    taken = set()
    assert [slug(t, taken) for t in ("A b", "A b", "!!")] == ["a-b", "a-b-2", "section"]


def test_section_add_chains():
    s = Section("S").add(Paragraph("a"), Note("b"))
    assert [type(b).__name__ for b in s.blocks] == ["Paragraph", "Note"]
    assert Document("T", [s]).count(Paragraph) == 1
