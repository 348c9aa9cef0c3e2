"""The content model of a report: one document, rendered two ways (HTML and PDF).

A :class:`Document` has a title, metadata (key-value pairs: version, seeds, date, machine)
and :class:`Section`\\ s; a section holds blocks: :class:`Paragraph`, :class:`Table` (from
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
>>> [s.title for s in doc.sections], doc.count(Table), doc.count(Note)
(['Data', 'Optimisers'], 1, 1)
"""
from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, Sequence, Union

__all__ = ["Document", "Section", "Paragraph", "Table", "Figure", "Note", "Block", "format_cell",
           "slug"]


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
        Significant digits of float cells.
    """

    frame: Any
    caption: str
    digits: int = 4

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

    def rows(self) -> list[list[str]]:
        """The cells as text (see :func:`format_cell`).

        Returns
        -------
        list of list of str
            One list of formatted cells per row of ``frame``.
        """
        return [[format_cell(v, self.digits) for v in row] for row in self.frame.itertuples(index=False)]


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
    def from_matplotlib(cls, fig, caption: str, *, alt: str = "", close: bool = True) -> "Figure":
        """Keep a matplotlib figure as self-contained SVG (text as paths, no fonts needed).

        Parameters
        ----------
        fig : matplotlib.figure.Figure
        caption : str
        alt : str
            Short text alternative (default: the caption).
        close : bool
            Close the figure afterwards (frees its memory).

        Returns
        -------
        Figure
        """
        import matplotlib.pyplot as plt  # heavy; only when a figure is made

        buf = io.StringIO()
        with plt.rc_context({"svg.fonttype": "path", "svg.hashsalt": "reports"}):
            fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
        if close:
            plt.close(fig)
        svg = buf.getvalue()
        svg = svg[svg.index("<svg"):]  # drop the XML prolog and doctype: inlined in HTML
        svg = re.sub(r"<metadata>.*?</metadata>\s*", "", svg, flags=re.S)  # RDF, names URLs
        return cls(svg=svg, caption=caption, alt=alt or caption)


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
        Shown under the title (package version, seeds, date, machine, inputs).
    subtitle : str
    """

    title: str
    sections: list[Section] = field(default_factory=list)
    metadata: Mapping[str, Any] = field(default_factory=dict)
    subtitle: str = ""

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
        yield from visit(self.sections, 1)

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
