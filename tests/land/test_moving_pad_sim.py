"""Landings on a moving pad in vl land --sim (issue 22, the simulator's side): each motion lands
with ArduPilot's moving-target option, and the summary's truth is against the pad where it was
at first contact. Truth-fed where the camera is not what is tested (test_moving_pad_camera
checks the renders), so that each flight stays short."""

import math

import pytest

TRUCK = {"vehicle.plnd_options": 1, "pad.motion.speed_mps": 1.5, "pad.motion.start_s": 9.0,
         "pad.motion.course_deg": 30.0, "pad.motion.radius_m": 10.0, "pad.motion.go_s": 5.0,
         "pad.motion.stop_s": 2.0}


# circling or stopping and going, the target accelerates and LAND feeds no acceleration
# forward: it lags a little
@pytest.mark.parametrize("kind, within_m", [("straight", 0.1), ("circle", 0.25),
                                            ("stop-go", 0.2)])
def test_each_ground_motion_is_landed_on_with_plnd_options_moving_target(fly, kind, within_m):
    summary, _ = fly({**TRUCK, "pad.motion.kind": kind}, truth_fed=True, start_height_m=3.0)
    assert summary["landed"] and summary["on_pad"], summary
    assert summary["touchdown_error_m"] < within_m
    assert 0.2 < summary["contact_speed_mps"] < 1.0  # LAND_SPEED 0.5 onto a level pad
    # the pad had driven off: the error is against where it was at first contact
    assert math.hypot(summary["touchdown_north_m"], summary["touchdown_east_m"]) == \
        pytest.approx(summary["touchdown_error_m"], abs=1e-3)
    moved = [e for e in summary["sim_events"] if e["event"] == "landed"][0]["t_s"] - 9.0
    assert moved > 3.0  # metres of travel at 1.5 m/s, far beyond the error


def test_without_the_moving_target_option_arducopter_trails_the_pad(fly):
    summary, _ = fly({**TRUCK, "vehicle.plnd_options": 0, "pad.motion.kind": "straight"},
                     truth_fed=True, start_height_m=3.0)
    assert summary["touchdown_error_m"] > 0.5  # the position controller lags 1.5 m/s


def test_the_heaving_deck_is_landed_on_through_the_camera(fly):
    summary, _ = fly({"vehicle.plnd_options": 1, "pad.motion.kind": "deck",
                      "pad.motion.heave_m": 0.3, "pad.motion.roll_deg": 4.0,
                      "pad.motion.pitch_deg": 2.0, "camera.rate_hz": 10}, start_height_m=3.0)
    assert summary["landed"] and summary["on_pad"], summary
    assert summary["touchdown_error_m"] < 0.1
    assert abs(summary["contact_speed_mps"]) < 1.0
