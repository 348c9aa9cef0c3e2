"""Checks of rendered reports, for the test suites of every application: open the HTML in
headless Chromium (console errors, requests, figure sizes, a screenshot) and read a PDF back
(text, fonts, pages rendered to images).

They need Playwright (a test dependency) with Debian's Chromium, pypdf and poppler's
``pdftoppm``; none of them is needed to *make* a report.
"""
from __future__ import annotations

import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["BrowserCheck", "open_in_chromium", "PdfCheck", "read_pdf", "CHROMIUM_ARGS"]

#: headless Chromium on this machine: no sandbox as root, no GPU, no background traffic
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-quic",
                 "--no-first-run", "--disable-component-update", "--disable-sync"]


@dataclass
class BrowserCheck:
    """What a page did in Chromium.

    Attributes
    ----------
    console_errors : list of str
        Console messages of type error and uncaught page errors.
    requests : list of str
        Every URL the page asked for other than itself.
    failed_requests : list of str
    figure_sizes : list of (float, float)
        Width and height of every ``figure svg`` element, CSS pixels.
    screenshot : Path
        Full-page PNG.
    distinct_colours : int
        Number of distinct colours in the screenshot (a blank page has 1).
    """

    console_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)
    figure_sizes: list[tuple[float, float]] = field(default_factory=list)
    screenshot: Path | None = None
    distinct_colours: int = 0


def open_in_chromium(html_path: str | os.PathLike, chromium: str, *, width: int = 390,
                     screenshot: str | os.PathLike | None = None) -> BrowserCheck:
    """Open a local HTML file in headless Chromium and record what it did.

    Parameters
    ----------
    html_path : path
    chromium : str
        The Chromium executable.
    width : int
        Viewport width (390: a phone).
    screenshot : path, optional
        Where the full-page screenshot goes (default: beside a temporary folder).

    Returns
    -------
    BrowserCheck
    """
    import numpy as np
    from playwright.sync_api import sync_playwright
    from skimage.io import imread

    page_url = Path(html_path).resolve().as_uri()
    shot = Path(screenshot) if screenshot else Path(tempfile.mkdtemp()) / "page.png"
    check = BrowserCheck(screenshot=shot)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": 800})
            page.on("console", lambda m: m.type == "error" and check.console_errors.append(m.text))
            page.on("pageerror", lambda e: check.console_errors.append(str(e)))
            page.on("request", lambda r: r.url != page_url and check.requests.append(r.url))
            page.on("requestfailed", lambda r: check.failed_requests.append(r.url))
            page.goto(page_url, wait_until="load")
            check.figure_sizes = [tuple(s) for s in page.eval_on_selector_all(
                "figure svg", "els => els.map(e => { const r = e.getBoundingClientRect(); "
                              "return [r.width, r.height]; })")]
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    pixels = imread(shot)[..., :3].reshape(-1, 3)
    check.distinct_colours = int(len(np.unique(pixels[:: max(1, len(pixels) // 200_000)], axis=0)))
    return check


@dataclass
class PdfCheck:
    """What a PDF holds.

    Attributes
    ----------
    pages : int
    text : str
        Extracted text of all pages.
    fonts : dict of str to bool
        Every font used, and whether it is embedded.
    page_images : list of Path
        The pages rendered to PNG by ``pdftoppm`` (when asked).
    """

    pages: int
    text: str
    fonts: dict[str, bool]
    page_images: list[Path] = field(default_factory=list)


def _fonts(reader) -> dict[str, bool]:
    fonts: dict[str, bool] = {}
    for page in reader.pages:
        resources = page.get("/Resources") or {}
        for font in (resources.get("/Font") or {}).values():
            font = font.get_object()
            descendants = font.get("/DescendantFonts")
            target = descendants[0].get_object() if descendants else font
            desc = target.get("/FontDescriptor")
            desc = desc.get_object() if desc is not None else {}
            embedded = any(k in desc for k in ("/FontFile", "/FontFile2", "/FontFile3"))
            fonts[str(font.get("/BaseFont"))] = embedded
    return fonts


def read_pdf(pdf_path: str | os.PathLike, *, pdftoppm: str | None = None, dpi: int = 40) -> PdfCheck:
    """Parse a PDF with pypdf and optionally render its pages with ``pdftoppm``.

    Parameters
    ----------
    pdf_path : path
    pdftoppm : str, optional
        The ``pdftoppm`` executable; pages are rendered when given.
    dpi : int

    Returns
    -------
    PdfCheck
    """
    from pypdf import PdfReader

    reader = PdfReader(str(pdf_path))
    text = "\n".join(page.extract_text() or "" for page in reader.pages)
    check = PdfCheck(pages=len(reader.pages), text=text, fonts=_fonts(reader))
    if pdftoppm:
        out = Path(tempfile.mkdtemp(prefix="pdfpages-"))
        subprocess.run([pdftoppm, "-r", str(dpi), "-png", str(pdf_path), str(out / "page")], check=True,
                       capture_output=True, timeout=120)
        check.page_images = sorted(out.glob("page*.png"))
    return check
