import numpy as np

from microcal.focus.study import outlier_study, sample_size_study, summarise


def test_max_step_error_falls_with_sample_size_as_in_table1():
    t = summarise(sample_size_study(sizes=(25, 250), runs=6, methods=("lstsq",), seed=2))
    small, large = t["mean"].to_numpy()
    # sd of the fitted curve scales as 1/sqrt(n): a tenfold sample should about third the error
    assert 2.0 < small / large < 5.0


def test_five_outlier_experiment_robust_against_least_squares():
    t = outlier_study(runs=6, methods=("robust", "lstsq"), seed=3)
    robust = t[t["method"] == "robust"]
    plain = t[t["method"] == "lstsq"]
    assert (robust["outliers_found"] == 5).all() and (robust["n_flagged"] == 5).all()
    assert robust["max_step_error"].mean() < 0.5 < plain["max_step_error"].mean()
    assert np.mean(plain["max_step_error"].to_numpy() > robust["max_step_error"].to_numpy()) >= 4 / 6
