"""puttstat.attribution.training: fit_attribution -- validation first, covariances,
calibration, unknown threshold, structure and circular features."""
import numpy as np
import pytest
from _attribution_data import CENTRES, gaussian_classes

import puttstat.attribution.crossval as crossval
import puttstat.attribution.training as training
from puttstat.attribution.evaluation import classification_metrics
from puttstat.attribution.training import fit_attribution
from swarmfit.errors import UserInputError

# ------------------------------------------------------------------ validation before any work

@pytest.fixture
def no_search(monkeypatch):
    """The search (and every out-of-fold pass) fails the test if it runs."""
    def fail(*args, **kwargs):
        raise AssertionError("the search ran before the options were checked")

    monkeypatch.setattr(training, "search", fail)
    monkeypatch.setattr(training, "out_of_fold", fail)


@pytest.mark.parametrize("option, value, match", [
    ("temperature", 0.0, "temperature: expected 'auto' or a positive number"),
    ("temperature", -1.0, "temperature"),
    ("temperature", "hot", "temperature: expected 'auto' or a positive number, got 'hot'"),
    ("temperature", "2.0", "temperature"),
    ("temperature", None, "temperature"),
    ("temperature", float("nan"), "temperature"),
    ("temperature", True, "temperature"),
    ("shrinkage", 1.5, "shrinkage"),
    ("shrinkage", "much", "shrinkage"),
    ("unknown_quantile", 0.7, "unknown_quantile"),
    ("unknown_quantile", "few", "unknown_quantile"),
    ("structure", "banded", "structure"),
    ("cv", 0, "cv"),
    ("cv", 2.5, "cv"),
    ("priors", "flat", "priors"),
    ("priors", [1.0, -1.0, 1.0, 1.0], "priors"),
])
def test_bad_options_are_refused_before_the_search(no_search, option, value, match):
    X, y = gaussian_classes(8)
    with pytest.raises(UserInputError, match=match):
        fit_attribution(X, y, **{option: value})


@pytest.mark.parametrize("args, match", [("nan", "NaN"), ("labels", "labels"), ("cov", "covariances"),
                                         ("names", "feature_names")])
def test_bad_arrays_are_refused_before_the_search(no_search, args, match):
    X, y = gaussian_classes(8)
    kw = {"nan": dict(X=np.where(X > 2.5, np.nan, X), y=y), "labels": dict(X=X, y=y[:-1]),
          "cov": dict(X=X, y=y, X_cov=np.zeros((len(X), 2, 2))),
          "names": dict(X=X, y=y, feature_names=["a"])}[args]
    with pytest.raises(UserInputError, match=match):
        fit_attribution(**kw)


def test_a_fixed_temperature_is_used_as_given():
    X, y = gaussian_classes(8)
    m = fit_attribution(X, y, temperature=2, seed=0)
    assert m.temperature == 2.0 and m.floor == 0.0


# ------------------------------------------------------------------ the model itself

@pytest.mark.parametrize("lam", ["auto", 0.0, 0.5])
def test_small_classes_never_give_a_singular_covariance(lam):
    rng = np.random.default_rng(2)
    X = rng.normal(size=(9, 6))  # 3 trials per class in 6 dimensions
    m = fit_attribution(X, np.repeat(["a", "b", "c"], 3), shrinkage=lam, seed=0)
    assert np.all(np.linalg.eigvalsh(m.covs) > 0)
    p = m.predict_proba(rng.normal(size=(5, 6)))
    assert np.all(np.isfinite(p)) and np.allclose(p.sum(axis=1), 1)


@pytest.fixture(scope="module")
def known_noise():
    # true within-player spread: identity; each stroke's own fit noise: 0.8 I, known
    rng = np.random.default_rng(4)
    n = 3000  # sd of a variance estimate ~ 1.8 * sqrt(2 / n) = 0.05
    truth = np.vstack([rng.normal(c, 1.0, size=(n, 3)) for c in CENTRES[:2]])
    noise_cov = 0.8 * np.eye(3)
    X = truth + rng.multivariate_normal(np.zeros(3), noise_cov, size=len(truth))
    return X, np.repeat(["a", "b"], n), np.repeat(noise_cov[None], len(X), axis=0)


def test_deconvolution_recovers_the_class_covariance(known_noise):
    assert np.allclose(fit_attribution(*known_noise, shrinkage=0.05, seed=0).covs, np.eye(3), atol=0.2)


def test_without_deconvolution_the_fit_noise_is_counted(known_noise):
    m = fit_attribution(*known_noise, shrinkage=0.05, deconvolve=False, seed=0)
    assert np.allclose(m.covs, 1.8 * np.eye(3), atol=0.3)


