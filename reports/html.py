"""Render a :class:`~reports.document.Document` as one self-contained HTML file.

Jinja2 templates (``reports/templates``) with autoescaping; figures inlined as SVG, the
stylesheet inlined, no script, no font and no request to anywhere. Readable on a phone
(fluid width, tables scroll sideways) and printable (print stylesheet, no breaks inside
figures or tables), with a table of contents linking to every section.

Examples
--------
>>> from reports.document import Document, Section, Paragraph
>>> html = render_html(Document("A <study>", sections=[Section("Data", [Paragraph("x < 1")])]))
>>> "<title>A &lt;study&gt;</title>" in html, "x &lt; 1" in html, "<script" in html
(True, True, False)
"""
from __future__ import annotations

import os
from pathlib import Path

from ._files import write_bytes_atomic
from .document import Document, Figure, Note, Paragraph, Section, Table, slug

__all__ = ["render_html", "write_html"]


def _environment():
    import jinja2  # imported when a report is rendered

    return jinja2.Environment(loader=jinja2.PackageLoader("reports", "templates"),
                              autoescape=True, trim_blocks=True, lstrip_blocks=True,
                              undefined=jinja2.StrictUndefined)


class _Numbering:
    def __init__(self) -> None:
        self.figures = 0
        self.tables = 0
        self.ids: set[str] = set()


def _esc(text) -> str:
    from markupsafe import escape

    return str(escape(str(text)))


def _table_html(t: Table, n: int) -> str:
    # text columns left-aligned, numbers right-aligned (class "t" marks a text column)
    cls = ["" if a == "right" else " class=\"t\"" for a in t.alignments()]
    head = "".join(f"<th scope=\"col\"{k}>{_esc(h)}</th>" for h, k in zip(t.header(), cls))
    body = "".join("<tr>" + "".join(f"<td{k}>{_esc(c)}</td>" for c, k in zip(row, cls)) + "</tr>"
                   for row in t.rows())
    wrap = " wrap" if t.wrap else ""
    # the caption sits above the scrolling box, so a wide table never clips it on a phone
    return (f"<figure class=\"table\" role=\"group\"><figcaption><span class=\"num\">Table {n}.</span> "
            f"{_esc(t.caption)}</figcaption><div class=\"table-wrap{wrap}\"><table><thead><tr>{head}</tr>"
            f"</thead><tbody>{body}</tbody></table></div></figure>")


def _figure_html(f: Figure, n: int) -> str:
    return (f"<figure role=\"group\" aria-label=\"{_esc(f.alt or f.caption)}\"><div class=\"svg\">{f.svg}</div>"
            f"<figcaption><span class=\"num\">Figure {n}.</span> {_esc(f.caption)}</figcaption></figure>")


def _blocks_html(blocks, depth: int, num: _Numbering, toc: list) -> str:
    parts = []
    for b in blocks:
        if isinstance(b, Section):
            anchor = slug(b.title, num.ids)
            toc.append((depth, b.title, anchor))
            level = min(depth + 1, 6)
            parts.append(f"<section id=\"{anchor}\"><h{level}>{_esc(b.title)}</h{level}>"
                         f"{_blocks_html(b.blocks, depth + 1, num, toc)}</section>")
        elif isinstance(b, Paragraph):
            parts.append(f"<p>{_esc(b.text)}</p>")
        elif isinstance(b, Note):
            parts.append(f"<p class=\"note\" role=\"note\">{_esc(b.text)}</p>")
        elif isinstance(b, Table):
            num.tables += 1
            parts.append(_table_html(b, num.tables))
        elif isinstance(b, Figure):
            num.figures += 1
            parts.append(_figure_html(b, num.figures))
        else:
            raise TypeError(f"unknown report block {type(b).__name__}")
    return "\n".join(parts)


def _toc_html(toc: list) -> str:
    out, depth = [], 0
    for d, title, anchor in toc:
        while depth < d:
            out.append("<ol>")
            depth += 1
        while depth > d:
            out.append("</ol>")
            depth -= 1
        out.append(f"<li><a href=\"#{anchor}\">{_esc(title)}</a></li>")
    out.extend("</ol>" for _ in range(depth))
    return "".join(out)


def render_html(doc: Document) -> str:
    """The document as one HTML page (a string).

    Parameters
    ----------
    doc : Document

    Returns
    -------
    str
    """
    from markupsafe import Markup

    toc: list = []
    num = _Numbering()
    # the summary comes first, above the contents; the metadata last, as an appendix
    lead = _blocks_html([doc.summary], 1, num, toc) if doc.summary is not None else ""
    rest = [*doc.sections, *([doc.metadata_section()] if doc.metadata else [])]
    body = _blocks_html(rest, 1, num, toc)
    from . import __version__

    template = _environment().get_template("document.html.j2")
    return template.render(doc=doc, lead=Markup(lead), toc=Markup(_toc_html(toc)), body=Markup(body),
                           version=__version__)


def write_html(doc: Document, path: str | os.PathLike) -> Path:
    """Render ``doc`` and write it to ``path`` atomically.

    Parameters
    ----------
    doc : Document
    path : path

    Returns
    -------
    Path
    """
    return write_bytes_atomic(path, render_html(doc).encode("utf-8"))
