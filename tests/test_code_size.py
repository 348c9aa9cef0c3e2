"""The house's size limits (GUIDE.md, issue 11), checked on the source as it is.

- no function or method in swarmfit, puttstat, microcal or reports over 100 lines of code;
- no module of theirs over 800 lines;
- ``swarmfit.posterior.sample_posterior`` at most 80 lines of code and 12 options.

A line of code is a line holding a token of Python: blank lines, comment lines and the
lines of docstrings (module, class and function) do not count. A function's lines include
its signature and its nested functions. A module's size is its number of lines, as
``wc -l`` counts them.
"""
from __future__ import annotations

import ast
import functools
import io
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("swarmfit", "puttstat", "microcal", "reports")
MAX_FUNCTION_LOC = 100
MAX_MODULE_LINES = 800
SAMPLE_POSTERIOR_LOC = 80
SAMPLE_POSTERIOR_OPTIONS = 12


def _docstring_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                lines.update(range(first.lineno, first.end_lineno + 1))
    return lines


def code_lines(source: str) -> tuple[ast.Module, set[int]]:
    """The parsed module and the numbers of its lines of code."""
    tree = ast.parse(source)
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
            tokenize.ENDMARKER}
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type not in skip:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return tree, lines - _docstring_lines(tree)


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _name(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


@functools.lru_cache(maxsize=None)
def function_sizes(path: Path) -> dict[str, int]:
    """Lines of code of every function and method of a module, by qualified name."""
    tree, lines = code_lines(path.read_text(encoding="utf-8"))
    sizes: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = prefix + child.name
                sizes[name] = sum(1 for n in lines if child.lineno <= n <= child.end_lineno)
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)

    visit(tree, "")
    return sizes


def _function(path: str, name: str) -> ast.FunctionDef:
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
    found = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name]
    assert found, f"{path}: no function {name}"
    return found[0]


def test_the_counter_skips_docstrings_comments_and_blank_lines():
    src = ('"""Module doc."""\n'
           "def f(x):\n"
           '    """Doc,\n\n    more doc."""\n'
           "    # a comment\n"
           "\n"
           "    y = (x +\n"
           "         1)  # trailing comment\n"
           "    s = '''not a docstring\n"
           "    still code'''\n"
           "    return y, s\n")
    _, lines = code_lines(src)
    assert sorted(lines) == [2, 8, 9, 10, 11, 12]


def test_the_sizes_name_methods_and_nested_functions(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("class A:\n    def g(self):\n        def h():\n            return 1\n        return h\n")
    assert function_sizes(f) == {"A.g": 4, "A.g.h": 2}


@pytest.mark.parametrize("package", PACKAGES)
def test_no_module_over_800_lines(package):
    big = {_name(p): n for p in _modules() if _name(p).startswith(package + "/")
           and (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert big == {}


@pytest.mark.parametrize("package", PACKAGES)
def test_no_function_over_100_lines_of_code(package):
    big = {f"{_name(p)}:{name}": n for p in _modules() if _name(p).startswith(package + "/")
           for name, n in function_sizes(p).items()
           if n > MAX_FUNCTION_LOC}
    assert big == {}


def test_sample_posterior_has_at_most_80_lines_of_code():
    assert function_sizes(ROOT / "swarmfit/posterior.py")["sample_posterior"] <= SAMPLE_POSTERIOR_LOC


def test_sample_posterior_has_at_most_12_options():
    """Options: the keyword arguments after the problem and the optimum it starts from."""
    args = _function("swarmfit/posterior.py", "sample_posterior").args
    positional = [a.arg for a in args.posonlyargs + args.args]
    assert positional == ["problem", "result"] and args.vararg is None and args.kwarg is None
    assert len(args.kwonlyargs) <= SAMPLE_POSTERIOR_OPTIONS, [a.arg for a in args.kwonlyargs]
