"""``python -m puttstat``: the ``puttstat`` command line."""
import sys

from .cli import main

sys.exit(main())
