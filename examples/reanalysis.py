"""Reanalysis with the Python API: fit a folder of strokes, compare two optimisers over 20 seeds,
plot the distribution of their final MSEs.

    python examples/reanalysis.py STROKES_DIR -o reanalysis.png     # your cloud CSVs
    python examples/reanalysis.py -o reanalysis.png                 # six synthetic strokes

Without a folder it writes six synthetic strokes (one per player of the golf paper's Table 2,
``puttstat.synth.study.synth_test_strokes``) into a temporary folder first.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from puttstat.cloud import read_cloud  # noqa: E402
from puttstat.fit import fit_stroke  # noqa: E402
from puttstat.optimiser_comparison import compare_optimisers  # noqa: E402
from puttstat.synth.study import synth_test_strokes  # noqa: E402


def fit_folder(folder: Path):
    """Fit every cloud CSV of ``folder``: one row per stroke with its MSE and Table 2 phases."""
    rows = []
    for path in sorted(folder.glob("*.csv")):
        fit = fit_stroke(read_cloud(path), seed=0)  # varpro: the exact least-squares optimum
        rows.append({"stroke": path.stem, "mse": fit.mse, **fit.phases})
    return rows


def compare(folder: Path, methods=("dpso", "pso"), runs: int = 20, max_evals: int = 2000):
    """``runs`` seeded runs of two optimisers on the first stroke at an equal evaluation budget
    (the golf paper's PSO and DPSO with its settings, Table 1; no MSE target: the fair comparison)."""
    first = sorted(folder.glob("*.csv"))[0]
    return compare_optimisers([first], methods=list(methods), runs=runs, target=None,
                              max_evals=max_evals, max_time=None, seed=0)


def plot(cmp, optimum: float, path: Path) -> Path:
    """Box plot with every run's final MSE, one box per method, against the least-squares optimum."""
    runs = cmp.fair_runs
    methods = list(dict.fromkeys(runs["method"]))
    fig, ax = plt.subplots(figsize=(5, 3.2), layout="constrained")
    ax.boxplot([runs.loc[runs["method"] == m, "mse"] for m in methods], tick_labels=methods)
    for i, m in enumerate(methods, start=1):
        values = runs.loc[runs["method"] == m, "mse"]
        ax.plot([i] * len(values), values, "o", alpha=0.4, ms=3)
    ax.axhline(optimum, ls="--", lw=1, color="grey", label="least-squares optimum (varpro)")
    ax.set_yscale("log")
    ax.set_ylabel("final MSE (cm$^2$)")
    ax.set_title(f"{len(runs) // len(methods)} seeded runs, {cmp.fair_max_evals} evaluations each")
    ax.legend(loc="lower right")
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", nargs="?", type=Path, help="folder of cloud CSVs (default: synthetic)")
    parser.add_argument("-o", "--output", type=Path, default=Path("reanalysis.png"))
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--max-evals", type=int, default=2000)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.folder
        if folder is None:
            folder = Path(tmp)
            synth_test_strokes(folder, n_per_player=1, seed=7)
        rows = fit_folder(folder)
        for row in rows:
            print(f"{row['stroke']:>10}  MSE {row['mse']:.3f} cm^2  backswing {row['backswing_frames']:.1f} "
                  f"frames  downswing {row['downswing_frames']:.1f} frames  impact {row['impact_speed']:.2f} m/s")
        cmp = compare(folder, runs=args.runs, max_evals=args.max_evals)
    columns = ["method", "runs", "median_mse", "q25", "q75", "min_mse", "median_nfev"]
    print(cmp.fair_summary[columns].to_string(index=False))
    print(f"figure: {plot(cmp, rows[0]['mse'], args.output)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
