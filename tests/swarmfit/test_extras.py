"""Optional dependencies (issue 25 item 2): the core install fits a stroke and a calibration; a
command whose extra is missing says which ``pip install`` line to run, exit code 2.

Most tests hide the optional packages from a subprocess of this environment (an import hook:
fast); one builds the core wheel, installs it alone into a fresh venv and runs a fit there.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

from swarmfit.extras import EXTRAS, MissingExtraError, import_optional, install_line, require

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]

# a subprocess in which the optional packages cannot be imported, as if they were not installed
HIDE = textwrap.dedent("""
    import sys
    HIDDEN = set(sys.argv.pop(1).split(","))

    class Hidden:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in HIDDEN:
                raise ModuleNotFoundError(f"No module named {name!r}", name=name)
            return None

    sys.meta_path.insert(0, Hidden())
    import runpy
    sys.argv = sys.argv[1:]
    runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
""")


def _without(hidden, *argv, cwd):
    """Run ``python -m MODULE ARGS`` with the packages ``hidden`` unimportable."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", HIDE, ",".join(sorted(hidden)), *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_every_optional_module_belongs_to_an_extra_of_pyproject():
    extras = PYPROJECT["optional-dependencies"]
    assert set(EXTRAS.values()) <= set(extras)
    everything = extras["all"][0]
    assert all(name in everything for name in set(EXTRAS.values()))
    core = " ".join(PYPROJECT["dependencies"])
    for dist in ("av", "nlopt", "typst", "jinja2", "dask", "scikit-learn", "coco-experiment"):
        assert f'"{dist}' not in core and not any(r.startswith(dist) for r in PYPROJECT["dependencies"])


def test_a_missing_module_names_its_extra_and_install_line():
    with pytest.raises(MissingExtraError) as err:
        import_optional("sklearn_is_not_this", "a test")
    assert err.value.extra is None and "pip install sklearn_is_not_this" in str(err.value)
    assert str(MissingExtraError("av", "reading a video")).endswith(install_line("video"))
    assert isinstance(MissingExtraError("av", "x"), ValueError)      # a user's mistake: exit code 2
    require(["json", "os"], "a test")                               # present: nothing happens
    with pytest.raises(MissingExtraError, match="typst_not_here"):
        require(["json", "typst_not_here"], "a report")


def test_an_error_inside_a_present_package_is_not_reported_as_missing(tmp_path, monkeypatch):
    (tmp_path / "brokenpkg_x").mkdir()
    (tmp_path / "brokenpkg_x" / "__init__.py").write_text("import not_a_real_dependency_x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ModuleNotFoundError, match="not_a_real_dependency_x"):
        import_optional("brokenpkg_x", "a test")


@pytest.fixture(scope="module")
def stroke(tmp_path_factory):
    from puttstat.synth.study import write_synth_study

    folder = tmp_path_factory.mktemp("study")
    write_synth_study(folder, n_trials=2, seed=0)
    return folder, next(iter(sorted(folder.rglob("trial01.csv"))))


def test_the_core_fits_a_stroke_and_a_calibration_without_any_extra(stroke, tmp_path):
    hidden = set(EXTRAS)
    folder, csv = stroke
    fit = _without(hidden, "puttstat", "fit", str(csv), "--seed", "1", "--json", cwd=tmp_path)
    assert fit.returncode == 0, fit.stderr
    assert '"rmse' in fit.stdout or '"params' in fit.stdout
    script = tmp_path / "views.py"
    script.write_text(textwrap.dedent("""
        import imageio.v3 as iio
        from microcal.synth.camera import render_chessboard, synthetic_views
        for k, v in enumerate(synthetic_views(n_views=4, seed=5, noise_px=0.0)):
            iio.imwrite(f"view{k}.png", render_chessboard(v, supersample=1, seed=k))
    """))
    made = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300)
    assert made.returncode == 0, made.stderr
    views = sorted(str(p) for p in tmp_path.glob("view*.png"))
    cal = _without(hidden, "microcal", "calibrate", *views, "--target", "chessboard", "--grid", "6x9",
                   "-o", "camera.json", cwd=tmp_path)
    assert cal.returncode == 0, cal.stderr
    assert (tmp_path / "camera.json").is_file()


