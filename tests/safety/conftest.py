# The data-safety corpus (issue 24), one file per kind of situation; the harness in _safety.py.
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
