"""Camera calibration benchmark: ``microcal calibrate``'s fit against ``cv2.calibrateCamera`` (issue 20, item 4).

Run alone (``make bench`` runs it through ``benchmarks/run_all.py``)::

    python benchmarks/bench_calibration.py             # photos + 200 synthetic sets
    python benchmarks/bench_calibration.py --quick     # photos + 40 synthetic sets

Every number is measured in this run:

* **Photos**: the 13 chessboard views (9x6 inner corners, 640x480) of OpenCV's sample data, from
  Debian's ``opencv-doc`` (``/usr/share/doc/opencv-doc/examples/data/left*.jpg``; installed with
  apt-get when missing and possible). The corners are detected once
  (:func:`microcal.calibration.targets.detect_target`) and both fits get the same corners: ours
  (:func:`microcal.calibration.fit.fit_camera`: Zhang's start, our Levenberg-Marquardt) and
  ``cv2.calibrateCamera`` (default flags: k1, k2, p1, p2, k3). Goals: overall RMS <= 1.05x
  OpenCV's, fx and fy within 1 px, cx and cy within 2 px, the 13 views calibrated in under 1 s
  (median of 3 timings of what ``microcal calibrate`` does after detection: the fit, its standard
  errors and the 13 leave-one-view-out refits; the CPU time and the load average are printed
  beside it); each view alone, with both models (the pinhole
  camera and the paper's 15-parameter model, :func:`microcal.calibration.paper.fit_paper`, its
  error in image pixels): RMS <= 1.1x OpenCV's one-view RMS.
* **Coverage**: synthetic sets with a known camera (:func:`microcal.synth.camera.synthetic_views`:
  8 views, 0.2 px noise, random poses; one seed per set): the 90 % intervals ``+-1.645 SE`` of
  fx, fy, cx, cy, k1, k2, p1, p2, k3 (standard errors from ``J^T J``) should cover the truth in
  85-95 % of the cases (all intrinsics pooled; per intrinsic printed too); and the 90 % posterior
  intervals of :func:`microcal.calibration.posterior.camera_posterior` (emcee seeded from the fit,
  a fixed step budget) on smaller sets (3 views of 4x5 points, tangential terms and k3 held), whose
  cost is minutes: 40 sets by default, none with ``--quick``.

Exit 1 when a goal is missed (the time goal is not enforced with ``--quick``).
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

DATA = Path("/usr/share/doc/opencv-doc/examples/data")
VIEWS = [f"left{k:02d}.jpg" for k in (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14)]
GOALS = {"rms_ratio": 1.05, "focal_px": 1.0, "centre_px": 2.0, "time_s": 1.0, "view_ratio": 1.1,
         "coverage": (0.85, 0.95)}
Z90 = 1.6448536269514722


def _photos() -> list[Path]:
    files = [DATA / v for v in VIEWS]
    if not all(f.is_file() for f in files) and os.geteuid() == 0 and shutil.which("apt-get"):
        env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
        for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "opencv-doc"]):
            subprocess.run(cmd, capture_output=True, env=env, timeout=900)
    missing = [f for f in files if not f.is_file()]
    if missing:
        sys.exit(f"bench_calibration: {missing[0]} missing: apt-get install opencv-doc")
    return files


def _corners(files):
    from microcal.calibration.targets import detect_target, read_view

    dets = [detect_target(read_view(f), "chessboard", 6, 9) for f in files]
    if any(d is None for d in dets):
        sys.exit("bench_calibration: a chessboard was not found in "
                 + ", ".join(str(f) for f, d in zip(files, dets) if d is None))
    return [d.object_points for d in dets], [d.image_points for d in dets]


def _opencv(objects, images, size):
    import cv2

    rms, K, dist, _, _ = cv2.calibrateCamera([o.astype(np.float32) for o in objects],
                                             [q.astype(np.float32) for q in images], size, None, None)
    return rms, K, dist.ravel()


def _many_views(objects, images, size) -> list[str]:
    from microcal.calibration.fit import fit_camera, leave_one_view_out

    times, fit_times, cpu = [], [], []
    for _ in range(3):                      # what microcal calibrate does after detection
        t0, c0 = time.perf_counter(), time.process_time()
        fit = fit_camera(objects, images, size)
        fit.standard_errors
        fit_times.append(time.perf_counter() - t0)
        leave_one_view_out(fit, objects, images)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    t0 = time.perf_counter()
    rms, K, dist = _opencv(objects, images, size)
    cv_time = time.perf_counter() - t0
    ours = [fit.camera_matrix[0, 0], fit.camera_matrix[1, 1], fit.camera_matrix[0, 2], fit.camera_matrix[1, 2]]
    theirs = [K[0, 0], K[1, 1], K[0, 2], K[1, 2]]
    d = np.abs(np.subtract(ours, theirs))
    t = float(np.median(times))
    print(f"13 views: RMS ours {fit.rms_px:.4f} px, OpenCV {rms:.4f} px, ratio {fit.rms_px / rms:.4f} "
          f"(goal <= {GOALS['rms_ratio']})")
    pairs = zip(("fx", "fy", "cx", "cy"), ours, theirs)
    print("          " + ", ".join(f"{n} {a:.3f} vs {b:.3f}" for n, a, b in pairs))
    print(f"          |dfx| {d[0]:.4f}, |dfy| {d[1]:.4f} px (goal <= {GOALS['focal_px']}), |dcx| {d[2]:.4f}, "
          f"|dcy| {d[3]:.4f} px (goal <= {GOALS['centre_px']})")
    print(f"          dist ours {np.round(fit.dist_coeffs, 5).tolist()}, OpenCV {np.round(dist, 5).tolist()}")
    print(f"          time ours {t * 1000:.1f} ms: fit and standard errors {np.median(fit_times) * 1000:.1f} ms, "
          f"then the 13 leave-one-view-out refits (median of 3; goal < {GOALS['time_s'] * 1000:.0f} ms; CPU time "
          f"{np.median(cpu) * 1000:.1f} ms; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print(f"          OpenCV {cv_time * 1000:.1f} ms (its fit alone); {fit.n_iter} LM iterations")
    missed = []
    if fit.rms_px > GOALS["rms_ratio"] * rms:
        missed.append("overall RMS ratio")
    if max(d[:2]) > GOALS["focal_px"]:
        missed.append("fx/fy")
    if max(d[2:]) > GOALS["centre_px"]:
        missed.append("cx/cy")
    return missed, t


def _one_view_each(objects, images, size) -> list[str]:
    """Each view alone, both models (the pinhole camera, the paper's 15-parameter model as
    ``microcal distortion`` fits it), against ``cv2.calibrateCamera`` on that view."""
    from microcal.calibration.fit import fit_camera
    from microcal.calibration.paper import fit_paper

    ratios = {"pinhole": [], "paper": []}
    for k, (o, q) in enumerate(zip(objects, images)):
        theirs = _opencv([o], [q], size)[0]
        ours = {"pinhole": fit_camera([o], [q], size).rms_px, "paper": fit_paper([o], [q], size).rms_px}
        for m, v in ours.items():
            ratios[m].append(v / theirs)
        print(f"  {VIEWS[k]}: one-view RMS OpenCV {theirs:.4f} px, pinhole {ours['pinhole']:.4f} "
              f"({ours['pinhole'] / theirs:.4f}), paper {ours['paper']:.4f} ({ours['paper'] / theirs:.4f})")
    missed = []
    for m, r in ratios.items():
        over = [VIEWS[k] for k, v in enumerate(r) if v > GOALS["view_ratio"]]
        print(f"one view each, {m}: worst ratio {max(r):.4f}, mean {np.mean(r):.4f} (goal <= {GOALS['view_ratio']} "
              f"on every view){'; over it: ' + ', '.join(over) if over else ''}")
        if over:
            missed.append(f"one-view RMS ratio ({m})")
    return missed


def _coverage(n_sets: int, seed: int) -> list[str]:
    from microcal.calibration.fit import fit_camera
    from microcal.synth.camera import synthetic_views
    from swarmfit.rng import spawn_seeds

    names = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
    hits = np.zeros((n_sets, len(names)), bool)
    for i, s in enumerate(spawn_seeds(seed, n_sets)):
        views = synthetic_views(n_views=8, seed=s, noise_px=0.2)
        fit = fit_camera([v.object_points for v in views], [v.image_points for v in views], views[0].size)
        se = fit.standard_errors
        truth = views[0].intrinsics
        hits[i] = [abs(fit.intrinsics[j] - truth[j]) <= Z90 * se[n] for j, n in enumerate(names)]
    pooled = hits.mean()
    lo, hi = GOALS["coverage"]
    # the spread of a pooled share over correlated intrinsics: a binomial over the sets is the honest floor
    spread = np.sqrt(pooled * (1 - pooled) / n_sets)
    print(f"coverage of the 90 % intervals (+-1.645 SE from J^T J) over {n_sets} synthetic sets "
          f"(8 views, 0.2 px noise, seed {seed}): pooled {pooled:.3f} (+-{spread:.3f}, goal {lo}-{hi})")
    print("          " + ", ".join(f"{n} {h:.3f}" for n, h in zip(names, hits.mean(0))))
    return [] if lo <= pooled <= hi else ["coverage"]


def _posterior_coverage(n_sets: int, seed: int, steps: int) -> list[str]:
    from microcal.calibration.fit import fit_camera
    from microcal.calibration.posterior import camera_posterior
    from microcal.synth.camera import synthetic_views
    from swarmfit.rng import child_seeds

    names = ("fx", "fy", "cx", "cy", "k1", "k2")
    hits, converged, t0 = np.zeros((n_sets, len(names)), bool), 0, time.perf_counter()
    for i, s in enumerate(child_seeds(seed, "posterior", n_sets)):
        views = synthetic_views(n_views=3, seed=s, rows=4, cols=5, noise_px=0.2)
        objects, images = [v.object_points for v in views], [v.image_points for v in views]
        fit = fit_camera(objects, images, views[0].size, fix=["tangential", "k3"])
        post = camera_posterior(fit, objects, images, seed=s, max_time=None, max_steps=steps)
        truth = views[0].intrinsics
        hits[i] = [post.intervals[n][0] <= truth[j] <= post.intervals[n][1] for j, n in enumerate(names)]
        converged += post.converged
    pooled = hits.mean()
    spread = np.sqrt(pooled * (1 - pooled) / n_sets)
    lo, hi = GOALS["coverage"]
    print(f"coverage of the 90 % posterior intervals (emcee, {steps} steps) over {n_sets} synthetic sets (3 views "
          f"of 4x5 points, 0.2 px noise, tangential and k3 held): pooled {pooled:.3f} (+-{spread:.3f}, "
          f"goal {lo}-{hi}); {converged} of {n_sets} chains converged; {time.perf_counter() - t0:.0f} s")
    print("          " + ", ".join(f"{n} {h:.3f}" for n, h in zip(names, hits.mean(0))))
    return [] if lo <= pooled <= hi else ["posterior coverage"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sets", type=int, default=None, help="synthetic sets of the coverage check")
    ap.add_argument("--posterior-sets", type=int, default=None,
                    help="synthetic sets of the posterior's coverage check (default 40; 0 with --quick)")
    ap.add_argument("--posterior-steps", type=int, default=1500, help="emcee steps per posterior")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    objects, images = _corners(_photos())
    size = (640, 480)
    missed, t = _many_views(objects, images, size)
    if t >= GOALS["time_s"] and not args.quick:
        missed.append("time")
    missed += _one_view_each(objects, images, size)
    missed += _coverage(args.sets or (40 if args.quick else 200), args.seed)
    n_post = args.posterior_sets if args.posterior_sets is not None else (0 if args.quick else 40)
    if n_post:
        missed += _posterior_coverage(n_post, args.seed, args.posterior_steps)
    print("goals met" if not missed else f"goals missed: {', '.join(missed)}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
