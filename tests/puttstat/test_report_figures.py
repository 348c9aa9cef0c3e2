"""The figures of a study report: the small multiples of every trial (one canvas for all panels)
keep every label inside the figure and every panel's data inside its cell."""
import numpy as np
import pytest

from puttstat.report_figures import _panel_data, small_multiples, trial_panels
from puttstat.signature import model_curve
from reports.style import style


def _trials(n: int, scale: float = 1.0, points: int = 120, seed: int = 3):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        params = np.array([20.0 * scale, 0.005, 1.7, 35.0 * scale, 0.017, -2.4]) * rng.uniform(0.9, 1.1, 6)
        frames = np.arange(points + 10 * k, dtype=float)
        x = model_curve(params.reshape(-1, 3), frames) + rng.normal(0, 0.8 * scale, len(frames))
        out.append({"label": f"trial{k + 1:02d} ({rng.uniform(0.1, 2):.2g})", "frames": frames, "x_cm": x,
                    "params": params, "draws": params * rng.normal(1, 0.01, (40, 6))})
    return out


def _outside(fig) -> list[str]:
    """The texts of ``fig`` whose drawn extent leaves the figure (cropped when saved)."""
    renderer = fig.canvas.get_renderer()
    w, h = fig.bbox.width, fig.bbox.height
    out = []
    for ax in fig.axes:
        for t in ax.texts:
            bb = t.get_window_extent(renderer)
            if bb.x0 < -0.5 or bb.y0 < -0.5 or bb.x1 > w + 0.5 or bb.y1 > h + 0.5:
                out.append(t.get_text())
    return out


@pytest.mark.parametrize("n, ncols, scale, points", [(30, 5, 1.0, 120), (7, 3, 1.0, 120), (12, 5, 1000.0, 120),
                                                   (1, 5, 0.01, 120), (8, 5, 1.0, 162)])
def test_no_label_of_the_small_multiples_is_cropped(n, ncols, scale, points):
    # 162 to 232 frames: the last x tick (240) just inside the right end, half its label beyond it
    with style():
        fig = small_multiples([_panel_data(tr) for tr in _trials(n, scale, points)], ncols,
                              1.3 * -(-n // ncols) + 0.3)
    assert _outside(fig) == []


def test_each_panel_holds_its_own_points_inside_its_cell():
    trials = _trials(7)
    with style():
        fig = small_multiples([_panel_data(tr) for tr in trials], 3, 4.2)
    canvas = fig.axes[0]
    points = [ln for ln in canvas.lines if ln.get_linestyle() == "None"]
    assert len(points) == len(trials)
    titles = [t for t in canvas.texts if t.get_fontsize() == 7]
    assert [t.get_text() for t in titles] == [tr["label"] for tr in trials]
    for ln, title in zip(points, titles):
        x, y = ln.get_xdata(), ln.get_ydata()
        cx = title.get_position()[0]  # the title is centred over its cell
        assert 0 < x.min() < cx < x.max() < 1 and 0 < y.min() < y.max() < title.get_position()[1]
        assert np.all(np.diff(x) > 0)  # frames in order: mapped, not shuffled


def test_tick_labels_only_on_the_outer_panels():
    with style():
        fig = small_multiples([_panel_data(tr) for tr in _trials(7)], 3, 4.2)
    canvas = fig.axes[0]
    ticks = [t for t in canvas.texts if t.get_fontsize() == 6]
    x_labels = {t.get_text() for t in ticks if t.get_horizontalalignment() == "center"}
    # 7 panels in 3 columns: three columns have nothing below (panels 5, 6 and 7), three rows a left panel
    n_x = sum(t.get_horizontalalignment() == "center" for t in ticks)
    n_y = sum(t.get_horizontalalignment() == "right" for t in ticks)
    assert n_x == 3 * len(x_labels) and n_y % 3 == 0 and n_y > 0
    assert "0" in x_labels and not any("e" in s or "+" in s for s in x_labels)


def test_shared_trial_panels_make_one_image_and_one_axes():
    with style():
        fig = trial_panels(_trials(12), "Every trial.", ncols=5, panel_height=1.3, shared=True)
    assert fig.svg.count("<image") == 1  # the points, curves and bands of all panels
    assert all(f"trial{k:02d}" in fig.svg for k in range(1, 13))  # every title (the SVG names each text)


@pytest.fixture
def drawn(monkeypatch):
    """The matplotlib figures behind the reports.Figure the functions return (laid out as saved)."""
    from reports import Figure

    figs, original = [], Figure.from_matplotlib.__func__

    def keep(cls, fig, *args, **kwargs):
        figs.append(fig)
        return original(cls, fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "from_matplotlib", classmethod(keep))
    return figs


def _legend_over_axes(fig) -> bool:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()  # closed once saved: a canvas again, same layout
    legends = fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends
    panels = [ax.get_window_extent(renderer) for ax in fig.axes if ax.get_label() != "rasterized layer"]
    return any(leg.get_window_extent(renderer).overlaps(bb) for leg in legends for bb in panels)


def test_the_ellipse_legend_hides_no_point(drawn):
    from puttstat.report_figures import ellipse_figure

    rng = np.random.default_rng(1)
    players = [f"P{i}" for i in range(1, 7)]
    pts = {p: rng.normal(0, 1, (30, 2)) for p in players}
    panel = {"names": ("a1", "b1"), "points": pts, "centre": {p: pts[p].mean(0) for p in players},
             "semi_axes": {p: pts[p].std(0) for p in players},
             "outliers": {r: {p: np.arange(30) == 0 for p in players} for r in ("paper", "calibrated")}}
    with style():
        ellipse_figure(1, [panel, {**panel, "names": ("a1", "c1")}], players, "Ellipses.")
    assert not _legend_over_axes(drawn[-1])


def test_the_time_to_target_legend_hides_no_curve(drawn):
    from puttstat.report_figures import time_to_target_figure

    rng = np.random.default_rng(2)
    methods = ["gradient", "pattern", "nelder-mead", "pso", "dpso", "lsq-multistart", "varpro"]
    curves = {m: 10 ** rng.uniform(-3, 1, 9) for m in methods}
    with style():
        time_to_target_figure(curves, {m: 9 for m in methods}, "seconds", "Time to target.")
    assert not _legend_over_axes(drawn[-1])
