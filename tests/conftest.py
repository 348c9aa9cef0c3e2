import os
import sys
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
# the helpers shared by tests of several folders (tests/_interrupted_runs.py)
sys.path.insert(0, str(Path(__file__).resolve().parent))

# ---- browser and PDF tools for the report tests (reports, microcal, puttstat): Debian's chromium
# and poppler-utils, installed here when missing (apt-get, as root); when that is impossible the
# tests that need them fail saying so: they never pass without having looked.
import contextlib  # noqa: E402
import fcntl  # noqa: E402
import io  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402

import pytest  # noqa: E402

PACKAGES = {"chromium": "chromium", "pdftoppm": "poppler-utils"}
_LOCK = Path(tempfile.gettempdir()) / "reports-tests-apt.lock"


def _install(missing: list[str]) -> str:
    if os.geteuid() != 0:
        return "not root, cannot apt-get install"
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", *missing]):
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
        if done.returncode != 0:
            return f"{' '.join(cmd)} failed: {(done.stderr or done.stdout).strip().splitlines()[-1:]}"
    return ""


def require_tool(tool: str) -> str:
    """The path of ``tool``, installing its Debian package if needed; fails the test otherwise."""
    found = shutil.which(tool)
    if found:
        return found
    with open(_LOCK, "w") as lock:  # two pytest workers: one apt-get at a time
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not shutil.which(tool):
            why = _install([PACKAGES[tool]])
            if why:
                pytest.fail(f"{tool} is needed for this test and could not be installed: {why}")
    found = shutil.which(tool)
    if not found:
        pytest.fail(f"{tool} is needed for this test and is still missing after installing {PACKAGES[tool]}")
    return found


@pytest.fixture(scope="session")
def chromium() -> str:
    return require_tool("chromium")


@pytest.fixture(scope="session")
def pdftoppm() -> str:
    return require_tool("pdftoppm")


# ---- a small Dask cluster for the executor tests (swarmfit.runner): 2 single-threaded worker
# processes, no dashboard; one per test module that asks for it
@pytest.fixture(scope="module")
def dask_scheduler() -> str:
    import logging

    from distributed import LocalCluster

    from swarmfit.runner import NO_DASHBOARD

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      scheduler_kwargs=NO_DASHBOARD, silence_logs=logging.ERROR) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="session")
def cli_run():
    """``run(main, argv) -> (exit code, stdout, stderr)`` of a command line run in-process:
    for module-scoped fixtures that run a command once for several tests (capsys is per test)."""
    def run(main, argv):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([str(a) for a in argv])
        return code, out.getvalue(), err.getvalue()

    return run


# ---- expensive outputs made once per test run and shared by the xdist workers (the quick demos)
@pytest.fixture(scope="session")
def once_per_run(tmp_path_factory):
    """``make(name, build)``: the folder ``build(folder)`` filled, built once per test run.

    With pytest-xdist the workers share it: the first to ask builds it under a file lock and the
    others wait and reuse it, so an expensive fixture never runs twice in one run.
    """
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # the run's folder, above every worker's own

    def make(name: str, build) -> Path:
        folder = root / name
        with open(root / f"{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if not (folder / ".built").exists():
                shutil.rmtree(folder, ignore_errors=True)
                folder.mkdir(parents=True)
                build(folder)
                (folder / ".built").touch()
        return folder

    return make


# ---- real calibration photos: the 13 chessboard views (9x6 inner corners, 640x480) of OpenCV's
# sample data, shipped by Debian's opencv-doc; installed here when missing (apt-get, as root). The
# tests that use them skip, saying why, only when installing is impossible (not root, no apt-get).
OPENCV_DOC_DATA = Path("/usr/share/doc/opencv-doc/examples/data")
OPENCV_CHESSBOARDS = [f"left{k:02d}.jpg" for k in (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14)]


def _chessboard_files() -> list[Path]:
    files = [OPENCV_DOC_DATA / name for name in OPENCV_CHESSBOARDS]
    return files if all(f.is_file() for f in files) else []


@pytest.fixture(scope="session")
def opencv_chessboards() -> list[Path]:
    """The 13 ``left*.jpg`` chessboard photos of Debian's opencv-doc, installing it if needed."""
    if _chessboard_files():
        return _chessboard_files()
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        pytest.skip("the opencv-doc chessboard photos are missing and cannot be installed here "
                    "(needs root and apt-get: apt-get install opencv-doc)")
    with open(_LOCK, "w") as lock:  # two pytest workers: one apt-get at a time
        fcntl.flock(lock, fcntl.LOCK_EX)
        why = "" if _chessboard_files() else _install(["opencv-doc"])
    if why or not _chessboard_files():
        pytest.fail(f"opencv-doc could not be installed or lacks {OPENCV_DOC_DATA}/left*.jpg: {why or 'files missing'}")
    return _chessboard_files()


# ---- numpy's print options are process-wide: a library imported by one test (colour-science sets
# legacy="1.13", 12-digit floats) must not change what later tests in the same worker print or write
@pytest.fixture(autouse=True)
def _numpy_print_options_restored():
    import numpy as np

    before = np.get_printoptions()
    yield
    if np.get_printoptions() != before:
        np.set_printoptions(**before)
