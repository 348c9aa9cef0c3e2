"""A griffe extension for the documentation site (:mod:`tools.docs_site`): Sphinx roles as code.

Our numpydoc docstrings cross-reference with Sphinx roles (``:func:`~swarmfit.api.minimize```,
``:class:`Result```), which Markdown would print as they are. Each becomes inline code of the
name a reader sees (the last part after ``~``), so the reference pages read as the docstrings mean.

Examples
--------
>>> plain_roles("see :func:`~swarmfit.api.minimize` and :mod:`swarmfit.io`")
'see `minimize` and `swarmfit.io`'
"""
from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|attr|data|obj|exc|const|ref|term):`(~?)([^`]+)`")


def plain_roles(text: str) -> str:
    """``text`` with every Sphinx role replaced by inline code of the name it shows."""
    def name(match: re.Match) -> str:
        target = match.group(2).split("<")[-1].rstrip(">").strip()
        shown = match.group(2).split("<")[0].strip() if "<" in match.group(2) else target
        return f"`{shown.rsplit('.', 1)[-1] if match.group(1) else shown}`"
    return _ROLE.sub(name, text)


class SphinxRolesAsCode(griffe.Extension):
    """Rewrite every loaded object's docstring with :func:`plain_roles`."""

    def on_object(self, *, obj, **kwargs) -> None:  # griffe's hook for every object it loads
        if obj.docstring is not None:
            obj.docstring.value = plain_roles(obj.docstring.value)
