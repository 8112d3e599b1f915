"""``vl locate --points``: the camera's position in each mode, sequences, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from vlcli.camera import CameraModel
from vlcli.camera.file import save_camera
from vlcli.cli import app
from vlcli.geometry import look_down_pose
from vlcli.synth.ground_points import ground_references

PINHOLE = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)


def runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:
        return CliRunner()


def _poses():
    return [look_down_pose(0.2 * k, -0.1 * k, 1.5 + 0.3 * k, 10.0 * k, tilt_x_deg=t)
            for k, t in enumerate((0.5, 2.0, 30.0))]


def _csv(tmp_path, poses, column="frame"):
    rng = np.random.default_rng(5)
    lines = [f"{column},name,x_m,y_m,u_px,v_px"]
    for k, pose in enumerate(poses):
        refs = ground_references(PINHOLE, pose, 10, 0.3, rng)
        key = str(k) if column == "frame" else f"{0.1 * k:g}"
        for i, (w, p) in enumerate(zip(refs.world_xy_m, refs.observed_px)):
            lines.append(f"{key},R{i},{w[0]:.6f},{w[1]:.6f},{p[0]:.4f},{p[1]:.4f}")
        lines.append(f"{key},Q,,,640,360")
    path = tmp_path / "track.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(*args):
    result = runner().invoke(app, ["locate", *args])
    return result, [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]


def test_sequence_in_each_mode(tmp_path):
    poses = _poses()
    csv = str(_csv(tmp_path, poses))
    # variable altitude: near nadir refused with the reason, oblique located
    result, objs = _run("--points", csv, "--image-size-px", "1280x720", "--json")
    assert result.exit_code == 0, result.stderr
    assert [o["frame"] for o in objs] == ["0", "1", "2"]
    for o in objs[:2]:
        assert o["camera_position_m"] is None
        assert "not observable" in o["camera_position_reason"]
        assert "--height-m" in o["camera_position_reason"]
    assert objs[2]["camera_position_method"] == "variable-altitude"
    assert np.allclose(objs[2]["camera_position_m"], poses[2].t_pad_cam_m, atol=0.03)
    # calibrated: every frame
    save_camera(PINHOLE, tmp_path / "cam.yaml")
    result, objs = _run("--points", csv, "--camera", str(tmp_path / "cam.yaml"), "--json")
    assert result.exit_code == 0, result.stderr
    for o, pose in zip(objs, poses):
        assert o["camera_position_method"] == "calibrated"
        assert np.allclose(o["camera_position_m"], pose.t_pad_cam_m, atol=0.01)
        assert len(o["camera_position_sigma_m"]) == 3


@pytest.mark.parametrize("column", ["frame", "t_s"])
def test_constant_altitude_track_table(tmp_path, column):
    poses = [look_down_pose(0.1 * k, 0.05 * k, 2.0, 5.0 * k, tilt_x_deg=0.5 * k) for k in range(3)]
    csv = str(_csv(tmp_path, poses, column))
    result, objs = _run("--points", csv, "--image-size-px", "1280x720", "--height-m", "2",
                        "--json")
    assert result.exit_code == 0, result.stderr
    for o, pose in zip(objs, poses):
        assert o["camera_position_method"] == "constant-altitude"
        x, y, h = o["camera_position_m"]
        assert h == 2.0 and np.hypot(x - pose.t_pad_cam_m[0], y - pose.t_pad_cam_m[1]) < 0.04
    if column == "t_s":
        assert [o["t_s"] for o in objs] == [0.0, 0.1, 0.2]
    result = runner().invoke(app, ["locate", "--points", csv, "--image-size-px", "1280x720",
                                   "--height-m", "2"])
    assert result.exit_code == 0, result.stderr
    assert "Camera track" in result.stdout and "constant-altitude" in result.stdout


def test_single_frame_reports_the_camera(tmp_path):
    pose = look_down_pose(0.3, 0.2, 1.2, 0.0, tilt_x_deg=1.0)
    refs = ground_references(PINHOLE, pose, 8, 0.3, np.random.default_rng(1))
    csv = tmp_path / "one.csv"
    csv.write_text("x_m,y_m,u_px,v_px\n" + "".join(
        f"{w[0]},{w[1]},{p[0]},{p[1]}\n" for w, p in zip(refs.world_xy_m, refs.observed_px)))
    result = runner().invoke(app, ["locate", "--points", str(csv), "--image-size-px", "1280x720",
                                   "--height-m", "1.2"])
    assert result.exit_code == 0, result.stderr
    assert "Camera (constant-altitude)" in result.stdout
    result = runner().invoke(app, ["locate", "--points", str(csv), "--image-size-px", "1280x720"])
    assert result.exit_code == 0 and "focal length is not observable" in result.stderr
    # the focal length given (as a field of view): the height from the geometry, near nadir
    result, (o,) = _run("--points", str(csv), "--image-size-px", "1280x720", "--fov-deg",
                        str(np.degrees(2 * np.arctan(640 / 900))), "--json")
    assert abs(o["camera_position_m"][2] - 1.2) < 0.012


@pytest.mark.parametrize("rows, args, message", [
    ("frame,x_m,y_m,u_px,v_px\n1,0,0,1,1\n1,1,0,50,1\n1,0,1,1,50\n1,1,1,50,50\n"
     "2,0,0,1,1\n2,1,0,50,1\n2,0,1,1,50\n", [], "frame 2 (lines 6, 7, 8): 3 reference point(s)"),
    ("x_m,y_m,u_px,v_px\n0,0,1,1\n1,0,2,1\n2,0,3,1\n3,0,4,1\n", [], "collinear"),
    ("x_m,y_m,u_px,v_px\n0,0,100,100\n1,0,200,100\n0,1,125,50\n1,1,175,50\n,,150,-1000\n", [],
     "point(s) line 6 lie beyond the horizon"),
    ("frame,x_m,y_m,u_px,v_px\n,0,0,1,1\n", [], "line 2, frame: empty"),
    ("x_m,y_m,u_px,v_px\n0,0,1,1\n1,0,50,1\n0,1,1,50\n1,1,50,50\n", ["--image-size-px", "12"],
     "not WIDTHxHEIGHT"),
    ("x_m,y_m,u_px,v_px\n0,0,1,1\n1,0,50,1\n0,1,1,50\n1,1,50,50\n",
     ["--height-m", "1", "--focal-px", "900"], "not --height-m and --focal-px"),
])
def test_bad_input_is_one_line(tmp_path, rows, args, message):
    csv = tmp_path / "p.csv"
    csv.write_text(rows)
    result = runner().invoke(app, ["locate", "--points", str(csv), *args])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines


def test_a_contradicting_height_names_the_frame(tmp_path):
    poses = [look_down_pose(0.0, 0.0, 2.0, 0.0, tilt_x_deg=30.0)]
    csv = str(_csv(tmp_path, poses))
    result = runner().invoke(app, ["locate", "--points", csv, "--image-size-px", "1280x720",
                                   "--height-m", "2.5"])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert "frame 0" in line and "contradicts the references" in line


@pytest.mark.parametrize("args, message", [
    (["photo.png", "--camera", "seed-002", "--focal-px", "900"], "uncalibrated planar path"),
    (["photo.png", "--estimator", "joint", "--fov-deg", "60"], "uncalibrated planar path"),
    (["photo.png", "--height-m", "1.5"], "--height-m is for --points"),
])
def test_image_options_that_do_not_fit(args, message):
    result = runner().invoke(app, ["locate", *args])
    assert result.exit_code == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: ") and message in line


def _many(tmp_path, count, seed=8):
    refs = ground_references(PINHOLE, look_down_pose(0.3, -0.2, 20.0, 15.0, tilt_x_deg=25.0),
                             count, 0.0, np.random.default_rng(seed))
    csv = tmp_path / "many.csv"
    csv.write_text("x_m,y_m,u_px,v_px\n" + "".join(
        f"{w[0]!r},{w[1]!r},{p[0]!r},{p[1]!r}\n" for w, p in zip(refs.world_xy_m.tolist(),
                                                                refs.exact_px.tolist())))
    return csv


def test_a_points_csv_of_many_rows_is_located_in_bounded_memory(tmp_path):
    """30,000 rows with 1.5 GB of address space (the checks this replaced needed 14 GB)."""
    import resource
    import subprocess
    import sys

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (1536 * 2**20, 1536 * 2**20))

    csv = _many(tmp_path, 30000)
    done = subprocess.run([sys.executable, "-m", "vlcli", "locate", "--points", str(csv),
                           "--camera", "generic-720p", "--json"], capture_output=True,
                          text=True, timeout=600, preexec_fn=limit)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout)
    assert len(out["residuals"]) == 30000 and out["rms_px"] < 1e-6
    assert out["camera_position_method"] == "calibrated"


def test_the_table_of_many_references_shows_the_largest_residuals(tmp_path):
    csv = _many(tmp_path, 80)
    lines = csv.read_text().splitlines()
    x, y, u, v = lines[40].split(",")
    lines[40] = f"{x},{y},{float(u) + 25},{v}"  # one reference 25 px off
    csv.write_text("\n".join(lines) + "\n")
    result = runner().invoke(app, ["locate", "--points", str(csv)])
    assert result.exit_code == 0, result.output
    assert "50 of 80 references, the largest residuals; --json lists every one" \
        in " ".join(result.stdout.split())
    rows = [r for r in result.stdout.splitlines() if "│ line " in r]
    assert len(rows) == 50 and any("│ line 41 " in r for r in rows)


def test_a_file_of_many_bad_rows_is_one_short_line(tmp_path):
    csv = tmp_path / "bad.csv"
    csv.write_text("x_m,y_m,u_px,v_px\n" + "a,0,1,1\n" * 5000)
    result = runner().invoke(app, ["locate", "--points", str(csv)])
    assert result.exit_code == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"error: {csv}: 5000 problems: line 2, x_m: 'a' is not a number; ")
    assert line.endswith("; and 4980 more") and len(line) < 2000


def test_a_points_csv_over_the_row_limit_is_refused(tmp_path, monkeypatch):
    from vlcli.pipeline import points_csv

    monkeypatch.setattr(points_csv, "MAX_ROWS", 50)
    csv = _many(tmp_path, 51)
    result = runner().invoke(app, ["locate", "--points", str(csv)])
    assert result.exit_code == 2
    assert result.stderr == f"error: {csv}: 51 rows: a points CSV holds at most 50 rows below " \
                            "its header\n"