@pytest.mark.parametrize("seed", range(4))
def test_calibrated_on_fresh_data_and_unknown_rate_near_the_quantile(seed):
    X, y = gaussian_classes(30, seed=seed, scale=1.2)
    m = fit_attribution(X, y, seed=seed)
    Xt, yt = gaussian_classes(200, seed=100 + seed, scale=1.2)
    met = classification_metrics(m.predict_proba(Xt), np.searchsorted(m.classes, yt), m.classes)
    assert met["ece"] <= 0.06
    assert m.is_unknown(Xt).mean() <= 0.10
    far = np.array([[12.0, -10.0, 0.0], [-9.0, 8.0, 9.0], [6.0, 6.0, -8.0]])
    assert m.is_unknown(far).all()


def test_unknown_rate_matches_the_quantile_over_many_seeds():
    rates = []
    for seed in range(12):
        X, y = gaussian_classes(30, seed=seed)
        m = fit_attribution(X, y, seed=seed, unknown_quantile=0.05)
        rates.append(m.is_unknown(gaussian_classes(100, seed=1000 + seed)[0]).mean())
    rates = np.array(rates)
    # out-of-fold threshold: close to 5% on average (a little less, full-data model is tighter)
    assert 0.01 <= rates.mean() <= 0.09, rates


@pytest.fixture(scope="module")
def correlated():
    rng = np.random.default_rng(7)
    # strongly correlated features: full covariances predict better than variances only
    base = rng.normal(size=(4 * 40, 1))
    X = np.hstack([base, base + 0.05 * rng.normal(size=base.shape), rng.normal(size=base.shape)])
    X[:, 0] += np.repeat([0.0, 0.3, 0.6, 0.9], 40)
    X[:, 2] += np.repeat([0.0, 2.0, 4.0, 6.0], 40)
    return X, np.repeat(["a", "b", "c", "d"], 40)


def test_structure_auto_chooses_full_covariances_for_correlated_features(correlated):
    assert fit_attribution(*correlated, seed=0).info["structure"] == "full"


def test_structure_diagonal_has_no_covariances(correlated):
    m = fit_attribution(*correlated, structure="diagonal", seed=0)
    assert np.count_nonzero(m.covs[0] - np.diag(np.diag(m.covs[0]))) == 0


@pytest.fixture(scope="module")
def angles():
    rng = np.random.default_rng(8)
    # an angle that straddles +-pi for class "a" and sits at 0 for class "b"
    ang_a = np.mod(np.pi + 0.2 * rng.normal(size=40) + np.pi, 2 * np.pi) - np.pi
    ang_b = 0.2 * rng.normal(size=40)
    X = np.column_stack([np.r_[ang_a, ang_b], rng.normal(size=80)])
    return fit_attribution(X, np.repeat(["a", "b"], 40), feature_names=["c1", "x"], seed=0)


def test_circular_features_default_to_the_phase_names(angles):
    assert angles.circular == ["c1"]


def test_circular_mean_straddles_pi(angles):
    assert abs(abs(angles.means[0, 0]) - np.pi) < 0.1


def test_circular_features_are_wrapped_in_predictions(angles):
    q = np.array([[np.pi - 0.05, 0.0], [-np.pi + 0.05, 0.0], [0.05, 0.0]])
    assert angles.predict(q).tolist() == ["a", "a", "b"]
    assert not angles.is_unknown(q[:2]).any()


@pytest.fixture
def out_of_fold_calls(monkeypatch):
    calls = []
    real = crossval.out_of_fold

    def counting(data, lam, *args, **kwargs):
        calls.append(lam)
        return real(data, lam, *args, **kwargs)

    monkeypatch.setattr(crossval, "out_of_fold", counting)  # the search's passes
    monkeypatch.setattr(training, "out_of_fold", counting)  # a pass outside the search
    return calls


def test_the_search_keeps_its_out_of_fold_predictions(out_of_fold_calls):
    # the winner's out-of-fold logits come from the search: one pass per grid point, no extra one
    m = fit_attribution(*gaussian_classes(12, seed=3), seed=0)
    assert len(out_of_fold_calls) == 2 * len(crossval.SHRINKAGE_GRID) == len(m.info["cv_log_loss"])


def test_one_candidate_takes_one_out_of_fold_pass(out_of_fold_calls):
    fit_attribution(*gaussian_classes(12, seed=3), structure="full", shrinkage=0.3, seed=0)
    assert out_of_fold_calls == [0.3]
