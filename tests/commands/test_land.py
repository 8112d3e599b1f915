"""vl land's bad input: one line before anything flies, exit 2."""

import socket

import pytest

from typer.testing import CliRunner

from vlcli.cli import app


@pytest.fixture(autouse=True)
def _logs_in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default log directory runs/<UTC time>/ goes there


def _run(*args):
    return CliRunner().invoke(app, ["land", *args])


def _one_error_line(result):
    lines = [l for l in result.output.splitlines() if l.startswith("error:")]
    assert len(lines) == 1, result.output
    assert "Traceback" not in result.output
    return lines[0]


def test_precision_landing_disabled_is_refused_with_the_parameters_to_set():
    result = _run("--sim", "--set", "vehicle.plnd_enabled=false")
    assert result.exit_code == 2
    line = _one_error_line(result)
    assert "PLND_ENABLED=1" in line and "PLND_TYPE=1" in line and "reboot" in line


def test_frames_not_matching_the_camera_model_are_refused():
    result = _run("--sim", "--camera", "seed-002", "--set", "camera.width_px=640",
                  "--set", "camera.height_px=360")
    assert result.exit_code == 2
    line = _one_error_line(result)
    assert "640x360" in line and "1280x720" in line and "--source" in line


def test_no_heartbeat_within_the_timeout():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    result = _run("--device", f"udpin:127.0.0.1:{port}", "--heartbeat-timeout-s", "1")
    assert result.exit_code == 2
    assert "no heartbeat" in _one_error_line(result)


def test_pad_file_error(tmp_path):
    bad = tmp_path / "pad.yaml"
    bad.write_text("markers: [1, 2\n")
    result = _run("--sim", "--pad", str(bad))
    assert result.exit_code == 2
    assert "pad.yaml" in _one_error_line(result)


@pytest.mark.parametrize("flags, marker, message", [
    (["--device", "tcp:127.0.0.1:1"], "{id: 1, size_mm: 100, center_mm: [.nan, 0]}",
     "markers[0].center_mm: [nan, 0]: x nan is not a finite number"),
    (["--sim"], "{id: 1, size_mm: .inf, center_mm: [0, 0]}",
     "markers[0].size_mm: inf is not a finite number"),
])
def test_pad_file_with_nan_or_inf_is_refused_with_the_field_named(tmp_path, flags, marker,
                                                                   message):
    bad = tmp_path / "pad.yaml"
    bad.write_text(f"vl_pad: 1\ndictionary: 6x6_250\nmarkers:\n  - {marker}\n")
    result = _run(*flags, "--pad", str(bad))
    assert result.exit_code == 2
    assert f"{bad}: {message}" in _one_error_line(result)
    assert not (tmp_path / "runs").exists()


def test_takeoff_needs_arm_and_sim_excludes_device():
    assert _run("--device", "tcp:127.0.0.1:1", "--takeoff", "5").exit_code == 2
    assert _run("--sim", "--device", "tcp:127.0.0.1:1").exit_code == 2
    assert _run().exit_code == 2


@pytest.mark.parametrize("args, message", [
    (["--packet-loss-percent", "150"], "--packet-loss-percent: 150 is out of range [0, 100]"),
    (["--latency-ms", "-5"], "--latency-ms: -5 is out of range [0, 10000]"),
    (["--wind-mps", "40"], "--wind-mps: 40 is out of range [0, 25]"),
    (["--speedup", "fast"], "--speedup: 'fast' is not a number in (0, 1000] or max"),
    (["--mount", "0,0"], "--mount: '0,0': expected ROLL,PITCH,YAW"),
    (["--pad-motion", "ship"], "pad.motion.kind: 'ship' is not one of none, straight, circle"),
    (["--pad-motion", "circle", "--pad-radius-m", "0.2"],
     "--pad-radius-m: 0.2 is out of range [1, 1000]"),
    (["--pad-motion", "deck", "--deck-heave-m", "nan"], "--deck-heave-m: nan is not a finite"),
])
def test_world_options_are_checked_in_the_unit_typed_before_anything_is_recorded(
        tmp_path, args, message):
    result = _run("--sim", *args)
    assert result.exit_code == 2
    assert message in _one_error_line(result)
    assert not (tmp_path / "runs").exists()  # refused before the log directory is made


