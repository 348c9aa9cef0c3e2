"""Seeds: named children (``child_seed``), numbered ones (``spawn_seeds``), the 32-bit reduction, and a
source scan that fails when anyone derives a seed by arithmetic again."""
import ast
from pathlib import Path

import numpy as np
import pytest

from swarmfit.rng import child_seed, child_seeds, legacy_seed, make_rng, spawn_seeds

ROOT = Path(__file__).resolve().parents[2]
#: where seeds are derived: library code, command lines, examples, benchmarks, tools
SCANNED = ("swarmfit", "puttstat", "microcal", "reports", "benchmarks", "examples", "tools")
#: the one module that may compute with seeds (it derives them through numpy's SeedSequence)
ALLOWED = {"swarmfit/rng.py"}


def test_a_child_is_stable_across_calls():
    assert child_seed(3, "held-out recording") == child_seed(3, "held-out recording")
    assert child_seeds(3, "fold models", 4) == child_seeds(3, "fold models", 4)


def test_a_child_is_numpys_seed_sequence_with_the_names_bytes_as_spawn_key():
    """The documented derivation, rebuilt from numpy: the same on every platform and executor."""
    ss = np.random.SeedSequence(11, spawn_key=(0x6E616D65, *"dot grid".encode()))
    assert child_seed(11, "dot grid") == int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def test_a_child_keeps_its_value_across_versions():
    """Seeded numbers everywhere hang on these: a change here changes every demo and fingerprint."""
    assert child_seed(0, "held-out recording") == 1458762193390274879
    assert spawn_seeds(0, 2) == [4334430513956379144, 2440950710608614359]


def test_children_differ_from_each_other_from_the_parent_and_from_numbered_children():
    names = ["a", "b", "ab", "ba", "held-out recording", "held-out recordings", "é", "\x01", "0", "1"]
    seeds = [child_seed(5, n) for n in names]
    assert len(set(seeds)) == len(names)
    numbered = set(spawn_seeds(5, 300))          # spawn keys (0,) .. (299,): every byte value a name could hold
    assert not set(seeds) & (numbered | {5, 6, 4})
    assert child_seed(5, "a") != child_seed(6, "a")


def test_children_draw_independent_numbers():
    a = np.random.default_rng(child_seed(0, "video")).standard_normal(4000)
    b = np.random.default_rng(child_seed(0, "players")).standard_normal(4000)
    parent = np.random.default_rng(0).standard_normal(4000)
    # independent streams: |correlation| ~ 1/sqrt(4000) = 0.016; 0.08 is five of those
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.08 and abs(np.corrcoef(a, parent)[0, 1]) < 0.08


def test_child_seeds_are_the_numbered_children_of_the_named_one():
    assert child_seeds(2, "cases", 3) == spawn_seeds(child_seed(2, "cases"), 3)
    assert len(set(child_seeds(2, "cases", 50))) == 50


def test_a_child_is_a_valid_seed():
    s = child_seed(2**62, "x")
    assert 0 <= s < 2**63 and make_rng(s)[0] == s


@pytest.mark.parametrize("name", ["", None, b"bytes"])
def test_a_child_needs_a_name(name):
    with pytest.raises(ValueError, match="name"):
        child_seed(0, name)


def test_legacy_seed_keeps_a_32_bit_seed_and_reduces_a_larger_one():
    assert legacy_seed(0) == 0 and legacy_seed(2**32 - 1) == 2**32 - 1
    assert legacy_seed(2**32) == 0 and legacy_seed(2**63 - 1) == 2**32 - 1


# ------------------------------------------------------------------ no arithmetic on seeds
def _is_seed(node: ast.AST) -> bool:
    """A seed-valued expression: a name or attribute called ``*seed*``, an item of one, ``int()`` of
    one, or arithmetic on one (``seed + 100 + k``)."""
    if isinstance(node, ast.Name):
        return "seed" in node.id.lower()
    if isinstance(node, ast.Attribute):
        return "seed" in node.attr.lower()
    if isinstance(node, ast.Subscript):
        return _is_seed(node.value)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "int" and node.args:
        return _is_seed(node.args[0])
    if isinstance(node, ast.BinOp):
        return _is_seed(node.left) or _is_seed(node.right)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd, ast.Invert)):
        return _is_seed(node.operand)
    return False


def seed_arithmetic(source: str) -> list[str]:
    """``line: expression`` of every arithmetic on a seed in ``source`` (the outermost expression once)."""
    found, reported = [], set()
    for node in ast.walk(ast.parse(source)):  # breadth first: an expression before its parts
        if id(node) in reported:
            continue
        target = node.target if isinstance(node, ast.AugAssign) else node
        if isinstance(node, (ast.BinOp, ast.UnaryOp, ast.AugAssign)) and _is_seed(target):
            found.append(f"{node.lineno}: {ast.unparse(node)}")
            reported.update(id(n) for n in ast.walk(node))
    return found


@pytest.mark.parametrize("snippet", [
    "f(seed=seed + 1)", "f(seed + 100 + k)", "g(1000 * seed + 10 * d)", "rng = default_rng(100 + seed)",
    "s = args.seed + i", "np.random.seed(seed % 2**32)", "r = int(seed) % (2**32)", "seed += 1",
    "x = seed_int + f", "spawn_seeds(seed + 1, n)", "t = seeds[i] + 1", "s = -seed",
])
def test_the_scan_finds_seed_arithmetic(snippet):
    assert seed_arithmetic(snippet), snippet


@pytest.mark.parametrize("snippet", [
    "f(seed=seeds[2 * (k - 1) + 1])", "d = points[idx[1:]] - points[seed]", "t = f'seed {seed}' + text",
    "y = render(grid, seed=seed) / 255.0", "z = default_rng(seed).normal(size=3) * 2", "f(seed=child_seed(seed, 'x'))",
    "seeds[i * n + j]",
])
def test_the_scan_leaves_other_arithmetic_alone(snippet):
    assert not seed_arithmetic(snippet), snippet


def _scanned_files():
    for top in SCANNED:
        yield from sorted((ROOT / top).rglob("*.py"))


def test_no_seed_is_derived_by_arithmetic():
    """Every derived seed is a named child (``child_seed``) or a numbered one (``spawn_seeds``);
    ``seed + 1`` is another user's seed 1, so a demo at seed 0 would share it with a run at seed 1."""
    offenders = []
    for path in _scanned_files():
        rel = path.relative_to(ROOT).as_posix()
        if rel in ALLOWED:
            continue
        offenders += [f"{rel}:{hit}" for hit in seed_arithmetic(path.read_text(encoding="utf-8"))]
    assert not offenders, "derive seeds with swarmfit.rng.child_seed / spawn_seeds, not arithmetic:\n" + "\n".join(
        offenders)

