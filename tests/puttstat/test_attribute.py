"""The attribution model on feature arrays: conventions, persistence, uncertainty,
calibration, unknown players. (End-to-end tests on synthetic strokes: test_study.py.)"""
import json
import pickle

import numpy as np
import pytest

from puttstat.attribution.crossval import stratified_folds
from puttstat.attribution.evaluation import classification_metrics, evaluate_attribution
from puttstat.attribution.model import SCHEMA_VERSION, load_model
from puttstat.attribution.training import fit_attribution
from swarmfit.errors import InputFileNotFound, UserInputError

CENTRES = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 1.0], [0.0, 3.0, -1.0], [2.0, 2.0, 2.5]])


def gaussian_classes(n_per=25, seed=0, centres=CENTRES, scale=1.0):
    rng = np.random.default_rng(seed)
    X = np.vstack([rng.normal(c, scale, size=(n_per, len(c))) for c in centres])
    y = np.repeat([f"P{i + 1}" for i in range(len(centres))], n_per)
    return X, y


# ------------------------------------------------------------------ scikit-learn conventions

def test_sklearn_clone_cross_val_score_pipeline_pickle():
    from sklearn.base import clone
    from sklearn.model_selection import cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from puttstat.attribution.estimator import SignatureClassifier

    X, y = gaussian_classes()
    est = SignatureClassifier(shrinkage=0.3, unknown_quantile=0.05)
    assert clone(est).get_params()["shrinkage"] == 0.3
    est.set_params(shrinkage="auto")
    assert est.get_params()["shrinkage"] == "auto"
    scores = cross_val_score(est, X, y, cv=5, scoring="neg_log_loss")
    assert np.all(np.isfinite(scores)) and -scores.mean() < 0.8
    pipe = make_pipeline(StandardScaler(), SignatureClassifier()).fit(X, y)
    assert pipe.predict(X[:3]).tolist() == ["P1"] * 3 or pipe.score(X, y) > 0.7
    fitted = SignatureClassifier().fit(X, y)
    assert fitted.classes_.tolist() == ["P1", "P2", "P3", "P4"]
    again = pickle.loads(pickle.dumps(fitted))
    assert np.allclose(again.predict_proba(X), fitted.predict_proba(X))


@pytest.mark.slow
def test_sklearn_estimator_checks():
    from sklearn.utils.estimator_checks import check_estimator

    from puttstat.attribution.estimator import SignatureClassifier

    # fixed hyper-parameters keep the ~40 checks quick; the CV search is tested elsewhere
    results = check_estimator(SignatureClassifier(cv=2, shrinkage=0.5, structure="full"), on_fail=None)
    failed = [(r["check_name"], str(r["exception"])[:200]) for r in results if r["status"] == "failed"]
    assert failed == []


