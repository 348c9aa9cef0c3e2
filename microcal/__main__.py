"""``python -m microcal``: the ``microcal`` command line."""
import sys

from .cli import main

sys.exit(main())
