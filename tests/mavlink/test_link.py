"""The companion link: heartbeat, streams, telemetry off the pipeline's thread, link loss,
and commands sent only when asked."""

import math
import socket
import threading
import time

import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.mavlink.connection import bound_address, open_connection
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.link import Link

mav = mavlink()


class FakeVehicle:
    """A bare pymavlink endpoint with a vehicle's heartbeat, recording what it is sent."""

    def __init__(self, system=3, clock_offset_s=None):
        self.clock_offset_s = clock_offset_s  # answers TIMESYNC with this boot clock if set
        self.conn = open_connection("tcpin:127.0.0.1:0", source_system=system, source_component=1)
        self.address = bound_address(self.conn)
        self.received = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        next_hb = 0.0
        while not self.stop.is_set():
            if time.monotonic() >= next_hb:
                gcs = self.conn.mav.srcSystem
                self.conn.mav.srcSystem = 255  # a ground station on the same wire first
                self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                self.conn.mav.srcSystem = gcs
                self.conn.mav.heartbeat_send(mav.MAV_TYPE_QUADROTOR,
                                             mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 4, 3)
                next_hb = time.monotonic() + 0.2
            msg = self.conn.recv_msg()
            if msg is None:
                self.conn.select(0.02)
            elif msg.get_type() != "BAD_DATA":
                self.received.append(msg)
                if msg.get_type() == "TIMESYNC" and msg.tc1 == 0 and \
                        self.clock_offset_s is not None:
                    boot_ns = int((time.monotonic() + self.clock_offset_s) * 1e9)
                    self.conn.mav.timesync_send(boot_ns, msg.ts1)

    def close(self):
        self.stop.set()
        self.thread.join(2)
        self.conn.close()


@pytest.fixture
def fake():
    vehicles = []

    def make(**kwargs):
        v = FakeVehicle(**kwargs)
        vehicles.append(v)
        return v

    yield make
    for v in vehicles:
        v.close()


def test_no_heartbeat_names_the_device_and_the_usual_causes():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InputError) as exc:
        Link.open(f"udpin:127.0.0.1:{port}", heartbeat_timeout_s=0.3)
    assert str(exc.value) == (f"--device udpin:127.0.0.1:{port}: no heartbeat from the vehicle "
                              "within 0.3 s: is the vehicle (or SITL, MAVProxy --out, vl sim) "
                              "sending to this port?")
    assert exc.value.exit_code == 2


def test_companion_heartbeat_and_nothing_else_unless_asked(fake):
    vehicle = fake(system=3)
    with Link.open(vehicle.address, heartbeat_timeout_s=2) as link:
        assert (link.target_system, link.target_component) == (3, 1)  # not the ground station
        time.sleep(1.5)
        kinds = {m.get_type() for m in vehicle.received}
        assert kinds == {"HEARTBEAT", "TIMESYNC"}  # never a command of its own
        assert all(m.tc1 == 0 for m in vehicle.received if m.get_type() == "TIMESYNC")
        hb = [m for m in vehicle.received if m.get_srcSystem() == 3 and
              m.get_type() == "HEARTBEAT"][-1]
        assert hb.type == mav.MAV_TYPE_ONBOARD_CONTROLLER
        assert hb.autopilot == mav.MAV_AUTOPILOT_INVALID
        assert hb.get_srcComponent() == mav.MAV_COMP_ID_ONBOARD_COMPUTER
        link.request_streams({"ATTITUDE": 50.0, "DISTANCE_SENSOR": 20.0})
        time.sleep(0.3)
        commands = [m for m in vehicle.received if m.get_type() == "COMMAND_LONG"]
        assert [(c.command, c.param1, c.param2) for c in commands] == [
            (mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 20000.0),
            (mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_DISTANCE_SENSOR, 50000.0)]
        assert all((c.target_system, c.target_component) == (3, 1) for c in commands)


def test_a_slow_pipeline_never_stalls_telemetry(sim):
    server = sim(speedup=1.0)
    with Link.open(server.endpoints[0].address) as link:
        link.request_streams()
        time.sleep(0.2)
        t0 = time.monotonic()
        time.sleep(1.0)  # a slow frame on the pipeline's thread
        t1 = time.monotonic()
        during = [a for a in link.telemetry_store._attitudes if t0 < a.t_s < t1]
        assert len(during) > 35  # about 50 Hz kept arriving meanwhile
        assert link.telemetry().attitude.t_s > t1 - 0.1


def test_link_loss_is_detected(sim):
    server = sim(speedup=2.0)
    with Link.open(server.endpoints[0].address, lost_after_s=0.4) as link:
        assert not link.lost
        server.close()
        t0 = time.monotonic()
        assert link.wait_for(lambda t: link.lost, 2.0)
        assert 0.3 < time.monotonic() - t0 < 1.0
        assert [e.kind for e in link.events] == ["lost"]


