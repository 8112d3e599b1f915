"""The telemetry store: records with both clocks, and attitude at any moment."""

import math

import numpy as np
import pytest

from vlcli.geometry import matrix_from_rpy
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.telemetry import TelemetryStore

mav = mavlink()


def attitude(t_ms, roll, yaw):
    return mav.MAVLink_attitude_message(t_ms, roll, 0.0, yaw, 0.1, 0.0, 0.0)


def test_latest_of_everything_with_both_clocks():
    store = TelemetryStore()
    assert store.snapshot().mode is None and not store.snapshot().armed
    store.update(mav.MAVLink_heartbeat_message(2, 3, 128 | 1, 4, 4, 3), t_s=10.0)
    store.update(attitude(1500, 0.1, 0.2), t_s=10.1)
    store.update(mav.MAVLink_local_position_ned_message(1520, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3), 10.2)
    store.update(mav.MAVLink_distance_sensor_message(1530, 5, 400, 310, 1, 0, 25, 255, 0, 0,
                                                     [0.0] * 4, 0), t_s=10.3)
    store.update(mav.MAVLink_extended_sys_state_message(0, 2), t_s=10.4)
    store.update(mav.MAVLink_statustext_message(2, b"PreArm: Need Position Estimate", 0, 0), 10.5)
    t = store.snapshot()
    assert (t.mode, t.armed, t.landed_state) == ("GUIDED", True, "IN_AIR")
    assert t.attitude.t_s == 10.1 and t.attitude.time_boot_s == 1.5 and t.attitude.roll_rad == \
        pytest.approx(0.1)
    assert (t.local_position.x_m, t.local_position.z_m) == pytest.approx((1.0, -3.0))
    assert t.rangefinder.distance_m == pytest.approx(3.1) and t.rangefinder.in_range
    assert t.vehicle_time_s == 1.53 and t.last_message_t_s == 10.5
    assert [s.text for s in store.status_texts()] == ["PreArm: Need Position Estimate"]


def test_rangefinder_out_of_range_and_other_orientations():
    store = TelemetryStore()
    store.update(mav.MAVLink_distance_sensor_message(0, 5, 400, 401, 1, 0, 25, 255, 0, 0,
                                                     [0.0] * 4, 0), t_s=1.0)
    assert not store.snapshot().rangefinder.in_range
    store.update(mav.MAVLink_distance_sensor_message(0, 5, 400, 100, 1, 0, 0, 255, 0, 0,
                                                     [0.0] * 4, 0), t_s=2.0)  # facing forward
    assert store.snapshot().rangefinder.t_s == 1.0


def test_attitude_at_interpolates_on_either_clock():
    store = TelemetryStore()
    store.update(attitude(1000, 0.0, math.pi - 0.1), t_s=5.0)
    store.update(attitude(1100, 0.0, -math.pi + 0.1), t_s=5.2)  # yaw wraps through +-pi
    store.update(attitude(1200, 0.2, -math.pi + 0.1), t_s=5.4)  # then a roll alone
    a = store.attitude_at(5.1)
    assert abs(a.yaw_rad) == pytest.approx(math.pi) and a.roll_rad == pytest.approx(0.0)
    assert store.attitude_at(5.15).yaw_rad == pytest.approx(-math.pi + 0.05)
    b = store.attitude_at(1.175, vehicle_clock=True)
    assert b.roll_rad == pytest.approx(0.15) and b.t_s == pytest.approx(5.35)
    assert b.yaw_rad == pytest.approx(-math.pi + 0.1)
    assert store.attitude_at(0.0).roll_rad == 0.0 and store.attitude_at(9.0).roll_rad == \
        pytest.approx(0.2)
    assert store.attitude_at(9.0, max_gap_s=1.0) is None
    assert store.attitude_at(5.5, max_gap_s=0.2).roll_rad == pytest.approx(0.2)


def test_attitude_is_slerped_along_the_shortest_turn():
    rng = np.random.default_rng(0)
    for _ in range(50):
        ra = rng.uniform([-0.6, -0.6, -math.pi], [0.6, 0.6, math.pi])
        rb = ra + rng.uniform(-0.4, 0.4, 3)
        rb[2] = math.remainder(rb[2], 2 * math.pi)
        store = TelemetryStore()
        store.update(mav.MAVLink_attitude_message(0, *ra, 0, 0, 0), t_s=1.0)
        store.update(mav.MAVLink_attitude_message(20, *rb, 0, 0, 0), t_s=1.02)
        w = rng.uniform()
        R = store.attitude_at(1.0 + 0.02 * w).R_ned_body
        Ra, Rb = matrix_from_rpy(*ra), matrix_from_rpy(*rb)
        whole = angle_between(Ra, Rb)
        assert angle_between(Ra, R) == pytest.approx(w * whole, abs=1e-9)
        assert angle_between(R, Rb) == pytest.approx((1 - w) * whole, abs=1e-9)


def angle_between(A, B):
    return math.acos(max(-1.0, min(1.0, (np.trace(A.T @ B) - 1) / 2)))


def distance(t_ms, cm, lo=20, hi=700):
    return mav.MAVLink_distance_sensor_message(t_ms, lo, hi, cm, 1, 0, 25, 255, 0, 0,
                                               [0.0] * 4, 0)


def test_rangefinder_at_interpolates_in_range_readings():
    store = TelemetryStore()
    assert store.rangefinder_at(1.0) is None
    store.update(distance(1000, 100), t_s=10.0)
    store.update(distance(1100, 80), t_s=10.1)
    store.update(distance(1200, 701), t_s=10.2)  # out of range
    r = store.rangefinder_at(10.025)
    assert r.in_range and r.distance_m == pytest.approx(0.95) and r.time_boot_s == \
        pytest.approx(1.025)
    assert store.rangefinder_at(1.075, vehicle_clock=True).distance_m == pytest.approx(0.85)
    assert not store.rangefinder_at(10.17).in_range  # nearer the out-of-range one
    assert store.rangefinder_at(10.12).distance_m == pytest.approx(0.8)
    assert store.rangefinder_at(12.0, max_gap_s=0.5) is None


def test_a_vehicle_reboot_drops_the_old_clock():
    store = TelemetryStore()
    store.update(attitude(50_000, 0.3, 0.0), t_s=1.0)
    store.update(distance(50_000, 300), t_s=1.0)
    store.update(attitude(200, 0.1, 0.0), t_s=2.0)  # boot clock back near zero
    store.update(distance(200, 120), t_s=2.0)
    assert store.attitude_at(50.0, vehicle_clock=True).roll_rad == pytest.approx(0.1)
    assert store.rangefinder_at(1.0).distance_m == pytest.approx(1.2)


def test_history_is_bounded():
    store = TelemetryStore(history_s=1.0)
    for i in range(100):
        store.update(attitude(i * 100, i * 0.01, 0.0), t_s=i * 0.1)
    assert store.attitude_at(0.0).t_s == pytest.approx(8.9)  # older ones are gone


def test_a_chunked_statustext_is_one_text():
    store = TelemetryStore()
    store.update(mav.MAVLink_statustext_message(
        2, b"Arming denied: Resolve system health failures firs", 15, 0), t_s=1.0)
    assert store.status_texts() == []
    store.update(mav.MAVLink_statustext_message(2, b"t", 15, 1), t_s=1.1)
    store.update(mav.MAVLink_statustext_message(6, b"Landing detected", 0, 0), t_s=1.2)
    assert [t.text for t in store.status_texts()] == [
        "Arming denied: Resolve system health failures first", "Landing detected"]
