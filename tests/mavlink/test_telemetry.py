"""The telemetry store: records with both clocks, and attitude at any moment."""

import math

import pytest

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
    store.update(attitude(1100, 0.2, -math.pi + 0.1), t_s=5.2)  # yaw wraps through +-pi
    a = store.attitude_at(5.1)
    assert a.roll_rad == pytest.approx(0.1) and abs(a.yaw_rad) == pytest.approx(math.pi)
    b = store.attitude_at(1.075, vehicle_clock=True)
    assert b.roll_rad == pytest.approx(0.15) and b.t_s == pytest.approx(5.15)
    assert store.attitude_at(0.0).roll_rad == 0.0 and store.attitude_at(9.0).roll_rad == \
        pytest.approx(0.2)


def test_history_is_bounded():
    store = TelemetryStore(history_s=1.0)
    for i in range(100):
        store.update(attitude(i * 100, i * 0.01, 0.0), t_s=i * 0.1)
    assert store.attitude_at(0.0).t_s == pytest.approx(8.9)  # older ones are gone
