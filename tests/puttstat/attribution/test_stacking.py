"""puttstat.attribution.stacking: convex weights over the candidates, cross-fitted, deployed as arrays."""
import json

import numpy as np
import pytest

from puttstat.attribution.choice import attach_chosen_classifier
from puttstat.attribution.evaluation import evaluate_attribution
from puttstat.attribution.model import AttributionModel
from puttstat.attribution.stacking import STACK, cross_fitted_stack, stack_weights
from puttstat.attribution.training import fit_attribution
from swarmfit.errors import UserInputError


def test_weights_go_to_the_candidate_that_predicts_the_true_class():
    rng = np.random.default_rng(0)
    P = np.column_stack([rng.uniform(0.7, 1.0, 200), rng.uniform(0.0, 0.5, 200)])
    w = stack_weights(P, prior=0.0)
    assert w[0] > 0.95 and np.isclose(w.sum(), 1.0)


def test_the_prior_keeps_weight_on_every_candidate():
    P = np.column_stack([np.full(20, 0.9), np.full(20, 0.3)])
    assert stack_weights(P, prior=0.0)[1] < 1e-6 < stack_weights(P, prior=1.0)[1]


def test_a_folds_weights_never_see_its_labels():
    yi, folds = np.array([0, 1, 0, 1]), np.array([0, 0, 1, 1])
    a = np.array([[0.9, 0.1], [0.1, 0.9], [0.1, 0.9], [0.9, 0.1]])   # right on fold 0, wrong on fold 1
    b = 1.0 - a
    oof, _ = cross_fitted_stack({"a": a, "b": b}, yi, folds, prior=0.0)
    # fold 0 is combined with fold 1's weights (all on b), so it gets b's wrong answers
    assert np.allclose(oof[folds == 0], b[folds == 0], atol=1e-3)


@pytest.fixture(scope="module")
def study():
    rng = np.random.default_rng(3)
    means = [(10.0, 5.0, 3.0), (12.0, 5.5, 3.0), (10.5, 6.5, 4.0)]
    X = np.vstack([rng.normal(m, 0.6, (15, 3)) for m in means])
    return X, np.repeat(["a", "b", "c"], 15)


def test_evaluation_scores_the_stack_and_prefers_it(study):
    X, y = study
    ev = evaluate_attribution(X, y, n_splits=3, seed=0)
    assert STACK in ev["models"] and abs(sum(ev[STACK]["weights"].values()) - 1.0) < 1e-9
    assert set(ev[STACK]["weights"]) == set(ev["models"]) - {STACK}
    assert STACK in ev["model_choice"]["rule"]
    if ev["chosen"] != STACK:   # only a win beyond two standard errors replaces it
        d = ev["model_choice"]["against"][STACK]
        assert -d["log_loss_difference"] > 2 * d["standard_error"]


def test_the_deployed_stack_is_the_weighted_sum_and_survives_json(study):
    X, y = study
    weights = {"signature": 0.5, "lda": 0.3, "qda_log": 0.2}
    model = attach_chosen_classifier(fit_attribution(X, y, seed=0), X, y, STACK, weights=weights)
    sig = fit_attribution(X, y, seed=0).predict_proba(X)
    parts = {n: model.classifier.components[n].predict_proba(X) for n in ("lda", "qda_log")}
    expected = 0.5 * sig + 0.3 * parts["lda"] + 0.2 * parts["qda_log"]
    assert model.model_name == STACK and np.allclose(model.predict_proba(X), expected)
    again = AttributionModel.from_json(json.loads(json.dumps(model.to_json())))
    assert np.allclose(again.predict_proba(X), expected)


def test_a_damaged_stack_is_one_line_naming_the_file(study):
    X, y = study
    model = attach_chosen_classifier(fit_attribution(X, y, seed=0), X, y, STACK, weights={"signature": 0.6, "lda": 0.4})
    obj = model.to_json()
    obj["classifier"]["weights"]["lda"] = 0.9
    with pytest.raises(UserInputError, match="model.json: classifier: damaged stack"):
        AttributionModel.from_json(obj, source="model.json")
