"""The document model (reports.document) and the house style."""
import pandas as pd
import pytest
from _reports_sample import sample_document

from reports.document import Document, Figure, Note, Paragraph, Section, Table, agree, format_cell, format_column, slug


def test_walk_counts_and_headings():
    doc = sample_document(n_figures=3)
    assert doc.count(Figure) == 3 and doc.count(Table) == 2 and doc.count(Note) == 1  # + the metadata's
    assert doc.headings() == [(1, "Data summary"), (1, "Details"), (2, "Nested part"),
                              (1, "Appendix: report metadata")]


def test_summary_first_metadata_last():
    doc = sample_document(n_figures=0)
    doc.summary = Section("Summary", [Paragraph("All good.")])
    titles = [s.title for s in doc.all_sections()]
    assert titles[0] == "Summary" and titles[-1] == "Appendix: report metadata"
    assert Document("T").metadata_section() is None and Document("T").all_sections() == []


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


def test_number_columns_share_one_precision_and_align_right():
    t = Table(pd.DataFrame({"name": ["a", "b", "c"], "mse": [0.5, 12.25, float("nan")], "n": [3, 40, 7],
                            "mixed": ["x", 1.0, None], "ok": [True, False, True]}), "A table.")
    assert [r[1] for r in t.rows()] == ["0.50", "12.25", "–"]  # one number of decimals in a column
    assert [r[2] for r in t.rows()] == ["3", "40", "7"]
    assert t.alignments() == ["left", "right", "right", "left", "left"]
    assert t.rows()[0][1] == "0.50"


@pytest.mark.parametrize("values, text", [([1e-9, 2.5], ["1.000e-09", "2.500e+00"]), ([2.0, 3.0], ["2", "3"]),
                                          ([0.001234, 0.5], ["0.0012", "0.5000"]), ([123456.7], ["123457"])])
def test_format_column(values, text):
    assert format_column(values)[0] == text


def test_agree_within_the_shown_precision():
    assert agree([1.8458882, 1.8458882 + 1e-8, 1.8458882]) and agree([3.0]) and agree([])
    assert not agree([1.0, 1.001]) and agree([1.0, 1.00001], digits=4) and not agree([1.0, 1.00001], digits=7)


def test_rasterized_artists_become_one_image_and_text_stays_vector():
    import numpy as np

    from reports.style import figure, style

    with style():
        fig, axes = figure(2, 2)
        for ax in axes.flat:
            ax.plot(np.arange(2000), np.sin(np.arange(2000)), ".", rasterized=True)
            ax.set_title("a panel")
    svg = Figure.from_matplotlib(fig, "Dense panels.", dpi=120).svg
    assert svg.count("<image") == 1 and svg.count("<use") > 10  # the four panels' points: one image; glyphs
    with style():
        fig, ax = figure()
        ax.plot(np.arange(2000), np.sin(np.arange(2000)), ".")
    assert "<image" not in Figure.from_matplotlib(fig, "Vector points.").svg
