"""benchmarks/pyswarms_anchor.py: the pyswarms anchor runs leave no report.log (or anything
else) in the working folder, and the process's logging is as before."""
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

# not imported here: importing pyswarms already writes report.log into the current folder
pytestmark = pytest.mark.skipif(importlib.util.find_spec("pyswarms") is None,
                                reason="pyswarms (the bench extra) is not installed")

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
CHECK = """
import json, logging, sys
handlers = list(logging.getLogger().handlers)
{call}
print(json.dumps({{"same_handlers": logging.getLogger().handlers == handlers,
                   "pyswarms_loaded": "pyswarms" in sys.modules}}))
"""
CALLS = {
    "bench_engine": "import bench_engine; bench_engine.pyswarms_run(seed=0, particles=10, iters=3)",
    "bench_rastrigin": "import bench_rastrigin; bench_rastrigin.pyswarms_trial((0, 3, 10, 3, (1, 3)))",
    "helper": ("import numpy as np; from pyswarms_anchor import isolated_pyswarms\n"
               "with isolated_pyswarms() as ps:\n"
               "    opt = ps.single.GlobalBestPSO(n_particles=8, dimensions=2,"
               " options={'c1': 0.5, 'c2': 0.3, 'w': 0.9})\n"
               "    opt.optimize(lambda X: (X ** 2).sum(1), iters=3, verbose=False)"),
}


@pytest.mark.parametrize("name", sorted(CALLS))
def test_pyswarms_runs_write_nothing_into_the_working_folder(name, tmp_path):
    checkout_log = BENCH.parent / "report.log"
    had_log = checkout_log.exists()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(BENCH), os.environ.get("PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, "-c", CHECK.format(call=CALLS[name])], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert list(tmp_path.iterdir()) == []  # no report.log where it ran
    assert checkout_log.exists() == had_log
    state = json.loads(r.stdout.strip().splitlines()[-1])
    assert state == {"same_handlers": True, "pyswarms_loaded": True}
    assert "INFO" not in r.stderr  # pyswarms' INFO lines kept off stderr


def test_pyswarms_is_imported_only_through_the_helper():
    for path in BENCH.glob("*.py"):
        text = path.read_text()
        if path.name != "pyswarms_anchor.py":
            assert "import pyswarms" not in text, path.name
