"""puttstat.attribution.model: the fitted model's predictions and its model.json."""
import json

import numpy as np
import pytest
from _attribution_data import CENTRES, gaussian_classes

from puttstat.attribution.model import SCHEMA_VERSION, load_model
from puttstat.attribution.training import fit_attribution
from swarmfit.errors import InputFileNotFound, UserInputError


@pytest.fixture(scope="module")
def model():
    X, y = gaussian_classes()
    return fit_attribution(X, y, feature_names=["f1", "f2", "f3"], seed=1)


@pytest.fixture(scope="module")
def saved(model, tmp_path_factory):
    path = model.save(tmp_path_factory.mktemp("model") / "model.json")
    return path, json.loads(path.read_text()), load_model(path.parent)


def test_saved_file_has_the_schema_version(saved):
    assert saved[1]["schema_version"] == SCHEMA_VERSION


def test_saved_file_has_the_unknown_threshold(saved, model):
    assert saved[1]["unknown"]["threshold"] == pytest.approx(model.unknown_threshold)


def test_loaded_model_keeps_classes_and_feature_names(saved, model):
    assert saved[2].classes == model.classes and saved[2].feature_names == ["f1", "f2", "f3"]


def test_loaded_model_predicts_identically(saved, model):
    X, _ = gaussian_classes()
    assert np.array_equal(saved[2].predict_proba(X), model.predict_proba(X))


def test_loaded_model_flags_identically(saved, model):
    X, _ = gaussian_classes()
    assert np.array_equal(saved[2].is_unknown(X), model.is_unknown(X))


def _damaged(obj, how):
    if how == "version":
        return json.dumps(dict(obj, schema_version="puttstat.attribution/0"))
    if how == "truncated":
        return json.dumps(obj)[:-20]
    bad = dict(obj)
    bad["covariances"] = [[[1.0]]] if how == "shape" else (-np.asarray(obj["covariances"])).tolist()
    return json.dumps(bad)


@pytest.mark.parametrize("how, match", [("version", "schema version .* not supported"),
                                        ("truncated", "corrupted model file"), ("shape", "damaged"),
                                        ("negative", "damaged")])
def test_model_of_another_version_or_damaged_is_a_clear_error(model, tmp_path, how, match):
    p = tmp_path / "model.json"
    p.write_text(_damaged(model.to_json(), how))
    with pytest.raises(UserInputError, match=match):
        load_model(p)


@pytest.mark.parametrize("field, scale, match", [
    ("means", 1e200, r"model.json: means: .* is beyond \+-1e\+100"),
    ("covariances", 1e300, r"model.json: covariances: eigenvalue .* outside \[1e-100, 1e\+100\]"),
    ("covariances", 1e-300, r"model.json: covariances: eigenvalue .* outside \[1e-100, 1e\+100\]"),
])
def test_a_model_too_large_or_small_to_compute_with_is_named(model, tmp_path, field, scale, match):
    """An edited model.json overflowed in attribute with a numpy warning (issue 24)."""
    obj = model.to_json()
    obj[field] = (np.asarray(obj[field]) * scale).tolist()
    p = tmp_path / "model.json"
    p.write_text(json.dumps(obj))
    with pytest.raises(UserInputError, match=match):
        load_model(p)


def test_missing_model_file_is_input_file_not_found(tmp_path):
    with pytest.raises(InputFileNotFound):
        load_model(tmp_path / "missing")


def test_zero_stroke_covariance_equals_none(model):
    q = CENTRES + 0.3
    assert np.allclose(model.predict_proba(q, np.zeros((len(q), 3, 3))), model.predict_proba(q))


def test_large_stroke_covariance_softens_the_probabilities(model):
    q = CENTRES + 0.3
    big = np.repeat(4.0 * np.eye(3)[None], len(q), axis=0)
    assert np.all(model.predict_proba(q, big).max(axis=1) < model.predict_proba(q).max(axis=1))


def test_large_stroke_covariance_shortens_the_distance(model):
    q = CENTRES + 0.3
    big = np.repeat(4.0 * np.eye(3)[None], len(q), axis=0)
    assert np.all(model.distance2(q, big) < model.distance2(q))


@pytest.mark.parametrize("args, match", [((np.zeros((2, 4)),), "expected shape"),
                                         ((np.zeros((2, 3)), np.zeros((2, 2, 2))), "covariances")])
def test_bad_query_arrays_are_refused(model, args, match):
    with pytest.raises(UserInputError, match=match):
        model.predict_proba(*args)


@pytest.fixture(scope="module")
def old_file(tmp_path_factory):
    """A model file written before ``log_features`` (and, earlier, ``floor`` and
    ``circular_features``) existed: the model then used raw features, no angle wrapping and
    plain ``softmax(logits / T)``."""
    X, y = gaussian_classes()
    X = X + 10.0  # all positive: "auto" would log-scale every feature, so the default matters
    obj = fit_attribution(X, y, feature_names=["f1", "f2", "f3"], log_transform=False, temperature=1.5,
                          seed=1).to_json()
    root = tmp_path_factory.mktemp("old")
    (root / "old.json").write_text(json.dumps({k: v for k, v in obj.items()
                                               if k not in ("log_features", "floor", "circular_features")}))
    (root / "new.json").write_text(json.dumps(obj))
    return obj, load_model(root / "old.json"), load_model(root / "new.json"), X[::9] + 0.2


def test_old_model_file_loads_with_the_old_defaults(old_file):
    m = old_file[1]
    assert m.log_features == [] and m.circular == [] and m.floor == 0.0


def test_old_model_file_predicts_the_raw_gaussians(old_file):
    # independent computation: Gaussians N(mu_c, (1 + 1/n_c) Sigma_c) on the raw features
    from scipy.stats import multivariate_normal

    obj, m, _, q = old_file
    logits = np.column_stack([
        multivariate_normal(np.asarray(mu), (1 + 1 / n) * np.asarray(S)).logpdf(q) + np.log(pi)
        for mu, S, n, pi in zip(obj["means"], obj["covariances"], obj["counts"], obj["priors"])]) / 1.5
    expected = np.exp(logits - logits.max(axis=1, keepdims=True))
    expected /= expected.sum(axis=1, keepdims=True)
    assert np.allclose(m.predict_proba(q), expected, rtol=1e-9, atol=1e-12)


def test_old_and_new_files_of_the_same_model_predict_alike(old_file):
    _, old, new, q = old_file
    assert np.array_equal(old.predict_proba(q), new.predict_proba(q))
