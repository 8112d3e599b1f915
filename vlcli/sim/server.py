"""``vl sim``'s MAVLink edge: the simulated Copter served on one or more connection strings.

The simulation runs on its own clock in fixed steps (200 Hz physics, 100 Hz ticks for the
link); ``speedup`` paces the ticks against the wall clock (2 = twice real time). Each endpoint
(``tcpin:``, ``udpin:``, ``udpout:``, ...) has its own message rates (SET_MESSAGE_INTERVAL,
REQUEST_DATA_STREAM), command acks go back where the command came from, and STATUSTEXTs go
everywhere. ``udpin:`` answers every peer that has sent to it, so a ground station and
``vl land`` can share one; ``tcpin:`` serves one client at a time (pymavlink).
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.frames import Origin
from vlcli.mavlink import signing
from vlcli.mavlink.connection import bound_address, open_connection
from vlcli.mavlink.modes import LAND, PX4_RTL, RTL
from vlcli.sim import flavour as flavour_mod
from vlcli.sim.dynamics import Airframe, Wind
from vlcli.sim.ekf import NavEstimate
from vlcli.sim.faults import LinkFaults
from vlcli.sim.lockstep import Lockstep
from vlcli.sim.precland import PrecLandParams
from vlcli.sim.scenario import Scenario
from vlcli.sim.sensors import STREAMABLE, Sensors
from vlcli.sim.vehicle import ARM_FORCE_MAGIC, Params, Vehicle

SYSTEM_ID, COMPONENT_ID = 1, mav.MAV_COMP_ID_AUTOPILOT1
PHYSICS_HZ = 200
TICK_STEPS = 2  # physics steps per link tick (100 Hz)

# What a client gets unasked: ArduPilot sends HEARTBEAT (and STATUSTEXTs) on every link, the
# rest only once asked (SRn_* are 0 on SITL's TCP ports); PX4 streams more (flavour.PX4).
ALWAYS_HZ = flavour_mod.ARDUPILOT.unasked_hz
# The rates `telemetry.default_streams` starts with (vl sim's defaults before issue 9); also
# what SET_MESSAGE_INTERVAL with interval 0 restores.
DEFAULT_RATES_HZ = {
    "HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "EXTENDED_SYS_STATE": 1.0, "EKF_STATUS_REPORT": 1.0,
    "ATTITUDE": 10.0, "LOCAL_POSITION_NED": 10.0, "GLOBAL_POSITION_INT": 5.0,
    "DISTANCE_SENSOR": 10.0, "VFR_HUD": 4.0, "SYSTEM_TIME": 1.0,
    "HOME_POSITION": 0.2, "GPS_GLOBAL_ORIGIN": 0.2, "SIM_STATE": 0.0,
}
# REQUEST_DATA_STREAM groups, as ArduPilot files these messages.
STREAM_GROUPS = {
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "EXTENDED_SYS_STATE", "GPS_RAW_INT"),
    mav.MAV_DATA_STREAM_POSITION: ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"),
    mav.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE", "SIM_STATE"),
    mav.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    mav.MAV_DATA_STREAM_EXTRA3: ("SYSTEM_TIME", "DISTANCE_SENSOR", "EKF_STATUS_REPORT"),
}
MSG_NAMES = {getattr(mav, f"MAVLINK_MSG_ID_{name}"): name for name in STREAMABLE}
MAX_RATE_HZ = PHYSICS_HZ / TICK_STEPS


def ardupilot_params(scenario: Scenario) -> dict[str, float]:
    return flavour_mod.ardupilot_params(scenario)


@dataclass
class Endpoint:
    spec: str
    conn: object
    faults: LinkFaults
    rates_hz: dict[str, float] = field(default_factory=dict)
    next_due_s: dict[str, float] = field(default_factory=dict)
    received: int = 0
    received_types: Counter = field(default_factory=Counter)  # what clients sent, by type
    bad_data: int = 0
    errors: int = 0
    sent: int = 0
    bytes_written: int = 0  # to the connection, garbage included (lockstep counts them)
    greeted: bool = False  # the boot STATUSTEXTs went to its first client

    @property
    def address(self) -> str | None:
        """What a client connects to, for listening endpoints."""
        return bound_address(self.conn)


def build_vehicle(scenario: Scenario, rng: np.random.Generator) -> Vehicle:
    """The scenario's vehicle, of its flavour's class (ArduPilot's :class:`Vehicle` or
    :class:`vlcli.sim.px4.Px4Vehicle`)."""
    v, w, st = scenario.vehicle, scenario.wind, scenario.start
    flavour = flavour_mod.flavour_for(scenario)
    ready_s = flavour_mod.ekf_ready_s(scenario)
    # PX4 has a position long before its estimator lets it arm
    position_s = min(3.0, ready_s) if flavour.is_px4 else None
    if not math.isnan(v.origin_after_s):  # no origin, no position, no arming before it
        position_s, ready_s = v.origin_after_s, max(ready_s, v.origin_after_s)
    plnd = PrecLandParams(enabled=v.plnd_enabled, est_type=v.plnd_est_type, lag_s=v.plnd_lag_s,
                          xy_dist_max_m=v.plnd_xy_dist_max_m, strict=v.plnd_strict,
                          retry_max=v.plnd_ret_max, timeout_s=v.plnd_timeout_s,
                          alt_min_m=v.plnd_alt_min_m, alt_max_m=v.plnd_alt_max_m,
                          options=v.plnd_options)
    params = Params(ekf_ready_s=ready_s, land_speed_mps=v.land_speed_mps,
                    position_ready_s=position_s,
                    vision_delay_s=flavour_mod.vision_delay_s(scenario),
                    land_speed_high_mps=v.land_speed_high_mps, land_alt_low_m=v.land_alt_low_m,
                    rtl_alt_m=v.rtl_alt_m, disarm_delay_s=v.disarm_delay_s, plnd=plnd)
    wind_rng, nav_rng = rng.spawn(2)
    wind = Wind(w.speed_mps, w.from_deg, w.gust_mps, rng=wind_rng)
    nav = NavEstimate(scenario.noise.position_m, scenario.noise.velocity_mps, rng=nav_rng,
                      gps=v.gps, vision_timeout_s=scenario.vision.timeout_s,
                      vision_default_sigma_m=flavour_mod.vision_sigma_m(scenario))
    airframe = Airframe(mass_kg=v.mass_kg)
    kwargs = dict(params=params, airframe=airframe, wind=wind, nav=nav,
                  start_ned_m=(st.north_m, st.east_m, 0.0),
                  start_yaw_rad=math.radians(st.yaw_deg), dt_s=1.0 / PHYSICS_HZ,
                  ground=pad_ground(scenario))
    if flavour.is_px4:
        from vlcli.sim.px4 import Px4Params, Px4Vehicle

        vehicle = Px4Vehicle(px4=Px4Params(ltest_mode=v.ltest_mode), **kwargs)
        o = scenario.origin
        vehicle.origin = Origin(o.lat_deg, o.lon_deg, o.alt_m)
        return vehicle
    return Vehicle(**kwargs)


def pad_ground(scenario: Scenario):
    """The pad's surface the vehicle comes down on (:class:`vlcli.sim.pad_motion.PadGround`),
    moving as ``pad.motion`` says."""
    from vlcli.pad.resolve import resolve_pad
    from vlcli.sim.pad_motion import PadGround, from_scenario

    pad = resolve_pad(scenario.pad.name)
    return PadGround(from_scenario(scenario, pad), scenario.vehicle.gear_height_m, pad.bounds_m)


class SimServer:
    """The simulated vehicle on its endpoints. ``start()`` runs it in a thread, ``run()`` in
    the caller's; ``stop()``/``close()`` end it. Always close (or use ``with``)."""

    def __init__(self, scenario: Scenario, endpoints: list[str], *, speedup: float = 1.0,
                 signing_key: bytes | None = None, option: str = "--mavlink",
                 lockstep: Lockstep | None = None):
        if not endpoints:
            raise ValueError("at least one endpoint")
        self.scenario = scenario
        self.flavour = flavour_mod.flavour_for(scenario)
        self.speedup = float(speedup)
        seeds = np.random.SeedSequence(scenario.seed).spawn(2 + len(endpoints))
        self.vehicle = build_vehicle(scenario, np.random.default_rng(seeds[0]))
        self.sensors = Sensors(self.vehicle, scenario, np.random.default_rng(seeds[1]),
                               self.flavour)
        self.params = self.flavour.params(scenario)
        self.endpoints: list[Endpoint] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._mode_change_done = False
        self.behind_s = 0.0  # how far the wall clock got ahead of the paced simulation
        # With a lockstep, the first endpoint's client decides how far time may run.
        self.lockstep = lockstep
        self._lockstep_greeted = False
        try:
            for spec, seed in zip(endpoints, seeds[2:]):
                conn = open_connection(spec, source_system=SYSTEM_ID,
                                       source_component=COMPONENT_ID, option=option)
                if signing_key is not None:
                    signing.setup_signing(conn, signing_key)
                ep = Endpoint(spec, conn, LinkFaults(scenario.faults,
                                                     np.random.default_rng(seed)),
                              rates_hz=dict(self.flavour.unasked_hz))
                if scenario.telemetry.default_streams:
                    ep.rates_hz.update(DEFAULT_RATES_HZ)
                self.endpoints.append(ep)
        except BaseException:
            self.close()
            raise

    # --- running ---

    @property
    def t_s(self) -> float:
        return self.vehicle.t_s

    def start(self, duration_s: float | None = None) -> "SimServer":
        self._thread = threading.Thread(target=self.run, args=(duration_s,), name="vl-sim",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)

    def close(self) -> None:
        self.stop()
        for ep in self.endpoints:
            try:
                ep.conn.close()
            except Exception:
                pass

    def __enter__(self) -> "SimServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def run(self, duration_s: float | None = None) -> None:
        """Tick until ``stop()`` or ``duration_s`` of simulated time, paced by ``speedup``."""
        wall0, sim0 = time.monotonic(), self.t_s
        while not self._stop.is_set():
            if duration_s is not None and self.t_s >= duration_s:
                break
            if self.lockstep is not None:
                self._lockstep_wait()
                if self._stop.is_set():
                    break
            self.tick()
            if self.lockstep is not None:
                self.lockstep.stepped(self.t_s)
            if math.isinf(self.speedup):
                continue
            ahead = wall0 + (self.t_s - sim0) / self.speedup - time.monotonic()
            if ahead > 0:
                self._stop.wait(ahead)
            elif ahead < -0.25:  # too slow for this speedup: slip rather than burst
                self.behind_s += -ahead
                wall0 += -ahead

    def _lockstep_wait(self) -> None:
        """Paused until the lockstep allows the next tick; meanwhile the client's messages are
        read and handled at the current time and the replies go out (vlcli.sim.lockstep)."""
        ls, ep = self.lockstep, self.endpoints[0]
        t_next = self.t_s + TICK_STEPS / PHYSICS_HZ
        while not self._stop.is_set():
            if ls.may_step(t_next, _rx_bytes(ep)):
                return
            for e in self.endpoints:
                self._read(e)
            if not self._lockstep_greeted and ep.received:
                # a paused vehicle still greets its client, so that it can connect at all
                self._lockstep_greeted = True
                m = ep.conn.mav
                buf = bytes(STREAMABLE["HEARTBEAT"](self.sensors).pack(m))
                m.seq = (m.seq + 1) % 256
                ep.conn.write(buf)  # past the link faults: time stands still until it arrives
                ep.bytes_written += len(buf)
            self._send_statustexts()
            for e in self.endpoints:
                self._flush(e, garbage=False)  # garbage comes with ticks, not with pauses
            ls.pause(self.t_s, ep.bytes_written, 0.0005)

    def tick(self) -> None:
        """One link tick: read and handle messages, step the physics, send what is due."""
        v = self.vehicle
        for ep in self.endpoints:
            self._read(ep)
        self._pilot_fault()
        for _ in range(TICK_STEPS):
            v.rangefinder_m = self.sensors.rangefinder_height_m()
            v.step()
        self._send_statustexts()
        for ep in self.endpoints:
            self._stream(ep)
            self._flush(ep)

    def _pilot_fault(self) -> None:
        f = self.scenario.faults
        if not self._mode_change_done and not math.isnan(f.mode_change_at_s) and \
                self.t_s >= f.mode_change_at_s:
            self._mode_change_done = True
            self.vehicle.set_mode(self.flavour.mode_number(f.mode_change_to), reason="pilot")

    # --- receiving ---

    def _read(self, ep: Endpoint) -> None:
        for _ in range(500):
            try:
                msg = ep.conn.recv_msg()
            except Exception:
                ep.errors += 1
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                ep.bad_data += 1
                continue
            ep.received += 1
            ep.received_types[msg.get_type()] += 1
            if not ep.greeted:  # as SITL's boot messages reach the client that woke it
                ep.greeted = True
                for text in self.flavour.boot_texts:
                    self._send(ep, mav.MAVLink_statustext_message(
                        mav.MAV_SEVERITY_INFO, text.encode()[:50], 0, 0))
            ep.faults.receive(msg, self.t_s)
        for msg in ep.faults.due_in(self.t_s):
            try:
                self._handle(ep, msg)
            except Exception:  # a malformed but parseable message never stops the sim
                ep.errors += 1

    def _for_us(self, msg) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, SYSTEM_ID)

    def _handle(self, ep: Endpoint, msg) -> None:
        kind = msg.get_type()
        if not self._for_us(msg):
            return
        v = self.vehicle
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            params = [msg.param1, msg.param2, msg.param3, msg.param4]
            if kind == "COMMAND_LONG":
                params += [msg.param5, msg.param6, msg.param7]
            else:  # x, y: latitude/longitude in 1e-7 degrees, as PX4's receiver reads them
                params += [math.nan if c == 0x7FFFFFFF else c * 1e-7 for c in (msg.x, msg.y)]
                params.append(msg.z)
            replies: list = []
            try:
                result = self._command(ep, msg.command, params, replies)
            except Exception:  # a command is always answered, as both autopilots do
                ep.errors += 1
                result, replies = mav.MAV_RESULT_FAILED, []
            self._send_statustexts()  # a refusal's reason comes before its ack, as in ArduPilot
            self._send(ep, mav.MAVLink_command_ack_message(msg.command, result, 0, 0,
                                                           msg.get_srcSystem(),
                                                           msg.get_srcComponent()))
            for reply in replies:  # requested messages follow the ack, as in ArduPilot
                self._send(ep, reply)
        elif kind == "SET_MODE":
            ok = msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            result = v.set_mode(msg.custom_mode) if ok else mav.MAV_RESULT_FAILED
            self._send_statustexts()
            self._send(ep, mav.MAVLink_command_ack_message(mav.MAVLINK_MSG_ID_SET_MODE, result,
                                                           0, 0, msg.get_srcSystem(),
                                                           msg.get_srcComponent()))
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            v.position_target(msg.coordinate_frame, msg.type_mask, (msg.x, msg.y, msg.z),
                              (msg.vx, msg.vy, msg.vz), msg.yaw, msg.yaw_rate)
        elif kind == "LANDING_TARGET":
            v.landing_target(msg.frame, bool(msg.position_valid), msg.x, msg.y, msg.z,
                             msg.angle_x, msg.angle_y, msg.distance, time_usec=msg.time_usec)
        elif kind == "VISION_POSITION_ESTIMATE":
            cov = list(msg.covariance)
            v.vision_position(msg.usec, (msg.x, msg.y, msg.z), (cov[0], cov[6], cov[11]))
        elif kind == "ODOMETRY":
            # the pose in a local frame (taken as NED-aligned: docs/sim.md)
            if msg.frame_id in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_FRD):
                cov = list(msg.pose_covariance)
                v.vision_position(msg.time_usec, (msg.x, msg.y, msg.z),
                                  (cov[0], cov[6], cov[11]))
        elif kind == "REQUEST_DATA_STREAM":
            self._request_data_stream(ep, msg.req_stream_id, msg.req_message_rate,
                                      msg.start_stop)
        elif kind == "PARAM_REQUEST_LIST":
            for name in self.params:
                self._send(ep, self._param_value(name))
        elif kind == "PARAM_REQUEST_READ":
            names = list(self.params)
            name = msg.param_id if msg.param_index < 0 else (
                names[msg.param_index] if msg.param_index < len(names) else None)
            if name in self.params:
                self._send(ep, self._param_value(name))
        elif kind == "PARAM_SET":
            if self._param_set(msg.param_id, msg.param_value, msg.param_type):
                self._send(ep, self._param_value(msg.param_id))
        elif kind == "PING" and msg.target_system == 0:  # a ping request: answered to its sender
            self._send(ep, mav.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                                    msg.get_srcComponent()))
        elif kind == "MISSION_REQUEST_LIST":
            self._send(ep, mav.MAVLink_mission_count_message(msg.get_srcSystem(),
                                                             msg.get_srcComponent(), 0,
                                                             msg.mission_type))
        elif kind == "FILE_TRANSFER_PROTOCOL":
            self._send(ep, ftp_nak(msg))
        elif kind == "TIMESYNC" and msg.tc1 == 0:
            self._send(ep, mav.MAVLink_timesync_message(int(self.t_s * 1e9), msg.ts1))

    def _param_value(self, name: str):
        value, kind = float(self.params[name]), mav.MAV_PARAM_TYPE_REAL32
        if name in self.flavour.int_params:  # PX4: integers bytewise in the float field
            value = struct.unpack("<f", struct.pack("<i", int(value)))[0]
            kind = mav.MAV_PARAM_TYPE_INT32
        return mav.MAVLink_param_value_message(name.encode(), value, kind, len(self.params),
                                               list(self.params).index(name))

    def _param_set(self, name: str, value: float, param_type: int) -> bool:
        """PARAM_SET of a parameter in the table: stored and handed to the vehicle (which
        applies the ones it models), True to answer with PARAM_VALUE. PX4 refuses a type other
        than the parameter's own and takes integers bytewise; ArduPilot converts any type."""
        if name not in self.params:
            return False  # both ignore an unknown name (PX4 logs it on its console)
        if self.flavour.is_px4:
            is_int = name in self.flavour.int_params
            if param_type != (mav.MAV_PARAM_TYPE_INT32 if is_int else mav.MAV_PARAM_TYPE_REAL32):
                return False
            if is_int:
                value = struct.unpack("<i", struct.pack("<f", value))[0]
        if not math.isfinite(value):
            return False
        self.params[name] = float(value)
        self.vehicle.param_set(name, float(value))
        return True

    def _command(self, ep: Endpoint, command: int, p: list[float], replies: list) -> int:
        v = self.vehicle
        if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            # PX4's clients (MAVSDK) send NaN for the parameters they do not use
            force = _whole(p[1]) == ARM_FORCE_MAGIC
            return v.arm(force) if p[0] >= 0.5 else v.disarm(force)
        if command == mav.MAV_CMD_DO_SET_MODE:
            custom = self.flavour.do_set_mode(*(0.0 if math.isnan(x) else x for x in p[:3]))
            return mav.MAV_RESULT_FAILED if custom is None else v.set_mode(custom)
        if command == mav.MAV_CMD_NAV_TAKEOFF:
            if self.flavour.is_px4:  # yaw, latitude, longitude, AMSL altitude
                return v.takeoff(p[6], yaw_deg=p[3], lat_deg=p[4], lon_deg=p[5])
            return v.takeoff(p[6])
        if command == mav.MAV_CMD_NAV_LAND:
            return v.command_land(_whole(p[1])) if self.flavour.is_px4 else v.set_mode(LAND)
        if command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return v.set_mode(PX4_RTL if self.flavour.is_px4 else RTL)
        if command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = MSG_NAMES.get(int(p[0]))
            if name is None:
                return mav.MAV_RESULT_FAILED
            interval_us = p[1]
            if interval_us < 0:
                rate = 0.0
            elif interval_us == 0:  # the default: what the flavour streams unasked, if it does
                rate = self.flavour.unasked_hz.get(name, 0.0) if self.flavour.is_px4 else \
                    DEFAULT_RATES_HZ.get(name, 0.0)
            else:
                rate = min(MAX_RATE_HZ, 1e6 / interval_us)
            self._set_rate(ep, name, rate)
            return mav.MAV_RESULT_ACCEPTED
        if command == mav.MAV_CMD_REQUEST_MESSAGE:
            name = MSG_NAMES.get(int(p[0]))
            msg = STREAMABLE[name](self.sensors) if name else None
            if msg is None:
                return mav.MAV_RESULT_FAILED
            replies.append(msg)
            return mav.MAV_RESULT_ACCEPTED
        if command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            replies.append(self.sensors.autopilot_version())
            return mav.MAV_RESULT_ACCEPTED
        if command == mav.MAV_CMD_GET_HOME_POSITION:
            msg = self.sensors.home_position()
            if msg is None:
                return mav.MAV_RESULT_FAILED
            replies.append(msg)
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_UNSUPPORTED

    def _set_rate(self, ep: Endpoint, name: str, rate_hz: float) -> None:
        ep.rates_hz[name] = rate_hz
        ep.next_due_s.pop(name, None)

    def _request_data_stream(self, ep: Endpoint, stream_id: int, rate_hz: int, start: int):
        groups = STREAM_GROUPS if stream_id == mav.MAV_DATA_STREAM_ALL else {
            stream_id: STREAM_GROUPS.get(stream_id, ())}
        for names in groups.values():
            for name in names:
                self._set_rate(ep, name, min(MAX_RATE_HZ, float(rate_hz)) if start else 0.0)

    # --- sending ---

    def _send(self, ep: Endpoint, msg) -> None:
        m = ep.conn.mav
        buf = msg.pack(m)
        m.seq = (m.seq + 1) % 256
        ep.faults.send(bytes(buf), self.t_s)

    def _send_statustexts(self) -> None:
        while self.vehicle.statustexts:
            severity, text = self.vehicle.statustexts.popleft()
            for msg in statustext_chunks(severity, text, self._next_text_id()):
                for ep in self.endpoints:
                    self._send(ep, msg)

    def _next_text_id(self) -> int:
        self._text_id = getattr(self, "_text_id", 0) % 65535 + 1
        return self._text_id

    def _stream(self, ep: Endpoint) -> None:
        t = self.t_s
        for name, rate in ep.rates_hz.items():
            if rate <= 0:
                continue
            due = ep.next_due_s.get(name)
            if due is None:  # newly (re)started: from the next point of its grid
                due = ep.next_due_s[name] = math.ceil(t * rate - 1e-6) / rate
            if t + 1e-9 < due:
                continue
            # The next multiple of the period on the simulated clock: streams of one rate go
            # out in the same tick whenever they were requested, so a SIM_STATE is always
            # dated by the ATTITUDE sent just before it (the camera source relies on that).
            ep.next_due_s[name] = (math.floor(t * rate + 1e-6) + 1) / rate
            msg = STREAMABLE[name](self.sensors)
            if msg is not None:
                self._send(ep, msg)

    def _flush(self, ep: Endpoint, garbage: bool = True) -> None:
        t = self.t_s
        noise = ep.faults.garbage(t, TICK_STEPS / PHYSICS_HZ) if garbage else []
        for buf in noise + ep.faults.due_out(t):
            try:
                ep.conn.write(buf)
                ep.sent += 1
                ep.bytes_written += len(buf)
            except Exception:
                ep.errors += 1

    # --- reporting ---

    def summary(self) -> dict:
        v = self.vehicle
        s = v.state
        ground = v.body.ground
        if ground is not None:  # where the pad is now: it may move
            pad_now = ground.motion.at(v.t_s, velocity=False).origin_ned_m[:2]
        else:
            pad_now = np.array([self.scenario.pad.north_m, self.scenario.pad.east_m])
        off = s.p_ned_m[:2] - pad_now
        return {
            "t_s": round(v.t_s, 3),
            "autopilot": self.flavour.name,
            "mode": self.flavour.mode_name(v.custom_mode),
            "armed": v.armed,
            "landed": v.land_complete,
            "position_ned_m": [round(float(x), 4) for x in s.p_ned_m],
            "distance_from_pad_m": round(float(np.hypot(*off)), 4),
            "pad_ned_m": [round(float(x), 4) for x in pad_now],
            "touchdowns": [touchdown_summary(t) for t in v.body.touchdowns],
            "landing_targets": v.landing_targets,
            "landing_targets_rejected": v.landing_targets_rejected,
            "vision_estimates": v.vision_estimates,
            "vision_fused": v.nav_estimate.vision_fixes,
            "events": [{"t_s": round(t, 3), "event": e} for t, e in v.events],
            "endpoints": [{"spec": ep.spec, "received": ep.received, "bad_data": ep.bad_data,
                           "sent": ep.sent, "dropped_out": ep.faults.dropped_out,
                           "dropped_in": ep.faults.dropped_in,
                           "garbage_bytes": ep.faults.garbage_bytes, "errors": ep.errors}
                          for ep in self.endpoints],
            "behind_s": round(self.behind_s, 3),
        }


