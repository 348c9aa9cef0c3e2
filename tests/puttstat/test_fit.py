import json

import numpy as np
import pytest

from puttstat import model
from puttstat.fit import StrokeFit, fit_stroke, is_mirrored, prepare_cloud
from puttstat.phases import PHASE_NAMES, PHASE_OUTPUT_NAMES, PhaseError
from puttstat.synth import players as P
from swarmfit.errors import UserInputError


def _strokes(n, seed):
    rng = np.random.default_rng(seed)
    names = [p.name for p in P.players()]
    return [P.synth_stroke(P.sample_player_params(names[i % 6], rng), rng) for i in range(n)]


def test_fit_recovers_noise_level_and_phases():
    for cloud, truth in _strokes(6, 0):
        fit = fit_stroke(cloud, seed=1)
        assert isinstance(fit, StrokeFit)
        # MSE near sigma^2 (the fit is at least as good as the truth on these points)
        mse_truth = np.mean((model.curve(truth["params"], cloud.frame) - cloud.x_cm) ** 2)
        assert fit.mse <= mse_truth * (1 + 1e-9)
        assert abs(fit.phases["impact_frame"] - truth["phases"]["impact_frame"]) < 4
        assert abs(fit.phases["neg_amplitude"] - truth["phases"]["neg_amplitude"]) < 1.5
        np.testing.assert_allclose(model.canonical(fit.x), fit.x)
        assert fit.params.shape == (3, 3) and fit.components == 3
        assert fit.nfev == fit.result.nfev and fit.stop_reason == "converged"


def test_json_dict_schema():
    cloud, _ = _strokes(1, 1)[0]
    d = fit_stroke(cloud, seed=0).to_json_dict()
    assert set(d) == {"file", "method", "components", "params", "mse", "nfev", "fit_time_s", "phases",
                      "mirrored", "frame_shift"}
    assert d["mirrored"] is False and d["frame_shift"] == 0
    assert [set(p) for p in d["params"]] == [{"a", "b", "c"}] * 3
    assert set(d["phases"]) == set(PHASE_OUTPUT_NAMES.values()) and len(d["phases"]) == len(PHASE_NAMES)
    json.dumps(d, allow_nan=False)


def test_other_methods_and_components():
    cloud, _ = _strokes(1, 2)[0]
    f1 = fit_stroke(cloud, method="random", seed=0, max_evals=500)
    assert f1.nfev == 500 and np.isfinite(f1.mse)
    f2 = fit_stroke(cloud, components=2, seed=0)
    assert f2.params.shape == (2, 3)
    f3 = fit_stroke(cloud, components=3, seed=0)
    assert f3.mse <= f2.mse * (1 + 1e-6)


def test_same_seed_same_fit():
    cloud, _ = _strokes(1, 3)[0]
    a, b = fit_stroke(cloud, seed=4), fit_stroke(cloud, seed=4)
    np.testing.assert_array_equal(a.x, b.x)


def test_bad_input_names_file(tmp_path):
    p = tmp_path / "few.csv"
    p.write_text("frame,x_cm\n" + "".join(f"{i},{-i * 0.1}\n" for i in range(6)))
    with pytest.raises(UserInputError, match="few.csv.*need at least 10 points"):
        fit_stroke(str(p))
    q = tmp_path / "nan.csv"
    q.write_text("frame,x_cm\n0,0\n1,nan\n")
    with pytest.raises(UserInputError, match="nan.csv: row 2"):
        fit_stroke(str(q))
    flat = tmp_path / "flat.csv"
    flat.write_text("frame,x_cm\n" + "".join(f"{i},{0.5 + 0.001 * i}\n" for i in range(40)))
    with pytest.raises(PhaseError, match="flat.csv"):
        fit_stroke(str(flat), seed=0)
    with pytest.raises(UserInputError, match="fps"):
        fit_stroke(str(flat), fps=-1)


