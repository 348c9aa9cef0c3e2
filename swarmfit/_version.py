"""The toolkit's version, read from its installed metadata: ``pyproject.toml`` is the one place it
is written (issue 25). Read on first use (``importlib.metadata`` costs tens of milliseconds, which a
command's ``--help`` should not pay).

Examples
--------
>>> distribution_version() == __import__("importlib.metadata").metadata.version(DISTRIBUTION)
True
"""
from __future__ import annotations

from functools import lru_cache

__all__ = ["DISTRIBUTION", "distribution_version"]

#: the distribution that installs swarmfit, puttstat, microcal and reports (``[project] name``)
DISTRIBUTION = "swarmfit-toolkit"


@lru_cache(maxsize=1)
def distribution_version() -> str:
    """The installed toolkit's version (``"0+unknown"`` when run from a tree that was never installed).

    Returns
    -------
    str
        A PEP 440 version, e.g. ``"0.1.0"``.

    Examples
    --------
    >>> distribution_version().count(".") >= 1 or distribution_version() == "0+unknown"
    True
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:
        return "0+unknown"
