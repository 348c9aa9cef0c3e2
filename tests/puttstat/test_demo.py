"""The demo from a normal (non-editable) install: the wheel ships puttstat's data
(Table 2 and the solved players, read with importlib.resources), and
``python -m puttstat demo --quick`` runs from another folder."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _run(cmd, **kwargs):
    r = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    return r


@pytest.mark.slow
def test_quick_demo_from_an_installed_wheel(tmp_path):
    wheels, target, elsewhere = tmp_path / "wheels", tmp_path / "site", tmp_path / "elsewhere"
    elsewhere.mkdir()
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT), "-w", str(wheels)])
    wheel = next(wheels.glob("swarmfit_toolkit-*.whl"))
    _run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)])
    assert (target / "puttstat" / "data" / "synth_players.json").is_file()
    env = {**os.environ, "PYTHONPATH": str(target), "OPENBLAS_NUM_THREADS": "1"}
    where = _run([sys.executable, "-c", "import puttstat; print(puttstat.__file__)"], cwd=elsewhere, env=env)
    assert Path(where.stdout.strip()).is_relative_to(target)   # the installed copy, not the checkout
    out = tmp_path / "demo"
    r = _run([sys.executable, "-m", "puttstat", "demo", "--quick", "-o", str(out)], cwd=elsewhere, env=env)
    assert "stroke  true  attributed" in r.stdout
    rows = [json.loads(ln) for ln in (out / "attribution.jsonl").read_text().splitlines() if ln.strip()]
    assert len(rows) == 2 and (out / "model").is_dir() and (out / "fits.jsonl").is_file()


def test_quick_demo_option_is_listed(capsys):
    from puttstat.cli import main

    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    assert "--quick" in capsys.readouterr().out