@pytest.mark.slow
def test_default_fit_reliability_on_102_synthetic_strokes():
    """Issue 4: the default fit reaches the best optimum any method finds (+0.1 % MSE) on
    >= 99 % of strokes (six Table 2 players, sigma 0.6-1.0 cm, 5-20 % gaps with a
    clustered gap near impact). Reference: :func:`puttstat.fit.reference_mse` (a dense
    default search and an independent dense full-parameter search, other seeds)."""
    from puttstat.fit import reference_mse

    strokes = _strokes(102, 2026)
    fails = []
    for i, (cloud, truth) in enumerate(strokes):
        fit = fit_stroke(cloud, seed=i)
        best = min(reference_mse(cloud.frame, cloud.x_cm, seed=10_000 + i), fit.mse)
        if fit.mse > best * 1.001:
            fails.append((i, fit.mse / best))
    # at exactly 99 % the failures are ~Poisson(1.02): <= 1 would fail 27 % of the time at
    # the target rate itself, <= 2 fails 8 %. The re-solved players' strokes (seed 2026)
    # give 2 (P5 +0.43 %, P3 +0.20 % MSE); the old players' gave at most 1.
    assert len(fails) <= 2, fails


@pytest.mark.parametrize("fps", [120.0, 210.0])
def test_a_stroke_at_another_frame_rate_is_fitted_as_well(fps):
    # frequencies scale with the camera: a 120 fps stroke needs b up to 0.0875 per frame,
    # beyond the paper's 0.05 (per frame at 210 fps); the fit must reach the truth's MSE
    rng = np.random.default_rng(11)
    names = [p.name for p in P.players()]
    for i in range(6):
        cloud, truth = P.synth_stroke(P.sample_player_params(names[i], rng), rng, fps=fps)
        fit = fit_stroke(cloud, seed=i)
        assert fit.fps == fps
        mse_truth = np.mean((model.curve(truth["params"], cloud.frame) - cloud.x_cm) ** 2)
        assert fit.mse <= mse_truth * (1 + 1e-9)
        assert np.all(fit.x[1::3] <= model.bounds(3, fps)[1::3, 1])
        # the impact (a fast zero crossing) is sharply determined; the finish of a soft
        # follow-through is not (P3's trial at 120 fps: its curve stays within the noise of
        # its peak for +-9 frames, so the fitted putt time may move by as much)
        t_imp = fit.phases["impact_frame"] / fps
        assert abs(t_imp - truth["phases"]["impact_frame"] / fps) < 4 / 210
        E = truth["phases"]["putt_frames"]
        soft = np.sqrt(2 * truth["sigma"] / -model.curve_derivative(truth["params"], np.array([E]), 2)[0])
        assert abs(fit.phases["putt_frames"] - E) < 4 * fps / 210 + soft, (i, soft)
        assert abs(fit.phases["neg_amplitude"] - truth["phases"]["neg_amplitude"]) < 1.5


def test_a_track_in_millimetres_is_a_clear_error_naming_the_unit():
    cloud, _ = _strokes(1, 3)[0]
    with pytest.raises(UserInputError, match=r"s\.csv: x_cm reaches .*millimetres"):
        fit_stroke(type(cloud)(frame=cloud.frame, x_cm=10 * cloud.x_cm, name="s.csv"))
    # a long putt in cm (100 cm on the bound) is still a putt
    assert prepare_cloud(cloud.frame, cloud.x_cm * 100 / np.abs(cloud.x_cm).max()).frame_shift == 0


def test_a_cloud_that_does_not_start_at_address_is_refused_or_shifted():
    cloud, _ = _strokes(1, 4)[0]
    late = (cloud.frame + 118, cloud.x_cm)
    with pytest.raises(UserInputError, match=r"starts at frame 118, but frame 0 must be the address.*--start auto"):
        fit_stroke(late, seed=1)
    base = fit_stroke((cloud.frame, cloud.x_cm), seed=1)
    shifted = fit_stroke(late, seed=1, start="auto")
    assert shifted.frame_shift == 118 and base.frame_shift == 0
    assert shifted.mse == pytest.approx(base.mse, rel=1e-9)
    assert shifted.phases["impact_frame"] == pytest.approx(base.phases["impact_frame"], abs=1e-6)
    assert "frame 118 is frame 0" in shifted.notes()[0]
    # a few missed address frames (first detection at frame 5 <= 0.05 s) are not a late start
    keep = cloud.frame >= 5
    assert fit_stroke((cloud.frame[keep], cloud.x_cm[keep]), seed=1).frame_shift == 0
    with pytest.raises(UserInputError, match="start"):
        fit_stroke(late, start="shift")
    early = (cloud.frame - 7, cloud.x_cm)                     # negative frames: not from address either
    with pytest.raises(UserInputError, match="starts at frame -7"):
        fit_stroke(early, seed=1)
    assert fit_stroke(early, seed=1, start="auto").frame_shift == -7


