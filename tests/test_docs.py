"""README.md stays short; README.md and docs/*.md link only inside the repository, to files that exist, and the
modules, functions and repository paths they name (in `code` spans outside code blocks) exist as named."""
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README_MAX_LINES = 200
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
WEB_ADDRESS = re.compile(r"https?://", re.IGNORECASE)
CODE_SPAN = re.compile(r"`([^`\n]+)`")
OUR_NAME = re.compile(r"(?<![\w./-])((?:swarmfit|puttstat|microcal|reports)(?:\.\w+)+)")
OUR_PATH = re.compile(r"^(?:swarmfit|puttstat|microcal|reports|benchmarks|examples|tests|tools|docs)/[^\s:]*$")


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks (a command's output may show any text)."""
    return re.sub(r"^```.*?^```", "", text, flags=re.MULTILINE | re.DOTALL)


def _anchor(heading: str) -> str:
    """The anchor a Markdown renderer gives ``heading`` (lower case, punctuation dropped, spaces to -)."""
    words = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return words.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    headings = re.findall(r"^#+ (.+)$", _prose(path.read_text(encoding="utf-8")), flags=re.MULTILINE)
    return {_anchor(h) for h in headings}


def _links(path: Path) -> list[str]:
    return LINK.findall(_prose(path.read_text(encoding="utf-8")))


def _code_spans(path: Path) -> list[str]:
    return CODE_SPAN.findall(_prose(path.read_text(encoding="utf-8")))


def _resolves(dotted: str) -> bool:
    """Whether ``dotted`` (``package.module.attribute``) names a module or an attribute of one."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


def test_readme_is_at_most_200_lines():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md: {len(lines)} lines, at most {README_MAX_LINES}"


def test_every_docs_file_is_linked_from_the_readme():
    linked = {(ROOT / target.split("#")[0]).resolve() for target in _links(ROOT / "README.md")}
    missing = [p.name for p in DOCUMENTS[1:] if p.resolve() not in linked]
    assert not missing, f"README.md: no link to docs/{', docs/'.join(missing)}"


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_web_address(path):
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        assert not WEB_ADDRESS.search(line), f"{path.relative_to(ROOT)}:{number}: a link outside the repository"


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_points_to_an_existing_file_and_heading(path):
    for target in _links(path):
        name, _, anchor = target.partition("#")
        where = (path.parent / name).resolve() if name else path
        assert where.exists(), f"{path.relative_to(ROOT)}: link {target!r}: no such file"
        assert where.is_relative_to(ROOT), f"{path.relative_to(ROOT)}: link {target!r} leaves the repository"
        if anchor and where.suffix == ".md":
            assert anchor in _anchors(where), f"{path.relative_to(ROOT)}: link {target!r}: no such heading"


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_module_and_function_named_exists(path):
    names = {m for span in _code_spans(path) for m in OUR_NAME.findall(span)}
    missing = sorted(n for n in names if not _resolves(n))
    assert not missing, f"{path.relative_to(ROOT)}: no such module or attribute: {', '.join(missing)}"


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_repository_path_named_exists(path):
    paths = {span for span in _code_spans(path) if OUR_PATH.match(span)}
    missing = sorted(p for p in paths if not list(ROOT.glob(p.rstrip("/"))))
    assert not missing, f"{path.relative_to(ROOT)}: no such file or folder: {', '.join(missing)}"


def test_resolves_names_modules_and_attributes_only():
    assert _resolves("swarmfit.minimize") and _resolves("puttstat.synth.players")
    assert not _resolves("swarmfit.no_such_module") and not _resolves("puttstat.fit.no_such_function")


def test_anchor_follows_the_renderers_rule():
    assert _anchor("Two commands do everything on a fresh machine") == "two-commands-do-everything-on-a-fresh-machine"
    assert _anchor("swarmfit — the engine") == "swarmfit--the-engine"
    assert _anchor("The papers' tables and figures") == "the-papers-tables-and-figures"


@pytest.mark.parametrize("package", ["swarmfit", "puttstat", "microcal", "reports"])
def test_the_package_docstring_names_every_module(package):
    """A package's modules are listed in one place, its docstring (README.md and docs/ point there)."""
    module = importlib.import_module(package)
    names = [m.name for m in pkgutil.iter_modules(module.__path__) if not m.name.startswith("_")]
    missing = [n for n in names if not re.search(rf"\b{package}\.{n}\b", module.__doc__ or "")]
    assert not missing, f"{package}/__init__.py: the docstring names no {', '.join(missing)}"
