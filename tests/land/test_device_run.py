"""vl land --device against a separate vl sim on the wall clock, as against ArduPilot SITL: a
cold start whose EKF origin comes 20 s after boot, the sim camera on its own thread, the
latency budget of a real link."""

import json

from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.sim.scenario import load_scenario
from vlcli.sim.server import SimServer

WORLD = {"pad.north_m": 0.4, "camera.width_px": 640, "camera.height_px": 360,
         "vehicle.origin_after_s": 20.0}


def test_a_cold_simulator_is_waited_for_then_vl_lands_on_it(tmp_path):
    server = SimServer(load_scenario(overrides=WORLD), ["tcpin:127.0.0.1:0"], speedup=2.0)
    sets = [a for k, v in WORLD.items() for a in ("--set", f"{k}={v}")]
    try:
        server.start()
        result = CliRunner().invoke(app, [
            "land", "--device", server.endpoints[0].address, "--source", "sim", "--arm",
            "--takeoff", "3", "--json", "--log-dir", str(tmp_path / "run"), *sets])
    finally:
        server.close()
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    reasons = [e.get("reason", "") for e in lines]
    wait = next(e for e in lines if e.get("phase") == "origin_wait")
    known = next(e for e in lines if e.get("phase") == "origin_known")
    assert wait["t_s"] < 20.0 <= known["t_s"]
    assert "sim camera: rendering from SIM_STATE (the simulator's truth)" in reasons
    summary = lines[-1]
    assert summary["event"] == "summary" and summary["landed"] is True
    assert server.summary()["distance_from_pad_m"] < 0.1
    budget = summary["latency_budget_ms"]
    # the camera's modelled 50 ms, on the vehicle's clock, its render hidden inside it
    assert 45.0 < budget["camera"] < 150.0 and budget["render"] < budget["camera"]
    assert budget["queue"] < 20.0 and budget["pipeline"] > 0 and "clock_uncertainty" in budget
    events = (tmp_path / "run" / "events.jsonl").read_text()
    assert "latency_budget_ms" in events.splitlines()[-2] + events.splitlines()[-1]
