"""puttstat.attribution.candidates: the scikit-learn candidates exported as plain arrays."""
import numpy as np
import pytest

from puttstat.attribution.candidates import (
    LOG_CANDIDATES,
    candidate_estimators,
    export_classifier,
    fit_candidate,
    log_feature_mask,
    on_log_features,
)


def _positive_classes(n_classes, seed=0):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(2.0, 6.0, size=(n_classes, 3))
    X = np.vstack([np.exp(np.log(c) + 0.15 * rng.normal(size=(20, 3))) for c in centres])
    X[:, 1] *= -1   # an amplitude-like negative feature: log-scaled too
    return X, np.repeat(np.arange(n_classes), 20)


@pytest.mark.parametrize("n_classes", [2, 4])
@pytest.mark.parametrize("name", sorted(candidate_estimators(0)))
def test_exported_candidate_predicts_as_scikit_learn(name, n_classes):
    X, yi = _positive_classes(n_classes)
    mask = log_feature_mask(X) if name in LOG_CANDIDATES else np.zeros(3, dtype=bool)
    Xf = on_log_features(X, mask)
    est = fit_candidate(candidate_estimators(0)[name], Xf, yi)
    names = ["f1", "f2", "f3"]
    clf = export_classifier(est, name, [f"P{i}" for i in range(n_classes)], names,
                            [n for n, m in zip(names, mask) if m])
    rng = np.random.default_rng(1)
    Xt = X[rng.permutation(len(X))[:15]] * rng.uniform(0.8, 1.25, size=(15, 3))
    assert np.allclose(clf.predict_proba(Xt), est.predict_proba(on_log_features(Xt, mask)), atol=1e-9)


def test_log_mask_takes_the_one_signed_features():
    X, _ = _positive_classes(2)
    X[0, 2] = -1.0
    assert log_feature_mask(X).tolist() == [True, True, False]
