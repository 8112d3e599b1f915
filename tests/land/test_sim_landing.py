"""Whole landings against the built-in simulator, in lockstep (vl land --sim)."""

import json
import math

import pytest

from typer.testing import CliRunner

from vlcli.cli import app

OFFSET_WINDY = {"seed": 5, "pad.north_m": 1.2, "pad.east_m": -0.8, "wind.speed_mps": 3.0,
                "wind.gust_mps": 1.0}


def test_vl_land_sim_json_lands_within_5_cm_from_5_m_in_calm_air(tmp_path):
    result = CliRunner().invoke(app, ["land", "--sim", "--json", "--start-height-m", "5",
                                      "--pad-north-m", "0.6", "--pad-east-m", "-0.4",
                                      "--log-dir", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in result.stdout.splitlines()]
    summary = lines[-1]
    assert summary["event"] == "summary"
    assert summary["landed"] is True
    assert summary["touchdown_error_m"] < 0.05
    assert summary["frames"] > 50 and summary["latency_ms_median"] > 0
    states = [e.get("state") for e in lines if e["event"] == "state"]
    assert states[-5:] == ["search", "approach", "descend", "final", "landed"][-5:] or \
        states[-1] == "disarmed"
    assert "disarmed" in states and "final" in states
    assert (tmp_path / "run" / "events.jsonl").stat().st_size > 0


def test_same_seed_lands_in_the_same_place_whatever_the_speed(fly):
    runs = [fly(OFFSET_WINDY, speedup=speed)[0] for speed in (math.inf, 8.0, 1.0)]
    assert all(r["landed"] for r in runs)
    assert runs[0]["touchdown_error_m"] > 0.001  # wind and an offset: not trivially zero
    for key in ("touchdown_error_m", "duration_s", "frames", "fixes", "targets_sent",
                "landing_targets_received"):
        assert runs[0][key] == runs[1][key] == runs[2][key], key


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_a_pad_out_of_view_at_the_hand_over_is_found_by_climbing(fly, autopilot):
    """3 m up, the pad 1.8 m off: outside the camera's view (21.6 degrees half-height) until
    the search has climbed (ArduPilot: in GUIDED; PX4: in OFFBOARD, then AUTO.PRECLAND)."""
    world = {"seed": 11, "pad.north_m": 1.8, "pad.east_m": 0.0, "start.yaw_deg": 0.0,
             "vehicle.autopilot": autopilot, "vehicle.ekf_ready_s": 5.0}
    summary, sink = fly(world, start_height_m=3.0)
    climbs = [e for e in sink.events if e.kind == "info" and "climbing" in e.reason]
    assert climbs and all(e.data["climb_m"] <= 1.0 for e in climbs)
    states = [e.state for e in sink.events if e.kind == "state"]
    assert states.index("approach") > states.index("search")
    assert summary["landed"] and summary["touchdown_error_m"] < 0.05


def test_the_truth_fed_baseline_lands(fly):
    """bench/land.py's baseline: the target from the simulator's truth (the pipeline's stand-in
    takes the frame's inputs as the camera pipeline does, the vehicle's velocity included)."""
    summary, _ = fly({"seed": 2}, truth_fed=True, start_height_m=3.0)
    assert summary["landed"] is True
    assert summary["touchdown_error_m"] < 0.1
