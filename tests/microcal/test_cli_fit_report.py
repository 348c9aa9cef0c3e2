"""``--report`` on microcal's fitting commands (issue 25 item 4): swarmfit.fit_report's text of the
calibration's own numbers (the standard errors of --json), the posterior's with --posterior, and
refused beside --json."""
import contextlib
import io
import json
import re

import pytest
from _report_results import make_inputs

from microcal.cli import main


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fitreport")
    make_inputs(folder)
    return folder


def _line(text, name):
    return next(ln for ln in text.splitlines() if ln.strip().startswith(f"{name}:"))


COMMANDS = {
    "focus-fit": lambda d: ["focus-fit", d / "cal.csv", "--order", "3", "-o", d / "cal.json"],
    "calibrate": lambda d: ["calibrate", *(d / f"board{k}.png" for k in range(3)), "--grid", "6x9",
                            "-o", d / "camera.json"],
    "distortion": lambda d: ["distortion", "--points", d / "det.csv", "--reference", d / "ref.csv",
                             "--size", "1920x1080", "-o", d / "model.json"],
    "colour": lambda d: ["colour", d / "measured.csv", d / "reference.csv", "--outliers", "1"],
    "match": lambda d: ["match", d / "template.png", d / "image.png"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_report_beside_json_is_refused_in_one_line(d, command):
    code, out, err = _run([*COMMANDS[command](d), "--report", "--json"])
    assert code == 2 and out == "" and err.count("\n") == 1 and "--report" in err, err


def test_calibrate_report_gives_the_standard_errors_of_camera_json(d):
    code, out, err = _run([*COMMANDS["calibrate"](d), "--json"])
    assert code == 0, err
    se = json.loads(out)["standard_errors"]
    code, text, err = _run([*COMMANDS["calibrate"](d), "--report"])
    assert code == 0, err
    assert text.startswith("[[Fit]]") and "[[Correlations]]" in text and "model         = pinhole" in text
    for name in ("fx", "fy", "cx", "cy", "k1"):
        assert f"+/- {se[name]:.4g}" in _line(text, name)


def test_focus_fit_report_gives_the_coefficients_errors(d):
    from microcal.focus import fit_focus
    from microcal.focus.fit import read_calibration

    fit = fit_focus(read_calibration(d / "cal.csv"), 3)
    code, text, err = _run([*COMMANDS["focus-fit"](d), "--report"])
    assert code == 0, err
    for k, (c, v) in enumerate(zip(fit.coefficients, fit.cov.diagonal())):
        assert _line(text, f"c{k}").split()[1] == f"{c:.6g}" and f"+/- {v ** 0.5:.4g}" in _line(text, f"c{k}")
    assert "[[Posterior]]" not in text


def test_focus_fit_report_with_the_posterior_adds_its_diagnostics(d):
    code, text, err = _run([*COMMANDS["focus-fit"](d), "--posterior", "--report"])
    assert code == 0, err
    post = text[text.index("[[Posterior]]"):]
    assert "r_hat max" in post and "ess_bulk" in post and text.index("[[Fit]]") < text.index("[[Posterior]]")


def test_distortion_and_colour_report_their_parameters(d):
    code, text, err = _run([*COMMANDS["distortion"](d), "--report"])
    assert code == 0, err
    assert [ln.split(":")[0].strip() for ln in text.split("[[Variables]]\n")[1].splitlines()][:3] == \
        ["h11", "h12", "h13"] and "intervals" in text
    code, text, err = _run([*COMMANDS["colour"](d), "--report"])
    assert code == 0, err
    assert re.search(r"^    c22: ", text, re.M) and "dropped patches" in text


def test_match_report_gives_the_subpixel_position_and_its_errors(d):
    code, out, err = _run([*COMMANDS["match"](d), "--json"])
    assert code == 0, err
    got = json.loads(out)
    code, text, err = _run([*COMMANDS["match"](d), "--report"])
    assert code == 0, err
    for name, value, se in zip("xy", got["position"], got["position_se"]):
        assert _line(text, name).split()[1] == f"{value:.6g}" and f"+/- {se:.4g}" in _line(text, name)


def test_the_paper_model_has_no_report(d):
    code, out, err = _run([*COMMANDS["calibrate"](d), "--model", "paper", "--report"])
    assert code == 2 and "--report: not available with --model paper" in err
