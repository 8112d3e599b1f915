"""`vl sim --no-gps`: the EKF's position only from vision; the test plays the companion,
sending VISION_POSITION_ESTIMATE of the vehicle relative to the pad computed from the truth."""

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from support.sim_client import horizontal_m

GUIDED, LAND, STABILIZE = 4, 9, 0


@pytest.fixture
def drive(drivers):
    return lambda overrides: drivers({"vehicle.ekf_ready_s": 1.0, "vehicle.gps": False,
                                      **overrides})


def test_position_modes_refused_without_vision(drive):
    d = drive({"pad.north_m": 2.0})
    d.pump(2.0)
    assert "LOCAL_POSITION_NED" not in d.counts or d.counts["LOCAL_POSITION_NED"] == 0
    assert d.set_mode(GUIDED) == 0  # ArduPilot: any mode while disarmed...
    assert d.arm() == mav.MAV_RESULT_FAILED  # ...but no arming in it
    assert "Arm: Need Position Estimate" in d.texts
    assert d.set_mode(STABILIZE) == 0 and d.arm() == 0  # STABILIZE needs no position
    assert d.set_mode(GUIDED) == mav.MAV_RESULT_FAILED
    assert "Mode change to GUIDED failed: requires position" in d.texts
    d.pump(0.5, each=d.every(1 / 30, d.send_vision_from_truth))
    assert d.set_mode(GUIDED) == 0  # with vision fixes arriving
    assert d.vehicle.nav_estimate.vision_fixes > 10


def test_px4_hold_refused_without_vision(drive):
    d = drive({"vehicle.autopilot": "px4"})
    d.pump(3.5)
    assert d.set_mode(4, 3) == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Switching to Hold is currently not available" in d.texts
    d.pump(0.5, each=d.every(1 / 30, d.send_vision_from_truth))
    assert d.set_mode(4, 3) == 0


def test_holds_over_the_pad_and_lands_on_vision_alone(drive):
    # the vehicle starts 1.5 m from the pad, in wind; the local frame is the pad's
    d = drive({"start.north_m": -1.5, "wind.speed_mps": 3.0, "wind.gust_mps": 1.0})
    vision = d.every(1 / 30, d.send_vision_from_truth)
    d.pump(1.5, each=vision)
    local = d.server.sensors.local_position_ned()  # what the autopilot reports
    assert (local.x, local.y) == pytest.approx((-1.5, 0.0), abs=0.05)  # the vision frame
    assert d.set_mode(GUIDED) == 0 and d.arm() == 0
    assert d.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 4.0) == 0
    d.pump(8.0, each=vision)
    d.m.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000,
                                               0.0, 0.0, -4.0, 0, 0, 0, 0, 0, 0, 0, 0)
    d.pump(8.0, each=vision)  # over the pad's centre, as the vision frame says
    pad = d.pad_ned_m()
    errors = []
    d.pump(5.0, each=lambda: (vision(), errors.append(horizontal_m(d.true_ned_m(), pad))))
    assert max(errors) < 0.15 and sum(e * e for e in errors) / len(errors) < 0.05 ** 2
    assert d.set_mode(LAND) == 0
    assert d.pump(40.0, each=vision, until=lambda: not d.vehicle.armed)
    [touchdown] = d.vehicle.body.touchdowns
    assert horizontal_m(touchdown["p_ned_m"], pad) < 0.1


def test_the_estimate_drifts_and_expires_without_vision(drive):
    d = drive({})
    d.pump(1.0, each=d.every(1 / 30, d.send_vision_from_truth))
    assert d.vehicle.position_ok
    d.pump(4.0)
    assert d.vehicle.position_ok  # dead reckoning for a while...
    d.pump(1.5)
    assert not d.vehicle.position_ok  # ...then no position (vision.timeout_s 5 s)


def test_px4_offboard_hold_over_the_pad_and_land_on_vision_alone(drive):
    d = drive({"vehicle.autopilot": "px4", "start.east_m": 1.0, "wind.speed_mps": 3.0})
    vision = d.every(1 / 30, d.send_vision_from_truth)

    def companion():
        vision()
        if round(d.t_s * 100) % 10 == 0:  # OFFBOARD setpoints at 10 Hz, in the pad's frame
            d.m.mav.set_position_target_local_ned_send(
                0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0b110111111000, 0.0, 0.0, -4.0,
                0, 0, 0, 0, 0, 0, 0, 0)
    d.pump(4.0, each=companion)
    assert d.set_mode(6) == 0 and d.arm() == 0  # OFFBOARD, the stream already running
    d.pump(15.0, each=companion)
    pad = d.pad_ned_m()
    errors = []
    d.pump(5.0, each=lambda: (companion(), errors.append(horizontal_m(d.true_ned_m(), pad))))
    assert max(errors) < 0.15
    assert -d.true_ned_m()[2] == pytest.approx(4.0 - pad[2], abs=0.1)  # 4 m over the pad
    assert d.set_mode(4, 6) == 0  # AUTO.LAND
    assert d.pump(40.0, each=vision, until=lambda: not d.vehicle.armed)
    [touchdown] = d.vehicle.body.touchdowns
    assert horizontal_m(touchdown["p_ned_m"], pad) < 0.1
    assert "Disarmed by landing" in d.texts


def test_sys_status_has_no_gps_but_a_vision_position(drive):
    d = drive({})
    d.pump(1.5)
    msg = d.server.sensors.sys_status()
    gps, vision = mav.MAV_SYS_STATUS_SENSOR_GPS, mav.MAV_SYS_STATUS_SENSOR_VISION_POSITION
    assert not msg.onboard_control_sensors_present & gps
    assert msg.onboard_control_sensors_present & vision
    assert not msg.onboard_control_sensors_health & vision  # no fixes yet
    d.pump(0.5, each=d.every(1 / 30, d.send_vision_from_truth))
    assert d.server.sensors.sys_status().onboard_control_sensors_health & vision
