"""`vl sim` from the command line: a subprocess flown by an ArduPilot-SITL-style pymavlink
script, its summary, and one error line (exit 2) for each kind of bad input."""

import json
import math
import re
import signal
import subprocess
import sys
import time

import pytest
from typer.testing import CliRunner

from vlcli.cli import app


def run(*args):
    return CliRunner().invoke(app, ["sim", *args])


def one_error_line(result, starts):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + starts), result.stderr
    assert "Traceback" not in result.output


@pytest.mark.parametrize("args, starts", [
    (["--mavlink", "serial0"], "--mavlink: 'serial0' is not a MAVLink connection string"),
    (["--mavlink", "tcpin:127.0.0.1"], "--mavlink: 'tcpin:127.0.0.1': expected tcpin:HOST:PORT"),
    (["--mavlink", "/dev/ttyVL_NONE"], "--mavlink /dev/ttyVL_NONE: no such device"),
    (["--speedup", "-2"], "--speedup: -2 is out of range (0, 1000]"),
    (["--speedup", "nan"], "--speedup: nan is not a finite number"),
    (["--wind-mps", "40"], "--wind-mps: 40 is out of range [0, 25]"),
    # in the unit the user typed, not the scenario's
    (["--packet-loss-percent", "150"], "--packet-loss-percent: 150 is out of range [0, 100]"),
    (["--latency-ms", "-5"], "--latency-ms: -5 is out of range [0, 10000]"),
    (["--duration-s", "-1"], "--duration-s: -1 is out of range (0, 1e+06]"),
    (["--duration-s", "inf"], "--duration-s: inf is not a finite number"),
    (["--dropout-at-s", "nan"], "--dropout-at-s: nan is not a finite number"),
    (["--autopilot", "inav"], "--autopilot: 'inav' is not ardupilot or px4"),
    (["--autopilot", "px4", "--mode-change-to", "GUIDED"],
     "faults.mode_change_to: 'GUIDED' is not one of POSCTL"),
    (["--duration-s", "0"], "--duration-s: 0 is out of range (0, 1e+06]"),
    (["--set", "camera.fps=30"], "camera.fps: unknown field (known: model, width_px"),
    (["--set", "oops"], "--set: 'oops': expected SECTION.FIELD=VALUE"),
    (["--mode-change-to", "FLIP"], "faults.mode_change_to: 'FLIP' is not one of"),
    (["--signing-key", "/nonexistent/key"], "/nonexistent/key: --signing-key: cannot read"),
    (["--pad-motion", "boat"], "pad.motion.kind: 'boat' is not one of none, straight, circle"),
    (["--pad-motion", "straight", "--pad-speed-mps", "-1"],
     "--pad-speed-mps: -1 is out of range [0, 30]"),
    (["--pad-speed-mps", "2"], "pad.motion.speed_mps: 2 with pad.motion.kind none"),
    (["--pad-motion", "circle", "--pad-radius-m", "inf"], "--pad-radius-m: inf is not a finite"),
    (["--pad-motion", "straight", "--deck-heave-m", "0.5"],
     "pad.motion.heave_m: 0.5 needs pad.motion.kind deck, not straight"),
])
def test_bad_input_is_one_line_and_exit_2(args, starts):
    one_error_line(run("--duration-s", "0.1", *args), starts)


def test_bad_scenario_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("pad: {north_m: 3, yaw: 10}\n")
    one_error_line(run("--scenario", str(path)),
                   f"{path}: pad.yaw: unknown field (known: name, north_m, east_m, yaw_deg, motion)")


def test_port_in_use():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        one_error_line(run("--mavlink", f"tcpin:127.0.0.1:{port}"),
                       f"--mavlink tcpin:127.0.0.1:{port}: port in use")


def test_duration_and_json_summary():
    result = run("--mavlink", "tcpin:127.0.0.1:0", "--duration-s", "2", "--speedup", "50",
                 "--json", "--pad-north-m", "3", "--pad-east-m", "4")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["t_s"] == 2.0 and summary["mode"] == "STABILIZE" and not summary["armed"]
    assert summary["distance_from_pad_m"] == 5.0
    assert re.search(r"vl sim: serving MAVLink on tcpin:127.0.0.1:0 \(clients: tcp:127.0.0.1:\d+\)",
                     result.stderr)


def test_the_pad_moves_on_its_course_and_the_summary_says_where_it_is():
    result = run("--mavlink", "tcpin:127.0.0.1:0", "--duration-s", "3", "--speedup", "50",
                 "--json", "--pad-north-m", "3", "--pad-motion", "straight", "--pad-speed-mps",
                 "2", "--pad-course-deg", "90", "--set", "pad.motion.accel_mps2=0")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["pad_ned_m"] == [3.0, 6.0]  # 3 s east at 2 m/s
    assert summary["distance_from_pad_m"] == pytest.approx(math.hypot(3.0, 6.0), abs=1e-3)
    assert "moving straight at 2 m/s" in result.stderr


