"""Whole landings against the built-in simulator, in lockstep (vl land --sim)."""

import json
import math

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
