"""``swarmfit methods``: list the method names."""
from __future__ import annotations

from ..optimizers import available_methods, method_families


def register(sub) -> None:
    """Add ``methods`` to the ``swarmfit`` sub-commands.

    Parameters
    ----------
    sub : argparse subparsers action
        The ``swarmfit`` sub-commands; ``methods`` is added to it.
    """
    p = sub.add_parser("methods", help="list the optimisation methods",
                       description="List the method names that swarmfit.minimize and every command accept.",
                       epilog="example: swarmfit methods")
    p.set_defaults(func=_run)


def _run(args) -> int:
    for name in available_methods():
        print(name)
    for prefix in method_families():
        print(f"{prefix}:<ALGORITHM>")
    return 0