def test_sklearn_is_not_imported_by_the_model_core():
    import subprocess
    import sys

    code = ("import sys, puttstat.attribution.model as a; m = a.AttributionModel.from_json; "
            "print(any(k.split('.')[0] in ('sklearn', 'pandas', 'matplotlib') for k in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ------------------------------------------------------------------ persistence

def test_json_round_trip_gives_identical_predictions(tmp_path):
    X, y = gaussian_classes()
    model = fit_attribution(X, y, feature_names=["f1", "f2", "f3"], seed=1)
    path = model.save(tmp_path / "model.json")
    obj = json.loads(path.read_text())
    assert obj["schema_version"] == SCHEMA_VERSION
    assert obj["unknown"]["threshold"] == pytest.approx(model.unknown_threshold)
    back = load_model(tmp_path)
    assert back.classes == model.classes and back.feature_names == ["f1", "f2", "f3"]
    assert np.array_equal(back.predict_proba(X), model.predict_proba(X))
    assert np.array_equal(back.is_unknown(X), model.is_unknown(X))


def test_model_of_another_version_or_corrupted_is_a_clear_error(tmp_path):
    X, y = gaussian_classes()
    obj = fit_attribution(X, y).to_json()
    p = tmp_path / "model.json"
    p.write_text(json.dumps(dict(obj, schema_version="puttstat.attribution/0")))
    with pytest.raises(UserInputError, match="schema version .* not supported"):
        load_model(p)
    p.write_text(json.dumps(obj)[:-20])
    with pytest.raises(UserInputError, match="corrupted model file"):
        load_model(p)
    bad = dict(obj)
    bad["covariances"] = [[[1.0]]]
    p.write_text(json.dumps(bad))
    with pytest.raises(UserInputError, match="damaged"):
        load_model(p)
    bad = dict(obj)
    bad["covariances"] = (-np.asarray(obj["covariances"])).tolist()
    p.write_text(json.dumps(bad))
    with pytest.raises(UserInputError, match="damaged"):
        load_model(p)
    with pytest.raises(InputFileNotFound):
        load_model(tmp_path / "missing")


# ------------------------------------------------------------------ the model itself

def test_small_classes_never_give_a_singular_covariance():
    rng = np.random.default_rng(2)
    X = rng.normal(size=(9, 6))  # 3 trials per class in 6 dimensions
    y = np.repeat(["a", "b", "c"], 3)
    for lam in ("auto", 0.0, 0.5):
        m = fit_attribution(X, y, shrinkage=lam, seed=0)
        assert np.all(np.linalg.eigvalsh(m.covs) > 0)
        p = m.predict_proba(rng.normal(size=(5, 6)))
        assert np.all(np.isfinite(p)) and np.allclose(p.sum(axis=1), 1)


def test_zero_stroke_covariance_equals_none_and_large_one_softens():
    X, y = gaussian_classes()
    m = fit_attribution(X, y, seed=0)
    q = CENTRES + 0.3
    zero = np.zeros((len(q), 3, 3))
    assert np.allclose(m.predict_proba(q, zero), m.predict_proba(q))
    big = np.repeat(4.0 * np.eye(3)[None], len(q), axis=0)
    sharp, soft = m.predict_proba(q).max(axis=1), m.predict_proba(q, big).max(axis=1)
    assert np.all(soft < sharp)
    assert np.all(m.distance2(q, big) < m.distance2(q))


def test_deconvolution_recovers_the_class_covariance_under_known_fit_noise():
    # true within-player spread: identity; each stroke's own fit noise: 0.8 I, known
    rng = np.random.default_rng(4)
    n = 3000  # sd of a variance estimate ~ 1.8 * sqrt(2 / n) = 0.05
    centres = CENTRES[:2]
    truth = np.vstack([rng.normal(c, 1.0, size=(n, 3)) for c in centres])
    noise_cov = 0.8 * np.eye(3)
    X = truth + rng.multivariate_normal(np.zeros(3), noise_cov, size=len(truth))
    y = np.repeat(["a", "b"], n)
    S = np.repeat(noise_cov[None], len(X), axis=0)
    with_dec = fit_attribution(X, y, S, shrinkage=0.05, seed=0)
    without = fit_attribution(X, y, S, shrinkage=0.05, deconvolve=False, seed=0)
    assert np.allclose(with_dec.covs, np.eye(3), atol=0.2)
    assert np.allclose(without.covs, 1.8 * np.eye(3), atol=0.3)


@pytest.mark.parametrize("seed", range(4))
def test_calibrated_on_fresh_data_and_unknown_rate_near_the_quantile(seed):
    X, y = gaussian_classes(30, seed=seed, scale=1.2)
    m = fit_attribution(X, y, seed=seed)
    Xt, yt = gaussian_classes(200, seed=100 + seed, scale=1.2)
    yi = np.searchsorted(m.classes, yt)
    met = classification_metrics(m.predict_proba(Xt), yi, m.classes)
    assert met["ece"] <= 0.06
    rate = m.is_unknown(Xt).mean()
    assert rate <= 0.10
    far = np.array([[12.0, -10.0, 0.0], [-9.0, 8.0, 9.0], [6.0, 6.0, -8.0]])
    assert m.is_unknown(far).all()


def test_unknown_rate_matches_the_quantile_over_many_seeds():
    rates = []
    for seed in range(12):
        X, y = gaussian_classes(30, seed=seed)
        m = fit_attribution(X, y, seed=seed, unknown_quantile=0.05)
        Xt, _ = gaussian_classes(100, seed=1000 + seed)
        rates.append(m.is_unknown(Xt).mean())
    rates = np.array(rates)
    # out-of-fold threshold: close to 5% on average (a little less, full-data model is tighter)
    assert 0.01 <= rates.mean() <= 0.09, rates


def test_bad_inputs_are_refused():
    X, y = gaussian_classes()
    with pytest.raises(UserInputError, match="NaN"):
        fit_attribution(np.where(X > 2.5, np.nan, X), y)
    with pytest.raises(UserInputError, match="labels"):
        fit_attribution(X, y[:-1])
    with pytest.raises(UserInputError, match="unknown_quantile"):
        fit_attribution(X, y, unknown_quantile=0.7)
    m = fit_attribution(X, y)
    with pytest.raises(UserInputError, match="expected shape"):
        m.predict_proba(np.zeros((2, 4)))
    with pytest.raises(UserInputError, match="covariances"):
        m.predict_proba(X[:2], np.zeros((2, 2, 2)))


# ------------------------------------------------------------------ metrics and evaluation

def test_metrics_on_hand_computed_values():
    proba = np.array([[0.7, 0.2, 0.1], [0.1, 0.6, 0.3], [0.5, 0.4, 0.1], [0.2, 0.2, 0.6]])
    yi = np.array([0, 1, 1, 2])
    m = classification_metrics(proba, yi, ["a", "b", "c"])
    assert m["accuracy"] == 0.75
    assert m["log_loss"] == pytest.approx(-np.mean(np.log([0.7, 0.6, 0.4, 0.6])))
    brier = np.mean([0.09 + 0.04 + 0.01, 0.01 + 0.16 + 0.09, 0.25 + 0.36 + 0.01, 0.04 + 0.04 + 0.16])
    assert m["brier"] == pytest.approx(brier)
    # bins: 0.7 (correct), 0.6 + 0.6 (both correct), 0.5 (wrong)
    ece = (1 * abs(1 - 0.7) + 2 * abs(1 - 0.6) + 1 * abs(0 - 0.5)) / 4
    assert m["ece"] == pytest.approx(ece)
    assert m["confusion_matrix"] == [[1, 0, 0], [1, 1, 0], [0, 0, 1]]
    assert sum(b["count"] for b in m["reliability"]["a"]) == 4


def test_stratified_folds_are_balanced_and_seeded():
    yi = np.repeat(np.arange(3), [10, 7, 5])
    f = stratified_folds(yi, 5, seed=3)
    for c in range(3):
        counts = np.bincount(f[yi == c], minlength=5)
        assert counts.max() - counts.min() <= 1
    assert np.array_equal(f, stratified_folds(yi, 5, seed=3))


def test_evaluation_reports_every_model_on_the_same_folds():
    X, y = gaussian_classes(12, seed=5, centres=CENTRES[:3])
    ev = evaluate_attribution(X, y, seed=0, n_splits=3)
    assert set(ev["models"]) == {"signature", "qda", "lda", "gaussian_nb", "logistic"}
    assert ev["best_baseline"] in ev["models"]
    for met in ev["models"].values():
        assert met["n"] == len(X) and 0 <= met["ece"] <= 1
    assert json.loads(json.dumps(ev)) == ev


def test_structure_follows_the_data():
    rng = np.random.default_rng(7)
    # strongly correlated features: full covariances predict better than variances only
    base = rng.normal(size=(4 * 40, 1))
    X = np.hstack([base, base + 0.05 * rng.normal(size=base.shape), rng.normal(size=base.shape)])
    y = np.repeat(["a", "b", "c", "d"], 40)
    X[:, 0] += np.repeat([0.0, 0.3, 0.6, 0.9], 40)
    X[:, 2] += np.repeat([0.0, 2.0, 4.0, 6.0], 40)
    assert fit_attribution(X, y, seed=0).info["structure"] == "full"
    m = fit_attribution(X, y, structure="diagonal", seed=0)
    assert np.count_nonzero(m.covs[0] - np.diag(np.diag(m.covs[0]))) == 0


def test_circular_features_are_wrapped():
    rng = np.random.default_rng(8)
    # an angle that straddles +-pi for class "a" and sits at 0 for class "b"
    ang_a = np.mod(np.pi + 0.2 * rng.normal(size=40) + np.pi, 2 * np.pi) - np.pi
    ang_b = 0.2 * rng.normal(size=40)
    X = np.column_stack([np.r_[ang_a, ang_b], rng.normal(size=80)])
    y = np.repeat(["a", "b"], 40)
    m = fit_attribution(X, y, feature_names=["c1", "x"], seed=0)
    assert m.circular == ["c1"]
    assert abs(abs(m.means[0, 0]) - np.pi) < 0.1
    q = np.array([[np.pi - 0.05, 0.0], [-np.pi + 0.05, 0.0], [0.05, 0.0]])
    assert m.predict(q).tolist() == ["a", "a", "b"]
    assert not m.is_unknown(q[:2]).any()


def test_model_file_from_before_log_features_loads_with_the_old_behaviour(tmp_path):
    # files written before `log_features` (and, earlier, `floor` and `circular_features`)
    # existed: the model then used raw features, no angle wrapping and plain softmax(logits / T)
    X, y = gaussian_classes()
    X = X + 10.0  # all positive: "auto" would log-scale every feature, so the default matters
    obj = fit_attribution(X, y, feature_names=["f1", "f2", "f3"], log_transform=False, temperature=1.5,
                          seed=1).to_json()
    old = {k: v for k, v in obj.items() if k not in ("log_features", "floor", "circular_features")}
    p = tmp_path / "model.json"
    p.write_text(json.dumps(old))
    m = load_model(p)
    assert m.log_features == [] and m.circular == [] and m.floor == 0.0
    # independent computation: Gaussians N(mu_c, (1 + 1/n_c) Sigma_c) on the raw features
    from scipy.stats import multivariate_normal

    q = X[::9] + 0.2
    logits = np.column_stack([
        multivariate_normal(np.asarray(mu), (1 + 1 / n) * np.asarray(S)).logpdf(q) + np.log(pi)
        for mu, S, n, pi in zip(obj["means"], obj["covariances"], obj["counts"], obj["priors"])]) / 1.5
    expected = np.exp(logits - logits.max(axis=1, keepdims=True))
    expected /= expected.sum(axis=1, keepdims=True)
    assert np.allclose(m.predict_proba(q), expected, rtol=1e-9, atol=1e-12)
    with_fields = tmp_path / "new.json"
    with_fields.write_text(json.dumps(obj))  # trained as the old model was: same predictions
    assert np.array_equal(m.predict_proba(q), load_model(with_fields).predict_proba(q))


def test_the_search_keeps_its_out_of_fold_predictions(monkeypatch):
    # the winner's out-of-fold logits come from the search: one pass per grid point, no extra one
    import puttstat.attribution.crossval as crossval
    import puttstat.attribution.training as training

    calls = []
    real = crossval.out_of_fold

    def counting(data, lam, *args, **kwargs):
        calls.append(lam)
        return real(data, lam, *args, **kwargs)

    monkeypatch.setattr(crossval, "out_of_fold", counting)  # the search's passes
    monkeypatch.setattr(training, "out_of_fold", counting)  # a pass outside the search
    X, y = gaussian_classes(12, seed=3)
    m = fit_attribution(X, y, seed=0)
    assert len(calls) == 2 * len(crossval.SHRINKAGE_GRID)
    assert len(m.info["cv_log_loss"]) == len(calls)
    calls.clear()
    fit_attribution(X, y, structure="full", shrinkage=0.3, seed=0)
    assert calls == [0.3]


# ------------------------------------------------------------------ stroke uncertainty

def _exact_stroke(player: str, noise_cm: float):
    """A stroke "fitted" at its true parameters (curve + Gaussian noise of ``noise_cm``)."""
    from types import SimpleNamespace

    from puttstat.model import curve
    from puttstat.phases import stroke_phases
    from puttstat.synth.players import player_params, stroke_window

    x = np.asarray(player_params(player), dtype=float).reshape(-1)
    frames = np.arange(0.0, np.floor(stroke_window(x)) + 1)
    x_cm = curve(x, frames) + np.random.default_rng(1).normal(0.0, noise_cm, len(frames))
    return SimpleNamespace(x=x, frames=frames, x_cm=x_cm, fps=210.0,
                           phases=stroke_phases(x, 210.0, frames[-1]))


def test_laplace_draws_agree_with_the_delta_method_when_linear_and_are_wider_when_not():
    from puttstat.attribution.features import stroke_features

    n = 2000  # sd of a standard deviation estimate: 1 / sqrt(2 n) = 1.6 %
    precise = _exact_stroke("P1", 0.05)
    x_delta, delta = stroke_features(precise)
    x_draws, draws = stroke_features(precise, laplace="draws", n_draws=n, seed=3)
    assert np.array_equal(x_delta, x_draws)  # the feature vector is the point fit's either way
    ratio = np.sqrt(np.diag(draws) / np.diag(delta))
    assert np.all(np.abs(ratio - 1) < 0.12), ratio  # ~7 sd; a wrong draw scale is off by far more
    Li = np.linalg.inv(np.linalg.cholesky(delta))
    ev = np.linalg.eigvalsh(Li @ draws @ Li.T)  # same shape, not only the same variances
    assert 0.75 < ev.min() and ev.max() < 1.45, ev
    again = stroke_features(precise, laplace="draws", n_draws=n, seed=3)[1]
    assert np.array_equal(again, draws)
    assert not np.array_equal(stroke_features(precise, laplace="draws", n_draws=n, seed=4)[1], draws)
    # a 30 times noisier stroke: the draws leave the linear regime and spread the phases more
    # than the delta method (the reason "delta" is the default; see stroke_features). P1's
    # stroke (no cancelling sinusoids since the players were re-solved) stays nearly linear
    # up to about 1 cm of noise (ratios 1.02-1.4 at 0.5 cm, where the old P1 gave > 1.8).
    noisy = _exact_stroke("P1", 1.5)
    _, delta = stroke_features(noisy)
    _, draws = stroke_features(noisy, laplace="draws", n_draws=n, seed=3)
    ratio = np.sqrt(np.diag(draws) / np.diag(delta))
    assert np.all(ratio > 1.05) and ratio.max() > 1.8, ratio
    with pytest.raises(UserInputError, match="laplace"):
        stroke_features(precise, laplace="sampled")


# ------------------------------------------------------------------ against plain baselines (issue 10, part 5)

def _shared_covariance_world(seed, n_per):
    """Six classes with one shared, correlated covariance (LDA's own assumptions), centred
    so that no feature keeps one sign (no log scale)."""
    rng = np.random.default_rng(1234)  # the same world for every seed
    A = rng.normal(size=(5, 5)) * 0.5 + np.eye(5)
    centres = rng.normal(size=(6, 5)) * 1.6
    centres -= centres.mean(axis=0)
    data = np.random.default_rng(seed)
    X = np.vstack([c + data.normal(size=(n_per, 5)) @ A.T for c in centres])
    return X, np.repeat([f"P{i + 1}" for i in range(6)], n_per)


@pytest.mark.slow
def test_as_good_as_lda_where_lda_is_right_and_finds_the_unknown_player():
    """LDA's world (shared covariance, Gaussian classes), 6 seeds of 6 x 30 training strokes
    and 6 x 40 fresh ones: our mean log loss is at most LDA's (outright), and a far player is
    flagged on every stroke while known strokes are flagged at most 5 % + 2 SE."""
    from puttstat.attribution.evaluation import evaluate_fresh

    ours, lda, false, found = [], [], [], []
    for seed in range(6):
        X, y = _shared_covariance_world(seed, 30)
        Xt, yt = _shared_covariance_world(100 + seed, 40)
        far = np.random.default_rng(seed).normal(size=(10, 5)) + 9.0
        ev = evaluate_fresh(X, y, None, np.vstack([Xt, far]), np.concatenate([yt, ["new"] * 10]),
                            unknown_label="new", seed=seed)
        m = ev["models"]
        ours.append(m["signature"]["log_loss"])
        lda.append(m["lda"]["log_loss"])
        false.append(m["signature"]["false_flag_rate"])
        found.append(m["signature"]["unknown_flag_rate"])
        assert set(m) == {"signature", "qda", "lda", "gaussian_nb", "logistic"}
        assert ev["n_test_known"] == 240 and ev["n_test_unknown"] == 10
    assert np.mean(ours) <= np.mean(lda), (ours, lda)
    assert min(found) == 1.0
    false = np.array(false)
    assert false.mean() <= 0.05 + 2 * false.std(ddof=1) / np.sqrt(len(false)), false


def test_pooled_mahalanobis_baseline_flags_its_stated_share():
    from puttstat.attribution.unknown import pooled_mahalanobis_unknown

    X, y = _shared_covariance_world(0, 60)
    yi = np.searchsorted(np.unique(y), y)
    Xt, _ = _shared_covariance_world(1, 200)
    d2, flags, thr = pooled_mahalanobis_unknown(X, yi, Xt, rate=0.05, seed=0)
    assert d2.shape == (1200,) and np.array_equal(flags, d2 > thr)
    assert 0.02 <= flags.mean() <= 0.09


def test_fresh_evaluation_refuses_test_players_the_training_never_saw_unless_unknown():
    from puttstat.attribution.evaluation import evaluate_fresh

    X, y = gaussian_classes(10, seed=0)
    with pytest.raises(UserInputError, match="not training players"):
        evaluate_fresh(X, y, None, X[:3], np.array(["P1", "P2", "Q"]), baselines=False)
    ev = evaluate_fresh(X, y, None, X[:3], np.array(["P1", "P1", "Q"]), unknown_label="Q", baselines=False)
    assert ev["n_test_unknown"] == 1 and ev["models"]["signature"]["unknown_flag_rate"] in (0.0, 1.0)
