"""Lens-distortion benchmark: fit time and error of LM, CMA-ES and the paper's PSO, and
dot detection on a rendered 1920x1080 chart.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_distortion.py            # PSO with Table 9's 25,000 cycles
    python benchmarks/bench_distortion.py --quick    # PSO with 2,000 cycles

Every number is measured in this run, on the paper's synthetic test (section 6.4.1): a
19x19 dot chart with random perspective and radial distortion within Table 10's ranges,
optical centre (4, -5), detection noise 0.05 px (:mod:`microcal.synth.distortion`).

(a) **Fits** on the detected points (:func:`microcal.distortion.fit_distortion`): ``lm``
    (analytic Jacobian; the anchor), ``lm-fd`` (finite differences), ``cma`` (CMA-ES in
    Table 10's box) and ``pso`` (Table 9: 50 particles, c1 = 2, c2 = 0.2, w = 0.9, 20 %
    clamp); time, evaluations, loss, maximum and mean pixel error beside the paper's
    0.22-0.28 and 0.08-0.09 px.
(b) **Detection + fit** from the rendered image: all 361 dots found and ordered
    (:func:`microcal.distortion.dots.detect_grid`), the reference grid fitted, then ``lm``; best of 3.

Goals (exit 1 if missed): ``lm`` max error <= 0.25 px and mean <= 0.08 px; detection and
fit together under 1 s.
"""
from __future__ import annotations

import argparse

import numpy as np
from timing import best_of

GOAL_DETECT_FIT_S = 1.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    pso_iter = 2000 if args.quick else 25_000

    from microcal.distortion import fit_distortion
    from microcal.distortion.dots import detect_grid, fit_reference_grid
    from microcal.synth.distortion import render_grid_image, synthetic_grid
    from swarmfit.study import blas_one_thread

    g = synthetic_grid(19, 19, 50.0, seed=args.seed, noise_px=0.05)
    print("(a) 19x19 chart, optical centre (4, -5), noise 0.05 px; paper: max 0.22-0.28, mean 0.08-0.09 px")
    print(f"    {'method':<16}{'time_s':>9}{'x lm':>8}{'nfev':>10}{'loss':>10}{'max_px':>9}{'mean_px':>9}")
    fits = {}
    with blas_one_thread():
        fit_distortion(g.detected, g.reference, g.size)                     # warm the imports
        for name, kw in (("lm", {}), ("lm-fd", {}), ("cma", {"seed": args.seed}),
                         (f"pso ({pso_iter})", {"seed": args.seed, "max_iter": pso_iter})):
            method = name.split()[0]
            t, fit = best_of(lambda: fit_distortion(g.detected, g.reference, g.size, method=method, **kw),
                              3 if method.startswith("lm") else 1)
            fits[name] = (t, fit)
        anchor = fits["lm"][0]
        for name, (t, f) in fits.items():
            print(f"    {name:<16}{t:9.3f}{t / anchor:8.1f}{f.nfev:10d}{f.loss:10.4f}{f.max_px_error:9.3f}"
                  f"{f.mean_px_error:9.3f}")

        image = render_grid_image(g, seed=args.seed)

        def detect_and_fit():
            grid = detect_grid(image, 19, 19)
            ref = fit_reference_grid(grid)
            return grid, fit_distortion(grid.reshape(-1, 2), ref.reshape(-1, 2), g.size)

        t_det, grid = best_of(lambda: detect_grid(image, 19, 19))
        t_all, (grid, fit) = best_of(detect_and_fit)
    err = np.hypot(*(grid.reshape(-1, 2) - g.exact).T)
    print(f"(b) rendered 1920x1080 chart: {grid.shape[0] * grid.shape[1]} dots ordered, detection "
          f"{t_det:.3f} s, detection + reference + lm fit {t_all:.3f} s; dot error vs truth max "
          f"{err.max():.3f} px, mean {err.mean():.3f} px; fit max {fit.max_px_error:.3f} px")
    lm = fits["lm"][1]
    ok_fit = lm.max_px_error <= 0.25 and lm.mean_px_error <= 0.08
    ok_time = t_all < GOAL_DETECT_FIT_S
    print(f"    goal lm max <= 0.25 px and mean <= 0.08 px: {'met' if ok_fit else 'MISSED'}; "
          f"detection + fit under {GOAL_DETECT_FIT_S:.0f} s: {'met' if ok_time else 'MISSED'}")
    return 0 if ok_fit and ok_time else 1


if __name__ == "__main__":
    raise SystemExit(main())
