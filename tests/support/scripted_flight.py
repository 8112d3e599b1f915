"""Issue 9's scripted flight against `vl sim`, as it was flown against ArduCopter SITL: take off
to 8 m, hold 1.5 m from the target, stream LANDING_TARGET computed from the true state
(SIM_STATE) at 30 Hz in MAV_FRAME_BODY_FRD with position_valid, switch to LAND, record until
disarm.

The simulator is driven in this thread (``SimServer.tick``, as fast as it goes) and the client is
pymavlink alone on a loopback TCP socket, reading after every tick, so the flight is the same
for a seed and no faster or slower than the machine allows. Everything measured is what the
client received (SIM_STATE, HEARTBEAT, STATUSTEXT) except the touchdown point, which is the
simulator's own record of the first contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.frames import Origin, R_ned_body_from_quaternion, global_to_ned
from vlcli.mavlink.dialect import mavutil
from vlcli.sim.scenario import load_scenario
from vlcli.sim.server import PHYSICS_HZ, TICK_STEPS, SimServer

TICK_S = TICK_STEPS / PHYSICS_HZ
GUIDED, LAND = 4, 9
HOLD_OFFSET_M = 1.5
TAKEOFF_M = 8.0
HOLD_S = 8.0


@dataclass
class Flight:
    unasked: set = field(default_factory=set)  # message types before any request
    takeoff_95_s: float = math.nan  # takeoff command to 95 % of 8 m
    hover_lean_deg: float = math.nan  # mean tilt in the last 2 s of the hold
    land_to_touchdown_s: float = math.nan
    touchdown_error_m: float = math.nan
    descent_1_2_mps: float = math.nan  # mean descent rate from 2 m to 1 m above the pad
    descent_035_2_mps: float = math.nan  # from 2 m to 0.35 m (the table's row)
    approach_tilt_deg: float = math.nan  # max tilt in the first 6 s of LAND
    within_20cm_s: float = math.nan  # LAND to within 0.2 m of the target, horizontally
    motion_starts_s: float = math.nan  # LAND to 5 cm of horizontal motion
    touchdown_to_disarm_s: float = math.nan
    statustexts: list = field(default_factory=list)


class Client:
    def __init__(self, server: SimServer):
        self.server = server
        self.m = mavutil().mavlink_connection(server.endpoints[0].address, source_system=255,
                                              source_component=190)
        self.truth: list = []  # (vehicle time s, SIM_STATE) at the requested rate
        self.acks: dict[int, int] = {}
        self.armed = False
        self.seen: set = set()
        self.texts: list = []
        self.origin: Origin | None = None
        self.last_attitude_s = 0.0

    def send_heartbeat(self) -> None:
        self.m.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def pump(self, ticks: int = 1, each=None) -> None:
        for _ in range(ticks):
            self.server.tick()
            while (msg := self.m.recv_msg()) is not None:
                self._take(msg)
            if each is not None:
                each()

    def _take(self, msg) -> None:
        kind = msg.get_type()
        self.seen.add(kind)
        if kind == "ATTITUDE":
            self.last_attitude_s = msg.time_boot_ms / 1000
        elif kind == "SIM_STATE":  # sent with the ATTITUDE of the same instant, after it
            self.truth.append((self.last_attitude_s, msg))
        elif kind == "COMMAND_ACK":
            self.acks[msg.command] = msg.result
        elif kind == "HEARTBEAT":
            self.armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "STATUSTEXT":
            self.texts.append(msg.text)
        elif kind == "GPS_GLOBAL_ORIGIN":
            self.origin = Origin(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)

    def command(self, command: int, *params: float, timeout_s: float = 2.0) -> int | None:
        p = list(params) + [0.0] * (7 - len(params))
        self.acks.pop(command, None)
        self.m.mav.command_long_send(1, 1, command, 0, *p)
        for _ in range(int(timeout_s / TICK_S)):
            self.pump()
            if command in self.acks:
                return self.acks[command]
        return None

    def true_position(self, msg) -> np.ndarray:
        return global_to_ned(self.origin, msg.lat_int, msg.lon_int, msg.alt)


def _tilt_deg(msg) -> float:
    R = R_ned_body_from_quaternion((msg.q1, msg.q2, msg.q3, msg.q4))
    return math.degrees(math.acos(min(1.0, R[2, 2])))


def fly(seed: int = 1, wind_mps: float = 0.0, gust_mps: float = 0.0, *,
        est_type: int = 1, check_unasked_s: float = 0.0) -> Flight:
    scenario = load_scenario(overrides={"seed": seed, "vehicle.ekf_ready_s": 1.0,
                                        "wind.speed_mps": wind_mps, "wind.gust_mps": gust_mps,
                                        "wind.from_deg": 270.0,
                                        "vehicle.plnd_est_type": est_type})
    gear = scenario.vehicle.gear_height_m
    pad = np.array([scenario.pad.north_m, scenario.pad.east_m, gear])
    out = Flight()
    with SimServer(scenario, ["tcpin:127.0.0.1:0"]) as server:
        c = Client(server)
        c.send_heartbeat()
        c.pump(int(max(check_unasked_s, 1.0) / TICK_S))
        out.unasked = set(c.seen)
        # what the script asks for: the truth at 30 Hz (dated by ATTITUDE), the EKF origin
        for name in ("ATTITUDE", "SIM_STATE"):
            msg_id = getattr(mav, f"MAVLINK_MSG_ID_{name}")
            assert c.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / 30) == 0
        c.m.mav.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_EXTENDED_STATUS, 2, 1)
        while c.origin is None:
            c.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN)
            c.pump(10)
        assert c.command(mav.MAV_CMD_DO_SET_MODE, 1, GUIDED) == 0
        while c.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) != 0:
            c.pump(10)

        # take off to 8 m
        t0 = server.t_s
        assert c.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, TAKEOFF_M) == 0
        while -c.true_position(c.truth[-1][1])[2] < 0.95 * TAKEOFF_M:
            c.pump()
            assert server.t_s - t0 < 30, "never reached 95 % of 8 m"
        out.takeoff_95_s = server.t_s - t0

        # hold 1.5 m north of the target; stream LANDING_TARGET for the last 3 s of it
        hold = (pad[0] + HOLD_OFFSET_M, pad[1], -TAKEOFF_M)
        c.m.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED,
                                                   0b110111111000, *hold, 0, 0, 0, 0, 0, 0, 0, 0)
        c.pump(int(HOLD_S / TICK_S))  # settled there
        sent = [len(c.truth)]

        def stream_landing_target():
            for _, msg in c.truth[sent[0]:]:
                R = R_ned_body_from_quaternion((msg.q1, msg.q2, msg.q3, msg.q4))
                rel = R.T @ (pad - c.true_position(msg))  # the pad in body FRD, from the truth
                c.m.mav.landing_target_send(0, 0, mav.MAV_FRAME_BODY_FRD, 0, 0,
                                            float(np.linalg.norm(rel)), 0, 0, *rel,
                                            [1, 0, 0, 0], mav.LANDING_TARGET_TYPE_VISION_FIDUCIAL,
                                            1)
            sent[0] = len(c.truth)
        leans = []
        c.pump(int(3.0 / TICK_S), lambda: (stream_landing_target(),
                                           leans.append(_tilt_deg(c.truth[-1][1]))))
        out.hover_lean_deg = float(np.mean(leans[-int(2.0 / TICK_S):]))

        # LAND, record until disarm
        first = len(c.truth)
        t_land = server.t_s
        assert c.command(mav.MAV_CMD_DO_SET_MODE, 1, LAND) == 0
        texts = len(c.texts)
        while "Disarming motors" not in c.texts[texts:]:  # sent the moment it disarms
            c.pump(1, stream_landing_target)
            assert server.t_s - t_land < 60, "never disarmed after LAND"
        t_disarm = server.t_s
        record = [(t - t_land, c.true_position(m), _tilt_deg(m)) for t, m in c.truth[first:]]
        out.statustexts = list(c.texts)
    t = np.array([r[0] for r in record])
    p = np.array([r[1] for r in record])
    tilt = np.array([r[2] for r in record])
    height = -p[:, 2]
    off = np.hypot(p[:, 0] - pad[0], p[:, 1] - pad[1])
    down = np.flatnonzero(height < 0.005)
    out.land_to_touchdown_s = float(t[down[0]])
    [touchdown, *_] = server.vehicle.body.touchdowns
    out.touchdown_error_m = float(np.hypot(*(touchdown["p_ned_m"][:2] - pad[:2])))
    out.touchdown_to_disarm_s = (t_disarm - t_land) - out.land_to_touchdown_s

    def crossing(h: float) -> float:
        return float(t[np.flatnonzero(height + gear <= h)[0]])  # above the pad's surface
    out.descent_1_2_mps = 1.0 / (crossing(1.0) - crossing(2.0))
    out.descent_035_2_mps = 1.65 / (crossing(0.35) - crossing(2.0))
    out.approach_tilt_deg = float(tilt[t < 6.0].max())
    out.within_20cm_s = float(t[np.flatnonzero(off < 0.2)[0]])
    moved = np.hypot(p[:, 0] - p[0, 0], p[:, 1] - p[0, 1])
    out.motion_starts_s = float(t[np.flatnonzero(moved > 0.05)[0]])
    return out