def touchdown_summary(t: dict) -> dict:
    """A first contact (:attr:`vlcli.sim.dynamics.RigidBody.touchdowns`) for the summary: where,
    how fast, and against the pad (where it was then, error from its centre, on it or not, the
    vertical speed relative to its surface)."""
    out = {"position_ned_m": [round(float(x), 4) for x in t["p_ned_m"]],
           "speed_mps": round(t["speed_mps"], 3)}
    if "pad_ned_m" in t:
        out.update({"t_s": round(t["t_s"], 3),
                    "pad_ned_m": [round(float(x), 4) for x in t["pad_ned_m"]],
                    "offset_ne_m": [round(float(x), 4) for x in t["offset_ne_m"]],
                    "error_m": round(t["error_m"], 4), "on_pad": t["on_pad"],
                    "contact_speed_mps": round(t["contact_speed_mps"], 3)})
    return out


def _whole(x: float) -> int | None:
    """An integer command parameter (``None`` for NaN: not given)."""
    return int(round(x)) if math.isfinite(x) else None


def _rx_bytes(ep: Endpoint) -> int:
    """Bytes of the endpoint's input the parser has finished with."""
    m = ep.conn.mav
    return m.total_bytes_received - m.buf_len()


def statustext_chunks(severity: int, text: str, text_id: int) -> list:
    """STATUSTEXT as MAVLink 2 sends a long text: 50-byte chunks sharing a nonzero ``id``,
    numbered by ``chunk_seq`` (a short text goes whole, id 0)."""
    data = text.encode()
    if len(data) <= 50:
        return [mav.MAVLink_statustext_message(severity, data, 0, 0)]
    return [mav.MAVLink_statustext_message(severity, data[i:i + 50], text_id, n)
            for n, i in enumerate(range(0, len(data), 50))]


