"""``python -m swarmfit``: the ``swarmfit`` command line."""
import sys

from .cli import main

sys.exit(main())
