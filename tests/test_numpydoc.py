"""Every public function and method of swarmfit, puttstat, microcal and reports has a numpydoc
``Parameters`` section when it takes parameters and a ``Returns`` (or ``Yields``) section when it
gives something back.

Public: defined in a module whose dotted name has no underscored part and not underscored itself,
or named in a package's ``__all__``. Methods: the public ones a public class defines itself
(properties excepted: numpydoc documents them as attributes), and ``__init__`` when it takes
parameters (documented in the class docstring or its own). "Gives something back": a ``return``
with a value or a ``yield`` in its own body, unless annotated ``-> None``/``-> NoReturn``.

Run ``python tests/test_numpydoc.py`` to list every gap.
"""
from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import re
import sys
import textwrap

import pytest

if __name__ == "__main__":
    sys.path.remove(sys.path[0])  # tests/ holds folders named like the packages

PACKAGES = ("swarmfit", "puttstat", "microcal", "reports")

# Modules being split by another developer (issue 11: attribute/study); their docstrings are
# written with the split. Listed by the checker, expected to fail until then.
PENDING = ()
# Modules whose sections are being written (issue 11); strict: a module leaves the list once it passes.
NOT_YET = ()



def _section(doc: str | None, *names: str) -> bool:
    """True when ``doc`` has a numpydoc section titled by one of ``names`` (a title, then dashes)."""
    if not doc:
        return False
    pattern = r"^\s*(%s)\s*\n\s*-{3,}\s*$" % "|".join(names)
    return re.search(pattern, inspect.cleandoc(doc), flags=re.MULTILINE) is not None


def _public_modules():
    for package in PACKAGES:
        root = importlib.import_module(package)
        yield root
        for info in pkgutil.walk_packages(root.__path__, package + "."):
            if not any(part.startswith("_") for part in info.name.split(".")):
                yield importlib.import_module(info.name)


def _function_node(func) -> ast.FunctionDef | ast.AsyncFunctionDef | None:
    try:
        source = textwrap.dedent(inspect.getsource(func))
    except (OSError, TypeError):
        return None
    tree = ast.parse(source)
    node = tree.body[0] if tree.body else None
    return node if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) else None


def _own_statements(node):
    """The nodes of ``node``'s body, not descending into nested functions, classes or lambdas."""
    stack = list(node.body)
    while stack:
        item = stack.pop()
        yield item
        for child in ast.iter_child_nodes(item):
            if not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
                stack.append(child)


def _gives_back(func) -> tuple[bool, bool]:
    """(returns a value, yields) for ``func``, from its source."""
    node = _function_node(func)
    if node is None:
        return False, False
    annotation = ast.unparse(node.returns) if node.returns is not None else ""
    if annotation in ("None", "NoReturn", "Never"):
        return False, False
    returns = yields = False
    for item in _own_statements(node):
        if isinstance(item, ast.Return) and item.value is not None:
            if not (isinstance(item.value, ast.Constant) and item.value.value is None):
                returns = True
        elif isinstance(item, (ast.Yield, ast.YieldFrom)):
            yields = True
    return returns, yields