FTP_NAK, FTP_ERR_FAIL = 129, 1  # MAVLink FTP: kRspNak, kErrFail


def ftp_nak(msg):
    """Every MAVLink FTP request is refused at once (no files here), so a ground station's
    parameter download over FTP falls back to PARAM_REQUEST_LIST without a time-out."""
    payload = bytes(msg.payload)
    seq = int.from_bytes(payload[0:2], "little")
    reply = bytearray(251)
    reply[0:2] = ((seq + 1) % 65536).to_bytes(2, "little")
    reply[2] = payload[2]  # session
    reply[3] = FTP_NAK
    reply[4] = 1  # size of the data: the error code
    reply[5] = payload[3]  # the request's opcode
    reply[12] = FTP_ERR_FAIL
    return mav.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(),
                                                      msg.get_srcComponent(), list(reply))


def serve(scenario: Scenario, endpoints: list[str], *, speedup: float = 1.0,
          duration_s: float | None = None, signing_key: bytes | None = None,
          on_ready=None) -> dict:
    """Run the simulator in this thread until ``duration_s`` (simulated) or ``stop()``;
    ``on_ready(server)`` is called once every endpoint is open. Returns :meth:`summary`."""
    if not speedup > 0 or speedup > 1000:
        from vlcli.errors import InputError

        raise InputError(f"{speedup!r} is not in (0, 1000]", field="--speedup")
    with SimServer(scenario, endpoints, speedup=speedup, signing_key=signing_key) as server:
        if on_ready is not None:
            on_ready(server)
        try:
            server.run(duration_s)
        except KeyboardInterrupt:
            pass
        return server.summary()
