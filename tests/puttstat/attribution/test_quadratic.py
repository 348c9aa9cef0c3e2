"""puttstat.attribution.quadratic: the numpy-only form of the scikit-learn candidates."""
import json

import numpy as np
import pytest

from puttstat.attribution.quadratic import QuadraticClassifier
from swarmfit.errors import UserInputError


def _gaussian_pair():
    # two unit Gaussians at -1 and +1: P(b | x) = 1 / (1 + exp(-2x))
    Q = np.ones((2, 1, 1))
    return QuadraticClassifier("qda", ["a", "b"], ["x"], [], np.zeros(1), np.ones(1), Q,
                               np.array([[-1.0], [1.0]]), np.array([-0.5, -0.5]))


def test_gaussian_classes_give_the_logistic_posterior():
    x = np.array([[-1.0], [0.0], [0.7]])
    p = _gaussian_pair().predict_proba(x)
    assert np.allclose(p[:, 1], 1 / (1 + np.exp(-2 * x[:, 0])))


def test_standardising_and_log_scale_apply_before_the_scores():
    clf = _gaussian_pair()
    clf.log_features, clf.centre, clf.scale = ["x"], np.array([1.0]), np.array([2.0])
    x = np.array([[np.e ** 3]])    # log -> 3, standardised -> 1
    assert np.allclose(clf.predict_proba(x), _gaussian_pair().predict_proba(np.array([[1.0]])))


def test_json_round_trip_predicts_the_same():
    clf = _gaussian_pair()
    back = QuadraticClassifier.from_json(json.loads(json.dumps(clf.to_json())))
    x = np.linspace(-3, 3, 7)[:, None]
    assert np.array_equal(back.predict_proba(x), clf.predict_proba(x)) and back.name == "qda"


@pytest.mark.parametrize("field,value", [("Q", [[[1.0]]]), ("scale", [0.0]), ("k", [float("nan"), 0.0]),
                                         ("log_features", ["y"])])
def test_damaged_classifier_is_refused_naming_the_source(field, value):
    obj = _gaussian_pair().to_json()
    obj[field] = value
    with pytest.raises(UserInputError, match="m.json: classifier: damaged"):
        QuadraticClassifier.from_json(obj, source="m.json")
