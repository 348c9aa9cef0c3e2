"""The size bound of a study report (issue 23 item 3: putting.html <= 3 MB for a 6 x 30 study).

Of the demo's 180-trial report (2.95 MB), the appendix's six figures of 30 trial panels are the
part that grows with the study (1.42 MB, 7.9 KB a trial); the rest measured 1.54 MB. The test draws
one such figure from 30 strokes of the demo's size (165 points, 200 posterior draws) and bounds it
at 1/6 of what the rest leaves of 3 MB; drawn as vectors (before issue 23) it was over 1 MB.
"""
import numpy as np

from puttstat.report_figures import trial_panels
from puttstat.signature import model_curve
from reports.style import style

#: the rest of the demo's 180-trial report (measured), and the bound
REST_MB, BOUND_MB = 1.54, 3.0


def _strokes(n: int = 30, points: int = 165, draws: int = 200):
    rng = np.random.default_rng(5)
    out = []
    for k in range(n):
        params = np.array([20.0, 0.005, 1.7, 35.0, 0.017, -2.4, 8.0, 0.045, 0.5]) * rng.uniform(0.9, 1.1, 9)
        frames = np.arange(points, dtype=float)
        x = model_curve(params.reshape(-1, 3), frames) + rng.normal(0, 0.8, points)
        out.append({"label": f"trial{k + 1:02d} (0.{k + 10})", "frames": frames, "x_cm": x, "params": params,
                    "draws": params * rng.normal(1, 0.002, (draws, 9))})
    return out


def test_a_figure_of_30_trial_panels_fits_the_3_mb_budget():
    with style():
        fig = trial_panels(_strokes(), "Every trial of P1 (30).", ncols=5, panel_height=1.3, marker_size=1.2,
                           shared=True)
    mb = len(fig.svg.encode()) / 1e6
    assert mb <= (BOUND_MB - REST_MB) / 6, mb
    assert fig.svg.count("<image") == 1  # the points, curves and bands of all 30 panels: one image
