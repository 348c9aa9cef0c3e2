"""The content model of a report: one document, rendered two ways (HTML and PDF).

A :class:`Document` has a title, a summary (the section a reader reads first), metadata
(key-value pairs: version, seeds, date, machine; shown in an appendix at the end) and
:class:`Section`\\ s; a section holds blocks: :class:`Paragraph`, :class:`Table` (from
a pandas DataFrame), :class:`Figure` (from a matplotlib figure, kept as SVG),
:class:`Note` (a remark, for example why a part is absent) and nested sections. Figures
and tables are numbered in document order by the renderers; every figure and table has
a caption.

Examples
--------
>>> import pandas as pd
>>> doc = Document("Study", metadata={"seed": 1}, sections=[
...     Section("Data", [Paragraph("Six players."),
...                      Table(pd.DataFrame({"player": ["P1"], "trials": [30]}), "Trials per player.")]),
...     Section("Optimisers", [Note("Not saved with this study.")])])
>>> [s.title for s in doc.all_sections()], doc.count(Table), doc.count(Note)
(['Data', 'Optimisers', 'Appendix: report metadata'], 2, 1)
"""
from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, Sequence, Union

__all__ = ["Document", "Section", "Paragraph", "Table", "Figure", "Note", "Block", "format_cell",
           "format_column", "agree", "slug"]


@dataclass
class Paragraph:
    """Plain text (no markup); line breaks inside are kept as spaces.

    Attributes
    ----------
    text : str
        The paragraph, as plain text.
    """

    text: str


@dataclass
class Note:
    """A remark set apart from the text, such as why a part of the report is absent.

    Attributes
    ----------
    text : str
        The remark, as plain text.
    """

    text: str


@dataclass
class Table:
    """A table from a pandas DataFrame, with a caption saying what it shows and from what.

    Attributes
    ----------
    frame : pandas.DataFrame
        Its columns become the header; the index is not shown (reset it to show it).
    caption : str
    digits : int
        Significant digits of float cells (the largest of a column; the column shares its decimals).
    wrap : bool
        Let long cell text wrap (a summary of sentences) instead of scrolling sideways.
    """

    frame: Any
    caption: str
    digits: int = 4
    wrap: bool = False

    def __post_init__(self) -> None:
        if not str(self.caption).strip():
            raise ValueError("a table needs a caption")

    def header(self) -> list[str]:
        """The column names as text.

        Returns
        -------
        list of str
            The column names as text.
        """
        return [str(c) for c in self.frame.columns]

    def _columns(self) -> list[tuple[list[str], bool]]:
        return [format_column(list(self.frame.iloc[:, j]), self.digits) for j in range(self.frame.shape[1])]

    def rows(self) -> list[list[str]]:
        """The cells as text: each number column to one precision (see :func:`format_column`).

        Returns
        -------
        list of list of str
            One list of formatted cells per row of ``frame``.
        """
        cols = [c for c, _ in self._columns()]
        return [list(r) for r in zip(*cols)] if cols else []

    def alignments(self) -> list[str]:
        """``"right"`` for every column of numbers, ``"left"`` for text columns.

        Returns
        -------
        list of str
        """
        return ["right" if numeric else "left" for _, numeric in self._columns()]


@dataclass
class Figure:
    """A figure as SVG text, with a caption saying what it shows and from what data.

    Build it from matplotlib with :meth:`from_matplotlib`.

    Attributes
    ----------
    svg : str
        The figure as SVG markup (holding an ``<svg>`` element).
    caption : str
        What the figure shows and from what data (required, not blank).
    alt : str
        Text alternative for screen readers (default: the caption).
    """

    svg: str
    caption: str
    alt: str = ""

    def __post_init__(self) -> None:
        if not str(self.caption).strip():
            raise ValueError("a figure needs a caption")
        if "<svg" not in self.svg:
            raise ValueError("a figure's svg must hold an <svg> element")

    @classmethod
    def from_matplotlib(cls, fig, caption: str, *, alt: str = "", close: bool = True,
                        dpi: float | None = None, tight: bool = True) -> "Figure":
        """Keep a matplotlib figure as self-contained SVG (text as paths, no fonts needed).

        Artists drawn with ``rasterized=True`` (dense points, many small panels) become an
        embedded PNG at ``dpi``; axes, ticks and text stay vector.

        Parameters
        ----------
        fig : matplotlib.figure.Figure
        caption : str
        alt : str
            Short text alternative (default: the caption).
        close : bool
            Close the figure afterwards (frees its memory).
        dpi : float, optional
            Resolution of the rasterised artists (default: the figure's).
        tight : bool
            Crop the margins to the drawn artists (one more layout pass); False keeps the
            figure's own margins (a grid laid out with fixed margins, drawn faster).

        Returns
        -------
        Figure
        """
        import matplotlib.pyplot as plt  # heavy; only when a figure is made

        buf = io.StringIO()
        with plt.rc_context({"svg.fonttype": "path", "svg.hashsalt": "reports"}):
            _flatten_rasterized(fig, dpi or fig.dpi)
            fig.savefig(buf, format="svg", bbox_inches="tight" if tight else None, metadata={"Date": None})
        if close:
            plt.close(fig)
        svg = buf.getvalue()
        svg = svg[svg.index("<svg"):]  # drop the XML prolog and doctype: inlined in HTML
        svg = re.sub(r"<metadata>.*?</metadata>\s*", "", svg, flags=re.S)  # RDF, names URLs
        return cls(svg=svg, caption=caption, alt=alt or caption)


