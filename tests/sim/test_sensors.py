"""What the simulated autopilot reports: the rangefinder's range and rate, noise, the truth."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.geometry import matrix_from_rpy
from vlcli.frames import Origin, global_to_ned
from vlcli.sim.ekf import NavEstimate
from vlcli.sim.scenario import load_scenario
from vlcli.sim.sensors import Sensors
from vlcli.sim.vehicle import Params, Vehicle


def sensors(**overrides):
    sc = load_scenario(overrides=overrides)
    v = Vehicle(params=Params(ekf_ready_s=sc.vehicle.ekf_ready_s))
    return v, Sensors(v, load_scenario(overrides=overrides), np.random.default_rng(0))


def place(v, down_m, R=np.eye(3)):
    v.state.p_ned_m = np.array([1.0, 2.0, down_m])
    v.state.R_ned_body = np.array(R, dtype=float)
    v.state.on_ground = False


def test_rangefinder_reads_along_the_body_axis_within_its_range():
    v, s = sensors(**{"rangefinder.enabled": True, "rangefinder.noise_m": 0.0})
    place(v, -2.9)
    msg = s.distance_sensor()
    assert (msg.current_distance, msg.min_distance, msg.max_distance) == (300, 5, 400)
    assert msg.orientation == mav.MAV_SENSOR_ROTATION_PITCH_270
    assert msg.type == mav.MAV_DISTANCE_SENSOR_ULTRASOUND
    v.t_s += 1.0
    place(v, -2.9, matrix_from_rpy(math.radians(20), 0, 0))  # tilted: a longer slant range
    assert s.distance_sensor().current_distance == round(300 / math.cos(math.radians(20)))
    v.t_s += 1.0
    place(v, -6.0)
    assert s.distance_sensor().current_distance == 401  # beyond max_m: max + 1, "nothing"
    assert s.rangefinder_m() is None
    v.t_s += 1.0
    place(v, 0.0)
    assert s.distance_sensor().current_distance == 10  # landed: the gear height


def test_rangefinder_updates_at_its_own_rate():
    v, s = sensors(**{"rangefinder.enabled": True, "rangefinder.rate_hz": 10.0,
                      "rangefinder.noise_m": 0.0})
    readings = []
    for i in range(20):  # asked at 100 Hz while climbing 1 cm per 10 ms
        v.t_s = i * 0.01
        place(v, -1.0 - i * 0.01)
        readings.append(s.distance_sensor().current_distance)
    assert readings == [110] * 10 + [120] * 10


def test_no_rangefinder_unless_the_scenario_adds_one():
    v, s = sensors()  # ArduPilot SITL's copter has none (RNGFND1_TYPE 0)
    place(v, -2.0)
    assert s.distance_sensor() is None and s.rangefinder_m() is None
    assert not s.sys_status().onboard_control_sensors_present & \
        mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION


def test_noise_is_what_the_scenario_says():
    v, s = sensors(**{"noise.attitude_deg": 0.5})
    v.t_s = 10.0  # the EKF has a position
    place(v, -5.0)
    rolls = [s.attitude().roll for _ in range(2000)]
    assert math.degrees(np.std(rolls)) == pytest.approx(0.5, rel=0.1)
    # LOCAL_POSITION_NED is the EKF's estimate: the truth with a wandering error
    nav = NavEstimate(0.1, 0.02, np.random.default_rng(3))
    errors = np.array([nav.update(v.state, 0.005).p_ned_m - v.state.p_ned_m
                       for _ in range(100000)])
    assert np.std(errors[:, 0]) == pytest.approx(0.1, rel=0.3)
    assert np.abs(np.diff(errors[:, 0])).max() < 0.02  # it wanders, it does not jump


def test_sys_status_says_what_ardupilot_says_so_mavproxy_sees_no_fence_breach():
    v, s = sensors(**{"vehicle.ekf_ready_s": 2.0})
    msg = s.sys_status()
    fence, prearm = mav.MAV_SYS_STATUS_GEOFENCE, mav.MAV_SYS_STATUS_PREARM_CHECK
    assert msg.onboard_control_sensors_health & fence  # healthy: no breach
    assert not msg.onboard_control_sensors_present & fence  # FENCE_ENABLE 0
    assert not msg.onboard_control_sensors_health & prearm  # no position yet
    v.t_s = 3.0
    msg = s.sys_status()
    assert msg.onboard_control_sensors_health & prearm
    for bit in (mav.MAV_SYS_STATUS_SENSOR_RC_RECEIVER, mav.MAV_SYS_STATUS_SENSOR_BATTERY,
                mav.MAV_SYS_STATUS_SENSOR_GPS, mav.MAV_SYS_STATUS_AHRS):
        assert msg.onboard_control_sensors_present & msg.onboard_control_sensors_health & bit


def test_px4_sets_only_the_prearm_health_bit():
    v, s = sensors(**{"vehicle.ekf_ready_s": 2.0, "vehicle.autopilot": "px4"})
    prearm = mav.MAV_SYS_STATUS_PREARM_CHECK
    v.t_s = 1.0
    msg = s.sys_status()
    assert not (msg.onboard_control_sensors_present | msg.onboard_control_sensors_health) & prearm
    v.t_s = 3.0
    msg = s.sys_status()
    assert msg.onboard_control_sensors_health & prearm
    assert not (msg.onboard_control_sensors_present | msg.onboard_control_sensors_enabled) & prearm


def test_gps_raw_int_altitude_and_estimator_status_as_mavsdk_reads_them():
    v, s = sensors(**{"vehicle.ekf_ready_s": 2.0})
    v.t_s = 1.0
    gps = s.gps_raw_int()
    assert gps.fix_type == mav.GPS_FIX_TYPE_NO_FIX and gps.satellites_visible == 0
    assert s.altitude() is None
    assert not s.estimator_status().flags & mav.ESTIMATOR_POS_HORIZ_ABS
    v.t_s = 3.0
    place(v, -7.5)
    v.state.v_ned_mps = np.array([0.0, 2.0, 0.0])  # east: course 90 degrees
    v.nav = v.nav_estimate.update(v.state, 0.0)
    gps = s.gps_raw_int()
    assert gps.fix_type == mav.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible == 10
    o = s.origin
    assert list(global_to_ned(o, gps.lat, gps.lon, gps.alt / 1000)) == pytest.approx(
        [1.0, 2.0, -7.5], abs=0.01)
    assert (gps.vel, gps.cog) == (200, 9000)
    alt = s.altitude()
    assert alt.altitude_amsl == pytest.approx(o.alt_m + 7.5, abs=0.05)
    assert alt.altitude_relative == pytest.approx(7.5, abs=0.05)
    assert s.estimator_status().flags & mav.ESTIMATOR_POS_HORIZ_ABS
    _, no_gps = sensors(**{"vehicle.gps": False})
    assert no_gps.gps_raw_int().fix_type == mav.GPS_FIX_TYPE_NO_GPS


def test_sim_state_is_the_truth():
    v, s = sensors(**{"noise.attitude_deg": 5.0, "noise.position_m": 1.0})
    R = matrix_from_rpy(0.1, 0.2, -2.0)
    place(v, -7.5, R)
    v.state.v_ned_mps = np.array([1.0, -2.0, 0.5])
    msg = s.sim_state()
    p = global_to_ned(Origin(), msg.lat_int, msg.lon_int, msg.alt)
    assert p == pytest.approx([1.0, 2.0, -7.5], abs=0.006)
    assert (msg.roll, msg.pitch, msg.yaw) == pytest.approx((0.1, 0.2, -2.0), abs=1e-6)
    assert (msg.vn, msg.ve, msg.vd) == pytest.approx((1.0, -2.0, 0.5))
    assert msg.lat == pytest.approx(msg.lat_int * 1e-7)
