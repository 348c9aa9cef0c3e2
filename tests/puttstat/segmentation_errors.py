"""Start errors (frames, found - true) of the segmentation on the test sessions (issue 10).

Run from the repository root: ``python tests/puttstat/segmentation_errors.py`` (about 4 min).
Track sessions: the ones of test_cloud.py::test_sessions_many_seeds_players_noise_and_gaps
(6 seeds x 2 camera sides, 7 strokes of all six players, rests 0.08-2 s, 5 % missing
frames) at noise 0.17 and 0.4 px; rendered sessions: those of test_detect.py (h264 seeds 11
and 21, PNG frames seed 12). Not collected by pytest (no ``test_`` prefix).
"""
import pathlib
import sys
import tempfile

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from _synthcache import session, session_video  # noqa: E402

from puttstat.cloud import find_strokes  # noqa: E402
from puttstat.detect import DetectorSettings, detect_video  # noqa: E402


def summary(name, e):
    e = np.asarray(e)
    print(f"{name}: n={e.size} within+-3={np.mean(np.abs(e) <= 3):.3f} min={e.min()} max={e.max()} "
          f"median|e|={np.median(np.abs(e)):.1f} counts={dict(zip(*np.unique(e, return_counts=True)))}")
for sd in (0.17, 0.4):
    errs = []
    for d in (1, -1):
        for seed in range(6):
            tr = session(seed, 7, first_rest_s=0.1 * np.random.default_rng(seed).random(), direction=d)
            rng = np.random.default_rng(100 * seed + int(10 * sd))
            y = tr.x_px + rng.normal(0, sd, tr.x_px.size)
            y[rng.choice(y.size, int(0.05 * y.size), replace=False)] = np.nan
            s = find_strokes(y, fps=210)
            assert len(s) == len(tr.start_frames)
            errs += (np.array([x.start_frame for x in s]) - tr.start_frames).tolist()
    summary(f"tracks sd={sd} (12 sessions x 7 strokes)", errs)
root = pathlib.Path(tempfile.mkdtemp())
allr = []
for seed, kw in ((11, dict(first_rest_s=0.02)), (12, dict(png=True, n_strokes=6, first_rest_s=0.09)), (21, dict(n_strokes=6))):
    v = session_video(root, seed, **kw)
    t = detect_video(v.path, DetectorSettings(roi=v.roi, rgb_min=v.rgb_min, rgb_max=v.rgb_max), fps=210)
    ok = t.detected
    s = find_strokes(t.x_px, fps=210)
    e = np.array([x.start_frame for x in s]) - v.trajectory.start_frames
    allr += e.tolist()
    print(f"rendered seed {seed} {'png' if kw.get('png') else 'h264'}: rms={np.sqrt(np.mean((t.x_px[ok]-v.x_px[ok])**2)):.3f} px, "
          f"players={v.trajectory.players}, rests_s={[round(r, 2) for r in v.trajectory.rest_s]}, errors={e.tolist()}")
summary("rendered (3 sessions, 19 strokes)", allr)
