"""`vl sim` end to end on loopback, driven by pymavlink alone as a ground station would."""

import math
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.frames import Origin, global_to_ned

GUIDED, LOITER, LAND = 4, 5, 9


def armed(hb):
    return bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)


def arm_when_ready(g, timeout_s=10.0):
    """Arm, retrying while the pre-arm checks fail (as a SITL script does)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if g.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED:
            return True
        time.sleep(0.1)
    return False


def fly_takeoff_velocity_land(g, velocity_s):
    """GUIDED, arm, take off to 5 m, fly north at 1 m/s, LAND; what was seen on the way."""
    seen = {}
    g.request_all()
    g.m.mav.set_mode_send(g.m.target_system, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
    ack = g.wait("COMMAND_ACK", lambda a: a.command == mav.MAVLINK_MSG_ID_SET_MODE)
    assert ack is not None and ack.result == mav.MAV_RESULT_ACCEPTED
    assert arm_when_ready(g)
    assert g.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 5.0) == \
        mav.MAV_RESULT_ACCEPTED
    at_5m = g.wait("LOCAL_POSITION_NED", lambda m: m.z < -4.8, timeout_s=60)
    assert at_5m is not None, "never reached 5 m"
    seen["north_before_m"] = at_5m.x
    hud = g.wait("GLOBAL_POSITION_INT")
    seen["relative_alt_m"] = hud.relative_alt / 1000
    start = g.wait("LOCAL_POSITION_NED")
    t_end = start.time_boot_ms / 1000 + velocity_s
    while True:
        g.m.mav.set_position_target_local_ned_send(
            0, g.m.target_system, g.m.target_component, mav.MAV_FRAME_LOCAL_NED, 0b110111000111,
            0, 0, 0, 1.0, 0, 0, 0, 0, 0, 0, 0)
        pos = g.wait("LOCAL_POSITION_NED", timeout_s=5)
        if pos.time_boot_ms / 1000 >= t_end:
            break
    seen["north_after_m"] = pos.x
    seen["vn_mps"] = pos.vx
    assert g.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LAND) == \
        mav.MAV_RESULT_ACCEPTED
    disarmed = g.wait("HEARTBEAT", lambda hb: hb.custom_mode == LAND and not armed(hb),
                      timeout_s=60)
    assert disarmed is not None, "never disarmed after LAND"
    seen["landed_state"] = g.wait("EXTENDED_SYS_STATE").landed_state
    seen["final"] = g.wait("LOCAL_POSITION_NED")
    return seen


def check_flight(seen, server):
    assert 4.7 < seen["relative_alt_m"] < 5.3
    assert seen["north_after_m"] - seen["north_before_m"] > 1.2  # flew north (jerk-limited)
    assert seen["vn_mps"] == pytest.approx(1.0, abs=0.2)
    assert seen["landed_state"] == mav.MAV_LANDED_STATE_ON_GROUND
    assert abs(seen["final"].z) < 0.15
    v = server.vehicle
    assert not v.armed and v.land_complete and v.state.on_ground
    [touchdown] = v.body.touchdowns
    assert touchdown["speed_mps"] < server.scenario.vehicle.land_speed_mps + 0.1  # not a fall
    assert ("Disarming motors (landed)" in [e for _, e in v.events])


def test_flight_in_real_time(start_sim, gcs):
    server = start_sim({"vehicle.land_speed_mps": 1.0}, speedup=1.0)
    g = gcs(server.endpoints[0].address)
    t0 = time.monotonic()
    seen = fly_takeoff_velocity_land(g, velocity_s=2.0)
    wall = time.monotonic() - t0
    check_flight(seen, server)
    assert wall > 0.8 * server.t_s  # never faster than real time
    # paced at 1x, apart from the time a loaded machine could not keep up (and says so)
    assert wall - server.behind_s == pytest.approx(server.t_s, rel=0.3, abs=2.0)


def test_flight_with_speedup(start_sim, gcs):
    server = start_sim(speedup=10.0)
    g = gcs(server.endpoints[0].address)
    t0 = time.monotonic()
    seen = fly_takeoff_velocity_land(g, velocity_s=3.0)
    wall = time.monotonic() - t0
    check_flight(seen, server)
    assert wall - server.behind_s < server.t_s / 4  # well faster than real time, when it can be


def test_arming_refused_until_the_ekf_has_a_position(start_sim, gcs):
    server = start_sim({"vehicle.ekf_ready_s": 3.0}, speedup=2.0)
    g = gcs(server.endpoints[0].address)
    g.request_all()
    g.m.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    first, then = (g.wait(["STATUSTEXT", "COMMAND_ACK"], lambda m: not (
        m.get_type() == "STATUSTEXT" and m.text.startswith(("ArduCopter", "Frame"))),
        timeout_s=2) for _ in range(2))
    assert first.get_type() == "STATUSTEXT"  # the reason, then the refusal, as ArduPilot
    assert first.text == "Arm: Need Position Estimate"  # "PreArm:" is the periodic report
    assert first.severity == mav.MAV_SEVERITY_CRITICAL
    assert then.get_type() == "COMMAND_ACK" and then.result == mav.MAV_RESULT_FAILED
    ekf = g.wait("EKF_STATUS_REPORT")
    assert not ekf.flags & mav.EKF_POS_HORIZ_ABS
    first_position = g.wait("LOCAL_POSITION_NED", timeout_s=5)
    assert first_position.time_boot_ms >= 3000  # no local position before the EKF has one
    ekf = g.wait("EKF_STATUS_REPORT", lambda m: m.flags & mav.EKF_POS_HORIZ_ABS, timeout_s=5)
    assert ekf is not None and server.t_s >= 3.0
    assert g.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED


def test_precision_landing_on_landing_target(start_sim, gcs):
    """In LAND it flies to the LANDING_TARGET, not straight down where it started."""
    pad_ne = np.array([2.0, -1.5])
    server = start_sim({"pad.north_m": pad_ne[0], "pad.east_m": pad_ne[1],
                        "vehicle.land_speed_mps": 1.0}, speedup=10.0)
    g = gcs(server.endpoints[0].address)
    g.request_all()
    g.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
    assert arm_when_ready(g)
    assert g.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5.0) == mav.MAV_RESULT_ACCEPTED
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.z < -4.8, timeout_s=30) is not None
    assert g.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_SIM_STATE, 1e6 / 20) \
        == mav.MAV_RESULT_ACCEPTED
    assert g.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN) == \
        mav.MAV_RESULT_ACCEPTED
    origin = g.wait("GPS_GLOBAL_ORIGIN", timeout_s=10)
    o = Origin(origin.latitude * 1e-7, origin.longitude * 1e-7, origin.altitude * 1e-3)
    assert g.command(mav.MAV_CMD_NAV_LAND) == mav.MAV_RESULT_ACCEPTED
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        truth = g.wait("SIM_STATE", timeout_s=2)
        hb = g.m.messages.get("HEARTBEAT")
        if hb is not None and not armed(hb) and hb.custom_mode == LAND:
            break
        # what a perfect camera would report: the pad in body FRD
        p = global_to_ned(o, truth.lat_int, truth.lon_int, truth.alt)
        R = _R_from_q(truth.q1, truth.q2, truth.q3, truth.q4)
        rel_body = R.T @ (np.array([pad_ne[0], pad_ne[1], 0.1]) - p)
        g.m.mav.landing_target_send(0, 0, mav.MAV_FRAME_BODY_FRD, 0, 0,
                                    float(np.linalg.norm(rel_body)), 0, 0, *rel_body,
                                    [1, 0, 0, 0], 2, 1)
    v = server.vehicle
    assert not v.armed, "did not land"
    [touchdown] = v.body.touchdowns
    assert np.hypot(*(touchdown["p_ned_m"][:2] - pad_ne)) < 0.15
    assert v.landing_targets > 20


def _R_from_q(w, x, y, z):
    from vlcli.frames import R_ned_body_from_quaternion

    return R_ned_body_from_quaternion((w, x, y, z))


def test_streams_follow_set_message_interval_and_request_data_stream(start_sim, gcs):
    server = start_sim(speedup=5.0)
    g = gcs(server.endpoints[0].address)
    assert g.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, 20000) == \
        mav.MAV_RESULT_ACCEPTED
    assert g.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD, -1) == \
        mav.MAV_RESULT_ACCEPTED
    g.m.mav.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_POSITION, 2, 1)
    g.wait("ATTITUDE", timeout_s=2)
    times = {"ATTITUDE": [], "LOCAL_POSITION_NED": [], "VFR_HUD": []}
    first = g.wait("ATTITUDE", lambda m: m.time_boot_ms > 0, 2).time_boot_ms
    while True:
        msg = g.m.recv_match(type=list(times), blocking=True, timeout=1)
        assert msg is not None
        times[msg.get_type()].append(msg.time_boot_ms if hasattr(msg, "time_boot_ms") else 0)
        if msg.get_type() == "ATTITUDE" and msg.time_boot_ms - first >= 2000:
            break
    assert 95 <= len(times["ATTITUDE"]) <= 101  # 50 Hz for 2 s of simulated time
    assert 3 <= len(times["LOCAL_POSITION_NED"]) <= 5  # 2 Hz
    assert times["VFR_HUD"] == []


def test_copter_answers_other_commands_as_a_copter_would(start_sim, gcs):
    server = start_sim(speedup=5.0)
    g = gcs(server.endpoints[0].address)
    g.request_all()
    FAILED = mav.MAV_RESULT_FAILED
    assert g.command(mav.MAV_CMD_DO_SET_MODE, 1, 2) == FAILED  # ALT_HOLD: not simulated
    assert g.command(mav.MAV_CMD_DO_SET_MODE, 1, 8) == FAILED  # Copter has no mode 8
    assert g.m.messages["STATUSTEXT"].text == "No such mode 8"  # sent just before the ack
    assert g.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == FAILED  # disarmed
    assert g.command(mav.MAV_CMD_DO_SET_MODE, 1, LAND) == mav.MAV_RESULT_ACCEPTED
    g.wait("EKF_STATUS_REPORT", lambda m: m.flags & mav.EKF_POS_HORIZ_ABS)
    assert g.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_FAILED  # not armable
    assert g.m.messages["STATUSTEXT"].text == "Arm: LAND mode not armable"
    assert g.command(mav.MAV_CMD_NAV_VTOL_TAKEOFF) == mav.MAV_RESULT_UNSUPPORTED  # a plane's
    assert g.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == \
        mav.MAV_RESULT_ACCEPTED
    assert g.wait("AUTOPILOT_VERSION", timeout_s=2).flight_sw_version >> 24 == 4
    # COMMAND_INT is handled like COMMAND_LONG
    g.m.mav.command_int_send(1, 1, 0, mav.MAV_CMD_DO_SET_MODE, 0, 0, 1, GUIDED, 0, 0, 0, 0, 0)
    ack = g.wait("COMMAND_ACK", lambda a: a.command == mav.MAV_CMD_DO_SET_MODE)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    assert g.wait("HEARTBEAT", lambda hb: hb.custom_mode == GUIDED) is not None
    # a velocity target outside GUIDED, or to another system, is ignored
    g.m.mav.set_position_target_local_ned_send(0, 7, 1, 1, 0b110111000111, 0, 0, 0, 3, 0, 0,
                                               0, 0, 0, 0, 0)
    g.m.mav.param_request_list_send(1, 1)
    params = {}
    while (p := g.wait("PARAM_VALUE", timeout_s=2)) is not None and len(params) < p.param_count:
        params[p.param_id] = p.param_value
    assert params["ARMING_CHECK"] == 1 and params["PLND_EST_TYPE"] == 1  # SITL's defaults
    assert params["RNGFND1_TYPE"] == 0 and params["LAND_SPEED"] == 50
    # PARAM_SET of any type, as ArduPilot converts it, answered with the new value
    g.m.mav.param_set_send(1, 1, b"LAND_SPEED", 30, mav.MAV_PARAM_TYPE_INT16)
    reply = g.wait("PARAM_VALUE", lambda p: p.param_id == "LAND_SPEED", timeout_s=2)
    assert reply.param_value == 30 and server.vehicle.params.land_speed_mps == pytest.approx(0.3)
    assert server.vehicle.guided.kind == "hold"
    # MAVLink FTP (MAVProxy's parameter download): refused at once, so it falls back
    request = bytearray(251)
    request[0:2], request[3] = (7).to_bytes(2, "little"), 4  # seq 7, OpenFileRO
    g.m.mav.file_transfer_protocol_send(0, 1, 1, list(request))
    nak = g.wait("FILE_TRANSFER_PROTOCOL", timeout_s=2)
    assert nak is not None and nak.payload[3] == 129 and nak.payload[5] == 4  # NAK of the open
    assert int.from_bytes(bytes(nak.payload[0:2]), "little") == 8


def test_nothing_but_heartbeat_and_statustext_until_a_client_asks(start_sim, gcs):
    """As ArduPilot SITL: a client that requests nothing gets nothing else."""
    server = start_sim(speedup=5.0)
    g = gcs(server.endpoints[0].address)
    seen = set()
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        msg = g.m.recv_match(blocking=True, timeout=0.1)
        if msg is not None:
            seen.add(msg.get_type())
    assert seen <= {"HEARTBEAT", "STATUSTEXT"} and "HEARTBEAT" in seen
    assert server.t_s > 2.0  # with the EKF ready, still nothing
    g.m.mav.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_POSITION, 5, 1)
    assert g.wait("LOCAL_POSITION_NED", timeout_s=2) is not None
    assert g.wait("ATTITUDE", timeout_s=0.5) is None  # only what was asked for


def test_a_scenario_option_keeps_the_old_default_streams(start_sim, gcs):
    server = start_sim({"telemetry.default_streams": True}, speedup=5.0)
    g = gcs(server.endpoints[0].address)
    for kind in ("ATTITUDE", "LOCAL_POSITION_NED", "SYS_STATUS", "EXTENDED_SYS_STATE"):
        assert g.wait(kind, timeout_s=2) is not None, kind


def test_garbage_sent_to_the_sim_never_stops_it(start_sim, gcs):
    server = start_sim(speedup=5.0)
    address = server.endpoints[0].address
    host, port = address.split(":")[1:]
    rng = np.random.default_rng(3)
    with socket.create_connection((host, int(port))) as sock:
        for _ in range(50):
            sock.sendall(rng.integers(0, 256, 200, dtype=np.uint8).tobytes())
            sock.sendall(b"\xfd\x09\x00\x00\x00\xff\xbe")  # a MAVLink 2 header, then junk
        time.sleep(0.3)
    g = gcs(address)  # the next client is served normally
    assert g.command(mav.MAV_CMD_DO_SET_MODE, 1, GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert server.endpoints[0].bad_data > 0
    assert server._thread.is_alive()


def test_udpin_serves_every_client_that_sends(start_sim, gcs):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = start_sim(speedup=5.0, endpoints=(f"udpin:127.0.0.1:{port}",))
    address = server.endpoints[0].address
    assert address == f"udpout:127.0.0.1:{port}"
    a = gcs(address)
    b = gcs(address)
    assert a.command(mav.MAV_CMD_DO_SET_MODE, 1, LOITER) == mav.MAV_RESULT_ACCEPTED
    assert b.wait("HEARTBEAT", lambda hb: hb.custom_mode == LOITER, timeout_s=3) is not None
