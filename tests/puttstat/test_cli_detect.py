"""Tests of ``puttstat detect``: outputs, JSON summary, preview and every bad input."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import av
import imageio.v3 as iio
import numpy as np
import pytest
from _synthcache import phone_video, session_video, still_video

from puttstat.cli import main
from puttstat.cloud import read_cloud
from puttstat.synth.video import default_trajectory, render_video


@pytest.fixture(scope="session")
def single(synth_root):
    tr = default_trajectory(1, seed=2, rest_s=(0.35, 0.4), back_s=(0.55, 0.7), return_s=(0.2, 0.3))
    hidden = np.zeros(tr.x_px.size, bool)
    hidden[[150, 151]] = True
    v = render_video(synth_root / "single.mp4", tr.x_px, hidden=hidden, seed=2, preset="ultrafast")
    v.trajectory = tr
    return v


def _args(v, *extra):
    return [str(v.path), "--roi", ",".join(map(str, v.roi)),
            "--rgb-min", ",".join(map(str, v.rgb_min)), "--rgb-max", ",".join(map(str, v.rgb_max)),
            *extra]


def _run(capsys, argv):
    rc = main(["detect", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_split_json_and_clouds(h264, tmp_path, capsys):
    out = tmp_path / "strokes"
    rc, stdout, err = _run(capsys, _args(h264, "--reference-px", "117", "--reference-mm", "585",
                                         "--split", "--json", "-o", str(out)))
    assert rc == 0, err
    s = json.loads(stdout)
    n = h264.x_px.size
    assert s["frames"] == n and s["missing"] == int(h264.hidden.sum())
    assert s["detected"] + s["missing"] == n and s["fps"] == 210.0 and s["frames_per_s"] > 0
    truth = h264.trajectory.start_frames
    assert [abs(st["start_frame"] - t) <= 1 for st, t in zip(s["strokes"], truth)] == [True] * len(truth)
    assert len(s["strokes"]) == len(truth)
    files = sorted(p.name for p in out.glob("stroke_*.csv"))
    assert files == [f"stroke_{i:02d}.csv" for i in range(1, len(truth) + 1)]
    for i, st in enumerate(s["strokes"], start=1):
        c = read_cloud(out / f"stroke_{i:02d}.csv")
        assert c.frame[0] == 0 and c.source_frame[0] == st["start_frame"]
        assert c.source_frame[-1] <= st["end_frame"]
        # px -> cm with 2 px/cm; backswing negative, follow-through positive
        assert abs(c.x_cm[0]) < 0.3
        assert c.x_cm.min() < -20 and c.x_cm.max() > 25
        assert c.x_cm[np.argmax(np.abs(c.x_cm[:120]))] < 0
    assert [p.name for p in tmp_path.iterdir()] == ["strokes"]


def test_single_stroke_csv_with_gaps(single, tmp_path, capsys):
    out = tmp_path / "one.csv"
    rc, stdout, err = _run(capsys, _args(single, "--px-per-cm", "2", "-o", str(out)))
    assert rc == 0, err
    assert "1 stroke(s)" in stdout
    lines = out.read_text().splitlines()
    assert lines[0] == "# fps: 210"                     # the recording's frame rate travels with the cloud
    lines = lines[1:]
    assert lines[0] == "frame,source_frame,x_px,y_px,x_cm"
    start = single.trajectory.start_frames[0]
    row = {int(l.split(",")[1]): l for l in lines[1:]}
    assert abs(int(lines[1].split(",")[1]) - start) <= 1
    assert row[150].endswith(",,,") and row[151].endswith(",,,")   # hidden: empty, kept as rows
    c = read_cloud(out)
    assert 150 not in c.source_frame.tolist() and c.fps == 210.0 and c.fps_source == "file"


def test_without_scale_x_cm_is_empty(single, tmp_path, capsys):
    out = tmp_path / "px.csv"
    rc, _, err = _run(capsys, _args(single, "-o", str(out)))
    assert rc == 0, err
    assert all(l.endswith(",") for l in out.read_text().splitlines()[2:])


def test_preview(h264, tmp_path, capsys):
    out = tmp_path / "p.png"
    rc, stdout, err = _run(capsys, _args(h264, "--preview", "10", "-o", str(out)))
    assert rc == 0, err
    assert "marker at" in stdout
    img = iio.imread(out)
    x0, y0, x1, y1 = h264.roi
    assert img.shape == (360, 480, 3) and tuple(img[y0, (x0 + x1) // 2]) == (255, 255, 0)
    plain = tmp_path / "plain.png"
    assert _run(capsys, [str(h264.path), "--preview", "0", "-o", str(plain)])[0] == 0
    assert iio.imread(plain).shape == (360, 480, 3)


def test_phone_recording_found_on_its_own(synth_root, tmp_path, capsys):
    """No --roi/--rgb-*: one note says what was chosen, the JSON summary has it, the axis is the
    track's (portrait, strokes along y), every stroke is found within 50 ms and the clouds hold the
    image positions."""
    v = phone_video(synth_root, colour="magenta", width=180, height=320, angle_deg=90.0)
    out = tmp_path / "strokes"
    rc, stdout, err = _run(capsys, [str(v.path), "--px-per-cm", "3", "--split", "--json", "-o", str(out)])
    assert rc == 0, err
    assert err.count("\n") == 1 and err.startswith("puttstat: note: marker found: hue ") and "(magenta)" in err
    s = json.loads(stdout)
    assert s["marker"]["colour"] == "magenta" and abs(abs(s["axis_deg"]) - 90) < 1
    assert f"--roi {','.join(map(str, s['marker']['roi']))}" in err
    truth = v.trajectory.start_frames
    assert [abs(st["start_frame"] - t) <= 6 for st, t in zip(s["strokes"], truth)] == [True] * len(truth)
    for i, st in enumerate(s["strokes"], start=1):
        c = read_cloud(out / f"stroke_{i:02d}.csv")
        assert c.fps == 120.0 and c.x_cm.min() < -5 and c.x_cm.max() > 5
        rows = np.loadtxt(out / f"stroke_{i:02d}.csv", delimiter=",", skiprows=2)
        src = rows[:, 1].astype(int)
        assert np.abs(rows[:, 2] - v.x_px[src]).max() < 1.5 and np.abs(rows[:, 3] - v.y_px[src]).max() < 1.5
    # --axis x on the same recording: the strokes run across it, so fewer (or none) are found
    rc, stdout, err = _run(capsys, [str(v.path), "--axis", "x", "--json", "-o", str(tmp_path / "x.csv")])
    assert rc == 0, err
    assert json.loads(stdout)["axis_deg"] == 0.0


def test_preview_of_the_marker_found(synth_root, tmp_path, capsys):
    v = phone_video(synth_root, colour="yellow")
    out = tmp_path / "p.png"
    rc, stdout, err = _run(capsys, [str(v.path), "--preview", "60", "--marker-colour", "yellow", "-o", str(out)])
    assert rc == 0, err
    assert "marker at" in stdout and "marker found" in err
    img = iio.imread(out)
    x0, y0, x1, y1 = (int(t) for t in err.split("--roi ")[1].split()[0].split(","))
    assert img.shape == (180, 320, 3) and tuple(img[y0, (x0 + x1) // 2]) == (255, 255, 0)


def test_entry_point_subprocess(single, tmp_path):
    out = tmp_path / "s.csv"
    code = "import sys; from puttstat.cli import main; sys.exit(main(sys.argv[1:]))"
    r = subprocess.run([sys.executable, "-c", code, "detect", *_args(single, "--json", "-o", str(out))],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["strokes"][0]["start_frame"] >= 0 and out.exists()


# ------------------------------------------------------------------ bad input
def _zero_frame_avi(path: Path) -> Path:
    c = av.open(str(path), "w")
    s = c.add_stream("mjpeg", rate=210)
    s.width, s.height, s.pix_fmt = 480, 360, "yuvj420p"
    c.start_encoding()
    for p in s.encode():
        c.mux(p)
    c.close()
    return path


def _bad_cases(tmp_path, h264, still):
    text = tmp_path / "notes.mp4"
    text.write_text("not a video\n")
    zero = _zero_frame_avi(tmp_path / "zero.avi")
    roi = ",".join(map(str, h264.roi))
    good = ["--roi", roi, "--rgb-min", "150,0,0", "--rgb-max", "255,100,100"]
    return {
        "missing file": ([str(tmp_path / "nope.mp4"), *good], "nope.mp4"),
        "not a video": ([str(text), *good], "not a readable video"),
        "zero frames": ([str(zero), *good], "no frames"),
        "roi outside": ([str(h264.path), "--roi", "400,200,500,300", "--rgb-min", "150,0,0",
                         "--rgb-max", "255,100,100"], "not inside"),
        "min > max": ([str(h264.path), "--roi", roi, "--rgb-min", "150,120,0",
                       "--rgb-max", "255,100,100"], "min > max"),
        "never found": ([str(h264.path), "--roi", "0,0,100,60", "--rgb-min", "150,0,0",
                         "--rgb-max", "255,100,100"], "marker never found"),
        "several strokes, no --split": ([str(h264.path), *good], "use --split"),
        "split without strokes": ([str(still.path), "--roi", ",".join(map(str, still.roi)),
                                   "--rgb-min", "150,0,0", "--rgb-max", "255,100,100", "--split"],
                                  "no stroke found"),
        "bad scale": ([str(h264.path), *good, "--px-per-cm", "-1"], "px-per-cm"),
        "half a reference": ([str(h264.path), *good, "--reference-px", "100"], "together"),
        "bad rgb": ([str(h264.path), "--roi", roi, "--rgb-min", "150,0", "--rgb-max", "255,100,100"],
                    "rgb-min"),
        "no roi": ([str(h264.path), "--rgb-min", "150,0,0", "--rgb-max", "255,100,100"], "--roi"),
        "bad min-rest": ([str(h264.path), *good, "--split", "--min-rest", "0"], "min-rest"),
        "no moving marker": ([str(still.path)], "no moving saturated blob found in"),
        "hint of another hue": ([str(still.path), "--marker-colour", "blue"], "--marker-colour NAME|R,G,B, or --roi"),
        "hint and settings": ([str(h264.path), *good, "--marker-colour", "red"], "one or the other"),
        "grey hint": ([str(h264.path), "--marker-colour", "128,128,130"], "nearly grey"),
        "bad axis": ([str(h264.path), *good, "--axis", "diagonal"], "--axis"),
        "nan min-rest": ([str(h264.path), *good, "--min-rest", "nan"], "min-rest"),
    }


CASES = ["missing file", "not a video", "zero frames", "roi outside", "min > max", "never found",
         "several strokes, no --split", "split without strokes", "bad scale", "half a reference",
         "bad rgb", "no roi", "bad min-rest", "nan min-rest", "no moving marker", "hint of another hue",
         "hint and settings", "grey hint", "bad axis"]


@pytest.mark.parametrize("case", CASES)
def test_bad_input_one_line_exit_2_nothing_written(case, h264, synth_root, tmp_path, capsys):
    still = still_video(synth_root)
    argv, words = _bad_cases(tmp_path, h264, still)[case]
    before = set(tmp_path.iterdir())
    out = tmp_path / "out.csv"
    rc, stdout, err = _run(capsys, [*argv, "-o", str(out)])
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("puttstat: error: ") and words in err, err
    assert set(tmp_path.iterdir()) == before   # no output, no temporary file left


def test_unwritable_output_path(single, tmp_path, capsys):
    for out in (tmp_path / "no_such_folder" / "o.csv", tmp_path / "no_such_folder" / "dir"):
        for extra in ([], ["--split"]):
            rc, _, err = _run(capsys, _args(single, *extra, "-o", str(out)))
            assert rc == 2 and err.count("\n") == 1 and "cannot write" in err
    f = tmp_path / "file.csv"
    f.write_text("keep")
    rc, _, err = _run(capsys, _args(single, "--split", "-o", str(f)))
    assert rc == 2 and "not a folder" in err and f.read_text() == "keep"
    d = tmp_path / "a_folder"
    d.mkdir()
    rc, _, err = _run(capsys, _args(single, "-o", str(d)))
    assert rc == 2 and "is a folder" in err and list(d.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_folder", "file.csv"]


def test_split_session_with_short_rests_and_min_rest(synth_root, tmp_path, capsys):
    """``--split`` on a practice session with rests from 0.08 s: one CSV per stroke and
    ``min_rest_s`` in the summary; ``--min-rest 0.3`` (recorded) finds only strokes that
    follow such a rest (or open the file), so fewer."""
    v = session_video(synth_root, 11, first_rest_s=0.02)
    truth = np.array(v.trajectory.start_frames)
    out = tmp_path / "strokes"
    rc, stdout, err = _run(capsys, _args(v, "--px-per-cm", "5", "--split", "--json", "-o", str(out)))
    assert rc == 0, err
    s = json.loads(stdout)
    assert s["min_rest_s"] == 0.08
    starts = np.array([st["start_frame"] for st in s["strokes"]])
    assert starts.size == truth.size and np.all(np.abs(starts - truth) <= 8)
    assert len(list(out.glob("stroke_*.csv"))) == truth.size
    for i in range(1, truth.size + 1):
        c = read_cloud(out / f"stroke_{i:02d}.csv")
        assert c.x_cm.min() < -5 and c.x_cm.max() > 5 and np.argmin(c.x_cm) < np.argmax(c.x_cm)
    long_rest = [t for t, r in zip(truth, v.trajectory.rest_s) if r >= 0.3]
    rc, stdout, err = _run(capsys, _args(v, "--split", "--json", "--min-rest", "0.3",
                                         "-o", str(tmp_path / "long")))
    assert rc == 0, err
    s = json.loads(stdout)
    assert s["min_rest_s"] == 0.3
    found = [st["start_frame"] for st in s["strokes"]]
    assert len(long_rest) <= len(found) < truth.size
    assert all(np.min(np.abs(truth - f)) <= 8 for f in found)
