"""reports: documents (sections, text, tables, matplotlib figures) rendered to
self-contained HTML or PDF. Knows nothing about golf or microscopes and imports nothing of ours.

:mod:`~reports.document` (the content model: :class:`Document`, :class:`Section`,
:class:`Paragraph`, :class:`Table`, :class:`Figure`, :class:`Note`), :mod:`~reports.html`
(Jinja2, one self-contained file), :mod:`~reports.pdf` (Typst through the ``typst`` wheel),
:mod:`~reports.style` (the one matplotlib style), :mod:`~reports.summary` (the summary a report
opens with: results, comparisons, verdicts against tolerances), :mod:`~reports.checks` (Chromium and PDF
checks for the test suites); :func:`write_report` picks HTML or PDF by the extension.
Design notes: ``docs/reports.md``.

Examples
--------
>>> import os, tempfile
>>> doc = Document("Demo", sections=[Section("Data", [Paragraph("Hello.")])])
>>> out = write_report(doc, os.path.join(tempfile.mkdtemp(), "r.html"))
>>> out.suffix, "Hello." in out.read_text()
('.html', True)
"""
from __future__ import annotations

import os
from pathlib import Path

from .document import Document, Figure, Note, Paragraph, Section, Table
from .html import render_html, write_html
from .pdf import render_pdf, write_pdf

__all__ = ["Document", "Section", "Paragraph", "Table", "Figure", "Note", "render_html",
           "render_pdf", "write_html", "write_pdf", "write_report", "FORMATS"]


def __getattr__(name: str):
    """``__version__``: the toolkit's installed version (one source: ``pyproject.toml``, read from the
    metadata on first use; reports imports nothing of ours, so it reads the metadata itself)."""
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("swarmfit-toolkit")
        except PackageNotFoundError:
            return "0+unknown"
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: output formats by file extension
FORMATS = {".html": "html", ".htm": "html", ".pdf": "pdf"}


def write_report(doc: Document, path: str | os.PathLike) -> Path:
    """Write ``doc`` as HTML or PDF, chosen by the extension of ``path``, atomically.

    Parameters
    ----------
    doc : Document
    path : path
        Ending in ``.html``/``.htm`` or ``.pdf``.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        For any other extension.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: report must end in .html or .pdf")
    return write_html(doc, path) if FORMATS[suffix] == "html" else write_pdf(doc, path)
