"""Colour correction on real charts: ours against colour-science's ``matrix_colour_correction``.

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_colour_real.py            # 3 cameras x 4 illuminants
    python benchmarks/bench_colour_real.py --quick    # 3 cameras x 1 illuminant

The charts: camera RGB of the ColorChecker (BabelColor's average measured reflectances) through
colour-science's measured spectral sensitivities of three cameras (Nikon 5100, Sigma SDMerill,
Canon EOS 5D Mark II) under daylight (D65), tungsten (A), a fluorescent tube (FL2) and D50, with
seeded shot-like noise; the reference is each patch's colour under that light as linear sRGB
(Bradford adaptation to D65, unclipped: cyan is out of gamut), :func:`microcal.synth.colour.camera_chart`.

Every number is a leave-one-patch-out mean CIEDE2000 (each patch corrected by the matrix fitted
to the other 23, CIEDE2000 between the linear values) on the same patches:

- ours: ``fit_colour(M, R, "ciede2000", model="auto")`` (the model, and the least-squares or the
  CIEDE2000 fit, with the lowest leave-one-out error), beside our 3x3 least squares and our
  ``auto`` with least squares only;
- theirs: the best over colour-science's methods and their settings (Cheung 2004 with 3-22 terms,
  Finlayson 2015 of degree 1-4 with and without roots, Vandermonde of degree 1-4), chosen per
  chart by the same leave-one-out error.

Goal: ours <= theirs on every chart. Also printed: ``--encoding srgb8`` (the sRGB curve) against
the paper's power 2.2 on 8-bit encodings of the same charts, and PSO (seed 0) against the
closed form.
"""
from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

THEIR_SETTINGS = ([("Cheung 2004", {"terms": t}) for t in (3, 5, 7, 8, 10, 11, 14, 16, 17, 19, 20, 22)]
                  + [("Finlayson 2015", {"degree": d, "root_polynomial_expansion": root})
                     for d in (1, 2, 3, 4) for root in (True, False)]
                  + [("Vandermonde", {"degree": d}) for d in (1, 2, 3, 4)])


def _label(method: str, kw: dict) -> str:
    if method == "Finlayson 2015":
        return f"Finlayson {'root ' if kw['root_polynomial_expansion'] else ''}deg {kw['degree']}"
    return f"{method.split()[0]} {'terms' if 'terms' in kw else 'deg'} {next(iter(kw.values()))}"


def theirs_loo(M: np.ndarray, R: np.ndarray) -> tuple[float, str]:
    """colour-science's best leave-one-out mean CIEDE2000 over its methods and settings."""
    import colour

    from microcal.colour import delta_e00

    best = (np.inf, "")
    n = len(M)
    for method, kw in THEIR_SETTINGS:
        pred = np.empty_like(R)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            for i in range(n):
                keep = np.arange(n) != i
                pred[i] = colour.characterisation.colour_correction(M[i], M[keep], R[keep], method=method, **kw)
        if np.all(np.isfinite(pred)):
            best = min(best, (float(np.mean(delta_e00(R, pred))), _label(method, kw)))
    return best


def _encoding_ratio(chart) -> float:
    """Leave nothing out: mean CIEDE2000 of the 3x3 on 8-bit sRGB values decoded by the power 2.2
    over decoded by the sRGB curve (pixels decoded alike, against the true linear colours)."""
    from microcal.colour import delta_e00, encode_as, fit_colour, linearise

    m8, r8 = np.round(encode_as(chart.measured, "srgb8")), np.round(encode_as(chart.reference, "srgb8"))
    de = {}
    for enc in ("srgb8", "gamma2.2-8"):
        M, R = linearise(m8, enc), linearise(r8, enc)
        de[enc] = float(np.mean(delta_e00(chart.reference, M @ fit_colour(M, R, "pinv").ccm.T)))
    return de["gamma2.2-8"] / de["srgb8"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    from microcal.colour import fit_colour
    from microcal.synth.colour import CAMERAS, ILLUMINANTS, camera_chart
    from swarmfit.rng import child_seeds

    cases = [(cam, ill) for ill in (ILLUMINANTS[:1] if args.quick else ILLUMINANTS) for cam in CAMERAS]
    seeds = child_seeds(args.seed, "real charts", len(cases))
    print(f"leave-one-patch-out mean CIEDE2000, {len(cases)} charts (24 patches each)")
    print(f"  {'camera':<22}{'light':<6}{'3x3 LS':>8}{'auto LS':>9}{'ours':>8}  {'(model, fit)':<22}"
          f"{'theirs':>8}  {'(best setting)':<22}{'ours/theirs':>12}{'ours s':>8}{'theirs s':>9}")
    met, ratios, enc, pso_rows = 0, [], [], []
    for (cam, ill), seed in zip(cases, seeds):
        chart = camera_chart(cam, ill, seed=seed)
        M, R = chart.measured, chart.reference
        t0 = time.perf_counter()
        ours = fit_colour(M, R, "ciede2000", model="auto")
        t_ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        theirs, setting = theirs_loo(M, R)
        t_theirs = time.perf_counter() - t0
        ls3 = fit_colour(M, R, "trimmed").info["loo_delta_e00"]
        auto_ls = fit_colour(M, R, "trimmed", model="auto").info["loo_delta_e00"]
        loo = ours.info["loo_delta_e00"]
        met += loo <= theirs + 1e-9
        ratios.append(loo / theirs)
        fit = "CIEDE2000" if ours.method == "ciede2000" else "LS"
        print(f"  {cam:<22}{ill:<6}{ls3:8.3f}{auto_ls:9.3f}{loo:8.3f}  {ours.model + ', ' + fit:<22}"
              f"{theirs:8.3f}  {setting:<22}{loo / theirs:12.4f}{t_ours:8.2f}{t_theirs:9.2f}")
        enc.append(_encoding_ratio(chart))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pso = fit_colour(M, R, "pso", 1, seed=0)
        closed = fit_colour(M, R, "trimmed", 1)
        pso_rows.append((pso.loss / closed.loss, len(caught)))
    print(f"  ours <= theirs on {met}/{len(cases)} charts; ours/theirs median {np.median(ratios):.4f}, "
          f"range {min(ratios):.4f}-{max(ratios):.4f}")
    print(f"  goal ours <= theirs on every chart: {'met' if met == len(cases) else 'MISSED'}")
    print(f"srgb8 decoding: the paper's power 2.2 gives {min(enc):.3f}-{max(enc):.3f}x the sRGB curve's mean "
          f"CIEDE2000 (3x3, 8-bit values, {len(enc)} charts)")
    worse = sum(r > 1 + 1e-9 and not said for r, said in pso_rows)
    print(f"pso (seed 0, 1 outlier) loss / closed form's: {min(r for r, _ in pso_rows):.6f}-"
          f"{max(r for r, _ in pso_rows):.6f}; worse without a warning on {worse}/{len(pso_rows)} charts")
    return 0 if met == len(cases) and worse == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
