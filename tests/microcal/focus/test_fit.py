import numpy as np
import pandas as pd
import pytest

from microcal.focus.fit import LARGEST_VALUE, fit_focus, read_calibration, repeat_focus, select_order
from microcal.synth.focus import calibration_table, true_steps
from swarmfit.errors import UserInputError

GRID = np.linspace(0.0, 25.0, 501)


def _max_error(fit, cal):
    lo, hi = fit.height_range
    g = GRID[(GRID >= lo) & (GRID <= hi)]
    return float(np.max(np.abs(fit.predict(g) - true_steps(g, cal.coefficients))))


def test_five_gross_outliers_flagged_and_robust_default_beats_least_squares():
    # the paper's Table 1 reports the maximum step error averaged over runs; so do we
    robust, plain = [], []
    for seed in range(12):
        cal = calibration_table(260, seed=seed, n_outliers=5)
        fit = fit_focus(cal.table, order=4)
        assert sorted(fit.outliers) == cal.outlier_rows.tolist()
        robust.append(_max_error(fit, cal))
        plain.append(_max_error(fit_focus(cal.table, order=4, method="lstsq"), cal))
    assert np.mean(robust) <= 0.5
    assert np.max(robust) < 1.0
    assert np.mean(plain) > 2.0 * np.mean(robust)
    assert np.mean(np.array(plain) > 1.0) > 0.5


@pytest.mark.parametrize("method", ["huber", "lts"])
def test_other_robust_methods_flag_the_same_outliers(method):
    cal = calibration_table(260, seed=3, n_outliers=5)
    fit = fit_focus(cal.table, order=4, method=method, seed=0)
    assert sorted(fit.outliers) == cal.outlier_rows.tolist()
    assert _max_error(fit, cal) < 1.0


@pytest.mark.parametrize("method", ["cma", "nlopt:LN_BOBYQA"])
def test_search_methods_reach_the_robust_optimum(method):
    cal = calibration_table(260, seed=0, n_outliers=5)
    ref = fit_focus(cal.table, order=3)
    fit = fit_focus(cal.table, order=3, method=method, seed=1)
    assert sorted(fit.outliers) == cal.outlier_rows.tolist()
    lo, hi = fit.height_range
    g = np.linspace(lo, hi, 200)
    assert np.max(np.abs(fit.predict(g) - ref.predict(g))) < 0.5


def test_pso_with_paper_settings_in_paper_bounds():
    cal = calibration_table(260, seed=0, n_outliers=5)
    fit = fit_focus(cal.table, order=4, method="pso", seed=2, max_evals=50 * 2000)
    assert fit.info["result"].method == "pso"
    assert sorted(fit.outliers) == cal.outlier_rows.tolist()
    assert _max_error(fit, cal) < 1.0


def test_repeated_runs_report_distribution():
    cal = calibration_table(120, seed=5)
    best, runs = repeat_focus(cal.table, 3, "nlopt:LN_BOBYQA", runs=3, seed=4)
    assert len(runs) == 3 and min(r["max_deviation_steps"] for r in runs) == 0.0
    assert best.info["loss"] == min(r["loss"] for r in runs)


def test_auto_order_reports_cv_aic_bic():
    table = calibration_table(260, seed=1, n_outliers=5).table
    order, rows = select_order(table)
    assert {"cv_rmse", "aic", "bic"} <= set(rows[0])
    assert order == min(rows, key=lambda r: r["cv_rmse"])["order"]
    fit = fit_focus(table, order="auto")
    assert fit.order == order and fit.order_selection == rows
    # a true quintic is chosen over a cubic
    h = np.linspace(0, 25, 260)
    quintic = pd.DataFrame({"height_mm": h, "focus_steps": 50 + 8 * h + 2e-4 * (h - 12.5) ** 5
                            + np.random.default_rng(0).uniform(-0.5, 0.5, h.size)})
    assert select_order(quintic)[0] == 5


