"""Raw strokes into a scikit-learn Pipeline (issue 25 item 7): ``StrokeFeatures`` (strokes ->
features) before ``SignatureClassifier``, both exported by ``puttstat.attribution``; the folds
and the Ledoit-Wolf shrinkage are scikit-learn's. ``check_estimator`` applies to the classifier
(a numeric matrix in: tests/puttstat/test_attribution_estimator.py runs it); the transformer
takes strokes, not a matrix, so the Pipeline and ``cross_val_score`` here are its check."""
import numpy as np
import pytest

pytest.importorskip("sklearn")

from sklearn.base import clone  # noqa: E402
from sklearn.covariance import ledoit_wolf as sklearn_ledoit_wolf  # noqa: E402
from sklearn.model_selection import StratifiedKFold, cross_val_score  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402

from puttstat.attribution import SignatureClassifier, StrokeFeatures  # noqa: E402
from puttstat.attribution.crossval import stratified_folds  # noqa: E402
from puttstat.attribution.gaussians import ledoit_wolf  # noqa: E402
from puttstat.synth.players import player_params, synth_stroke  # noqa: E402

PLAYERS = ("P1", "P4", "P6")


@pytest.fixture(scope="module")
def strokes():
    X, y = [], []
    for j, name in enumerate(PLAYERS):
        for i in range(6):
            X.append(synth_stroke(player_params(name), np.random.default_rng(100 * j + i))[0])
            y.append(name)
    return X, np.array(y)


def test_raw_strokes_go_through_a_pipeline_and_cross_val_score(strokes):
    X, y = strokes
    pipe = make_pipeline(StrokeFeatures(), SignatureClassifier(cv=3, shrinkage=0.5, structure="full"))
    scores = cross_val_score(pipe, X, y, cv=StratifiedKFold(3, shuffle=True, random_state=0))
    assert scores.shape == (3,) and scores.mean() > 1 / len(PLAYERS) + 0.2  # far above chance
    fitted = clone(pipe).fit(X, y)
    assert list(fitted.classes_) == sorted(PLAYERS)
    proba = fitted.predict_proba(X[:2])
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)


def test_stroke_features_are_the_fits_features_and_it_refuses_numbers(strokes):
    from puttstat.attribution.features import FEATURE_NAMES, features_from_phases
    from puttstat.fit import fit_stroke
    from swarmfit.rng import child_seed

    X, _ = strokes
    t = StrokeFeatures(random_state=3).fit(X[:2])
    F = t.transform(X[:2])
    fit = fit_stroke(X[0], seed=child_seed(3, "stroke features 0"))  # the transformer's seed of stroke 0
    np.testing.assert_allclose(F[0], features_from_phases(fit.phases, FEATURE_NAMES), rtol=1e-6)
    np.testing.assert_allclose(t.transform([fit]), F[:1], rtol=1e-6)  # a StrokeFit goes in as it is
    assert list(t.get_feature_names_out()) == list(FEATURE_NAMES)
    assert StrokeFeatures(features="both").fit(X[:1]).transform(X[:1]).shape == (1, 15)
    with pytest.raises(ValueError, match="expected a sequence of strokes"):
        t.transform(np.zeros((2, 6)))


@pytest.mark.parametrize("seed", range(5))
def test_folds_are_stratified_kfold_and_ledoit_wolf_is_scikit_learns(seed):
    rng = np.random.default_rng(seed)
    yi = np.repeat([0, 1, 2], [7, 5, 9])
    folds = stratified_folds(yi, 3, seed)
    splits = StratifiedKFold(3, shuffle=True, random_state=seed).split(np.zeros((len(yi), 1)), yi)
    for k, (_, test) in enumerate(splits):
        assert set(np.flatnonzero(folds == k)) == set(test)
    xc = rng.normal(size=(30, 4)) @ rng.normal(size=(4, 4))
    xc -= xc.mean(axis=0)
    ours, gamma = ledoit_wolf(xc)
    theirs, shrinkage = sklearn_ledoit_wolf(xc, assume_centered=True)
    np.testing.assert_allclose(ours, theirs) and np.testing.assert_allclose(gamma, shrinkage)
    assert (stratified_folds(yi, 1, seed) == 0).all()