@pytest.mark.parametrize("args, message", [
    (["--arm", "--takeoff", "1000"], "--takeoff: 1000 is out of range (0, 120] (the maximum "
     "height is --max-height-m 120; give --max-height-m to fly higher)"),
    (["--arm", "--takeoff", "nan"], "--takeoff: nan is not a finite number"),
    (["--arm", "--takeoff", "-1"], "--takeoff: -1 is out of range (0, 120]"),
    (["--arm", "--takeoff", "150", "--max-height-m", "nan"],
     "--max-height-m: nan is not a finite number"),
    (["--heartbeat-timeout-s", "inf"], "--heartbeat-timeout-s: inf is not a finite number"),
    (["--heartbeat-timeout-s", "nan"], "--heartbeat-timeout-s: nan is not a finite number"),
    (["--heartbeat-timeout-s", "-1"], "--heartbeat-timeout-s: -1 is out of range (0, 3600]"),
    (["--hold-s", "nan"], "--hold-s: nan is not a finite number"),
    (["--baud", "-5"], "--baud: -5 is out of range [1, 1e+07]"),
    (["--mount", "nan,0,0"], "--mount: roll_deg nan is not a finite number"),
    (["--mount", "0,0,0,0,0,1e9"], "--mount: down_m 1e+09 is beyond +-5 m"),
])
def test_numeric_options_are_finite_and_in_range_before_anything_connects(args, message):
    # port 1 refuses connections: anything that got as far as connecting would say so instead
    result = _run("--device", "tcp:127.0.0.1:1", *args)
    assert result.exit_code == 2
    assert _one_error_line(result) == f"error: {message}"


@pytest.mark.parametrize("args, message", [
    (["--start-height-m", "nan"], "--start-height-m: nan is not a finite number"),
    (["--start-height-m", "inf"], "--start-height-m: inf is not a finite number"),
    (["--start-height-m", "-1"], "--start-height-m: -1 is out of range (0, 120]"),
    (["--start-height-m", "500"], "--start-height-m: 500 is out of range (0, 120] (the "
     "maximum height is --max-height-m 120; give --max-height-m to fly higher)"),
    (["--start-height-m", "500", "--max-height-m", "400"],
     "--start-height-m: 500 is out of range (0, 400]"),
    (["--camera-freeze-s", "nan"], "--camera-freeze-s: nan is not a finite number"),
    (["--camera-freeze-at-s", "nan"], "--camera-freeze-at-s: nan is not a finite number"),
    (["--target-lost-s", "nan"], "--target-lost-s: nan is not a finite number"),
    (["--target-lost-at-m", "nan"], "--target-lost-at-m: nan is not a finite number"),
    (["--target-lost-s", "-1"], "--target-lost-s: -1 is out of range [0, 1e+06]"),
    (["--dropout-s", "nan"], "--dropout-s: nan is not a finite number"),
])
def test_sim_heights_and_faults_are_checked_before_anything_is_recorded(tmp_path, args, message):
    result = _run("--sim", *args)
    assert result.exit_code == 2
    assert message in _one_error_line(result)
    assert not (tmp_path / "runs").exists()


def test_a_camera_matrix_whose_last_entry_is_0_is_refused(tmp_path):
    bad = tmp_path / "cv.yaml"
    bad.write_text("%YAML:1.0\n---\nimage_width: 640\nimage_height: 360\n"
                   "camera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
                   "  data: [500., 0., 320., 0., 500., 180., 0., 0., 0.]\n")
    result = _run("--sim", "--camera", str(bad))
    assert result.exit_code == 2
    assert _one_error_line(result) == (f"error: --camera: {bad}: camera_matrix: the last row "
                                       "must be [0, 0, 1], got [0, 0, 0]")
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("value", ["nan", "0", "inf", "-3"])
def test_the_ready_timeout_is_checked_before_anything_flies(value):
    result = _run("--sim", "--ready-timeout-s", value)
    assert result.exit_code == 2
    line = _one_error_line(result)
    assert line.startswith("error: --ready-timeout-s: ")
    assert ("not a finite number" in line) or ("out of range [1, 3600]" in line), line
