"""Each strategy x autopilot flavour x GPS on/off flown once against the built-in simulator,
each landing checked against the simulator's truth (docs/land.md)."""

import pytest

from vlcli.land.runner import LandOptions

# GPS off: the vehicle takes off from the pad's centre, the camera over its nested marker (the
# EKF's only position is vl's, from the pad), holds, then lands;
# PX4's estimator settles in 5 s here instead of 35 so CI stays quick
CASES = [(s, a, g) for s in ("precland", "servo") for a in ("ardupilot", "px4")
         for g in (True, False)]


@pytest.mark.parametrize("strategy, autopilot, gps", CASES)
def test_each_strategy_autopilot_and_gps_lands_on_the_pad(fly, strategy, autopilot, gps):
    world = {"seed": 11, "vehicle.autopilot": autopilot, "vehicle.gps": gps,
             "vehicle.ekf_ready_s": 5.0, "wind.speed_mps": 2.0, "wind.gust_mps": 0.5}
    world.update({"pad.north_m": 0.7, "pad.east_m": -0.5} if gps else
                 {"pad.north_m": 0.0, "pad.east_m": 0.0, "camera.oversample": 1})
    options = LandOptions(vision_position=not gps, hold_s=0.0 if gps else 3.0)
    summary, sink = fly(world, strategy=strategy, options=options, start_height_m=3.0)
    assert summary["landed"], summary
    assert summary["touchdown_error_m"] < 0.1, summary  # the simulator's truth
    infos = [e.reason for e in sink.events]
    assert f"autopilot: {autopilot}; landing in" in " ".join(infos)
    if strategy == "precland":
        assert summary["landing_targets_received"] == summary["targets_sent"] > 20
    else:
        assert summary["landing_targets_received"] == 0
        assert any("motor cut" in r for r in infos)
    if gps:
        assert summary["vision_sent"] == 0
    else:  # every vision fix vl sent reached the EKF, and vl sent only fixes it had
        assert summary["vision_received"] == summary["vision_sent"] > 30
        assert summary["vision_sent"] <= summary["fixes"]
    mode = summary["mode"]
    if autopilot == "px4":
        assert mode in ("AUTO.PRECLAND", "OFFBOARD", "AUTO.LAND"), mode
    else:
        assert mode in ("LAND", "GUIDED"), mode


def test_pad_lost_without_gps_stops_the_vision_stream_and_the_machine_holds(fly):
    from vlcli.land.camera_faults import CameraFaults

    world = {"seed": 4, "vehicle.gps": False, "camera.oversample": 1}
    summary, sink = fly(world, strategy="servo", start_height_m=3.0,
                        options=LandOptions(vision_position=True, hold_s=1.0),
                        camera_faults=CameraFaults(target_lost_at_m=2.5, target_lost_s=3.0))
    holds = [e for e in sink.events if e.state == "hold"]
    assert holds and "target lost" in holds[0].reason
    # a position only for a frame whose fix the filter accepted: none while the pad was hidden
    # (a fix with no attitude record at its capture time is not sent either)
    assert summary["fixes"] - 2 <= summary["vision_sent"] <= summary["fixes"]
    assert summary["vision_received"] == summary["vision_sent"]
    assert summary["frames"] - summary["fixes"] >= 3.0 * 15 * 0.8
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1


def test_cli_flies_the_gps_denied_case_and_refuses_vision_without_the_parameters(tmp_path):
    import json

    from typer.testing import CliRunner

    from vlcli.cli import app

    base = ["land", "--sim", "--json", "--log-dir", str(tmp_path / "run"),
            "--start-height-m", "2", "--set",
            "camera.width_px=640", "--set", "camera.height_px=360", "--set",
            "camera.oversample=1"]
    result = CliRunner().invoke(app, [*base, "--no-gps", "--vision-position", "--hold-s", "2",
                                      "--strategy", "servo"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout.splitlines()[-1])
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1
    assert summary["vision_received"] > 20
    # GPS on: the simulated ArduPilot's EKF does not take vision (VISO_TYPE=0)
    base[4] = str(tmp_path / "run2")
    result = CliRunner().invoke(app, [*base, "--vision-position"])
    assert result.exit_code == 2, result.output
    assert "VISO_TYPE=0" in result.output and "EK3_SRC1_POSXY=3" in result.output
    assert "Traceback" not in result.output
    result = CliRunner().invoke(app, ["land", "--sim", "--autopilot", "betaflight"])
    assert result.exit_code == 2 and "error: --autopilot:" in result.output
