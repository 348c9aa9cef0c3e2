"""puttstat.attribution.rules: the unknown-player rules and the chosen one as plain arrays."""
import json

import numpy as np
import pytest
from _attribution_data import gaussian_classes

from puttstat.attribution.rules import UnknownRule, fit_pooled, pooled_scores
from puttstat.attribution.unknown import pooled_mahalanobis_unknown
from swarmfit.errors import UserInputError


def test_pooled_rule_is_the_plain_baselines_distance():
    X, y = gaussian_classes(20, seed=3)
    yi = np.unique(y, return_inverse=True)[1]
    Xt = np.random.default_rng(4).normal(1.0, 2.0, (10, 3))
    d2 = pooled_mahalanobis_unknown(X, yi, Xt)[0]
    assert np.allclose(pooled_scores(fit_pooled(X, yi, np.zeros(3, dtype=bool)), Xt), d2)


def test_log_rule_is_the_pooled_rule_on_log_features():
    X, y = gaussian_classes(20, seed=3)
    X = np.exp(X / 4)
    yi = np.unique(y, return_inverse=True)[1]
    mask = np.ones(3, dtype=bool)
    on_logs = fit_pooled(np.log(X), yi, np.zeros(3, dtype=bool))
    assert np.allclose(pooled_scores(fit_pooled(X, yi, mask), X[:5]), pooled_scores(on_logs, np.log(X[:5])))


def test_rule_json_round_trip_scores_the_same():
    X, y = gaussian_classes(20, seed=1)
    yi = np.unique(y, return_inverse=True)[1]
    rule = UnknownRule("mahalanobis", 0.05, 12.5, fit_pooled(X, yi, np.zeros(3, dtype=bool)))
    back = UnknownRule.from_json(json.loads(json.dumps(rule.to_json())), n_classes=4, d=3)
    assert np.array_equal(back.scores(X), rule.scores(X)) and back.threshold == 12.5


def test_signature_rule_scores_are_the_models_distances():
    rule = UnknownRule("signature", 0.05, 3.0)
    back = UnknownRule.from_json(rule.to_json(), n_classes=2, d=1)
    assert back.pooled is None and back.scores(np.zeros((2, 1)), np.array([1.0, 5.0])).tolist() == [1.0, 5.0]


@pytest.mark.parametrize("field,value", [("name", "nearest"), ("rate", 1.5), ("cholesky", [[0.0, 0.0], [0.0, 1.0]]),
                                         ("means", [[1.0]])])
def test_damaged_rule_is_refused(field, value):
    obj = UnknownRule("mahalanobis", 0.05, 1.0).to_json()
    obj.update(name="mahalanobis", means=[[0.0, 0.0]], cholesky=[[1.0, 0.0], [0.0, 1.0]], log_mask=[False, False])
    obj[field] = value
    with pytest.raises(UserInputError, match="m.json: unknown_rule: damaged"):
        UnknownRule.from_json(obj, n_classes=1, d=2, source="m.json")
