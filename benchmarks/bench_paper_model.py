"""Why the paper's model on one view stays above OpenCV's one-view RMS (issue 20, item 4's one-view goal).

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``; minutes)::

    python benchmarks/bench_paper_model.py              # 20 starts per fit
    python benchmarks/bench_paper_model.py --starts 5

On each of the 13 opencv-doc chessboard views (the corners of ``bench_calibration.py``), against
``cv2.calibrateCamera`` on that view alone:

* ``paper``: ``--model paper`` as it is (:func:`microcal.calibration.paper.fit_paper`: the
  paper's loss, in the corrected frame), its error in image pixels;
* ``image``: the same model fitted on the image-pixel error itself
  (:func:`microcal.calibration.beyond_paper.fit_image_error`) from the paper fit's optimum, then
  the best of ``--starts`` seeded starts, how many of them end within 1e-4 px of that best, and the
  relative gradient ``|J^T r| / (|J| |r|)`` there: if the optimiser stopped short of the optimum,
  the best start would be lower than the first; if the model cannot, every start ends at the same
  RMS;
* ``+p1p2``: the same, with Brown's decentring terms added to the correction (BEYOND THE PAPER).

Every number is measured in this run. Exit 0 (this is evidence, not a goal).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(argv: list[str] | None = None) -> int:
    from bench_calibration import VIEWS, _corners, _opencv, _photos

    from microcal.calibration.beyond_paper import fit_image_error

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=20, help="starts per fit (the first: the paper fit's optimum)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    objects, images = _corners(_photos())
    size, t0 = (640, 480), time.perf_counter()
    ratios = {"paper": [], "image": [], "+p1p2": []}
    for k, (o, q) in enumerate(zip(objects, images)):
        cv = _opencv([o], [q], size)[0]
        plain = fit_image_error(o, q, size, n_starts=args.starts, seed=args.seed)
        tang = fit_image_error(o, q, size, tangential=True, n_starts=args.starts, seed=args.seed)
        same = int(np.sum(np.abs(plain.start_rms_px - plain.rms_px) < 1e-4))
        ratios["paper"].append(plain.paper_rms_px / cv)
        ratios["image"].append(plain.rms_px / cv)
        ratios["+p1p2"].append(tang.rms_px / cv)
        print(f"  {VIEWS[k]}: OpenCV {cv:.4f} px; paper {plain.paper_rms_px:.4f} ({plain.paper_rms_px / cv:.3f}); "
              f"image error from it {plain.from_paper_rms_px:.4f}, best of {args.starts} starts {plain.rms_px:.4f} "
              f"({plain.rms_px / cv:.3f}; {same} starts end there; gradient {plain.gradient:.1e}); "
              f"+p1p2 {tang.rms_px:.4f} ({tang.rms_px / cv:.3f})", flush=True)
    for name, r in ratios.items():
        r = np.array(r)
        over = [VIEWS[k] for k in np.flatnonzero(r > 1.1)]
        print(f"{name}: worst ratio {r.max():.3f}, mean {r.mean():.3f}; over 1.1: {', '.join(over) or 'none'}")
    print(f"{time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
