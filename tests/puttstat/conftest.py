import sys
from pathlib import Path

import pytest

# Tests import their shared fixtures module (_synthcache) by name; with
# --import-mode=importlib the test folder is not put on sys.path automatically.
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _synthcache import multi_stroke_video  # noqa: E402  (needs the path above)


@pytest.fixture(scope="session")
def synth_root(tmp_path_factory):
    """One folder for the rendered test recordings of a test process."""
    return tmp_path_factory.mktemp("videos")


@pytest.fixture(scope="session")
def h264(synth_root):
    """The shared two-stroke h264 recording with hidden frames (:func:`_synthcache.multi_stroke_video`)."""
    return multi_stroke_video(synth_root, codec="h264")
