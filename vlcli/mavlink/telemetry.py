"""Time-stamped vehicle telemetry, as the pipeline reads it (pure: messages in, records out).

Every record carries two clocks: ``t_s`` when this process received it (``time.monotonic()``)
and ``time_boot_s``, the vehicle's own clock from the message (``None`` if it has none). With
``vl sim --speedup`` only the vehicle clock runs at simulated speed.
"""

from __future__ import annotations

import bisect
import threading
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from vlcli.geometry import matrix_from_rpy
from vlcli.mavlink.modes import mode_name

MAV_MODE_FLAG_SAFETY_ARMED = 128
LANDED_STATES = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}


@dataclass(frozen=True)
class Attitude:
    t_s: float
    time_boot_s: float | None
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    rollspeed_radps: float = 0.0
    pitchspeed_radps: float = 0.0
    yawspeed_radps: float = 0.0

    @property
    def R_ned_body(self) -> np.ndarray:
        """Body FRD axes in local NED (MAVLink's roll, pitch, yaw: Z-Y-X)."""
        return matrix_from_rpy(self.roll_rad, self.pitch_rad, self.yaw_rad)


@dataclass(frozen=True)
class LocalPosition:
    """LOCAL_POSITION_NED: the autopilot's estimate, metres and m/s in its local NED frame."""

    t_s: float
    time_boot_s: float | None
    x_m: float
    y_m: float
    z_m: float
    vx_mps: float
    vy_mps: float
    vz_mps: float


@dataclass(frozen=True)
class Rangefinder:
    """DISTANCE_SENSOR facing down (orientation PITCH_270)."""

    t_s: float
    time_boot_s: float | None
    distance_m: float
    min_m: float
    max_m: float
    in_range: bool


@dataclass(frozen=True)
class Heartbeat:
    t_s: float
    custom_mode: int
    mode: str
    armed: bool
    system_status: int
    mav_type: int
    autopilot: int


@dataclass(frozen=True)
class LandedState:
    t_s: float
    value: int

    @property
    def name(self) -> str:
        return LANDED_STATES.get(self.value, str(self.value))


@dataclass(frozen=True)
class StatusText:
    t_s: float
    severity: int
    text: str


@dataclass(frozen=True)
class Telemetry:
    """The latest of everything, as one consistent snapshot."""

    heartbeat: Heartbeat | None = None
    attitude: Attitude | None = None
    local_position: LocalPosition | None = None
    rangefinder: Rangefinder | None = None
    landed: LandedState | None = None
    last_message_t_s: float | None = None
    vehicle_time_s: float | None = None  # the newest vehicle clock seen in any message

    @property
    def mode(self) -> str | None:
        return self.heartbeat.mode if self.heartbeat else None

    @property
    def armed(self) -> bool:
        return bool(self.heartbeat and self.heartbeat.armed)

    @property
    def landed_state(self) -> str | None:
        return self.landed.name if self.landed else None


def _boot_s(msg) -> float | None:
    ms = getattr(msg, "time_boot_ms", None)
    return None if ms is None else ms / 1000.0