def _flatten_rasterized(fig, dpi: float) -> None:
    """Draw every artist marked ``rasterized=True`` into one transparent image laid over the figure
    (one raster pass for all panels, where matplotlib's mixed-mode renderer makes one image per
    artist, each the size of the whole figure); the layout is frozen first, so the image lines up
    with the axes, ticks and text that stay vector."""
    marked = [a for ax in fig.axes for a in ax.get_children() if a.get_rasterized() and a.get_visible()]
    if not marked:
        return
    import numpy as np
    from matplotlib.backends.backend_agg import RendererAgg

    if fig.get_layout_engine() is not None:  # lay out with every label in place, then keep it
        fig.draw_without_rendering()  # the layout pass of a draw, nothing rendered
        fig.set_layout_engine("none")
    old = fig.dpi
    fig.dpi = dpi  # the artists' display transforms follow the figure's dpi
    try:
        w, h = fig.get_size_inches() * dpi
        renderer = RendererAgg(int(round(w)), int(round(h)), dpi)
        for a in sorted(marked, key=lambda a: (fig.axes.index(a.axes), a.get_zorder())):
            a.draw(renderer)
        image = np.asarray(renderer.buffer_rgba()).copy()
    finally:
        fig.dpi = old
    for a in marked:
        a.set_visible(False)
    layer = fig.add_axes((0, 0, 1, 1), zorder=10, label="rasterized layer")
    layer.imshow(image, extent=(0, 1, 0, 1), aspect="auto", interpolation="none")  # "none": kept as drawn
    layer.set_axis_off()
    layer.patch.set_alpha(0)


@dataclass
class Section:
    """A titled section of blocks (paragraphs, tables, figures, notes, subsections).

    Attributes
    ----------
    title : str
        The heading.
    blocks : list of Paragraph, Table, Figure, Note or Section
        The contents in order; a Section among them is a subsection.
    """

    title: str
    blocks: list["Block"] = field(default_factory=list)

    def add(self, *blocks: "Block") -> "Section":
        """Append blocks; returns the section.

        Parameters
        ----------
        *blocks : Paragraph, Table, Figure, Note or Section
            Appended in order.

        Returns
        -------
        Section
            This section (so calls chain).
        """
        self.blocks.extend(blocks)
        return self


Block = Union[Paragraph, Note, Table, Figure, Section]


@dataclass
class Document:
    """A report: title, metadata and sections.

    Attributes
    ----------
    title : str
    sections : list of Section
    metadata : mapping of str to value
        Package version, seeds, date, machine, inputs: shown at the end, in an appendix
        (:meth:`metadata_section`), never before the results.
    subtitle : str
    summary : Section, optional
        The answer the reader came for, shown first: page 1 of the PDF and the top of the
        HTML page, before the table of contents.
    """

    title: str
    sections: list[Section] = field(default_factory=list)
    metadata: Mapping[str, Any] = field(default_factory=dict)
    subtitle: str = ""
    summary: Section | None = None

    def metadata_section(self) -> Section | None:
        """The metadata as a last section, "Appendix: report metadata" (None without metadata).

        Returns
        -------
        Section or None
        """
        if not self.metadata:
            return None
        import pandas as pd  # only for a document with metadata

        frame = pd.DataFrame({"field": [str(k) for k in self.metadata],
                              "value": [format_cell(v) for v in self.metadata.values()]})
        return Section("Appendix: report metadata", [Table(frame, "How and from what this report was made.")])

    def all_sections(self) -> list[Section]:
        """The summary, the sections and the metadata appendix, in the order they are shown.

        Returns
        -------
        list of Section
        """
        meta = self.metadata_section()
        return [s for s in (self.summary, *self.sections, meta) if s is not None]

    def walk(self) -> Iterator[tuple[int, Block]]:
        """Every block in document order with its section depth (sections are depth 1).

        Yields
        ------
        depth : int
            Section depth of the block (a top-level section is 1, its blocks 2, ...).
        block : Paragraph, Table, Figure, Note or Section
        """
        def visit(blocks: Sequence[Block], depth: int):
            for b in blocks:
                yield depth, b
                if isinstance(b, Section):
                    yield from visit(b.blocks, depth + 1)
        yield from visit(self.all_sections(), 1)

    def count(self, kind: type) -> int:
        """How many blocks of ``kind`` the document holds.

        Parameters
        ----------
        kind : type
            A block class (``Table``, ``Figure``, ``Section``, ...).

        Returns
        -------
        int
            Number of such blocks at any depth.
        """
        return sum(isinstance(b, kind) for _, b in self.walk())

    def headings(self) -> list[tuple[int, str]]:
        """``(depth, title)`` of every section, in order (the table of contents).

        Returns
        -------
        list of (int, str)
            ``(depth, title)`` per section, in document order.
        """
        return [(d, b.title) for d, b in self.walk() if isinstance(b, Section)]


