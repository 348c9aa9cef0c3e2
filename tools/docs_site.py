"""Build the documentation site (``make docs``): MkDocs with mkdocstrings on the numpydoc docstrings.

The site's sources are assembled into ``build/docs/`` from what the repository already holds, so
nothing is written twice: the README becomes the home page (its ``docs/`` links made relative),
every ``docs/*.md`` a page, the changelog, the papers' tables (``puttstat/data/table2.csv``,
``microcal/data/table5.csv``) one page of tables, and every public module of the four packages
one API page rendered by mkdocstrings from its docstrings. ``mkdocs build --strict`` then turns
every warning (a broken link, a docstring mkdocstrings cannot parse, a page left out of the
navigation) into an error. The site goes to ``build/site/`` (``--site DIR`` to change).

Examples
--------
>>> [m for m in public_modules("reports")][:2]
['reports', 'reports.checks']
>>> relative_links("[tour](docs/tour.md) and [it](docs/api.md#entry)")
'[tour](tour.md) and [it](api.md#entry)'
"""
from __future__ import annotations

import argparse
import csv
import importlib
import json
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("swarmfit", "puttstat", "microcal", "reports")
#: modules kept under an old name for one release (each only warns and re-exports the new one)
DEPRECATED = {"swarmfit.executors", "swarmfit.targets", "swarmfit.optimizers", "microcal.aliases"}
#: the papers' tables shipped with the packages: (title, file, what it is)
PAPER_TABLES = (
    ("Golf putting paper, Table 2: putting characteristics of every player", "puttstat/data/table2.csv"),
    ("Digital microscope paper, Table 5: measured and reference colours of the chart", "microcal/data/table5.csv"),
)


def public_modules(package: str) -> list[str]:
    """Every module of ``package`` that belongs in the API reference, sorted.

    Left out: the command lines (``*.cli*``, documented by their ``--help`` and the tour),
    ``__main__``, private modules (a leading underscore) and the old names of :data:`DEPRECATED`.

    Parameters
    ----------
    package : str

    Returns
    -------
    list of str
    """
    root = importlib.import_module(package)
    names = [package] + [m.name for m in pkgutil.walk_packages(root.__path__, prefix=package + ".")]
    keep = [n for n in names
            if ".cli" not in n and not n.endswith("__main__") and not any(p.startswith("_") for p in n.split(".")[1:])
            and not any(n == d or n.startswith(d + ".") for d in DEPRECATED)]
    return sorted(keep)


def relative_links(markdown: str) -> str:
    """The README's links into ``docs/`` and the docs' links to the README as links between pages."""
    markdown = re.sub(r"\]\(\.\./README\.md", "](index.md", markdown)
    return re.sub(r"\]\(docs/([^)]+)\)", r"](\1)", markdown)


def _repository_links(markdown: str) -> str:
    """Links to repository files that are not pages (``../examples/x.py``, ``LICENSE``) as code."""
    def plain(match: re.Match) -> str:
        text, target = match.group(1), match.group(2)
        if target.startswith(("#", "http")) or target.split("#")[0].endswith(".md"):
            return match.group(0)
        return f"{text} (`{target.removeprefix('../')}` in the repository)"
    return re.sub(r"\[([^\]]+)\]\(([^)]+)\)", plain, markdown)


def _table_page() -> str:
    lines = ["# The papers' tables", "",
             "The tables of the two papers that the toolkit ships as data, as the packages read them "
             "(`importlib.resources`); [papers.md](papers.md) names the command that computes each.", ""]
    for title, rel in PAPER_TABLES:
        text = (ROOT / rel).read_text().splitlines()
        notes = [ln.lstrip("# ").strip() for ln in text if ln.startswith("#")]
        rows = list(csv.reader(ln for ln in text if ln.strip() and not ln.startswith("#")))
        lines += [f"## {title}", "", f"`{rel}`" + (": " + " ".join(notes) if notes else ""), "",
                  "| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
        lines += ["| " + " | ".join(r) + " |" for r in rows[1:]]
        lines.append("")
    return "\n".join(lines)


def assemble(out: Path) -> dict:
    """Write the site's sources into ``out`` and return the navigation (MkDocs' ``nav``)."""
    if out.exists():
        shutil.rmtree(out)
    (out / "api").mkdir(parents=True)
    (out / "index.md").write_text(_repository_links(relative_links((ROOT / "README.md").read_text())))
    pages = sorted(p.name for p in (ROOT / "docs").glob("*.md"))
    for name in pages:
        (out / name).write_text(_repository_links(relative_links((ROOT / "docs" / name).read_text())))
    shutil.copyfile(ROOT / "CHANGELOG.md", out / "CHANGELOG.md")
    (out / "paper-tables.md").write_text(_table_page())
    api = []
    for package in PACKAGES:
        entries = []
        for module in public_modules(package):
            (out / "api" / f"{module}.md").write_text(f"# `{module}`\n\n::: {module}\n")
            entries.append({module: f"api/{module}.md"})
        api.append({package: entries})
    guides = [{Path(n).stem: n} for n in pages]
    return [{"Home": "index.md"}, {"Guides": guides}, {"The papers' tables": "paper-tables.md"},
            {"Changelog": "CHANGELOG.md"},
            {"API reference": api}]


def config(docs_dir: Path, site_dir: Path, nav) -> dict:
    """MkDocs' configuration: the built-in theme, mkdocstrings reading numpydoc, strict validation."""
    return {
        "site_name": "swarmfit toolkit", "docs_dir": str(docs_dir), "site_dir": str(site_dir),
        "use_directory_urls": False, "theme": {"name": "mkdocs"}, "nav": nav,
        "markdown_extensions": ["tables", "toc", "fenced_code"],
        "validation": {"omitted_files": "warn", "absolute_links": "warn", "unrecognized_links": "warn",
                       "anchors": "warn", "links": {"not_found": "warn"}},
        "plugins": [{"search": {}}, {"mkdocstrings": {"handlers": {"python": {
            "paths": [str(ROOT)],
            "options": {"extensions": [f"{ROOT / 'tools' / 'docs_griffe.py'}:SphinxRolesAsCode"],
                        "docstring_style": "numpy", "show_source": False, "members_order": "source",
                        "show_root_heading": False, "filters": ["!^_"], "show_submodules": False,
                        "docstring_options": {"warn_unknown_params": False}}}}}}],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python tools/docs_site.py", description=__doc__.splitlines()[0])
    parser.add_argument("--site", default=str(ROOT / "build" / "site"), help="output folder (default build/site)")
    parser.add_argument("--sources", default=str(ROOT / "build" / "docs"),
                        help="assembled sources (default build/docs)")
    args = parser.parse_args(argv)

    sources, site = Path(args.sources), Path(args.site)
    nav = assemble(sources)
    cfg = sources.parent / "mkdocs.yml"
    cfg.write_text(json.dumps(config(sources, site, nav), indent=1))   # JSON is YAML
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(cfg)]).returncode


if __name__ == "__main__":
    sys.exit(main())
