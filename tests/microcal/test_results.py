"""The saved-results layout (microcal.results)."""
import json

import numpy as np
import pandas as pd
import pytest

from microcal.results import LAYOUT_VERSION, jsonable, load_results, save_task
from swarmfit.errors import InputFileNotFound, UserInputError


def _save(root, **kw):
    args = dict(inputs={"cal": "cal.csv"}, settings={"order": 3}, seed=7,
                result={"rms": np.float64(0.25), "coefficients": np.array([1.0, 2.0])},
                tables={"runs": pd.DataFrame({"seed": [1, 2, 3], "loss": [0.3, 0.2, 0.1]})})
    args.update(kw)
    return save_task(root, "focus-fit", **args)


def test_round_trip_keeps_result_settings_seed_and_tables(tmp_path):
    _save(tmp_path / "res")
    saved = load_results(tmp_path / "res")["focus-fit"]
    assert saved.task == "focus-fit" and saved.seed == 7 and saved.settings == {"order": 3}
    assert saved.result == {"rms": 0.25, "coefficients": [1.0, 2.0]}
    assert saved.inputs == {"cal": "cal.csv"} and saved.meta["layout_version"] == LAYOUT_VERSION
    assert saved.tables() == ["runs"] and saved.table("runs")["loss"].tolist() == [0.3, 0.2, 0.1]


def test_saving_again_replaces_the_task_and_keeps_others(tmp_path):
    root = tmp_path / "res"
    _save(root)
    save_task(root, "colour", result={"total_abs_error_255": 310.0})
    _save(root, tables={})
    saved = load_results(root)
    assert sorted(saved) == ["colour", "focus-fit"] and saved["focus-fit"].tables() == []
    assert not [p for p in root.iterdir() if p.name.startswith(".")]


def test_artefacts_are_copied_and_named_results_coexist(tmp_path):
    art = tmp_path / "mosaic.png"
    art.write_bytes(b"\x89PNG")
    root = tmp_path / "res"
    save_task(root, "stitch", result={"width": 10}, artefacts={"mosaic.png": art}, name="stitch-a")
    save_task(root, "stitch", result={"width": 12}, name="stitch-b")
    saved = load_results(root)
    assert sorted(saved) == ["stitch-a", "stitch-b"]
    assert saved["stitch-a"].artefact("mosaic.png").read_bytes() == b"\x89PNG"
    with pytest.raises(UserInputError, match="no such saved file"):
        saved["stitch-b"].artefact("mosaic.png")


def test_nan_is_refused_and_nothing_is_written(tmp_path):
    with pytest.raises(ValueError, match="non-finite"):
        _save(tmp_path / "res", result={"rms": float("nan")})
    assert not (tmp_path / "res" / "focus-fit").exists()


def test_unknown_task_and_bad_name_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown task"):
        save_task(tmp_path, "nope", result={})
    with pytest.raises(UserInputError, match="invalid result name"):
        save_task(tmp_path, "colour", result={}, name="../x")


@pytest.mark.parametrize("case", ["missing", "file", "empty", "corrupt", "old_version", "foreign"])
def test_load_errors_name_the_folder(tmp_path, case):
    root = tmp_path / "res"
    if case == "file":
        root.write_text("x")
    elif case != "missing":
        root.mkdir()
    if case in ("corrupt", "old_version", "foreign"):
        _save(root)
        meta_path = root / "focus-fit" / "result.json"
        meta = json.loads(meta_path.read_text())
        if case == "corrupt":
            meta_path.write_text("{nope")
        elif case == "old_version":
            meta["layout_version"] = 0
            meta_path.write_text(json.dumps(meta))
        else:
            meta["layout"] = "something-else"
            meta_path.write_text(json.dumps(meta))
    error = InputFileNotFound if case == "missing" else UserInputError
    with pytest.raises(error) as exc:
        load_results(root)
    assert str(root) in str(exc.value) and "\n" not in str(exc.value)
    if case == "old_version":
        assert "layout version 0" in str(exc.value)


def test_jsonable_refuses_unknown_types():
    with pytest.raises(TypeError, match="object"):
        jsonable({"a": object()})


def test_a_result_saved_before_schema_3_reads_under_todays_time_names(tmp_path):
    save_task(tmp_path, "distortion", result={"loss": 1.0, "time_s": 0.5, "runs": [{"seed": 1, "time_s": 0.4}],
                                              "posterior": {"n_draws": 10, "time_s": 2.0}},
              tables={"runs": pd.DataFrame({"seed": [1], "time_s": [0.4]})})
    save_task(tmp_path, "focus-map", result={"map_time_s": 0.1, "confidence_median": 0.5})
    save_task(tmp_path, "focus-map", name="old-map", result={"time_s": 0.2})
    save_task(tmp_path, "match", result={"x": 3, "fit_time_s": 0.3, "time_s": 9.0})   # new key wins
    saved = load_results(tmp_path)
    r = saved["distortion"].result
    assert r == {"loss": 1.0, "fit_time_s": 0.5, "runs": [{"seed": 1, "fit_time_s": 0.4}],
                 "posterior": {"n_draws": 10, "sampling_time_s": 2.0}}
    assert saved["distortion"].table("runs").columns.tolist() == ["seed", "fit_time_s"]
    assert saved["focus-map"].result == {"map_time_s": 0.1, "confidence_median": 0.5}   # new layout unchanged
    assert saved["old-map"].result == {"map_time_s": 0.2}
    assert saved["match"].result["fit_time_s"] == 0.3
