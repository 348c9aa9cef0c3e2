"""The documentation site (issue 25 item 8): ``make docs`` builds MkDocs + mkdocstrings from the
numpydoc docstrings and ``docs/``, with every warning an error (``mkdocs build --strict``)."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import docs_griffe  # noqa: E402
import docs_site  # noqa: E402


def test_sphinx_roles_become_the_names_a_reader_sees():
    assert docs_griffe.plain_roles(":class:`~swarmfit.result.Result` or :func:`swarmfit.minimize`") == \
        "`Result` or `swarmfit.minimize`"
    assert docs_griffe.plain_roles(":meth:`the fit <puttstat.fit.fit_stroke>`") == "`the fit`"
    assert docs_griffe.plain_roles("no role here: `code`") == "no role here: `code`"


def test_the_api_reference_leaves_out_command_lines_private_and_deprecated_modules():
    mods = docs_site.public_modules("swarmfit")
    assert "swarmfit.api" in mods and "swarmfit.extras" in mods
    assert not [m for m in mods if ".cli" in m or m in docs_site.DEPRECATED or "._" in m]


def test_a_broken_link_fails_the_strict_build(tmp_path):
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "index.md").write_text("# Home\n\nSee [the tour](tour.md).\n")
    cfg = docs_site.config(docs, tmp_path / "site", [{"Home": "index.md"}])
    cfg["plugins"] = [{"search": {}}]
    (tmp_path / "mkdocs.yml").write_text(json.dumps(cfg))
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f",
                          str(tmp_path / "mkdocs.yml")], capture_output=True, text=True, timeout=300)
    assert out.returncode != 0 and "tour.md" in out.stderr


@pytest.mark.slow
def test_make_docs_builds_every_page_without_a_warning(tmp_path):
    site = tmp_path / "site"
    code = docs_site.main(["--site", str(site), "--sources", str(tmp_path / "docs")])
    assert code == 0
    for package in docs_site.PACKAGES:
        for module in docs_site.public_modules(package):
            page = (site / "api" / f"{module}.html").read_text()
            assert module in page
            assert not re.search(r":(func|class|mod|meth):`", page), module
    assert all((site / p.with_suffix(".html").name).is_file() for p in (ROOT / "docs").glob("*.md"))
    tables = (site / "paper-tables.html").read_text()
    assert all(f"<td>P{k}</td>" in tables for k in range(1, 7)) and "<td>24</td>" in tables
    minimize = (site / "api" / "swarmfit.api.html").read_text()
    assert "max_evals" in minimize and "Parameters" in minimize
