"""Print every dependency of pyproject.toml pinned at its lower bound (``>=X`` -> ``==X``).

``make test-lowest`` installs these into ``.venv-lowest`` and runs the quick part of the
suite there, which is how the lower bounds in pyproject.toml are kept true.

Examples
--------
>>> pins(['numpy>=1.26.4', 'dask[distributed]>=2024.1', 'tqdm'])
['numpy==1.26.4', 'dask[distributed]==2024.1', 'tqdm']
"""
from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path


def pins(requirements: list[str]) -> list[str]:
    """Each requirement with its ``>=`` bound turned into ``==``."""
    return [re.sub(r"\s*>=\s*", "==", r.split(";")[0].strip()) for r in requirements]


def main(path: str = "pyproject.toml") -> int:
    project = tomllib.loads(Path(path).read_text())["project"]
    extras = project.get("optional-dependencies", {})
    # the library with every extra (not [all]: it names the others) and the tests; of the bench
    # anchors only pyswarms, which a test runs
    bench = [r for r in extras.get("bench", []) if r.startswith("pyswarms")]
    optional = [r for name, reqs in extras.items() if name not in ("all", "test", "bench") for r in reqs]
    requirements = project["dependencies"] + optional + extras.get("test", []) + bench
    print("\n".join(pins(requirements)))  # a requirements file
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
