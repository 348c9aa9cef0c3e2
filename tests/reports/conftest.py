"""The report tests' shared sample (_reports_sample); the chromium and pdftoppm fixtures
live in tests/conftest.py (the application report tests use them too)."""
import sys
from pathlib import Path

# the tests import their shared sample (_reports_sample) by name (--import-mode=importlib)
sys.path.insert(0, str(Path(__file__).resolve().parent))