def _takes_parameters(func) -> bool:
    try:
        params = list(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        return False
    if params and params[0] in ("self", "cls") and "." in func.__qualname__:
        params = params[1:]
    return bool(params)


def _missing(func, doc: str | None, *, init: bool = False) -> list[str]:
    gaps = []
    if _takes_parameters(func) and not _section(doc, "Parameters", "Other Parameters"):
        gaps.append("Parameters")
    if not init:
        returns, yields = _gives_back(func)
        if returns and not _section(doc, "Returns"):
            gaps.append("Returns")
        if yields and not _section(doc, "Yields"):
            gaps.append("Yields")
    return gaps


def _defined_in(obj, module) -> bool:
    return getattr(obj, "__module__", None) == module.__name__


def _class_members(cls):
    for name, raw in vars(cls).items():
        if isinstance(raw, property) or (name.startswith("_") and name != "__init__"):
            continue
        func = raw.__func__ if isinstance(raw, (staticmethod, classmethod)) else raw
        if inspect.isfunction(func) and func.__qualname__.startswith(cls.__qualname__ + "."):
            yield name, func


def _class_gaps(qualname: str, cls) -> dict[str, list[str]]:
    gaps = {}
    for name, func in _class_members(cls):
        if name == "__init__":
            doc = (cls.__doc__ or "") + "\n" + (func.__doc__ or "")
            missing = _missing(func, doc, init=True)
            if missing and _generated_init(cls) and _section(cls.__doc__, "Attributes"):
                missing = []  # a dataclass's fields are its parameters: Attributes documents both
        else:
            missing = _missing(func, func.__doc__)
        if missing:
            gaps[f"{qualname}.{name}"] = missing
    return gaps


def _private_home(obj) -> bool:
    """Defined in one of our private modules (``swarmfit.optimisers._swarm``): public where exported."""
    parts = str(getattr(obj, "__module__", "")).split(".")
    return parts[0] in PACKAGES and any(part.startswith("_") for part in parts)


def _generated_init(cls) -> bool:
    """The class's ``__init__`` is written by ``dataclass`` or ``NamedTuple``, not by hand."""
    return dataclasses.is_dataclass(cls) or (issubclass(cls, tuple) and hasattr(cls, "_fields"))


def module_gaps(module) -> dict[str, list[str]]:
    """The public functions and methods of ``module`` lacking a section, with the missing sections.

    Parameters
    ----------
    module : module

    Returns
    -------
    dict
        ``"module.function"`` or ``"module.Class.method"`` -> list of missing section titles.
    """
    gaps: dict[str, list[str]] = {}
    exported = set(getattr(module, "__all__", ()))
    for name, obj in list(vars(module).items()):
        mine = _defined_in(obj, module) and not name.startswith("_")
        if not (mine or (name in exported and _private_home(obj))):
            continue
        where = f"{obj.__module__}.{obj.__qualname__}" if hasattr(obj, "__qualname__") else name
        if inspect.isfunction(obj):
            missing = _missing(obj, obj.__doc__)
            if missing:
                gaps[where] = missing
        elif inspect.isclass(obj):
            gaps.update(_class_gaps(where, obj))
    return gaps


def public_api_gaps() -> dict[str, list[str]]:
    """Every public function or method lacking a section (:func:`module_gaps` over every public module).

    Returns
    -------
    dict
        Dotted name -> list of missing section titles.
    """
    gaps: dict[str, list[str]] = {}
    for module in _public_modules():
        gaps.update(module_gaps(module))
    return gaps


def _marks(name: str):
    if name in PENDING:
        return [pytest.mark.xfail(reason=f"{name} is being split (issue 11, the `attrib` developer); "
                                         "its docstrings come with the split", strict=False)]
    if name in NOT_YET:
        return [pytest.mark.xfail(reason=f"{name}: sections being written", strict=True)]
    return []


@pytest.mark.parametrize("name", [pytest.param(m.__name__, marks=_marks(m.__name__)) for m in _public_modules()])
def test_public_functions_have_parameters_and_returns_sections(name):
    gaps = module_gaps(importlib.import_module(name))
    listing = "\n".join(f"{where}: {', '.join(missing)}" for where, missing in sorted(gaps.items()))
    assert not gaps, f"{len(gaps)} public functions of {name} lack numpydoc sections:\n{listing}"


def test_checker_finds_missing_sections():
    def documented(a, b=1):
        """Add.

        Parameters
        ----------
        a, b : int

        Returns
        -------
        int
        """
        return a + b

    def undocumented(a):
        """Add one."""
        return a + 1

    def generator(n):
        """Count.

        Parameters
        ----------
        n : int
        """
        yield from range(n)

    def procedure() -> None:
        """Nothing to say."""
        return None

    assert _missing(documented, documented.__doc__) == []
    assert _missing(undocumented, undocumented.__doc__) == ["Parameters", "Returns"]
    assert _missing(generator, generator.__doc__) == ["Yields"]
    assert _missing(procedure, procedure.__doc__) == []


if __name__ == "__main__":
    _GAPS = public_api_gaps()
    pending = [name for name in _GAPS if name.startswith(tuple(m + "." for m in PENDING))]
    for name, missing in sorted(_GAPS.items()):
        print(f"{name}: {', '.join(missing)}" + ("  (being split)" if name in pending else ""))
    print(f"{len(_GAPS)} gaps, {len(pending)} in modules being split", file=sys.stderr)
