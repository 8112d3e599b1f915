"""vl land --device against vl sim in a process of its own, on the wall clock, as against
ArduPilot SITL: a cold start (the EKF origin 20 s after boot), the sim camera on its own
thread, the latency budget of a real link."""

import json
import socket
import subprocess
import sys
import time

from typer.testing import CliRunner

from vlcli.cli import app

WORLD = {"pad.north_m": 0.4, "camera.width_px": 640, "camera.height_px": 360,
         "vehicle.origin_after_s": 20.0}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_cold_simulator_is_waited_for_then_vl_lands_on_it(tmp_path):
    port = free_port()
    sets = [a for k, v in WORLD.items() for a in ("--set", f"{k}={v}")]
    sim = subprocess.Popen([sys.executable, "-m", "vlcli", "sim", "--mavlink",
                            f"tcpin:127.0.0.1:{port}", "--json", *sets],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while "serving MAVLink" not in sim.stderr.readline():
            assert time.monotonic() < deadline and sim.poll() is None, "vl sim did not start"
        result = CliRunner().invoke(app, [
            "land", "--device", f"tcp:127.0.0.1:{port}", "--source", "sim", "--arm",
            "--takeoff", "3", "--json", "--log-dir", str(tmp_path / "run"), *sets])
    finally:
        sim.terminate()
        truth = json.loads(sim.communicate(timeout=30)[0])
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    reasons = [e.get("reason", "") for e in lines]
    # it waits, saying for what: the origin, or (a busy machine) the renderer's set-up first
    waits = [e for e in lines if e.get("phase") in ("origin_wait", "camera_prepare")]
    camera_ok = next(e for e in lines if e.get("reason", "").startswith("camera ok"))
    assert waits and waits[0]["t_s"] < 20.0 <= camera_ok["t_s"]
    assert "sim camera: rendering from SIM_STATE (the simulator's truth)" in reasons
    summary = lines[-1]
    assert summary["event"] == "summary" and summary["landed"] is True
    assert truth["landed"] and truth["distance_from_pad_m"] < 0.1
    budget = summary["latency_budget_ms"]
    # the camera's modelled 50 ms at least, on the vehicle's clock, the render inside it
    assert budget["camera"] >= 45.0 and budget["render"] <= budget["camera"] + 5.0
    assert budget["pipeline"] > 0 and "clock_uncertainty" in budget
    end = (tmp_path / "run" / "events.jsonl").read_text().splitlines()[-3:]
    assert any('"latency_budget_ms"' in line for line in end)  # the log's end has it too