class TelemetryStore:
    """Updated from the link's reader thread, read from any other: every method locks."""

    def __init__(self, history_s: float = 5.0, statustext_keep: int = 100):
        self._lock = threading.Lock()
        self._now = Telemetry()
        self._history_s = history_s
        self._attitudes: deque[Attitude] = deque()
        self._ranges: deque[Rangefinder] = deque()
        self.statustexts: deque[StatusText] = deque(maxlen=statustext_keep)

    def update(self, msg, t_s: float) -> None:
        kind = msg.get_type()
        handler = _HANDLERS.get(kind)
        with self._lock:
            now = self._now
            boot = _boot_s(msg)
            if boot is not None and (now.vehicle_time_s is None or boot > now.vehicle_time_s
                                     or boot < now.vehicle_time_s - 10.0):  # vehicle reboot
                now = replace(now, vehicle_time_s=boot)
            now = replace(now, last_message_t_s=t_s)
            if handler is not None:
                now = handler(self, now, msg, t_s, boot)
            self._now = now

    def snapshot(self) -> Telemetry:
        with self._lock:
            return self._now

    def status_texts(self) -> list[StatusText]:
        with self._lock:
            return list(self.statustexts)

    def attitude_at(self, t_s: float, *, vehicle_clock: bool = False,
                    max_gap_s: float | None = None) -> Attitude | None:
        """The attitude at ``t_s`` (host clock, or the vehicle's), slerped between the two
        records around it (rates interpolated linearly); the nearest record outside the kept
        history, or ``None`` when that is more than ``max_gap_s`` away (or there is none)."""
        with self._lock:
            history = list(self._attitudes)
        found = _bracket(history, t_s, vehicle_clock, max_gap_s)
        if found is None or found[1] is None:
            return None if found is None else found[0]
        a, b, w = found
        return _blend(a, b, w)

    def rangefinder_at(self, t_s: float, *, vehicle_clock: bool = False,
                       max_gap_s: float | None = None) -> Rangefinder | None:
        """The downward range at ``t_s``, interpolated linearly between the two records around
        it when both are in range (else the nearer one, which says it is out of range);
        outside the kept history the nearest, or ``None`` beyond ``max_gap_s``."""
        with self._lock:
            history = list(self._ranges)
        found = _bracket(history, t_s, vehicle_clock, max_gap_s)
        if found is None or found[1] is None:
            return None if found is None else found[0]
        a, b, w = found
        if not (a.in_range and b.in_range):
            return a if w < 0.5 else b
        lerp = (lambda x, y: x + w * (y - x))
        boot = None if a.time_boot_s is None or b.time_boot_s is None else \
            lerp(a.time_boot_s, b.time_boot_s)
        return Rangefinder(lerp(a.t_s, b.t_s), boot, lerp(a.distance_m, b.distance_m),
                           b.min_m, b.max_m, True)

    def add(self, record: Attitude | Rangefinder) -> None:
        """Keeps a record read back from a log (a replay's telemetry: vlcli.replay)."""
        with self._lock:
            history = self._attitudes if isinstance(record, Attitude) else self._ranges
            self._keep(history, record, record.t_s)

    def _keep(self, history: deque, record, t_s: float) -> None:
        if history and record.time_boot_s is not None and history[-1].time_boot_s is not None \
                and record.time_boot_s < history[-1].time_boot_s - 1.0:
            history.clear()  # the vehicle rebooted: its old clock means nothing now
        history.append(record)
        while history and history[0].t_s < t_s - self._history_s:
            history.popleft()

    # --- message handlers (called under the lock) ---

    def _attitude(self, now, msg, t_s, boot):
        att = Attitude(t_s, boot, msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed,
                       msg.yawspeed)
        self._keep(self._attitudes, att, t_s)
        return replace(now, attitude=att)

    def _local_position(self, now, msg, t_s, boot):
        return replace(now, local_position=LocalPosition(t_s, boot, msg.x, msg.y, msg.z, msg.vx,
                                                         msg.vy, msg.vz))

    def _distance_sensor(self, now, msg, t_s, boot):
        if msg.orientation != 25:  # MAV_SENSOR_ROTATION_PITCH_270: facing down
            return now
        d, lo, hi = msg.current_distance / 100.0, msg.min_distance / 100.0, msg.max_distance / 100.0
        record = Rangefinder(t_s, boot, d, lo, hi, lo <= d <= hi)
        self._keep(self._ranges, record, t_s)
        return replace(now, rangefinder=record)

    def _heartbeat(self, now, msg, t_s, boot):
        hb = Heartbeat(t_s, msg.custom_mode, mode_name(msg.custom_mode, msg.autopilot),
                       bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED), msg.system_status,
                       msg.type, msg.autopilot)
        return replace(now, heartbeat=hb)

    def _extended_sys_state(self, now, msg, t_s, boot):
        return replace(now, landed=LandedState(t_s, msg.landed_state))

    def _statustext(self, now, msg, t_s, boot):
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        text = text.rstrip("\x00")
        text_id = getattr(msg, "id", 0) or 0
        if text_id:  # MAVLink 2: a long text in 50-byte chunks sharing an id (PX4, ArduPilot)
            part = getattr(self, "_text_part", None)
            if part is None or part[0] != text_id or msg.chunk_seq == 0:
                part = (text_id, "")
            self._text_part = (text_id, part[1] + text)
            if len(text) == 50:  # more to come
                return now
            text, self._text_part = self._text_part[1], None
        self.statustexts.append(StatusText(t_s, msg.severity, text))
        return now


_HANDLERS = {
    "HEARTBEAT": TelemetryStore._heartbeat,
    "ATTITUDE": TelemetryStore._attitude,
    "LOCAL_POSITION_NED": TelemetryStore._local_position,
    "DISTANCE_SENSOR": TelemetryStore._distance_sensor,
    "EXTENDED_SYS_STATE": TelemetryStore._extended_sys_state,
    "STATUSTEXT": TelemetryStore._statustext,
}


def _bracket(history: list, t_s: float, vehicle_clock: bool, max_gap_s: float | None):
    """(a, b, w) with ``t_s`` between records a and b at fraction w; (nearest, None, 0) outside
    the history; ``None`` when empty or the nearest is more than ``max_gap_s`` away."""
    if vehicle_clock:
        history = [r for r in history if r.time_boot_s is not None]
        times = [r.time_boot_s for r in history]
    else:
        times = [r.t_s for r in history]
    if not history:
        return None
    i = bisect.bisect_left(times, t_s)
    if i < len(history) and times[i] == t_s:
        return history[i], None, 0.0
    if i == 0 or i >= len(history):
        j = 0 if i == 0 else len(history) - 1
        if max_gap_s is not None and abs(times[j] - t_s) > max_gap_s:
            return None
        return history[j], None, 0.0
    span = times[i] - times[i - 1]
    if max_gap_s is not None and min(t_s - times[i - 1], times[i] - t_s) > max_gap_s:
        return None
    return history[i - 1], history[i], (0.0 if span <= 0 else (t_s - times[i - 1]) / span)


def _blend(a: Attitude, b: Attitude, w: float) -> Attitude:
    """Spherical interpolation of the attitude (the shortest turn from a to b, through any
    wrap of yaw or roll), linear for the rates and times."""
    def lerp(x, y):
        return x + w * (y - x)

    ra = Rotation.from_euler("ZYX", [a.yaw_rad, a.pitch_rad, a.roll_rad])
    rb = Rotation.from_euler("ZYX", [b.yaw_rad, b.pitch_rad, b.roll_rad])
    r = ra * Rotation.from_rotvec(w * (ra.inv() * rb).as_rotvec())
    yaw, pitch, roll = r.as_euler("ZYX")
    boot = None if a.time_boot_s is None or b.time_boot_s is None else lerp(a.time_boot_s,
                                                                           b.time_boot_s)
    return Attitude(lerp(a.t_s, b.t_s), boot, float(roll), float(pitch), float(yaw),
                    lerp(a.rollspeed_radps, b.rollspeed_radps),
                    lerp(a.pitchspeed_radps, b.pitchspeed_radps),
                    lerp(a.yawspeed_radps, b.yawspeed_radps))