@pytest.mark.parametrize("hidden, argv, extra", [
    ("typst,jinja2", ["puttstat", "report", "STUDY", "-o", "r.pdf"], "report"),
    ("sklearn", ["puttstat", "study", "STUDY", "-o", "out"], "ml"),
    ("nlopt", ["swarmfit", "bench", "run", "-o", "out", "--methods", "nlopt:LN_NELDERMEAD", "--problems",
               "sphere-2", "--runs", "1", "--max-evals", "100"], "nlopt"),
    ("dask,distributed", ["swarmfit", "bench", "run", "-o", "out", "--methods", "pso", "--problems", "sphere-2",
                          "--runs", "2", "--max-evals", "100", "--executor", "dask"], "dask"),
    ("av", ["puttstat", "detect", "VIDEO", "-o", "out"], "video"),
])
def test_a_command_whose_extra_is_missing_says_which_pip_line_to_run(stroke, tmp_path, hidden, argv, extra):
    folder, _ = stroke
    video = tmp_path / "v.mp4"
    video.write_bytes(b"\x00" * 64)
    argv = [str(folder) if a == "STUDY" else str(video) if a == "VIDEO" else a for a in argv]
    out = _without(set(hidden.split(",")), *argv, cwd=tmp_path)
    assert out.returncode == 2, (out.returncode, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert lines[0].endswith(install_line(extra)), lines[0]
    assert not (tmp_path / "out").exists() and not (tmp_path / "r.pdf").exists()


_OFFLINE = ("Could not fetch", "NewConnectionError", "Temporary failure in name resolution", "Network is unreachable")
# nothing of this checkout on the path: it holds an .egg-info, and pip would take the project as installed
_CLEAN_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


def _run(*argv, cwd, timeout=900):
    return subprocess.run([str(a) for a in argv], cwd=cwd, env=_CLEAN_ENV, capture_output=True, text=True,
                          timeout=timeout)


def _pip(*args, cwd):
    """This environment's pip (``--python`` picks the target), so the fresh venv needs no pip of its own."""
    out = _run(sys.executable, "-m", "pip", "--disable-pip-version-check", *args, cwd=cwd)
    if out.returncode != 0 and any(s in out.stderr for s in _OFFLINE):
        pytest.skip(f"no package index reachable for pip ({out.stderr.strip().splitlines()[-1]})")
    assert out.returncode == 0, out.stderr[-2000:]
    return out


@pytest.mark.slow
def test_the_core_wheel_alone_in_a_fresh_venv_fits_a_stroke(stroke, tmp_path):
    """The wheel's core requirements only: no extra is installed, a fit works, a report says what to install."""
    _pip("wheel", "--quiet", "--no-deps", "-w", tmp_path / "dist", ROOT, cwd=tmp_path)
    wheel = next((tmp_path / "dist").glob("swarmfit_toolkit-*.whl"))
    venv = tmp_path / "venv"
    assert _run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=tmp_path).returncode == 0
    python, bin_ = venv / "bin" / "python", venv / "bin"
    _pip("--python", python, "install", "--quiet", "--no-compile", wheel, cwd=tmp_path)
    probe = "import importlib.util as u, sys; print(','.join(m for m in sys.argv[1:] if u.find_spec(m)))"
    present = _run(python, "-c", probe, *EXTRAS, cwd=tmp_path)
    assert present.returncode == 0 and present.stdout.strip() == "", \
        f"the core install brought optional packages: {present.stdout} {present.stderr}"
    folder, csv = stroke
    fit = _run(bin_ / "puttstat", "fit", csv, "--seed", "1", "--json", cwd=tmp_path, timeout=300)
    assert fit.returncode == 0, fit.stderr
    report = _run(bin_ / "puttstat", "report", folder, "-o", "r.html", cwd=tmp_path, timeout=300)
    assert report.returncode == 2 and report.stderr.strip().endswith(install_line("report")), report.stderr
