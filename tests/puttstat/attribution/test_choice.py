"""puttstat.attribution.choice: the chosen classifier and unknown rule attached to a study's model."""
import json

import numpy as np
from _attribution_data import gaussian_classes

from puttstat.attribution.choice import attach_chosen_classifier, unknown_players
from puttstat.attribution.model import AttributionModel
from puttstat.attribution.training import fit_attribution


def _data():
    X, y = gaussian_classes(15, seed=4)
    return np.exp(X / 3), y   # positive: the log candidates see logs


def test_chosen_classifier_answers_and_survives_model_json():
    X, y = _data()
    model = attach_chosen_classifier(fit_attribution(X, y, seed=0), X, y, "logistic_log")
    back = AttributionModel.from_json(json.loads(json.dumps(model.to_json())))
    assert back.model_name == "logistic_log" and np.allclose(back.predict_proba(X), model.predict_proba(X))
    assert [r["model"] for r in back.attribute(X[:2])] == ["logistic_log"] * 2


def test_signature_chosen_keeps_the_signature_probabilities():
    X, y = _data()
    plain = fit_attribution(X, y, seed=0)
    model = attach_chosen_classifier(fit_attribution(X, y, seed=0), X, y, "signature")
    assert model.classifier is None and np.array_equal(model.predict_proba(X), plain.predict_proba(X))
    assert "classifier" not in model.to_json()


def test_unknown_block_attaches_the_chosen_rule():
    X, y = _data()
    model = fit_attribution(X, y, seed=0)
    block = unknown_players(model, X, y, None, n_splits=3, seed=1)
    assert model.rule_name == block["chosen"] and block["measured_on"] == "leave-one-player-out"
    back = AttributionModel.from_json(json.loads(json.dumps(model.to_json())))
    far = X[:3] * 50.0
    assert back.rule_name == block["chosen"] and back.is_unknown(far).all()
    assert [r["unknown_rule"] for r in back.attribute(far)] == [block["chosen"]] * 3


def test_unknown_block_with_unseen_strokes_measures_them():
    X, y = _data()
    model = fit_attribution(X, y, seed=0)
    block = unknown_players(model, X, y, None, n_splits=3, seed=1, X_unknown=X[:4] * 40.0)
    assert block["n_unknown"] == 4 and all(m["flagged_rate"] == 1.0 for m in block["models"].values())
