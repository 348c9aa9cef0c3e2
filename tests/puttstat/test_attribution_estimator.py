"""puttstat.attribution.estimator: SignatureClassifier follows scikit-learn's conventions."""
import pickle
import subprocess
import sys

import numpy as np
import pytest
from _attribution_data import gaussian_classes

from puttstat.attribution.estimator import SignatureClassifier


@pytest.fixture(scope="module")
def data():
    return gaussian_classes()


@pytest.fixture(scope="module")
def fitted(data):
    return SignatureClassifier().fit(*data)


def test_clone_keeps_the_hyper_parameters():
    from sklearn.base import clone

    assert clone(SignatureClassifier(shrinkage=0.3, unknown_quantile=0.05)).get_params()["shrinkage"] == 0.3


def test_set_params_sets_them():
    est = SignatureClassifier(shrinkage=0.3).set_params(shrinkage="auto")
    assert est.get_params()["shrinkage"] == "auto"


def test_cross_val_score_with_log_loss(data):
    from sklearn.model_selection import cross_val_score

    scores = cross_val_score(SignatureClassifier(), *data, cv=5, scoring="neg_log_loss")
    assert np.all(np.isfinite(scores)) and -scores.mean() < 0.8


def test_in_a_pipeline(data):
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    X, y = data
    pipe = make_pipeline(StandardScaler(), SignatureClassifier()).fit(X, y)
    assert pipe.score(X, y) > 0.7


def test_classes_are_the_labels(fitted):
    assert fitted.classes_.tolist() == ["P1", "P2", "P3", "P4"]


def test_pickle_round_trip_predicts_the_same(fitted, data):
    again = pickle.loads(pickle.dumps(fitted))
    assert np.allclose(again.predict_proba(data[0]), fitted.predict_proba(data[0]))


@pytest.mark.slow
def test_sklearn_estimator_checks():
    from sklearn.utils.estimator_checks import check_estimator

    # fixed hyper-parameters keep the ~40 checks quick; the CV search is tested elsewhere
    results = check_estimator(SignatureClassifier(cv=2, shrinkage=0.5, structure="full"), on_fail=None)
    failed = [(r["check_name"], str(r["exception"])[:200]) for r in results if r["status"] == "failed"]
    assert failed == []


def test_sklearn_is_not_imported_by_the_model_core():
    code = ("import sys, puttstat.attribution.model as a; m = a.AttributionModel.from_json; "
            "print(any(k.split('.')[0] in ('sklearn', 'pandas', 'matplotlib') for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
