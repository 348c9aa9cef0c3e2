"""Render a :class:`~reports.document.Document` as a PDF through Typst.

The document becomes Typst markup (every piece of text passed as an escaped string
literal, so no character of the input is read as markup), figures are written beside it
as SVG files, and the ``typst`` wheel (which bundles its compiler and fonts, embedded in
the PDF as subsets) compiles it: multi-page A4 with page numbers, the same table of
contents, numbered figures and tables with their captions, selectable and searchable text.

Examples
--------
>>> from reports.document import Document, Section, Paragraph
>>> markup = to_typst(Document('Say "hi" #1', sections=[Section("Data", [Paragraph("a*b_c $x$")])]))
>>> '#"Say \\\\"hi\\\\" #1"' in markup, '#"a*b_c $x$"' in markup
(True, True)
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ._files import write_bytes_atomic
from .document import Document, Figure, Note, Paragraph, Section, Table

__all__ = ["to_typst", "render_pdf", "write_pdf", "typst_string"]

_PREAMBLE = """#set document(title: {title})
#set page(paper: "a4", margin: (x: 2cm, y: 2.2cm), numbering: "1 / 1", number-align: center)
#set text(size: 10pt, lang: "en")
#set par(justify: false)
#set heading(numbering: "1.1")
#show heading.where(level: 1): set block(above: 1.6em, below: 0.8em)
#show figure.where(kind: table): set block(breakable: true)
#show figure.where(kind: table): set figure.caption(position: top)
#show figure.caption.where(position: top): it => block(sticky: true, it)
#show figure.caption: set text(size: 9pt)
#set table(stroke: (x, y) => if y == 0 {{ (bottom: 0.8pt) }} else {{ (bottom: 0.3pt + luma(200)) }})
#set table.cell(inset: (x: 4pt, y: 3pt))
"""


def typst_string(text) -> str:
    """``text`` as a Typst string literal, inserted as plain text (``#"..."``).

    Parameters
    ----------
    text : any
        Converted with ``str``; line breaks become spaces.

    Returns
    -------
    str

    Examples
    --------
    >>> typst_string('a "b" \\\\ #c')
    '#"a \\\\"b\\\\" \\\\\\\\ #c"'
    """
    s = " ".join(str(text).splitlines())
    return '#"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _literal(text) -> str:
    return typst_string(text)[1:]  # the string literal without the leading '#' (code mode)


def _table(t: Table) -> str:
    header = t.header()
    align = ", ".join(t.alignments()) if header else "left"  # text left, numbers right
    head = ", ".join(f"[*{typst_string(h)}*]" for h in header)
    cells = ", ".join(f"[{typst_string(c)}]" for row in t.rows() for c in row)
    columns = str(len(header))
    size = ""
    if t.wrap and len(header) > 2:  # sentences: the first and last columns as wide as they need, the rest share
        columns = "(" + ", ".join(["auto", *["1fr"] * (len(header) - 2), "auto"]) + ")"
        size = "#set text(size: 8.5pt)\n"
    return (f"#figure(kind: table, caption: [{typst_string(t.caption)}])[{size}"
            f"#table(columns: {columns}, align: ({align},), table.header({head}),\n  {cells})]\n")


def _blocks(blocks, depth: int, figures: list[Figure]) -> list[str]:
    out = []
    for b in blocks:
        if isinstance(b, Section):
            out.append(f"#heading(level: {min(depth, 6)})[{typst_string(b.title)}]\n")
            out.extend(_blocks(b.blocks, depth + 1, figures))
        elif isinstance(b, Paragraph):
            out.append(f"{typst_string(b.text)}\n")
        elif isinstance(b, Note):
            out.append(f"#block(fill: rgb(\"#fff7e0\"), stroke: (left: 3pt + rgb(\"#E69F00\")), inset: 7pt, "
                       f"width: 100%)[{typst_string(b.text)}]\n")
        elif isinstance(b, Table):
            out.append(_table(b))
        elif isinstance(b, Figure):
            figures.append(b)
            out.append(f"#figure(image(\"fig-{len(figures)}.svg\", width: 100%), "
                       f"caption: [{typst_string(b.caption)}])\n")
        else:
            raise TypeError(f"unknown report block {type(b).__name__}")
    return out


def _title_block(doc: Document, figures: list[Figure]) -> str:
    """Title, subtitle and the summary on page 1; the contents from page 2 (page 1 only without a summary)."""
    parts = [f"#align(center)[#text(size: 17pt, weight: \"bold\")[{typst_string(doc.title)}]]\n"]
    if doc.subtitle:
        parts.append(f"#align(center)[#text(fill: luma(90))[{typst_string(doc.subtitle)}]]\n")
    if doc.summary is not None:
        parts.append(f"#heading(level: 1, numbering: none)[{typst_string(doc.summary.title)}]\n")
        parts.extend(_blocks(doc.summary.blocks, 2, figures))
        parts.append("#pagebreak(weak: true)\n")
    parts.append("#outline(title: [Contents], depth: 3, indent: auto)\n")
    return "\n".join(parts)


def to_typst(doc: Document, figures: list[Figure] | None = None) -> str:
    """The document as Typst markup; figures are appended to ``figures`` (``fig-N.svg``).

    Parameters
    ----------
    doc : Document
    figures : list, optional
        Receives the figures in order, to be written as ``fig-1.svg``, ``fig-2.svg``, ...

    Returns
    -------
    str
    """
    figures = [] if figures is None else figures
    title = _title_block(doc, figures)
    body = _blocks([*doc.sections, *([doc.metadata_section()] if doc.metadata else [])], 1, figures)
    return "\n".join([_PREAMBLE.format(title=_literal(doc.title)), title, *body])


def render_pdf(doc: Document) -> bytes:
    """Compile the document to PDF bytes with the ``typst`` wheel.

    Parameters
    ----------
    doc : Document

    Returns
    -------
    bytes

    Raises
    ------
    RuntimeError
        When Typst refuses the markup (a bug of this renderer, never of the text).
    """
    import typst  # the bundled compiler; imported when a PDF is made

    figures: list[Figure] = []
    markup = to_typst(doc, figures)
    with tempfile.TemporaryDirectory(prefix="reports-typst-") as tmp:
        root = Path(tmp)
        (root / "main.typ").write_text(markup, encoding="utf-8")
        for k, fig in enumerate(figures, start=1):
            (root / f"fig-{k}.svg").write_text(fig.svg, encoding="utf-8")
        try:
            return typst.compile(str(root / "main.typ"), root=str(root))
        except typst.TypstError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise RuntimeError(f"typst could not compile the report: {first}") from exc


def write_pdf(doc: Document, path: str | os.PathLike) -> Path:
    """Render ``doc`` as PDF and write it to ``path`` atomically.

    Parameters
    ----------
    doc : Document
    path : path

    Returns
    -------
    Path
    """
    return write_bytes_atomic(path, render_pdf(doc))