def format_cell(value: Any, digits: int = 4) -> str:
    """A table cell as text: floats to ``digits`` significant digits, missing as an en dash.

    Parameters
    ----------
    value : any
    digits : int

    Returns
    -------
    str

    Examples
    --------
    >>> [format_cell(v) for v in (0.123456, 12345.678, float("nan"), None, 3, True, "P1")]
    ['0.1235', '1.235e+04', '–', '–', '3', 'True', 'P1']
    """
    if value is None:
        return "–"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float) or type(value).__name__.startswith("float"):
        v = float(value)
        if math.isnan(v):
            return "–"
        if math.isinf(v):
            return "∞" if v > 0 else "−∞"
        return f"{v:.{digits}g}"
    return str(value)


def _number(value: Any) -> float | None:
    """``value`` as a float when it is a number (not a bool), NaN when missing, else None."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or type(value).__name__.startswith("bool"):
        return None
    if isinstance(value, (int, float)) or type(value).__name__.startswith(("float", "int", "uint")):
        return float(value)
    return None


def _decimals(finite: list[float], digits: int) -> int | None:
    """Decimals shared by a column: ``digits`` significant digits of its largest value and at
    least two of its smallest non-zero one; None when that needs scientific notation."""
    nonzero = [abs(v) for v in finite if v != 0]
    if not nonzero:
        return 0
    big, small = max(nonzero), min(nonzero)
    if big >= 1e7 or big < 1e-3:
        return None
    d = max(digits - 1 - math.floor(math.log10(big)), 1 - math.floor(math.log10(small)), 0)
    return d if d <= 6 else None


def format_column(values: Sequence[Any], digits: int = 4) -> tuple[list[str], bool]:
    """A table column as text, and whether it is a column of numbers.

    Numbers share one precision: integers (and floats that are all whole) without decimals,
    other floats with the same number of decimals (``digits`` significant digits of the
    largest, at least two of the smallest), or all in scientific notation when their sizes
    are too far apart; missing values are an en dash. Any text makes it a text column, each
    cell as :func:`format_cell` writes it.

    Parameters
    ----------
    values : sequence
    digits : int

    Returns
    -------
    (list of str, bool)

    Examples
    --------
    >>> format_column([0.5, 12.25, float("nan")])
    (['0.50', '12.25', '–'], True)
    >>> format_column([3.0, 41.0]), format_column(["P1", 2])
    ((['3', '41'], True), (['P1', '2'], False))
    >>> format_column([1e-9, 2.5])[0]
    ['1.000e-09', '2.500e+00']
    """
    numbers = [_number(v) for v in values]
    if not values or any(n is None for n in numbers):
        return [format_cell(v, digits) for v in values], False
    finite = [n for n in numbers if math.isfinite(n)]
    whole = all(n == int(n) and abs(n) < 1e15 for n in finite)
    d = 0 if whole else _decimals(finite, digits)

    def one(n: float) -> str:
        if math.isnan(n):
            return "–"
        if math.isinf(n):
            return "∞" if n > 0 else "−∞"
        return f"{n:.{digits - 1}e}" if d is None else f"{n:.{d}f}"
    return [one(n) for n in numbers], True


def agree(values: Sequence[float], digits: int = 4) -> bool:
    """Whether all finite ``values`` are the same to ``digits`` significant digits (a spread
    no table or axis could show).

    Parameters
    ----------
    values : sequence of float
    digits : int

    Returns
    -------
    bool
        True for one value or none.

    Examples
    --------
    >>> agree([1.8458882, 1.8458882 + 1e-8]), agree([1.0, 1.01])
    (True, False)
    """
    v = [float(x) for x in values if math.isfinite(float(x))]
    return len({f"{x:.{digits - 1}e}" for x in v}) <= 1


def slug(text: str, taken: set[str]) -> str:
    """An HTML id from a heading, unique among ``taken`` (which it extends).

    Parameters
    ----------
    text : str
        A heading.
    taken : set of str
        Ids already used in the document; the new id is added to it.

    Returns
    -------
    str
        Lower-case letters, digits and dashes, with ``-2``, ``-3``, ... when already taken.

    Examples
    --------
    >>> taken = set()
    >>> slug("Optimiser comparison", taken), slug("Optimiser comparison", taken)
    ('optimiser-comparison', 'optimiser-comparison-2')
    """
    base = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
    candidate, k = base, 1
    while candidate in taken:
        k += 1
        candidate = f"{base}-{k}"
    taken.add(candidate)
    return candidate