def test_mirror_detection_on_strokes_of_every_player():
    rng = np.random.default_rng(21)
    names = [p.name for p in P.players()]
    for i in range(60):
        cloud, _ = P.synth_stroke(P.player_params(names[i % 6]), rng)
        assert not is_mirrored(cloud.x_cm), i
        assert is_mirrored(-cloud.x_cm), i
    t = np.arange(120.0)
    assert not is_mirrored(10 * np.sin(np.pi * t / 120))      # one side only: no stroke either way


def test_a_mirrored_cloud_is_fitted_mirrored_and_says_so():
    for cloud, truth in _strokes(4, 5):
        fit = fit_stroke((cloud.frame, -cloud.x_cm), seed=2)
        assert fit.mirrored and fit.to_json_dict()["mirrored"] is True
        np.testing.assert_allclose(fit.x_cm, cloud.x_cm)           # the fitted (mirrored) track
        mse_truth = np.mean((model.curve(truth["params"], cloud.frame) - cloud.x_cm) ** 2)
        assert fit.mse <= mse_truth * (1 + 1e-9)
        assert abs(fit.phases["impact_frame"] - truth["phases"]["impact_frame"]) < 4
        assert abs(fit.phases["neg_amplitude"] - truth["phases"]["neg_amplitude"]) < 1.5


# ---- the frame rate travels with the data (issue 19, item 4)
def test_a_cloud_file_at_120_fps_is_fitted_at_120(tmp_path):
    """A file saying ``# fps: 120`` is fitted at 120 fps with no ``fps=``: the frequency bounds follow (the
    stroke needs b beyond the 210 fps cap) and the phases in seconds are the truth's; ``fps=`` must agree."""
    from puttstat.cloud import read_cloud, write_cloud

    cloud, truth = P.synth_stroke(P.player_params("P5"), np.random.default_rng(3), fps=120.0)
    path = str(write_cloud(tmp_path / "b.csv", cloud))
    fit = fit_stroke(path, seed=2)
    assert fit.fps == 120.0 and max(fit.x[1::3]) > 0.05
    assert fit.mse <= np.mean((model.curve(truth["params"], cloud.frame) - cloud.x_cm) ** 2) * (1 + 1e-6)
    assert fit.phases["time_s"] == pytest.approx(truth["phases"]["time_s"], abs=3 / 120)
    assert fit.phases["impact_speed"] == pytest.approx(truth["phases"]["impact_speed"], rel=0.05)
    bare = tmp_path / "bare.csv"                       # the same points without the line: read at 210
    bare.write_text("".join(open(path).readlines()[1:]))
    at_210 = fit_stroke(str(bare), seed=2)
    assert at_210.fps == 210.0 and max(at_210.x[1::3]) <= 0.05 + 1e-12
    assert fit_stroke(path, seed=2, fps=120).fps == 120.0
    with pytest.raises(UserInputError, match="b.csv: recorded at 120 fps .* fps = 210 was given"):
        fit_stroke(path, seed=2, fps=210)
    with pytest.raises(UserInputError, match="recorded at 120 fps"):      # a cloud read from the file too
        fit_stroke(read_cloud(path), seed=2, fps=210)


def test_a_cloud_file_without_the_comment_is_fitted_at_the_default(tmp_path):
    from puttstat.cloud import write_cloud

    cloud, _ = _strokes(1, 4)[0]
    p = write_cloud(tmp_path / "a.csv", cloud)
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(p.read_text().splitlines(keepends=True)[1:]))
    fit = fit_stroke(str(bare), seed=1)
    assert fit.fps == model.DEFAULT_FPS and fit.x.tolist() == fit_stroke(str(p), seed=1).x.tolist()
    assert fit_stroke(str(bare), seed=1, fps=120).fps == 120.0
