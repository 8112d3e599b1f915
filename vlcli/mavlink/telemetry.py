"""Time-stamped vehicle telemetry, as the pipeline reads it (pure: messages in, records out).

Every record carries two clocks: ``t_s`` when this process received it (``time.monotonic()``)
and ``time_boot_s``, the vehicle's own clock from the message (``None`` if it has none). With
``vl sim --speedup`` only the vehicle clock runs at simulated speed.
"""

from __future__ import annotations

import bisect
import math
import threading
from collections import deque
from dataclasses import dataclass, replace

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

    def attitude_at(self, t_s: float, *, vehicle_clock: bool = False) -> Attitude | None:
        """The attitude at ``t_s`` (host clock, or the vehicle's), interpolated between the two
        records around it; the nearest record outside the kept history."""
        with self._lock:
            history = list(self._attitudes)
        if not history:
            return None
        key = (lambda a: a.time_boot_s) if vehicle_clock else (lambda a: a.t_s)
        times = [key(a) if key(a) is not None else a.t_s for a in history]
        i = bisect.bisect_left(times, t_s)
        if i == 0:
            return history[0]
        if i >= len(history):
            return history[-1]
        a, b = history[i - 1], history[i]
        span = times[i] - times[i - 1]
        w = 0.0 if span <= 0 else (t_s - times[i - 1]) / span
        return _blend(a, b, w)

    # --- message handlers (called under the lock) ---

    def _attitude(self, now, msg, t_s, boot):
        att = Attitude(t_s, boot, msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed,
                       msg.yawspeed)
        self._attitudes.append(att)
        while self._attitudes and self._attitudes[0].t_s < t_s - self._history_s:
            self._attitudes.popleft()
        return replace(now, attitude=att)

    def _local_position(self, now, msg, t_s, boot):
        return replace(now, local_position=LocalPosition(t_s, boot, msg.x, msg.y, msg.z, msg.vx,
                                                         msg.vy, msg.vz))

    def _distance_sensor(self, now, msg, t_s, boot):
        if msg.orientation != 25:  # MAV_SENSOR_ROTATION_PITCH_270: facing down
            return now
        d, lo, hi = msg.current_distance / 100.0, msg.min_distance / 100.0, msg.max_distance / 100.0
        return replace(now, rangefinder=Rangefinder(t_s, boot, d, lo, hi, lo <= d <= hi))

    def _heartbeat(self, now, msg, t_s, boot):
        hb = Heartbeat(t_s, msg.custom_mode, mode_name(msg.custom_mode),
                       bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED), msg.system_status,
                       msg.type, msg.autopilot)
        return replace(now, heartbeat=hb)

    def _extended_sys_state(self, now, msg, t_s, boot):
        return replace(now, landed=LandedState(t_s, msg.landed_state))

    def _statustext(self, now, msg, t_s, boot):
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        self.statustexts.append(StatusText(t_s, msg.severity, text.rstrip("\x00")))
        return now


_HANDLERS = {
    "HEARTBEAT": TelemetryStore._heartbeat,
    "ATTITUDE": TelemetryStore._attitude,
    "LOCAL_POSITION_NED": TelemetryStore._local_position,
    "DISTANCE_SENSOR": TelemetryStore._distance_sensor,
    "EXTENDED_SYS_STATE": TelemetryStore._extended_sys_state,
    "STATUSTEXT": TelemetryStore._statustext,
}


def _blend(a: Attitude, b: Attitude, w: float) -> Attitude:
    def lerp(x, y):
        return x + w * (y - x)

    def lerp_angle(x, y):
        return x + w * math.remainder(y - x, 2 * math.pi)

    boot = None if a.time_boot_s is None or b.time_boot_s is None else lerp(a.time_boot_s,
                                                                           b.time_boot_s)
    return Attitude(lerp(a.t_s, b.t_s), boot, lerp_angle(a.roll_rad, b.roll_rad),
                    lerp_angle(a.pitch_rad, b.pitch_rad), lerp_angle(a.yaw_rad, b.yaw_rad),
                    lerp(a.rollspeed_radps, b.rollspeed_radps),
                    lerp(a.pitchspeed_radps, b.pitchspeed_radps),
                    lerp(a.yawspeed_radps, b.yawspeed_radps))
