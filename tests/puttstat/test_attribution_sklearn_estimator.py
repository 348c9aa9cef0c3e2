"""puttstat.attribution.sklearn_estimator: SignatureClassifier is a module-level class that
pickles by reference, and estimators pickled under its old home still load."""
import pickle
import subprocess
import sys

import joblib
import numpy as np
import pytest
from _attribution_data import gaussian_classes

import puttstat.attribution.estimator as public
from puttstat.attribution.sklearn_estimator import SignatureClassifier


@pytest.fixture(scope="module")
def data():
    return gaussian_classes()


@pytest.fixture(scope="module")
def fitted(data):
    return SignatureClassifier().fit(*data)


def test_the_public_name_is_the_module_level_class():
    assert public.SignatureClassifier is SignatureClassifier
    assert (SignatureClassifier.__module__, SignatureClassifier.__qualname__) == (
        "puttstat.attribution.sklearn_estimator", "SignatureClassifier")


def test_pickled_by_reference_to_its_module(fitted):
    assert b"puttstat.attribution.sklearn_estimator" in pickle.dumps(fitted)


def test_joblib_round_trip_predicts_the_same(fitted, data, tmp_path):
    joblib.dump(fitted, tmp_path / "est.joblib")
    again = joblib.load(tmp_path / "est.joblib")
    assert np.array_equal(again.predict_proba(data[0]), fitted.predict_proba(data[0]))


def test_a_pickle_naming_the_old_module_loads(fitted, data, monkeypatch):
    # before the class moved it was pickled as puttstat.attribution.estimator.SignatureClassifier
    monkeypatch.setattr(SignatureClassifier, "__module__", "puttstat.attribution.estimator")
    old = pickle.dumps(fitted)
    monkeypatch.undo()
    assert b"puttstat.attribution.sklearn_estimator" not in old
    again = pickle.loads(old)
    assert type(again) is SignatureClassifier
    assert np.array_equal(again.predict_proba(data[0]), fitted.predict_proba(data[0]))


def test_the_public_module_imports_no_sklearn():
    code = ("import sys, puttstat.attribution.estimator; "
            "print(any(k.split('.')[0] == 'sklearn' for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        public.Nope  # noqa: B018
