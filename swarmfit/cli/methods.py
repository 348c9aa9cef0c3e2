"""``swarmfit methods``: list the method names."""
from __future__ import annotations

from ..optimisers import available_methods, method_families
from .framework import examples
from .vocabulary import print_json


def register(sub) -> None:
    """Add ``methods`` to the ``swarmfit`` sub-commands.

    Parameters
    ----------
    sub : argparse subparsers action
        The ``swarmfit`` sub-commands; ``methods`` is added to it.
    """
    p = sub.add_parser("methods", help="list the optimisation methods",
                       description="List the method names that swarmfit.minimize and every command accept "
                                   "(installed ones only), then the families that take an algorithm name.",
                       epilog=examples("swarmfit methods", "swarmfit methods --json"))
    p.add_argument("--json", action="store_true",
                   help='print one JSON object: {"methods": [...], "families": ["nlopt", ...]}')
    p.set_defaults(func=_run)


def _run(args) -> int:
    if args.json:
        print_json(args, {"methods": list(available_methods()), "families": list(method_families())})
        return 0
    for name in available_methods():
        print(name)
    for prefix in method_families():
        print(f"{prefix}:<ALGORITHM>")
    return 0
