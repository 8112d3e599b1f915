"""The Copter stand-in without a link: modes, arming, takeoff, LAND, precision landing."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from support.vehicle_steps import run
from vlcli.sim.dynamics import Wind
from vlcli.sim.precland import PrecLandParams
from vlcli.sim.vehicle import (GUIDED, LAND, LOITER, ON_GROUND, RTL, STABILIZE, TAKEOFF,
                               Params, Vehicle)

ACCEPTED, FAILED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_FAILED
VELOCITY_MASK = 0b110111000111
POSITION_MASK = 0b110111111000


def airborne(height_m=5.0, **kwargs):
    v = Vehicle(params=Params(ekf_ready_s=0.5, **kwargs.pop("params", {})), **kwargs)
    run(v, 0.6)
    assert v.set_mode(GUIDED) == ACCEPTED and v.arm() == ACCEPTED
    assert v.takeoff(height_m) == ACCEPTED
    run(v, 2.0 + height_m)
    assert v.state.height_m == pytest.approx(height_m, abs=0.1)
    return v


def test_arming_waits_for_the_ekf_position_and_says_why():
    v = Vehicle(params=Params(ekf_ready_s=2.0))
    assert v.arm() == FAILED and not v.armed
    # a refused arm command says "Arm: ...", as AP_Arming::check_failed does while arming
    assert list(v.statustexts) == [(mav.MAV_SEVERITY_CRITICAL, "Arm: Need Position Estimate")]
    run(v, 2.0)
    assert v.ekf_ready and v.arm() == ACCEPTED and v.armed


def test_mode_rules_as_arducopter():
    v = Vehicle(params=Params(ekf_ready_s=5.0))
    assert v.set_mode(2) == FAILED  # ALT_HOLD is not simulated
    assert v.set_mode(GUIDED) == ACCEPTED  # any mode while disarmed
    assert v.set_mode(STABILIZE) == ACCEPTED
    assert v.arm(force=True) == ACCEPTED  # forced: the checks are skipped
    assert v.set_mode(LOITER) == FAILED  # armed without a position
    assert "Mode change to LOITER failed: requires position" in [t for _, t in v.statustexts]
    assert v.disarm() == ACCEPTED
    run(v, 5.0)
    assert v.set_mode(LAND) == ACCEPTED and v.arm() == FAILED  # LAND is not armable
    assert v.set_mode(RTL) == ACCEPTED and v.arm() == FAILED


def test_takeoff_needs_guided_armed_and_on_the_ground():
    v = Vehicle(params=Params(ekf_ready_s=0.0))
    assert v.takeoff(5) == FAILED  # disarmed
    v.arm()
    assert v.takeoff(5) == FAILED  # STABILIZE
    v.set_mode(GUIDED)
    assert v.takeoff(5) == ACCEPTED
    heights, states = [], []
    run(v, 8.0, lambda veh: (heights.append(veh.state.height_m),
                             states.append(veh.landed_state)))
    spool = int(v.params.spool_time_s / v.dt_s)
    assert max(heights[:spool]) == 0.0  # MOT_SPOOL_TIME first, then the TKOFF_SLEW ramp
    assert states[0] == ON_GROUND and TAKEOFF in states
    assert v.state.height_m == pytest.approx(5.0, abs=0.05)
    assert v.landed_state == mav.MAV_LANDED_STATE_IN_AIR
    assert v.takeoff(8) == FAILED  # already flying


def test_guided_velocity_stops_after_three_seconds_without_a_new_target():
    v = airborne()
    assert v.position_target(mav.MAV_FRAME_LOCAL_NED, VELOCITY_MASK, (0, 0, 0), (2, 0, 0), 0, 0)
    run(v, 2.5)
    assert v.state.v_ned_mps[0] == pytest.approx(2.0, abs=0.1)
    run(v, 3.0)  # the target is 5.5 s old
    assert abs(v.state.v_ned_mps[0]) < 0.4 and v.guided.kind == "position"
    run(v, 5.0)
    assert np.linalg.norm(v.state.v_ned_mps) < 0.05


def test_body_frames_turn_with_the_heading():
    v = airborne()
    v.position_target(mav.MAV_FRAME_LOCAL_NED, POSITION_MASK & ~(1 << 10), (0, 0, -5), (0, 0, 0),
                      math.pi / 2, 0)
    run(v, 4.0)
    assert v.state.yaw_rad == pytest.approx(math.pi / 2, abs=0.02)
    start = v.state.p_ned_m.copy()
    v.position_target(mav.MAV_FRAME_BODY_OFFSET_NED, POSITION_MASK, (3, 0, 0), (0, 0, 0), 0, 0)
    run(v, 8.0)
    assert v.state.p_ned_m - start == pytest.approx([0, 3, 0], abs=0.05)  # forward is east
    v.position_target(mav.MAV_FRAME_BODY_NED, VELOCITY_MASK, (0, 0, 0), (0, -1, 0), 0, 0)
    run(v, 2.0)
    assert v.state.v_ned_mps == pytest.approx([1, 0, 0], abs=0.1)  # left of east is north


def test_targets_are_ignored_outside_guided_and_on_the_ground():
    v = airborne()
    v.set_mode(LOITER)
    assert not v.position_target(mav.MAV_FRAME_LOCAL_NED, VELOCITY_MASK, (0, 0, 0), (2, 0, 0),
                                 0, 0)
    w = Vehicle(params=Params(ekf_ready_s=0.0))
    w.set_mode(GUIDED)
    w.arm()
    assert not w.position_target(mav.MAV_FRAME_LOCAL_NED, VELOCITY_MASK, (0, 0, 0), (1, 0, 0),
                                 0, 0)  # no climb: stays on the ground
    assert not w.position_target(mav.MAV_FRAME_GLOBAL, POSITION_MASK, (0, 0, -3), (0, 0, 0), 0, 0)


def test_land_touches_down_and_disarms_itself_and_the_motors_stop():
    v = airborne(3.0)
    assert v.set_mode(LAND) == ACCEPTED
    run(v, 3.0)
    assert -v.state.v_ned_mps[2] == pytest.approx(-v.params.land_speed_mps, abs=0.05)
    run(v, 7.0)
    assert not v.armed and v.land_complete and v.landed_state == ON_GROUND
    assert "Disarming motors" in [t for _, t in v.statustexts]
    assert "Disarming motors (landed)" in [e for _, e in v.events]
    run(v, 0.5)
    assert v.state.thrust_n < 0.01
    assert v.body.touchdowns[0]["speed_mps"] == pytest.approx(v.params.land_speed_mps, abs=0.1)


def test_armed_on_the_ground_disarms_after_disarm_delay():
    v = Vehicle(params=Params(ekf_ready_s=0.0, disarm_delay_s=2.0))
    v.set_mode(GUIDED)
    v.arm()
    run(v, 1.9)
    assert v.armed
    run(v, 0.2)
    assert not v.armed and "Disarming motors (auto-disarm)" in [e for _, e in v.events]


def test_a_parameter_set_changes_the_behaviour_in_its_own_unit():
    v = Vehicle(params=Params(ekf_ready_s=0.0))
    v.param_set("DISARM_DELAY", 1.0)
    v.param_set("LAND_SPEED", 30.0)  # cm/s
    v.param_set("SIM_WIND_SPD", 9.0)  # not one the vehicle models: no change
    assert v.params.disarm_delay_s == 1.0 and v.params.land_speed_mps == pytest.approx(0.3)
    v.set_mode(GUIDED)
    v.arm()
    run(v, 1.1)
    assert not v.armed and "Disarming motors (auto-disarm)" in [e for _, e in v.events]


def test_rtl_climbs_flies_home_and_lands():
    v = airborne(3.0, params={"rtl_alt_m": 6.0})
    v.position_target(mav.MAV_FRAME_LOCAL_NED, POSITION_MASK, (6, -4, -3), (0, 0, 0), 0, 0)
    run(v, 6.0)
    v.set_mode(RTL)
    peak = []
    run(v, 35.0, lambda veh: peak.append(veh.state.height_m))
    assert max(peak) == pytest.approx(6.0, abs=0.15)
    assert not v.armed and np.hypot(*v.state.p_ned_m[:2]) < 0.3


def perfect_camera(target_ned, frame=mav.MAV_FRAME_BODY_FRD, form="position"):
    """Each step, what an ideal companion would send: the target from the true state."""
    def send(v):
        s = v.state
        rel_ned = np.asarray(target_ned, dtype=float) - s.p_ned_m
        if frame == mav.MAV_FRAME_LOCAL_FRD:
            c, sn = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
            R = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
        else:
            R = s.R_ned_body
        rel = R.T @ rel_ned
        if form == "position":
            v.landing_target(frame, True, *rel, 0, 0, float(np.linalg.norm(rel)))
        else:  # angles, the distance from a rangefinder (tilt-corrected, as Copter's)
            angle_x = math.atan2(rel[1], rel[2])
            angle_y = math.atan2(-rel[0], rel[2])
            v.rangefinder_m = 0.1 - s.p_ned_m[2]
            v.landing_target(frame, False, 0, 0, 0, angle_x, angle_y, 0.0)
    return send


@pytest.mark.parametrize("frame, form", [(mav.MAV_FRAME_BODY_FRD, "position"),
                                         (mav.MAV_FRAME_BODY_FRD, "angles"),
                                         (mav.MAV_FRAME_LOCAL_FRD, "position")])
def test_precision_landing_lands_on_the_target(frame, form):
    v = airborne(4.0, wind=Wind(3.0, 200.0))
    target = (1.5, -1.0, 0.1)
    v.set_mode(LAND)
    run(v, 20.0, perfect_camera(target, frame, form))
    assert not v.armed
    assert np.hypot(*(v.body.touchdowns[0]["p_ned_m"][:2] - target[:2])) < 0.1
    assert v.landing_targets > 1000 and v.landing_targets_rejected == 0


def test_landing_target_in_an_unsupported_frame_is_ignored_and_said_once():
    v = airborne(3.0)
    v.set_mode(LAND)
    run(v, 10.0, perfect_camera((2.0, 0, 0.1), mav.MAV_FRAME_LOCAL_NED))
    assert not v.armed and np.hypot(*v.body.touchdowns[0]["p_ned_m"][:2]) < 0.05  # straight down
    assert [t for _, t in v.statustexts].count("Plnd: Frame not supported") == 1
    assert v.landing_targets == 0
    no_distance = (mav.MAV_FRAME_BODY_FRD, True, 1, 0, 3, 0, 0, 0.0)
    assert not v.landing_target(*no_distance)


def test_descent_pauses_while_the_target_is_farther_than_plnd_xy_dist_max():
    v = airborne(5.0, params={"plnd": PrecLandParams(est_type=0)})
    v.set_mode(LAND)
    heights = []

    def far_target(veh):
        perfect_camera((6.0, 0.0, 0.1))(veh)
        off = np.hypot(*(np.array([6.0, 0.0]) - veh.state.p_ned_m[:2]))
        heights.append((off, veh.state.height_m))
    run(v, 4.0, far_target)
    far = [h for off, h in heights if off > 3.0]
    assert far and max(far) - min(far) < 0.1  # held its height while far
    assert heights[-1][0] < 2.5 and heights[-1][1] < 4.9  # then came over and descended


def test_same_seed_same_flight():
    def flight(seed):
        v = airborne(3.0, wind=Wind(2.0, 90.0, gust_mps=1.5, rng=np.random.default_rng(seed)))
        v.position_target(mav.MAV_FRAME_LOCAL_NED, VELOCITY_MASK, (0, 0, 0), (1, 1, 0), 0, 0)
        run(v, 2.0)
        return v.state.p_ned_m.copy()
    assert np.array_equal(flight(5), flight(5))
    assert not np.array_equal(flight(5), flight(6))
