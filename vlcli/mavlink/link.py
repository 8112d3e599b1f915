"""The companion computer's MAVLink link to the autopilot (real, ArduPilot SITL or ``vl sim``).

``Link.open(spec)`` opens the connection, sends the companion heartbeat
(MAV_TYPE_ONBOARD_CONTROLLER, component MAV_COMP_ID_ONBOARD_COMPUTER, the vehicle's system id
once known), waits for the vehicle's heartbeat and starts a reader thread that keeps
time-stamped telemetry (:mod:`vlcli.mavlink.telemetry`), command acks and subscriptions, so a
slow frame in the pipeline never stalls telemetry. A third thread sends TIMESYNC requests so
that :meth:`Link.vehicle_time_s` maps this computer's ``time.monotonic()`` onto the vehicle's
boot clock (:mod:`vlcli.mavlink.timesync`; SYSTEM_TIME when TIMESYNC goes unanswered).

Safety: the link never commands the vehicle on its own. It only requests streams and the
vehicle's time (TIMESYNC, which it also answers); arming,
modes, takeoff and setpoints are methods that send when, and only when, they are called.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Iterable

from vlcli.errors import InputError
from vlcli.mavlink import signing
from vlcli.mavlink.connection import open_connection, parse_spec
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.modes import set_mode_params
from vlcli.mavlink.telemetry import Telemetry, TelemetryStore
from vlcli.mavlink.timesync import ClockFit, ClockSync

mav = mavlink()

MAV_COMP_ID_ONBOARD_COMPUTER = mav.MAV_COMP_ID_ONBOARD_COMPUTER  # 191
ARM_FORCE_MAGIC = 21196  # param2 of COMPONENT_ARM_DISARM that skips the pre-arm checks

# What `vl land` needs, in Hz (MAV_CMD_SET_MESSAGE_INTERVAL).
DEFAULT_STREAMS_HZ = {
    "ATTITUDE": 50.0,
    "LOCAL_POSITION_NED": 20.0,
    "DISTANCE_SENSOR": 20.0,
    "EXTENDED_SYS_STATE": 2.0,
    "SYS_STATUS": 1.0,
    "GLOBAL_POSITION_INT": 5.0,
    "SYSTEM_TIME": 1.0,  # the clock's fallback when TIMESYNC goes unanswered
}

# Vehicle heartbeats come from these; ground stations, companions and gimbals do not count.
_NOT_VEHICLES = {mav.MAV_TYPE_GCS, mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_TYPE_GIMBAL,
                 mav.MAV_TYPE_ADSB, mav.MAV_TYPE_CAMERA}

# POSITION_TARGET_TYPEMASK bits: what a SET_POSITION_TARGET_LOCAL_NED says to ignore.
IGNORE_POSITION = 0b111
IGNORE_VELOCITY = 0b111 << 3
IGNORE_ACCELERATION = 0b111 << 6
IGNORE_YAW = 1 << 10
IGNORE_YAW_RATE = 1 << 11


@dataclass(frozen=True)
class Received:
    """A message as it arrived: host receive time and the newest vehicle clock at that moment."""

    msg: object
    t_s: float
    vehicle_time_s: float | None


@dataclass(frozen=True)
class LinkEvent:
    t_s: float
    kind: str  # "lost" | "regained"


class Subscription:
    """Messages of some types from the vehicle, queued by the reader thread."""

    def __init__(self, types: Iterable[str], maxlen: int):
        self.types = frozenset(types)
        self._items: deque[Received] = deque(maxlen=maxlen)
        self._cv = threading.Condition()
        self.closed = False

    def put(self, item: Received) -> None:
        with self._cv:
            self._items.append(item)
            self._cv.notify_all()

    def get(self, timeout_s: float | None = None) -> Received | None:
        """The oldest queued message, waiting up to ``timeout_s``; ``None`` on timeout/close."""
        with self._cv:
            if not self._cv.wait_for(lambda: self._items or self.closed, timeout_s):
                return None
            return self._items.popleft() if self._items else None

    def drain(self) -> list[Received]:
        with self._cv:
            items = list(self._items)
            self._items.clear()
            return items

    def close(self) -> None:
        with self._cv:
            self.closed = True
            self._cv.notify_all()


def no_heartbeat_hint(spec: str, baud: int) -> str:
    """The usual causes of silence on ``spec``, for the error line."""
    scheme, _ = parse_spec(spec)
    if scheme == "serial":
        return (f"is the autopilot powered and the cable in, the baud rate right (--baud, now "
                f"{baud}), the port not held by MAVProxy or a ground station, and the "
                "telemetry port set to MAVLink (SERIALn_PROTOCOL 2)?")
    if scheme in ("udpin", "udp"):
        return "is the vehicle (or SITL, MAVProxy --out, vl sim) sending to this port?"
    if scheme in ("udpout", "udpbcast"):
        return "is the vehicle (or vl sim --mavlink udpin:...) listening on that port?"
    return "is the vehicle (ArduPilot SITL, vl sim) serving on that address, with no other client?"


class Link:
    """A running link to one vehicle. Use :meth:`open`; always :meth:`close` (or ``with``)."""

    def __init__(self, conn, *, spec: str, baud: int = 115200, lost_after_s: float = 2.0,
                 heartbeat_hz: float = 1.0, option: str = "--device",
                 timesync_period_s: float = 1.0):
        self.conn = conn
        self.spec = spec
        self.baud = baud
        self.option = option
        self.lost_after_s = lost_after_s
        self.heartbeat_period_s = 1.0 / heartbeat_hz
        self.target_system: int | None = None
        self.target_component: int | None = None
        self.telemetry_store = TelemetryStore()
        self.events: deque[LinkEvent] = deque(maxlen=100)
        self.bad_data = 0
        self.bad_signatures = 0
        self.reader_errors = 0
        self._lost = False
        self._last_rx_t_s: float | None = None
        self._last: dict[str, Received] = {}
        self._acks: dict[int, Received] = {}
        self._subs: list[Subscription] = []
        self._lock = threading.Lock()
        self._cv = threading.Condition(self._lock)
        self._io_lock = threading.Lock()  # one thread at a time in pymavlink
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._confirmation = 0
        self.rx_bytes_handled = 0  # input bytes parsed and dispatched (a lockstep waits on it)
        self.timesync_period_s = timesync_period_s
        self._clock = ClockSync()
        self._clock_lock = threading.Lock()

    # --- opening and closing ---

    @classmethod
    def open(cls, spec: str, *, baud: int = 115200, heartbeat_timeout_s: float = 10.0,
             signing_key: str | bytes | None = None, lost_after_s: float = 2.0,
             option: str = "--device", connect_timeout_s: float = 5.0,
             timesync_period_s: float = 1.0) -> "Link":
        """Open ``spec``, wait for the vehicle's heartbeat and start reading.

        ``signing_key`` is a key file path (see :mod:`vlcli.mavlink.signing`) or the 32-byte
        secret; with it every message sent is signed and unsigned ones are refused.
        """
        key = None
        if signing_key is not None:
            key = signing_key if isinstance(signing_key, bytes) else signing.load_key(signing_key)
        conn = open_connection(spec, baud=baud, source_system=255,
                               source_component=MAV_COMP_ID_ONBOARD_COMPUTER, option=option,
                               connect_timeout_s=connect_timeout_s)
        link = cls(conn, spec=spec, baud=baud, lost_after_s=lost_after_s, option=option,
                   timesync_period_s=timesync_period_s)
        try:
            if key is not None:
                signing.setup_signing(conn, key)
            link._start_thread(link._heartbeat_loop, "vl-link-heartbeat")
            link.wait_heartbeat(heartbeat_timeout_s)
            link._start_thread(link._read_loop, "vl-link-reader")
            if link.timesync_period_s > 0:
                link._start_thread(link._timesync_loop, "vl-link-timesync")
        except BaseException:
            link.close()
            raise
        return link

    def _start_thread(self, target, name: str) -> None:
        thread = threading.Thread(target=target, name=name, daemon=True)
        thread.start()
        self._threads.append(thread)

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout=2.0)
        with self._lock:
            for sub in self._subs:
                sub.close()
        try:
            self.conn.close()
        except Exception:
            pass

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- reading ---

    def wait_heartbeat(self, timeout_s: float) -> None:
        """Read (in the calling thread) until a vehicle heartbeat arrives; then it is the
        target. No heartbeat within ``timeout_s`` is an :class:`InputError` with the causes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self._recv_one(timeout_s=min(0.1, max(0.0, deadline - time.monotonic())))
            if msg is None or msg.get_type() != "HEARTBEAT":
                continue
            if msg.type in _NOT_VEHICLES or msg.autopilot == mav.MAV_AUTOPILOT_INVALID:
                continue
            with self._lock:
                self.target_system = msg.get_srcSystem()
                self.target_component = msg.get_srcComponent()
            with self._io_lock:
                self.conn.mav.srcSystem = self.target_system  # a companion shares its id
            self._dispatch(msg, time.monotonic())
            return
        reason = f"no heartbeat from the vehicle within {timeout_s:g} s"
        if self.bad_signatures:
            reason += (f" ({self.bad_signatures} messages failed the signature check: is the "
                       "signing key the vehicle's?)")
        else:
            reason += ": " + no_heartbeat_hint(self.spec, self.baud)
        raise InputError(reason, field=f"{self.option} {self.spec}")

    def _recv_one(self, timeout_s: float):
        """One parsed message, or None after ``timeout_s``; garbage never raises."""
        try:
            # pymavlink's parser and sender share state (sequence, signing timestamps)
            with self._io_lock:
                msg = self.conn.recv_msg()
            if msg is None:
                self.conn.select(timeout_s)
                with self._io_lock:
                    msg = self.conn.recv_msg()
        except Exception:
            self.reader_errors += 1
            time.sleep(0.01)
            return None
        if msg is not None and msg.get_type() == "BAD_DATA":
            self.bad_data += 1
            if "signature" in str(getattr(msg, "reason", "")).lower():
                self.bad_signatures += 1
            return None
        return msg

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            msg = self._recv_one(timeout_s=0.02)
            now = time.monotonic()
            if msg is not None:
                self._dispatch(msg, now)
            m = self.conn.mav
            self.rx_bytes_handled = m.total_bytes_received - m.buf_len()
            self._check_lost(now)

    def _dispatch(self, msg, t_s: float) -> None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) != (self.target_system,
                                                              self.target_component):
            return
        self.telemetry_store.update(msg, t_s)
        kind = msg.get_type()
        if kind in ("TIMESYNC", "SYSTEM_TIME"):
            self._on_clock(msg, t_s)
        item = Received(msg, t_s, self.telemetry_store.snapshot().vehicle_time_s)
        with self._cv:
            self._last_rx_t_s = t_s
            if self._lost:
                self._lost = False
                self.events.append(LinkEvent(t_s, "regained"))
            self._last[kind] = item
            if kind == "COMMAND_ACK":
                self._acks[msg.command] = item
            subs = [s for s in self._subs if kind in s.types]
            self._cv.notify_all()
        for sub in subs:
            sub.put(item)

    def _check_lost(self, now: float) -> None:
        with self._cv:
            if (not self._lost and self._last_rx_t_s is not None
                    and now - self._last_rx_t_s > self.lost_after_s):
                self._lost = True
                self.events.append(LinkEvent(now, "lost"))
                self._cv.notify_all()

    @property
    def lost(self) -> bool:
        """True once nothing has come from the vehicle for ``lost_after_s``."""
        with self._lock:
            return self._lost

    def telemetry(self) -> Telemetry:
        return self.telemetry_store.snapshot()

    def last(self, kind: str) -> Received | None:
        """The newest message of type ``kind`` from the vehicle."""
        with self._lock:
            return self._last.get(kind)

    def subscribe(self, *kinds: str, maxlen: int = 200) -> Subscription:
        sub = Subscription(kinds, maxlen)
        with self._lock:
            self._subs.append(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        with self._lock:
            if sub in self._subs:
                self._subs.remove(sub)
        sub.close()

    def wait_for(self, predicate, timeout_s: float) -> bool:
        """Wait until ``predicate(telemetry)`` holds (re-checked on every message)."""
        deadline = time.monotonic() + timeout_s
        while True:
            if predicate(self.telemetry()):
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            with self._cv:
                self._cv.wait(min(remaining, 0.1))

    # --- the vehicle's clock ---

    def _on_clock(self, msg, t_s: float) -> None:
        if msg.get_type() == "SYSTEM_TIME":
            with self._clock_lock:
                self._clock.on_system_time(msg.time_boot_ms, t_s)
        elif msg.tc1 != 0:
            with self._clock_lock:
                self._clock.on_timesync(msg.tc1, msg.ts1, t_s)
        else:
            # The vehicle asks for our clock. Everything we stamp (LANDING_TARGET time_usec,
            # setpoints' time_boot_ms) is on the vehicle's own clock, so that is the clock we
            # answer with: PX4 adds the offset it learns to our stamps (Timesync::sync_stamp),
            # and an answer in our monotonic time would shift them; ArduPilot only logs it.
            vehicle_s = self.vehicle_time_s(t_s)
            if vehicle_s is not None and vehicle_s > 0:
                self.send(mav.MAVLink_timesync_message(int(vehicle_s * 1e9), msg.ts1))

    def _timesync_loop(self) -> None:
        quick = 5  # a few requests at once for a good first estimate, then one per period
        while not self._stop.is_set():
            with self._clock_lock:
                tc1, ts1 = self._clock.request(time.monotonic())
            self.send(mav.MAVLink_timesync_message(tc1, ts1))
            quick -= 1
            self._stop.wait(0.05 if quick > 0 else self.timesync_period_s)

    def clock_fit(self) -> ClockFit | None:
        """The current host-to-vehicle clock estimate (its source, rate and uncertainty)."""
        with self._clock_lock:
            return self._clock.fit()

    def vehicle_time_s(self, t_monotonic_s: float | None = None) -> float | None:
        """The vehicle's boot clock (seconds) at host time ``t_monotonic_s`` (a
        ``time.monotonic()`` reading, e.g. a camera frame's capture time; default now), or
        ``None`` until the vehicle has answered a TIMESYNC or sent a SYSTEM_TIME."""
        fit = self.clock_fit()
        if fit is None:
            return None
        return fit.vehicle_s(time.monotonic() if t_monotonic_s is None else t_monotonic_s)

    def host_time_s(self, vehicle_time_s: float) -> float | None:
        """The inverse of :meth:`vehicle_time_s`: the ``time.monotonic()`` of a vehicle time."""
        fit = self.clock_fit()
        return None if fit is None else fit.host_s(vehicle_time_s)

    # --- sending ---

    def send(self, msg) -> None:
        """Send one message (thread-safe)."""
        with self._io_lock:
            self.conn.mav.send(msg)

    @property
    def tx_bytes(self) -> int:
        """Bytes sent so far."""
        return self.conn.mav.total_bytes_sent

    def _heartbeat_loop(self) -> None:
        while not self._stop.is_set():
            self.send(mav.MAVLink_heartbeat_message(
                mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                mav.MAV_STATE_ACTIVE, 3))
            self._stop.wait(self.heartbeat_period_s)

    def _target(self) -> tuple[int, int]:
        if self.target_system is None:
            raise RuntimeError("no vehicle yet: wait_heartbeat() first")
        return self.target_system, self.target_component

    def command_long(self, command: int, *params: float, wait_s: float | None = 3.0,
                     retries: int = 0) -> int | None:
        """Send COMMAND_LONG; with ``wait_s`` wait for its COMMAND_ACK and return the
        MAV_RESULT (``None`` if none came). Each retry raises the confirmation field."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        system, component = self._target()
        for confirmation in range(retries + 1):
            sent_t_s = time.monotonic()
            self.send(mav.MAVLink_command_long_message(system, component, command, confirmation,
                                                       *p[:7]))
            if wait_s is None:
                return None
            ack = self._wait_ack(command, sent_t_s, wait_s)
            if ack is not None:
                return ack
        return None

    def _wait_ack(self, command: int, after_t_s: float, wait_s: float) -> int | None:
        deadline = time.monotonic() + wait_s
        with self._cv:
            while True:
                item = self._acks.get(command)
                if item is not None and item.t_s >= after_t_s and \
                        item.msg.result != mav.MAV_RESULT_IN_PROGRESS:
                    return item.msg.result
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cv.wait(remaining)

    def request_message_interval(self, kind: str | int, rate_hz: float, *,
                                 wait_s: float | None = None, retries: int = 0) -> int | None:
        """Ask for message ``kind`` at ``rate_hz`` (0 stops it)."""
        msg_id = kind if isinstance(kind, int) else getattr(mav, f"MAVLINK_MSG_ID_{kind}")
        interval_us = -1.0 if rate_hz <= 0 else 1e6 / rate_hz
        return self.command_long(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us,
                                 wait_s=wait_s, retries=retries)

    def request_streams(self, rates_hz: dict[str, float] | None = None) -> None:
        for kind, rate in (DEFAULT_STREAMS_HZ if rates_hz is None else rates_hz).items():
            self.request_message_interval(kind, rate)

    def request_message(self, kind: str, *, wait_s: float | None = None) -> int | None:
        """Ask for one ``kind`` message now (MAV_CMD_REQUEST_MESSAGE)."""
        return self.command_long(mav.MAV_CMD_REQUEST_MESSAGE,
                                 getattr(mav, f"MAVLINK_MSG_ID_{kind}"), wait_s=wait_s)

    # Commands: each sends exactly when called, never on the link's own initiative.

    @property
    def autopilot(self) -> int | None:
        """The vehicle heartbeat's MAV_AUTOPILOT (3 ArduPilot, 12 PX4), ``None`` before one."""
        hb = self.telemetry().heartbeat
        return hb.autopilot if hb is not None else None

    def set_mode(self, mode: str | int, *, wait_s: float | None = 3.0, retries: int = 0):
        """DO_SET_MODE in the vehicle's encoding: a Copter mode number for ArduPilot, main
        and sub mode for PX4 (``AUTO.PRECLAND`` -> 1, 4, 9), by name or custom_mode."""
        params = set_mode_params(mode, self.autopilot)
        return self.command_long(mav.MAV_CMD_DO_SET_MODE, *params, wait_s=wait_s,
                                 retries=retries)

    def arm(self, *, force: bool = False, wait_s: float | None = 3.0, retries: int = 0):
        return self.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1,
                                 ARM_FORCE_MAGIC if force else 0, wait_s=wait_s, retries=retries)

    def disarm(self, *, force: bool = False, wait_s: float | None = 3.0, retries: int = 0):
        return self.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                 ARM_FORCE_MAGIC if force else 0, wait_s=wait_s, retries=retries)

    def takeoff(self, altitude_m: float, *, wait_s: float | None = 3.0, retries: int = 0):
        # latitude/longitude NaN: PX4 flies to param5/param6 whenever both are finite (0, 0 is
        # the Gulf of Guinea); ArduPilot reads only param7
        return self.command_long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                                 altitude_m, wait_s=wait_s, retries=retries)

    def land(self, *, wait_s: float | None = 3.0, retries: int = 0):
        return self.command_long(mav.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, 0, 0, 0,
                                 wait_s=wait_s, retries=retries)

    def _time_boot_ms(self) -> int:
        """Now on the vehicle's clock: the TIMESYNC estimate, never behind the newest vehicle
        time seen in any message (which lags by the link's delay, the fallback)."""
        estimates = [t for t in (self.vehicle_time_s(), self.telemetry().vehicle_time_s)
                     if t is not None]
        t = max(estimates, default=0.0)
        return 0 if t < 0 else int(t * 1000) & 0xFFFFFFFF

    def send_velocity_ned(self, vn_mps: float, ve_mps: float, vd_mps: float,
                          yaw_rate_radps: float | None = None, *,
                          frame: int = mav.MAV_FRAME_LOCAL_NED) -> None:
        """GUIDED velocity setpoint; re-send at least every second (ArduPilot stops after 3 s)."""
        mask = IGNORE_POSITION | IGNORE_ACCELERATION | IGNORE_YAW
        if yaw_rate_radps is None:
            mask |= IGNORE_YAW_RATE
        system, component = self._target()
        self.send(mav.MAVLink_set_position_target_local_ned_message(
            self._time_boot_ms(), system, component, frame, mask, 0, 0, 0, vn_mps, ve_mps,
            vd_mps, 0, 0, 0, 0, yaw_rate_radps or 0.0))

    def send_position_ned(self, north_m: float, east_m: float, down_m: float,
                          yaw_rad: float | None = None, *,
                          frame: int = mav.MAV_FRAME_LOCAL_NED) -> None:
        mask = IGNORE_VELOCITY | IGNORE_ACCELERATION | IGNORE_YAW_RATE
        if yaw_rad is None:
            mask |= IGNORE_YAW
        system, component = self._target()
        self.send(mav.MAVLink_set_position_target_local_ned_message(
            self._time_boot_ms(), system, component, frame, mask, north_m, east_m, down_m,
            0, 0, 0, 0, 0, 0, yaw_rad or 0.0, 0))

    def send_landing_target(self, *, angle_x_rad: float = 0.0, angle_y_rad: float = 0.0,
                            distance_m: float = 0.0,
                            position_m: tuple[float, float, float] | None = None,
                            frame: int = mav.MAV_FRAME_BODY_FRD, time_usec: int | None = None,
                            target_num: int = 0, size_rad: tuple[float, float] = (0.0, 0.0),
                            ) -> None:
        """LANDING_TARGET, as ArduPilot precision landing reads it (DESIGN.md): ``position_m``
        (x, y, z in ``frame``) with ``distance_m > 0``, or the angle form."""
        if time_usec is None:
            time_usec = self._time_boot_ms() * 1000
        x, y, z = position_m if position_m is not None else (0.0, 0.0, 0.0)
        self.send(mav.MAVLink_landing_target_message(
            int(time_usec), target_num, frame, angle_x_rad, angle_y_rad, distance_m,
            size_rad[0], size_rad[1], x, y, z, [1.0, 0.0, 0.0, 0.0],
            mav.LANDING_TARGET_TYPE_VISION_FIDUCIAL, 1 if position_m is not None else 0))

    def send_vision_position_estimate(self, time_usec: int, x_m: float, y_m: float, z_m: float,
                                      roll_rad: float, pitch_rad: float, yaw_rad: float, *,
                                      covariance: list[float] | None = None,
                                      reset_counter: int = 0) -> None:
        cov = covariance if covariance is not None else [math.nan] + [0.0] * 20
        self.send(mav.MAVLink_vision_position_estimate_message(
            int(time_usec), x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad, cov, reset_counter))