def test_flying_through_the_link_api(sim):
    server = sim({"pad.north_m": -1.0, "pad.east_m": 2.0, "vehicle.land_speed_mps": 1.0,
                  "vehicle.ekf_ready_s": 3.0, "rangefinder.enabled": True},
                 speedup=10.0)
    with Link.open(server.endpoints[0].address) as link:
        link.request_streams()
        assert link.arm() == mav.MAV_RESULT_FAILED  # EKF not ready yet
        assert "Arm: Need Position Estimate" in [s.text for s in
                                                   link.telemetry_store.status_texts()]
        assert link.set_mode("GUIDED") == mav.MAV_RESULT_ACCEPTED
        assert link.wait_for(lambda t: t.local_position is not None, 5)
        assert link.arm() == mav.MAV_RESULT_ACCEPTED
        assert link.takeoff(3.0) == mav.MAV_RESULT_ACCEPTED
        assert link.wait_for(lambda t: t.landed_state == "TAKEOFF", 3)
        assert link.wait_for(lambda t: t.local_position.z_m < -2.9, 10)
        time.sleep(0.2)
        t = link.telemetry()
        # the rangefinder sits 0.1 m (gear height) above the ground when landed
        assert t.rangefinder.in_range
        assert t.rangefinder.distance_m == pytest.approx(0.1 - t.local_position.z_m, abs=0.06)
        link.send_position_ned(1.0, 1.0, -3.0)
        assert link.wait_for(lambda t: abs(t.local_position.x_m - 1) < 0.05 and
                             abs(t.local_position.y_m - 1) < 0.05, 10)
        end_s = link.telemetry().vehicle_time_s + 1.5
        while link.telemetry().vehicle_time_s < end_s:  # 1.5 s west, on the vehicle's clock
            link.send_velocity_ned(0.0, -1.0, 0.0)
            time.sleep(0.01)
        assert link.telemetry().local_position.vy_mps == pytest.approx(-1.0, abs=0.15)
        assert link.land() == mav.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 30
        pad = np.array([-1.0, 2.0, 0.1])
        while link.telemetry().armed and time.monotonic() < deadline:
            t = link.telemetry()
            p = np.array([t.local_position.x_m, t.local_position.y_m, t.local_position.z_m])
            a = t.attitude
            R = _rpy(a.roll_rad, a.pitch_rad, a.yaw_rad)
            rel = R.T @ (pad - p)  # what a camera under the vehicle would measure, body FRD
            link.send_landing_target(position_m=tuple(rel), distance_m=float(np.linalg.norm(rel)))
            time.sleep(0.01)
        assert not link.telemetry().armed
    [touchdown] = server.vehicle.body.touchdowns
    assert np.hypot(*(touchdown["p_ned_m"][:2] - pad[:2])) < 0.2


def _rpy(roll, pitch, yaw):
    from vlcli.geometry import matrix_from_rpy

    return matrix_from_rpy(roll, pitch, yaw)


def test_takeoff_and_land_commands_carry_the_arducopter_fields(fake):
    vehicle = fake(system=1)
    with Link.open(vehicle.address) as link:
        assert link.takeoff(7.5, wait_s=0.05) is None  # the fake never acks
        link.land(wait_s=None)
        link.send_velocity_ned(1.0, 2.0, -0.5, yaw_rate_radps=0.1)
        time.sleep(0.3)
    sent = [m for m in vehicle.received if m.get_type() not in ("HEARTBEAT", "TIMESYNC")]
    takeoff, land, velocity = sent
    assert takeoff.command == mav.MAV_CMD_NAV_TAKEOFF and takeoff.param7 == 7.5
    assert math.isnan(takeoff.param4)  # yaw: keep the current heading
    assert land.command == mav.MAV_CMD_NAV_LAND
    assert velocity.type_mask == 0b0000_0101_1100_0111  # velocity and yaw rate, no yaw
    assert (velocity.vx, velocity.vy, velocity.vz, velocity.yaw_rate) == pytest.approx(
        (1.0, 2.0, -0.5, 0.1))


def test_vehicle_clock_from_timesync(fake):
    offset_s = 12.25 - time.monotonic()  # the vehicle booted 12.25 s ago
    vehicle = fake(clock_offset_s=offset_s)
    with Link.open(vehicle.address, heartbeat_timeout_s=2, timesync_period_s=0.2) as link:
        assert link.wait_for(lambda t: link.clock_fit() is not None, 2.0)
        time.sleep(0.5)
        fit = link.clock_fit()
        assert fit.source == "timesync" and fit.samples >= 3 and fit.uncertainty_s < 0.02
        now = time.monotonic()
        assert link.vehicle_time_s(now) == pytest.approx(now + offset_s, abs=fit.uncertainty_s)
        assert link.host_time_s(link.vehicle_time_s(now)) == pytest.approx(now, abs=1e-9)
        # the vehicle asks for our time (PX4 does): the answer is on the vehicle's clock, which
        # is what our messages are stamped with, so the offset the vehicle learns is ~0
        asked_boot_s = time.monotonic() + offset_s
        vehicle.conn.mav.timesync_send(0, 777)
        time.sleep(0.3)
        link.send_landing_target(position_m=(0.1, 0.2, 3.0), distance_m=3.0)
        sent_boot_s = time.monotonic() + offset_s
        time.sleep(0.3)
    answers = [m for m in vehicle.received if m.get_type() == "TIMESYNC" and m.ts1 == 777]
    target = [m for m in vehicle.received if m.get_type() == "LANDING_TARGET"][-1]
    assert target.time_usec * 1e-6 == pytest.approx(sent_boot_s, abs=0.02)  # stamped in its clock
    assert len(answers) == 1
    assert answers[0].tc1 * 1e-9 == pytest.approx(asked_boot_s, abs=0.1)


def test_vehicle_clock_against_vl_sim(sim):
    server = sim(speedup=1.0)
    with Link.open(server.endpoints[0].address, heartbeat_timeout_s=5) as link:
        assert link.wait_for(lambda t: link.clock_fit() is not None, 3.0)
        time.sleep(0.3)
        # the simulator ticks at 100 Hz and may lag its pacing a little under load
        for _ in range(3):
            t_host, t_sim = time.monotonic(), server.t_s
            assert link.vehicle_time_s(t_host) == pytest.approx(t_sim, abs=0.05)
            time.sleep(0.1)