def test_px4_flavour_without_gps_from_the_command_line():
    result = run("--mavlink", "tcpin:127.0.0.1:0", "--duration-s", "1", "--speedup", "50",
                 "--json", "--autopilot", "px4", "--no-gps")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["autopilot"] == "px4" and summary["mode"] == "MANUAL"
    assert "simulated PX4 Copter, no GPS (vision position only)" in result.stderr


def test_subprocess_flown_by_a_sitl_script(tmp_path):
    """The same script that flies ArduPilot SITL: heartbeat, GUIDED, arm, takeoff, LAND."""
    from pymavlink import mavutil

    log = tmp_path / "stderr.txt"
    with open(log, "w") as err:
        proc = subprocess.Popen([sys.executable, "-m", "vlcli", "sim", "--mavlink",
                                 "tcpin:127.0.0.1:0", "--speedup", "10", "--json",
                                 "--set", "vehicle.ekf_ready_s=2"],
                                stdout=subprocess.PIPE, stderr=err, text=True)
    try:
        address = None
        deadline = time.monotonic() + 30
        while address is None and time.monotonic() < deadline and proc.poll() is None:
            m = re.search(r"clients: (tcp:127\.0\.0\.1:\d+)", log.read_text())
            address = m.group(1) if m else time.sleep(0.1)
        assert address, log.read_text()

        master = mavutil.mavlink_connection(address)
        assert master.wait_heartbeat(timeout=10) is not None
        # as with SITL, telemetry only once asked for (MAVProxy asks on connecting)
        master.mav.request_data_stream_send(master.target_system, master.target_component,
                                            mavutil.mavlink.MAV_DATA_STREAM_ALL, 10, 1)
        master.set_mode_apm("GUIDED")

        def heartbeat():
            return master.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        deadline = time.monotonic() + 20
        while not master.motors_armed():  # arming fails until the EKF has a position
            assert time.monotonic() < deadline
            master.arducopter_arm()
            heartbeat()
        master.mav.command_long_send(master.target_system, master.target_component,
                                     mavutil.mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, math.nan,
                                     0, 0, 5)
        pos = None
        while pos is None or pos.relative_alt < 4800:
            pos = master.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
            assert pos is not None
        t_end = pos.time_boot_ms + 3000
        north0 = None
        while True:  # 3 s north at 1 m/s, re-sent as GUIDED wants
            master.mav.set_position_target_local_ned_send(
                0, master.target_system, master.target_component,
                mavutil.mavlink.MAV_FRAME_LOCAL_NED, 0b110111000111, 0, 0, 0, 1, 0, 0, 0, 0, 0,
                0, 0)
            local = master.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=5)
            north0 = local.x if north0 is None else north0
            if local.time_boot_ms >= t_end:
                break
        assert local.x - north0 > 2.0
        master.set_mode_apm("LAND")
        deadline = time.monotonic() + 30
        while master.motors_armed() or master.flightmode != "LAND":
            assert time.monotonic() < deadline, "did not land and disarm"
            heartbeat()
        master.close()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, log.read_text()
    summary = json.loads(out)
    assert summary["mode"] == "LAND" and not summary["armed"] and summary["landed"]
    [touchdown] = summary["touchdowns"]
    assert touchdown["speed_mps"] < 0.7 and touchdown["position_ned_m"][0] > 2.0
    assert "Traceback" not in log.read_text()


def test_default_streams_flag_keeps_the_old_unasked_telemetry(monkeypatch):
    """`--default-streams` is the scenario's telemetry.default_streams; without it, nothing."""
    import vlcli.sim.server as server

    seen = []

    def fake_serve(scenario, endpoints, **kwargs):
        seen.append(scenario.telemetry.default_streams)
        return {
            "t_s": 0.0, "mode": "STABILIZE", "armed": False, "landed": True,
            "position_ned_m": [0.0, 0.0, 0.0], "distance_from_pad_m": 0.0, "touchdowns": [],
            "behind_s": 0.0}
    monkeypatch.setattr(server, "serve", fake_serve)
    assert run("--duration-s", "1").exit_code == 0
    assert run("--duration-s", "1", "--default-streams").exit_code == 0
    assert seen == [False, True]


def test_the_text_summary_gives_each_touchdown_against_the_pad(capsys):
    from vlcli.commands.sim import _print_summary

    _print_summary({"position_ned_m": [10.0, 2.0, 0.0], "armed": False, "landed": True,
                    "t_s": 30.0, "mode": "LAND", "distance_from_pad_m": 3.2, "behind_s": 0.0,
                    "touchdowns": [{"position_ned_m": [10.0, 2.0, 0.0], "speed_mps": 0.5,
                                    "error_m": 0.031, "on_pad": True,
                                    "contact_speed_mps": 0.42}]})
    out = capsys.readouterr().out
    assert "touchdown at N 10.000 m E 2.000 m, 0.50 m/s; 0.031 m from the pad centre " \
           "(on the pad), 0.42 m/s down onto its surface" in out
