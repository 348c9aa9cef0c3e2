"""puttstat.model_selection: K = 1..4 under one likelihood; the best-K rule."""
from __future__ import annotations

import math

import numpy as np
import pytest

from puttstat.cloud import Cloud
from puttstat.model import curve
from puttstat.model_selection import ROW_KEYS, compare_stroke_models, rule_best_loo
from swarmfit.compare import information_criteria
from swarmfit.errors import UserInputError

FAST = {"max_draws": 1000}


def _one_sinusoid(seed, sigma=0.8):
    rng = np.random.default_rng(seed)
    t = np.arange(0, 170)
    keep = rng.random(t.size) > 0.1
    keep[0] = True
    t = t[keep]
    amp = rng.uniform(8, 20)
    y = curve(np.array([amp, np.pi / rng.uniform(80, 110), -np.pi]), t.astype(float))
    return Cloud(frame=t, x_cm=y + sigma * rng.standard_normal(t.size))


def _player(name, seed):
    from puttstat.synth.players import sample_player_params, synth_stroke

    rng = np.random.default_rng(seed)
    for _ in range(50):
        try:
            return synth_stroke(sample_player_params(name, rng), rng)[0]
        except UserInputError:
            continue
    raise AssertionError("no synthetic stroke")


def test_rule_best_loo():
    assert rule_best_loo([-300.0, -250.0, -249.0], [20.0, 1.5, 0.0]) == 1
    assert rule_best_loo([-300.0, -250.0, -240.0], [20.0, 2.0, 0.0]) == 2
    assert rule_best_loo([-100.0, -99.0, -98.5], [1.0, 0.5, 0.0]) == 0
    assert rule_best_loo([-100.0, -90.0], [6.0, 0.0]) == 0          # within 2 dse
    with pytest.raises(UserInputError):
        rule_best_loo([], [])


def test_information_criteria_rows_follow_one_convention():
    res = compare_stroke_models(_one_sinusoid(0), 2, seed=1, criterion="bic")
    for k, row in res.table.iterrows():
        n = len(res.fits[k].frames)
        ic = information_criteria(row["mse"] * n, n, 3 * k)
        assert row["loglik"] == pytest.approx(ic["loglik"])
        assert row["aic"] == pytest.approx(2 * (3 * k + 1) - 2 * ic["loglik"])
        assert row["bic"] == pytest.approx((3 * k + 1) * math.log(n) - 2 * ic["loglik"])
    assert res.criterion == "bic" and res.best == int(res.table["bic"].idxmin())
    d = res.to_json_dict()
    assert [r["components"] for r in d["models"]] == [1, 2]
    assert set(ROW_KEYS) <= set(d["models"][0])


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_one_sinusoid_strokes_choose_one_component(seed):
    res = compare_stroke_models(_one_sinusoid(seed), 3, seed=seed, posterior_options=FAST)
    assert res.criterion == "loo"
    assert res.best == 1, res.table
    assert res.table["weight"].sum() == pytest.approx(1.0, abs=1e-6)
    assert np.all(np.isfinite(res.table["elpd_loo"]))


@pytest.mark.slow
@pytest.mark.parametrize("name,seed", [("P1", 4), ("P3", 5), ("P5", 6)])
def test_table2_strokes_need_at_least_two_components(name, seed):
    res = compare_stroke_models(_player(name, seed), 3, seed=seed, posterior_options=FAST)
    assert res.best >= 2, res.table
    # the paper's observation: one sinusoid is far worse (MSE 2.66 vs 0.71 / 0.69)
    assert res.table.loc[1, "mse"] > 2 * res.table.loc[2, "mse"]


def test_bad_arguments():
    c = _one_sinusoid(0)
    with pytest.raises(UserInputError, match="^max_components: expected an integer 1..4"):
        compare_stroke_models(c, 5)
    with pytest.raises(UserInputError, match="criterion"):
        compare_stroke_models(c, 2, criterion="waic")
    tiny = Cloud(frame=np.arange(4), x_cm=np.zeros(4))
    with pytest.raises(UserInputError, match="too few"):
        compare_stroke_models(tiny, 2, criterion="bic")
