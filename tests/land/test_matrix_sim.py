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
