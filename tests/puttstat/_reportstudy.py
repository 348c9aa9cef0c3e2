"""A small saved study for the report tests, made once per test process by the real
command line: ``puttstat study`` (3 players x 4 trials, posteriors), then
``compare-optimisers --json`` and ``compare-models --json`` saved into the model folder."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

PY = [sys.executable, "-c", "import sys; from puttstat.cli import main; sys.exit(main())"]
_CACHE: dict = {}


def _cli(args: list[str], stdout=None) -> None:
    proc = subprocess.run(PY + args, stdout=stdout if stdout is not None else subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
    assert proc.returncode == 0, proc.stderr


def saved_study(root: Path) -> Path:
    """The model folder (``root/model``), with the optimiser and model comparisons saved."""
    if "model" in _CACHE:
        return _CACHE["model"]
    from puttstat.synth.study import write_synth_study

    data = root / "study"
    write_synth_study(data, n_trials=4, variation=0.10, seed=11, players=["P1", "P3", "P5"])
    model = root / "model"
    _cli(["study", str(data), "-o", str(model), "--seed", "3", "--workers", "1"])
    strokes = [str(data / "P1" / "trial01.csv"), str(data / "P3" / "trial02.csv")]
    # --max-time 600 never binds: every run stops at the target or the budget (with 1 s, a
    # Nelder-Mead run on a loaded machine stopped after one evaluation), so the saved
    # comparison is the same on every machine
    with open(model / "compare_optimisers.json", "w") as fh:
        _cli(["compare-optimisers", *strokes, "--methods", "varpro,nelder-mead", "--runs", "2",
              "--max-time", "600", "--max-evals", "1500", "--json"], stdout=fh)
    with open(model / "compare_models.json", "w") as fh:
        for s in strokes:
            _cli(["compare-models", s, "--criterion", "bic", "--max-components", "3", "--seed", "1", "--json"],
                 stdout=fh)
    _CACHE["model"] = model
    return model


#: the section headings every report has
HEADINGS = ("Attribution", "Unknown players", "Signatures", "Posterior diagnostics", "Optimiser comparison",
            "Model comparison", "Data", "Trial fits", "Outliers", "Average trajectories", "Appendix: every trial",
            "Appendix: run metadata")
