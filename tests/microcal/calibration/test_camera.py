"""camera.json's object and OpenCV's FileStorage YAML, read back by cv2.FileStorage."""
import numpy as np
import pytest

from microcal.calibration.camera import camera_arrays, camera_json, lovo_summary, write_opencv_yaml
from microcal.calibration.fit import fit_camera, leave_one_view_out
from microcal.calibration.targets import Detection, ViewRecord
from microcal.synth.camera import synthetic_views
from swarmfit.errors import UserInputError


@pytest.fixture(scope="module")
def camera():
    views = synthetic_views(n_views=4, seed=41)
    objects, images = [v.object_points for v in views], [v.image_points for v in views]
    fit = fit_camera(objects, images, (640, 480))
    records = [ViewRecord(f"v{k}.png", Detection(v.image_points, v.object_points, 6, 9, "synthetic"))
               for k, v in enumerate(views)]
    records.insert(1, ViewRecord("missing.png", None, "no chessboard of 6x9 (or 9x6) found"))
    return fit, camera_json(fit, records, lovo=leave_one_view_out(fit, objects, images))


def test_the_object_lists_every_input_and_the_used_views_errors(camera):
    fit, cam = camera
    assert [v["file"] for v in cam["views"]] == ["v0.png", "missing.png", "v1.png", "v2.png", "v3.png"]
    assert [v["used"] for v in cam["views"]] == [True, False, True, True, True]
    assert cam["views"][2]["rms_px"] == pytest.approx(fit.view_rms_px[1]) and "rms_px" not in cam["views"][1]
    assert cam["rms_px"] == fit.rms_px and cam["leave_one_view_out_rms_px"] > fit.rms_px
    assert cam["dist_names"] == ["k1", "k2", "p1", "p2", "k3"] and len(cam["dist_coeffs"]) == 5
    assert cam["standard_errors"]["fx"] > 0 and cam["at_bounds"] == []


def test_opencv_reads_the_yaml_back(camera, tmp_path):
    cv2 = pytest.importorskip("cv2")
    _, cam = camera
    write_opencv_yaml(tmp_path / "cam.yml", cam)
    fs = cv2.FileStorage(str(tmp_path / "cam.yml"), cv2.FILE_STORAGE_READ)
    assert np.allclose(fs.getNode("camera_matrix").mat(), cam["camera_matrix"])
    assert np.allclose(fs.getNode("distortion_coefficients").mat().ravel(), cam["dist_coeffs"])
    assert (fs.getNode("image_width").real(), fs.getNode("image_height").real()) == (640, 480)
    assert fs.getNode("per_view_reprojection_errors").mat().shape == (4, 1)
    fs.release()
    assert [p.name for p in tmp_path.iterdir()] == ["cam.yml"]        # no temporary left


def test_not_a_camera_file():
    with pytest.raises(UserInputError, match="cam.json: not a camera file"):
        camera_arrays({"rms_px": 1}, "cam.json")
    assert lovo_summary(np.array([np.nan]), [3]) is None
