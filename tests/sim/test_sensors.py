"""What the simulated autopilot reports: the rangefinder's range and rate, noise, the truth."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.geometry import matrix_from_rpy
from vlcli.frames import Origin, global_to_ned
from vlcli.sim.scenario import load_scenario
from vlcli.sim.sensors import Sensors
from vlcli.sim.vehicle import Vehicle


def sensors(**overrides):
    v = Vehicle()
    return v, Sensors(v, load_scenario(overrides=overrides), np.random.default_rng(0))


def place(v, down_m, R=np.eye(3)):
    v.state.p_ned_m = np.array([1.0, 2.0, down_m])
    v.state.R_ned_body = np.array(R, dtype=float)
    v.state.on_ground = False


def test_rangefinder_reads_along_the_body_axis_within_its_range():
    v, s = sensors(**{"rangefinder.noise_m": 0.0})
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
    v, s = sensors(**{"rangefinder.rate_hz": 10.0, "rangefinder.noise_m": 0.0})
    readings = []
    for i in range(20):  # asked at 100 Hz while climbing 1 cm per 10 ms
        v.t_s = i * 0.01
        place(v, -1.0 - i * 0.01)
        readings.append(s.distance_sensor().current_distance)
    assert readings == [110] * 10 + [120] * 10


def test_noise_is_what_the_scenario_says():
    v, s = sensors(**{"noise.attitude_deg": 0.5, "noise.position_m": 0.1})
    v.t_s = 10.0  # the EKF has a position
    place(v, -5.0)
    rolls = [s.attitude().roll for _ in range(2000)]
    xs = [s.local_position_ned().x for _ in range(2000)]
    assert math.degrees(np.std(rolls)) == pytest.approx(0.5, rel=0.1)
    assert np.mean(xs) == pytest.approx(1.0, abs=0.01) and np.std(xs) == pytest.approx(0.1, rel=0.1)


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
