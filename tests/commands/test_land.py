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
])
def test_world_options_are_checked_in_the_unit_typed_before_anything_is_recorded(
        tmp_path, args, message):
    result = _run("--sim", *args)
    assert result.exit_code == 2
    assert message in _one_error_line(result)
    assert not (tmp_path / "runs").exists()  # refused before the log directory is made


@pytest.mark.parametrize("value", ["nan", "0", "inf", "-3"])
def test_the_ready_timeout_is_checked_before_anything_flies(value):
    result = _run("--sim", "--ready-timeout-s", value)
    assert result.exit_code == 2
    assert "--ready-timeout-s" in _one_error_line(result) and "1..3600 s" in result.output
