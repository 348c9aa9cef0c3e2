"""microcal.cli.FLAGS (issue 19 item 1): the library's errors name the parameter, the command line its flag."""
import contextlib
import io

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest
import tifffile

from microcal.choices import check_choice
from microcal.cli import FLAGS, build_parser, main
from microcal.colour import check_patches, fit_colour
from microcal.colour.posterior import colour_posterior
from microcal.distortion.dots import fit_reference_grid
from microcal.focus import fit_focus, focus_posterior
from microcal.focus.lookup import height_from_steps, lookup_table
from microcal.focus.map import pixel_focus
from microcal.focus.stack import focus_measure, parse_roi, peak_position
from microcal.images import channel_stack
from microcal.matching import match_template
from microcal.stitching import stitch
from microcal.synth.colour import colour_chart, patch_frame
from microcal.synth.distortion import render_grid_image, synthetic_grid
from microcal.synth.focus import calibration_table, render_stack
from swarmfit.cli.framework import leaf_parsers
from swarmfit.errors import UserInputError


@pytest.fixture(scope="module")
def focus_fit():
    return fit_focus(calibration_table(40, seed=0).table, order=3)


def _patches(n=6):
    M = np.random.default_rng(0).uniform(0.1, 0.9, (n, 3))
    return M, M @ np.diag([1.1, 0.9, 1.0])


_LOOKUP = pd.DataFrame({"height_mm": [0.0, 1.0], "focus_steps": [0.0, 10.0], "lo": [0.0, 9.0], "hi": [1.0, 11.0],
                        "pred_lo": [0.0, 9.0], "pred_hi": [1.0, 11.0]})

#: a library call a user's value makes fail -> the parameter its error names
LIBRARY_ERRORS = {
    "method": lambda fit: fit_focus(calibration_table(20, seed=0).table, order=3, method="newton"),
    "order": lambda fit: fit_focus(calibration_table(20, seed=0).table, order=7),
    "step": lambda fit: lookup_table(fit, step=0.0),
    "likelihood": lambda fit: focus_posterior(calibration_table(20, seed=0).table, fit, likelihood="cauchy"),
    "focus_steps": lambda fit: height_from_steps(_LOOKUP, float("nan")),
    "roi": lambda fit: parse_roi("1,2,3"),
    "measure": lambda fit: focus_measure(np.zeros((4, 4)), "sharpness"),
    "window": lambda fit: pixel_focus(np.zeros((8, 8)), window=4),
    "interpolation": lambda fit: peak_position(np.array([1.0, 3.0, 2.0]), "cubic"),
    "cycles": lambda fit: match_template(np.zeros((3, 3)), np.zeros((9, 9)), method="pso", cycles=1),
    "channel": lambda fit: channel_stack(np.zeros((4, 4, 3)), "red"),
    "encoding": lambda fit: check_patches(*map(patch_frame, _patches()), encoding="gamma"),
    "reference_encoding": lambda fit: check_patches(*map(patch_frame, _patches()), reference_encoding="gamma"),
    "outliers": lambda fit: fit_colour(*_patches(), outliers=3),
    "grid": lambda fit: stitch([np.zeros((8, 8))] * 3, grid=(2, 2), overlap=0.2),
    "overlap": lambda fit: stitch([np.zeros((8, 8))] * 4, grid=(2, 2), overlap=0.95),
    "model": lambda fit: fit_colour(*_patches(), method="pso", model="rp2"),
    "pitch": lambda fit: fit_reference_grid(synthetic_grid(5, 5, 40.0, seed=1).reference.reshape(5, 5, 2), pitch=-1.0),
}


@pytest.mark.parametrize("parameter", sorted(LIBRARY_ERRORS))
def test_library_errors_name_the_parameter_not_a_flag(parameter, focus_fit):
    with pytest.raises(UserInputError) as exc:
        LIBRARY_ERRORS[parameter](focus_fit)
    assert exc.value.parameter == parameter
    assert str(exc.value).startswith(parameter) and not str(exc.value).startswith("--")
    assert exc.value.for_command_line(FLAGS).startswith(FLAGS[parameter])


def test_the_colour_posterior_and_a_choice_name_their_parameter():
    with pytest.raises(UserInputError, match="^likelihood: unknown 'cauchy'") as exc:
        colour_posterior(*_patches(), fit=None, likelihood="cauchy")
    assert exc.value.parameter == "likelihood"
    with pytest.raises(UserInputError, match="^channel: unknown 'x'; expected one of a, b$") as exc:
        check_choice("x", ("a", "b"), "channel")
    assert exc.value.for_command_line(FLAGS) == "--channel: unknown 'x'; expected one of a, b"


def test_every_flag_of_the_mapping_is_an_option_of_a_command():
    options = {s for p in leaf_parsers(build_parser()).values() for a in p._actions for s in a.option_strings}
    assert set(FLAGS) == set(LIBRARY_ERRORS)
    assert sorted(f for f in FLAGS.values() if f not in options) == []


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("mcflags")
    calibration_table(40, seed=5).table.to_csv(d / "cal.csv", index=False)
    tifffile.imwrite(d / "stack.tif", np.stack(render_stack(5, 2.3, seed=1, size=24)))
    chart = colour_chart(seed=3)
    patch_frame(chart.measured).to_csv(d / "measured.csv", index=False)
    patch_frame(chart.reference).to_csv(d / "reference.csv", index=False)
    iio.imwrite(d / "grid.png", render_grid_image(synthetic_grid(7, 7, 120.0, seed=33), seed=33))
    return d


def _err(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("argv, line", [
    (["focus-fit", "cal.csv", "--order", "7", "-o", "x.json"], "--order: expected 3, 4, 5 or auto, got '7'"),
    (["focus-fit", "cal.csv", "--method", "newton", "-o", "x.json"], "--method: unknown 'newton'; expected one of "),
    (["focus-fit", "cal.csv", "--step", "0", "-o", "x.json"], "--step: expected a positive height step in mm, got 0.0"),
    (["focus-stack", "stack.tif", "--roi", "1,2,3"], "--roi: expected four numbers X0,Y0,X1,Y1, got '1,2,3'"),
    (["focus-map", "stack.tif", "--window", "4", "-o", "depth"],
     "--window: expected an odd positive number of pixels, got 4"),
    (["colour", "measured.csv", "reference.csv", "--outliers", "40"], "--outliers: 40 of 24 patches leaves fewer"),
    (["colour", "measured.csv", "reference.csv", "--outliers", "12"], "--outliers 12: 2704156 subsets of 24 patches"),
    (["distortion", "grid.png", "--grid", "7x7", "--pitch-px", "-1", "-o", "m.json"],
     "--pitch-px: expected a positive number, got -1.0"),
])
def test_the_command_line_names_the_flag(inputs, tmp_path, argv, line):
    argv = [inputs / a if (inputs / a).exists() else tmp_path / a if a.endswith(".json") or a == "depth" else a for a in argv]
    code, out, err = _err(argv)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"microcal: error: {line}")
    assert list(tmp_path.iterdir()) == []
