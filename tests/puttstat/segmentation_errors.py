"""Start errors (frames, found - true) of the segmentation on the test sessions (issue 10),
and what two oracles reach on the same noisy tracks.

Run from the repository root: ``python tests/puttstat/segmentation_errors.py [SEEDS]``
(about 1-2 min; ``SEEDS`` track seeds per camera side, default 24, the sessions of
test_cloud.py::test_sessions_many_seeds_players_noise_and_gaps: 7 strokes of all six
players, rests 0.08-2 s, first rest 0.01-0.1 s, 5 % missing frames, at noise 0.17 and
0.4 px; ``--no-video`` skips the rendered ones). Rendered sessions: those of
test_detect.py (h264 seeds 11 and 21, PNG frames seed 12). Not collected by pytest (no
``test_`` prefix).

The truth is the session's start frame: the last address frame, which is the model
curve's ``t = 0`` (``x(0) = 0``; :func:`puttstat.synth.video.session_trajectory`), the
fit's frame 0. The oracles bound what any estimator can do from the noisy frames:

* *shape oracle*: knows each stroke's true curve and fits only its onset frame and the
  address level (least squares over the rest and the stroke up to the follow-through's
  peak): the error left by the noise alone;
* *frequency oracle*: knows the three true frequencies but not the amplitudes and
  phases (a rest, then any curve of those frequencies, continuous at the onset, fitted
  by least squares): what the stroke model itself identifies when the shape must be
  estimated from the same data, as a start estimator must.
"""
import pathlib
import sys
import tempfile

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _synthcache import first_rest_s, session, session_video  # noqa: E402

from puttstat.detect import DetectorSettings, detect_video  # noqa: E402
from puttstat.segmentation import find_strokes  # noqa: E402
from puttstat.synth.players import stroke_window  # noqa: E402


def summary(name, e):
    e = np.asarray(e)
    print(f"{name}: n={e.size} within+-3={np.mean(np.abs(e) <= 3):.3f} min={e.min()} max={e.max()} "
          f"median|e|={np.median(np.abs(e)):.1f} counts={ {int(k): int(v) for k, v in zip(*np.unique(e, return_counts=True))} }")


def _window(tr, i, y):
    """Frames of stroke ``i`` for the oracles: up to 40 rest frames before the start, the
    stroke to the follow-through's peak; onset candidates within 20 frames of the truth."""
    start = tr.start_frames[i]
    rest = max(1, int(round(tr.rest_s[i] * tr.fps)))
    peak = start + int(stroke_window(tr.params[i], tail_frames=15)) - 15
    t = np.arange(start - min(rest - 1, 40), peak + 1)
    ok = np.isfinite(y[t])
    return t[ok], y[t[ok]] - tr.address_px[i], np.arange(max(t[0], start - 20), start + 21)


def shape_oracle(tr, i, y, direction):
    """Onset of the known curve (shifted by whole frames) and a free address level."""
    t, y, taus = _window(tr, i, y)
    start = tr.start_frames[i]
    shape = tr.x_px[start:start + 400] - tr.x_px[start]
    h = t[None, :] - taus[:, None]
    s = np.where(h > 0, shape[np.clip(h, 0, shape.size - 1)], 0.0)
    level = np.mean(y[None] - s, axis=1)
    sse = np.sum((y[None] - s - level[:, None]) ** 2, axis=1)
    return int(taus[np.argmin(sse)]) - start


def frequency_oracle(tr, i, y):
    """Onset of a rest followed by a sum of sinusoids of the true frequencies (amplitudes
    and phases free), continuous at the onset."""
    t, y, taus = _window(tr, i, y)
    b = np.asarray(tr.params[i])[1::3]
    tt = (t - tr.start_frames[i]).astype(float)
    sse = []
    for tau in (taus - tr.start_frames[i]).astype(float):
        rows = np.where(tt[:, None] <= tau, tau, tt[:, None]) * b[None, :]
        a = np.hstack([np.sin(rows), np.cos(rows)])       # rest rows repeat the onset's value
        coef, *_ = np.linalg.lstsq(a, y, rcond=None)
        sse.append(float(np.sum((y - a @ coef) ** 2)))
    return int(taus[int(np.argmin(sse))]) - tr.start_frames[i]


n_seeds = int(next((a for a in sys.argv[1:] if a.isdigit()), 24))
for sd in (0.17, 0.4):
    errs, shape_errs, freq_errs = [], [], []
    for d in (1, -1):
        for seed in range(n_seeds):
            tr = session(seed, 7, first_rest_s=first_rest_s(seed), direction=d)
            rng = np.random.default_rng(100 * seed + int(10 * sd))
            y = tr.x_px + rng.normal(0, sd, tr.x_px.size)
            y[rng.choice(y.size, int(0.05 * y.size), replace=False)] = np.nan
            s = find_strokes(y, fps=210)
            if len(s) != len(tr.start_frames):
                print(f"  seed {seed} side {d} sd {sd}: {len(s)} strokes found of {len(tr.start_frames)}: "
                      f"found {[x.start_frame for x in s]}, true {tr.start_frames}")
            else:
                errs += (np.array([x.start_frame for x in s]) - tr.start_frames).tolist()
            for i in range(len(tr.start_frames)):
                shape_errs.append(shape_oracle(tr, i, y, d))
                freq_errs.append(frequency_oracle(tr, i, y))
    label = f"tracks sd={sd} ({n_seeds} seeds x 2 sides x 7 strokes)"
    summary(label, errs)
    summary(f"  shape oracle (knows the true curve), {label}", shape_errs)
    summary(f"  frequency oracle (knows the true frequencies), {label}", freq_errs)
if "--no-video" in sys.argv:
    sys.exit(0)
root = pathlib.Path(tempfile.mkdtemp())
allr = []
for seed, kw in ((11, dict(first_rest_s=0.02)), (12, dict(png=True, n_strokes=6, first_rest_s=0.09)),
                 (21, dict(n_strokes=6))):
    v = session_video(root, seed, **kw)
    t = detect_video(v.path, DetectorSettings(roi=v.roi, rgb_min=v.rgb_min, rgb_max=v.rgb_max), fps=210)
    ok = t.detected
    s = find_strokes(t.x_px, fps=210)
    e = np.array([x.start_frame for x in s]) - v.trajectory.start_frames
    allr += e.tolist()
    print(f"rendered seed {seed} {'png' if kw.get('png') else 'h264'}: "
          f"rms={np.sqrt(np.mean((t.x_px[ok] - v.x_px[ok]) ** 2)):.3f} px, players={v.trajectory.players}, "
          f"rests_s={[round(r, 2) for r in v.trajectory.rest_s]}, errors={e.tolist()}")
summary("rendered (3 sessions, 19 strokes)", allr)
