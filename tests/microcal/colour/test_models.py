import numpy as np
import pytest

from microcal.choices import COLOUR_MODELS
from microcal.colour import delta_e00, fit_colour, table5
from microcal.colour.models import (
    MODEL_CHOICES,
    MODELS,
    TERM_NAMES,
    choose_model,
    fit_ciede2000,
    fit_least_squares,
    loo_delta_e,
    loo_predictions,
    terms,
)
from swarmfit.errors import UserInputError

#: our model -> colour-science's matrix_colour_correction method and settings for the same terms
THEIRS = {"3x3": ("Cheung 2004", {"terms": 3}), "affine": ("Vandermonde", {"degree": 1}),
          "rp2": ("Finlayson 2015", {"degree": 2, "root_polynomial_expansion": True}),
          "rp3": ("Finlayson 2015", {"degree": 3, "root_polynomial_expansion": True}),
          **{f"cheung{n}": ("Cheung 2004", {"terms": n}) for n in (5, 7, 8, 10, 11)}}


@pytest.fixture(scope="module")
def real_chart():
    from microcal.synth.colour import camera_chart

    return camera_chart("Canon EOS 5D Mark II", "A", seed=2)


def test_the_model_names_are_the_command_lines_and_every_model_has_its_term_names():
    assert MODEL_CHOICES == COLOUR_MODELS and set(MODELS) == set(TERM_NAMES)
    m = table5()[0]
    for name in MODELS:
        assert terms(m, name).shape == (24, len(TERM_NAMES[name]))


def test_root_polynomials_scale_with_exposure_and_cheung_terms_do_not():
    m = table5()[0]
    for name in ("3x3", "rp2", "rp3"):
        assert np.allclose(terms(0.5 * m, name), 0.5 * terms(m, name))
    assert not np.allclose(terms(0.5 * m, "cheung7"), 0.5 * terms(m, "cheung7"))


def test_each_model_predicts_left_out_patches_as_colour_sciences_same_model(real_chart):
    import colour

    M, R = real_chart.measured, real_chart.reference
    for name, (method, kw) in THEIRS.items():
        ours = loo_predictions(terms(M, name), R)
        theirs = np.array([colour.characterisation.colour_correction(M[i], np.delete(M, i, 0), np.delete(R, i, 0),
                                                                     method=method, **kw) for i in range(len(M))])
        assert np.allclose(ours, theirs, atol=1e-6), name


def test_leave_one_out_closed_form_is_the_refit_without_the_patch(real_chart):
    M, R = real_chart.measured, real_chart.reference
    X = terms(M, "rp3")
    pred = loo_predictions(X, R)
    for i in (0, 7, 23):
        C = fit_least_squares(np.delete(X, i, 0), np.delete(R, i, 0))
        assert np.allclose(pred[i], C @ X[i])


def test_the_ciede2000_fit_lowers_the_mean_ciede2000_of_least_squares_on_real_charts():
    from microcal.synth.colour import camera_chart

    for k, cam in enumerate(("Nikon 5100 (NPL)", "Sigma SDMerill (NPL)")):
        chart = camera_chart(cam, "D65", seed=k)
        for name in ("3x3", "rp2"):
            X = terms(chart.measured, name)
            C, info = fit_ciede2000(X, chart.reference)
            ls = float(np.mean(delta_e00(chart.reference, X @ fit_least_squares(X, chart.reference).T)))
            assert info["start_mean_delta_e00"] == pytest.approx(ls, rel=1e-6)
            assert info["mean_delta_e00"] < 0.995 * ls
            assert np.mean(delta_e00(chart.reference, X @ C.T)) == pytest.approx(info["mean_delta_e00"], rel=1e-6)


def test_auto_takes_the_lowest_leave_one_out_error_and_matches_colour_sciences_best(real_chart):
    import colour

    M, R = real_chart.measured, real_chart.reference
    best, table = choose_model(M, R)
    assert best == min(table, key=lambda r: r["loo_delta_e00"])["model"]
    theirs = []
    for method, kw in [*THEIRS.values(), ("Vandermonde", {"degree": 2}), ("Cheung 2004", {"terms": 14})]:
        pred = np.array([colour.characterisation.colour_correction(M[i], np.delete(M, i, 0), np.delete(R, i, 0),
                                                                   method=method, **kw) for i in range(len(M))])
        theirs.append(float(np.mean(delta_e00(R, pred))))
    fit = fit_colour(M, R, "ciede2000", model="auto")
    assert fit.info["loo_delta_e00"] <= min(theirs) + 1e-9
    assert fit.info["loo_delta_e00"] == pytest.approx(min(r["loo_delta_e00"] for r in fit.info["models"]))


def test_too_few_patches_for_a_model_and_pso_beyond_the_3x3_are_refused():
    m, r = table5()
    with pytest.raises(UserInputError, match="m.csv: 10 patches .* too few for model rp3's 13 terms"):
        fit_colour(m[:10], r[:10], model="rp3", where="m.csv")
    with pytest.raises(UserInputError, match="pso searches the 3x3 matrix only"):
        fit_colour(m, r, "pso", model="rp2")
    assert loo_delta_e(m[:8], r[:8], "cheung7") > 0
    with pytest.raises(UserInputError, match="model: unknown 'rp9'"):
        terms(m, "rp9")
