"""The house style of report figures (reports.style)."""
import numpy as np
import pytest

from reports.style import figure, style


@pytest.mark.parametrize("centre, spread", [(1.8458882, 1e-8), (1e6, 1e-3), (-42.0, 1e-6)])
def test_runs_that_barely_differ_get_no_offset_text_over_the_axis(centre, spread):
    values = centre + spread * np.random.default_rng(0).standard_normal(20)
    with style():
        fig, ax = figure()
        ax.plot(values, values)
        fig.canvas.draw()
        assert ax.yaxis.get_offset_text().get_text() == "" and ax.xaxis.get_offset_text().get_text() == ""
        assert all(label.get_text() for label in ax.get_yticklabels())


def test_outside_the_style_matplotlib_keeps_its_own_default():
    import matplotlib as mpl

    with style():
        assert mpl.rcParams["axes.formatter.useoffset"] is False
    assert mpl.rcParams["axes.formatter.useoffset"] is True
