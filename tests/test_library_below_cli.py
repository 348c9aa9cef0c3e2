"""No library module imports a command-line module or argparse: ``cli/`` sits on top of its package (the
demos, which run commands, live in ``cli/``); only the ``__main__`` entry points call it."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imported_modules(path: Path, package: str) -> set[str]:
    """Absolute names of the modules ``path`` imports (relative imports resolved)."""
    here = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    base = here.rsplit(".", 1)[0] if path.name != "__init__.py" else here.removesuffix(".__init__")
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            parent = base.rsplit(".", node.level - 1)[0] if node.level > 1 else base
            mod = node.module if not node.level else ".".join(filter(None, [parent, node.module]))
            names.add(mod)
            names.update(f"{mod}.{a.name}" for a in node.names)
    return names


def _library_modules(package: str):
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if "/cli/" not in rel and path.name != "__main__.py":
            yield path


@pytest.mark.parametrize("package", ["swarmfit", "puttstat", "microcal", "reports"])
def test_no_library_module_imports_a_cli_module(package):
    bad = {p.relative_to(ROOT).as_posix(): sorted(m for m in _imported_modules(p, package)
                                                  if ".cli." in f".{m}." and m.split(".")[0] in
                                                  ("swarmfit", "puttstat", "microcal", "reports"))
           for p in _library_modules(package)}
    assert {k: v for k, v in bad.items() if v} == {}


def test_the_check_sees_a_relative_import_of_cli(tmp_path):
    assert "puttstat.cli" in _imported_modules(ROOT / "puttstat" / "__main__.py", "puttstat")


@pytest.mark.parametrize("package", ["swarmfit", "puttstat", "microcal", "reports"])
def test_no_library_module_imports_argparse(package):
    bad = [p.relative_to(ROOT).as_posix() for p in _library_modules(package)
           if "argparse" in _imported_modules(p, package)]
    assert bad == []


def test_the_argparse_check_sees_an_import(tmp_path):
    assert "argparse" in _imported_modules(ROOT / "swarmfit" / "cli" / "execution_options.py", "swarmfit")
