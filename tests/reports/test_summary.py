"""The summary section (reports.summary): verdicts, tolerances read from PART=VALUE, bad settings refused."""
import math

import pytest

from reports.summary import FAIL, NOT_JUDGED, PASS, Check, Criterion, parse_tolerances, summary_section

CRIT = {"fit": Criterion("fit", "median MSE", "max", 1.0), "acc": Criterion("acc", "accuracy", "min", 0.9, 0, 1)}


def _check(key, value):
    return Check(key, f"part {key}", "result", "sure", "compared", value)


@pytest.mark.parametrize("key, value, tol, verdict", [("fit", 0.8, 1.0, PASS), ("fit", 1.0, 1.0, PASS),
                                                      ("fit", 1.2, 1.0, FAIL), ("acc", 0.95, 0.9, PASS),
                                                      ("acc", 0.85, 0.9, FAIL), ("acc", None, 0.9, NOT_JUDGED),
                                                      ("fit", math.nan, 1.0, NOT_JUDGED)])
def test_verdict(key, value, tol, verdict):
    assert _check(key, value).verdict(CRIT[key], tol) == verdict


def test_defaults_and_settings():
    assert parse_tolerances(None, CRIT) == {"fit": 1.0, "acc": 0.9}
    assert parse_tolerances(["fit=0.5", "acc = 1", "fit=2"], CRIT) == {"fit": 2.0, "acc": 1.0}


@pytest.mark.parametrize("item, words", [("fit", "PART=VALUE"), ("=1", "PART=VALUE"), ("fit=", "PART=VALUE"),
                                         ("nope=1", "unknown part 'nope'"), ("fit=abc", "not a number"),
                                         ("fit=0", "above 0"), ("fit=-1", "above 0"), ("acc=1.5", "at most 1"),
                                         ("fit=nan", "above 0"), ("acc=-0.1", "at least 0")])
def test_bad_settings_name_the_setting(item, words):
    with pytest.raises(ValueError) as err:
        parse_tolerances([item], CRIT)
    msg = str(err.value)
    assert msg.startswith(f"tolerance: {item!r}") and words in msg and "\n" not in msg


def test_a_tolerance_flips_the_verdict_in_the_section():
    checks = [_check("fit", 0.8), _check("acc", 0.95)]
    table = lambda tol: summary_section(checks, CRIT, parse_tolerances(tol, CRIT)).blocks[1].frame  # noqa: E731
    assert table([])["verdict"].tolist() == [PASS, PASS]
    flipped = summary_section(checks, CRIT, parse_tolerances(["fit=0.5"], CRIT))
    assert flipped.blocks[1].frame["verdict"].tolist() == [FAIL, PASS]
    assert "1 of 2 judged parts pass" in flipped.blocks[0].text and "part fit fail" in flipped.blocks[0].text
    assert "(default 1)" in flipped.blocks[2].text


def test_not_judged_says_why():
    sec = summary_section([Check("fit", "fits", "none", "–", "–", None, "no chains")], CRIT, {"fit": 1.0, "acc": .9})
    assert sec.blocks[1].frame["result"][0] == "none (not judged: no chains)"
    assert "0 of 0 judged parts pass" in sec.blocks[0].text and "1 not judged" in sec.blocks[0].text
