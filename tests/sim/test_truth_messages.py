"""The sim camera's poses from each message it can render from, against the truth put in."""

import numpy as np
import pytest

from vlcli.frames import Origin, ned_to_global, quaternion_from_R
from vlcli.geometry import matrix_from_rpy
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.telemetry import Attitude
from vlcli.sim import truth_messages as tm
from vlcli.sim.scenario import load_scenario
from vlcli.sim.sensors import Sensors
from vlcli.sim.server import build_vehicle

mav = mavlink()
R = matrix_from_rpy(0.1, -0.05, 1.2)
P = (3.0, -4.0, -2.5)


def test_hil_state_quaternion_as_px4_sih_sends_it():
    origin = Origin()
    lat, lon, alt = ned_to_global(origin, P)
    msg = mav.MAVLink_hil_state_quaternion_message(
        7_250_000, list(quaternion_from_R(R)), 0.1, 0.2, 0.3, lat, lon, int(round(alt * 1000)),
        100, 200, -50, 0, 0, 0, 0, -1000)
    pose = tm.from_hil_state_quaternion(msg, origin)
    assert pose.time_boot_s == 7.25
    assert pose.p_ned_m == pytest.approx(P, abs=0.006)  # degE7 and mm
    assert pose.R_ned_body == pytest.approx(R, abs=1e-7)
    assert pose.v_ned_mps == pytest.approx([1.0, 2.0, -0.5])
    assert pose.omega_body_radps == pytest.approx([0.1, 0.2, 0.3])


def test_vl_sims_px4_sends_hil_state_quaternion_and_no_sim_state():
    scenario = load_scenario(overrides={"vehicle.autopilot": "px4", "start.north_m": 3.0,
                                        "start.east_m": -2.0, "start.yaw_deg": 30.0})
    rng = np.random.default_rng(0)
    vehicle = build_vehicle(scenario, rng)
    sensors = Sensors(vehicle, scenario, rng)
    assert sensors.sim_state() is None
    o = scenario.origin
    pose = tm.from_hil_state_quaternion(sensors.hil_state_quaternion(),
                                        Origin(o.lat_deg, o.lon_deg, o.alt_m))
    s = vehicle.state
    assert pose.time_boot_s == vehicle.t_s
    assert pose.p_ned_m == pytest.approx(s.p_ned_m, abs=0.01)
    assert pose.R_ned_body == pytest.approx(s.R_ned_body, abs=1e-7)
    ardupilot = load_scenario()
    assert Sensors(build_vehicle(ardupilot, rng), ardupilot, rng).hil_state_quaternion() is None


def test_odometry_with_body_velocity_and_local_position_with_attitude_are_the_estimate():
    v_body = R.T @ np.array([1.0, 2.0, -0.5])
    odo = mav.MAVLink_odometry_message(
        4_000_000, mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, *P,
        list(quaternion_from_R(R)), *v_body, 0.1, 0.2, 0.3, [float("nan")] * 21,
        [float("nan")] * 21, 0, 0, 100)
    pose = tm.from_odometry(odo)
    assert pose.time_boot_s == 4.0 and pose.p_ned_m == pytest.approx(P)
    assert pose.v_ned_mps == pytest.approx([1.0, 2.0, -0.5])
    assert pose.R_ned_body == pytest.approx(R, abs=1e-7)
    lp = mav.MAVLink_local_position_ned_message(4000, *P, 1.0, 2.0, -0.5)
    att = Attitude(0.0, 4.0, 0.1, -0.05, 1.2, 0.1, 0.2, 0.3)
    pose = tm.from_local_position(lp, att)
    assert pose.p_ned_m == pytest.approx(P) and pose.R_ned_body == pytest.approx(R)
    assert pose.omega_body_radps == pytest.approx([0.1, 0.2, 0.3])
    body_frame = mav.MAVLink_odometry_message(0, mav.MAV_FRAME_BODY_FRD, 0, *P, [1, 0, 0, 0],
                                              0, 0, 0, 0, 0, 0, [0.0] * 21, [0.0] * 21, 0, 0,
                                              0)
    assert not tm.usable(body_frame) and tm.usable(odo)