def test_analytic_bands_cover_at_nominal_rates():
    # robust fits with two gross outliers each; one height per calibration (independent points)
    rng = np.random.default_rng(7)
    cover_curve, cover_pred, n = 0, 0, 300
    for seed in range(n):
        cal = calibration_table(50, seed=seed, noise=1.5, noise_kind="gaussian", n_outliers=2)
        fit = fit_focus(cal.table, order=3)
        h = rng.uniform(*fit.height_range, size=1)
        b = fit.bands(h)
        truth = true_steps(h)
        new = truth + 1.5 * rng.standard_normal(1)
        cover_curve += int(np.sum((b["lo"] <= truth) & (truth <= b["hi"])))
        cover_pred += int(np.sum((b["pred_lo"] <= new) & (new <= b["pred_hi"])))
    # 300 points: binomial sd 0.017; 3 sd either way, and the 85-95 % for new points
    assert abs(cover_curve / n - 0.9) < 0.052
    assert 0.85 <= cover_pred / n <= 0.95


def test_bad_tables(tmp_path):
    p = tmp_path / "c.csv"
    p.write_text("height_mm,focus_steps\n1,2\n2,nan\n")
    with pytest.raises(UserInputError, match="row 2"):
        read_calibration(p)
    p.write_text("height,focus_steps\n1,2\n")
    with pytest.raises(UserInputError, match="missing column 'height_mm'"):
        read_calibration(p)
    few = pd.DataFrame({"height_mm": [0.0, 1.0, 2.0, 3.0], "focus_steps": [0.0, 1.0, 2.0, 3.0]})
    with pytest.raises(UserInputError, match="fewer than needed"):
        fit_focus(few, order=4, where="c.csv")
    h = np.linspace(0, 10, 50)
    vee = pd.DataFrame({"height_mm": h, "focus_steps": (h - 5.0) ** 2})
    with pytest.raises(UserInputError, match="not monotone"):
        fit_focus(vee, order=3, where="v.csv")


def _table(h, y) -> pd.DataFrame:
    return pd.DataFrame({"height_mm": np.asarray(h, float), "focus_steps": np.asarray(y, float)})


@pytest.mark.parametrize("method", ["robust", "lstsq", "pso"])
def test_heights_that_cannot_determine_the_polynomial_are_named(method):
    h = np.arange(20.0)
    with pytest.raises(UserInputError, match=r"c.csv: only 2 distinct heights; an order-4 polynomial needs at least 5"):
        fit_focus(_table(h % 2, 100 + h), 4, method, where="c.csv")
    far = np.append(h, 1e5)                       # one mistyped height crowds the others into a corner
    with pytest.raises(UserInputError, match=r"c.csv: the heights crowd .* \(row 21: 100000 mm lies far"):
        fit_focus(_table(far, 100 + 10 * far), 4, method, where="c.csv", options={"max_iter": 5})


def test_select_order_refuses_the_same_degenerate_heights():
    far = np.append(np.arange(20.0), 1e6)
    with pytest.raises(UserInputError, match="crowd"):
        select_order(_table(far, 100 + far), where="c.csv")


def test_a_calibration_value_beyond_LARGEST_VALUE_or_constant_steps_is_refused(tmp_path):
    p = tmp_path / "cal.csv"
    p.write_text("height_mm,focus_steps\n" + "".join(f"{h},{100 + 10 * h}\n" for h in range(10)) + f"3,{2 * LARGEST_VALUE:g}\n")
    with pytest.raises(UserInputError, match=r"cal.csv: row 11: focus_steps is 2e\+09 \(beyond ±1e\+09"):
        read_calibration(p)
    p.write_text("height_mm,focus_steps\n" + "".join(f"{h},250\n" for h in range(10)))
    with pytest.raises(UserInputError, match="focus_steps is 250 in every row"):
        read_calibration(p)
