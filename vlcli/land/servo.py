"""Controller ``servo``: vl flies the landing itself with GUIDED velocity setpoints
(SET_POSITION_TARGET_LOCAL_NED, velocity only) from the filter's target state.

Two laws (``law``): ``p``, seed 001's proportional visual servo (v = k e on every axis, the
descent proportional to the height), and ``pid``, seed 002's cascade (an outer PI position loop
giving the velocity wanted, an inner PI velocity loop on top of it; both integrators clamped and
frozen while the output saturates). Common to both: yaw turns to the pad's orientation, the
descent runs only while the pad is inside a cone narrowing with height (slower near the ground),
a lost target gives a hold and a slow climb; the touchdown band: once the feet are below
``commit_height_m`` with the pad within ``commit_radius_m``, vl commits to the touchdown and
descends at ``touchdown_mps`` without stopping, through the last centimetres where a tilted
camera loses the pad (a loss there keeps going down, as the autopilots' LAND does); seed 002's
cut: the motors are cut (a forced disarm) when the height is under ``cut_height_m`` and the
horizontal error under ``cut_radius_m``, and only then. The cascade's integrators work only
within ``i_zone_m`` of the pad; its inner loop takes the filter's velocity, or the autopilot's.

Signs: ``state.position_ned_m`` is the pad minus the vehicle, so the vehicle flies along it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from vlcli.errors import InputError
from vlcli.types import Command, TargetState

LAWS = ("p", "pid")
VELOCITY_KNOWN_VAR = 1e2  # (m/s)^2: a filter's velocity variance above this is "not estimated"


@dataclass(frozen=True)
class ServoConfig:
    law: str = "pid"
    # seed 001: v = kp * e
    kp: float = 0.8  # 1/s, horizontal
    kp_z: float = 0.4  # 1/s, descent per metre of height
    # seed 002: outer position PI, inner velocity PI
    kp_pos: float = 0.9  # 1/s
    ki_pos: float = 0.15  # 1/s^2
    kp_vel: float = 0.3  # velocity-error feedback on top of the wanted velocity
    ki_vel: float = 0.2  # 1/s
    i_limit_mps: float = 0.5  # anti-windup: each integrator's contribution at most this ...
    i_zone_m: float = 0.3  # ... and they integrate only this close to the pad (not on the way)
    max_speed_mps: float = 1.5  # horizontal
    # the descent
    max_descent_mps: float = 0.8
    min_descent_mps: float = 0.15  # the slowest descent (near the ground)
    cone_radius_m: float = 0.06  # horizontal error allowed for descent at the pad ...
    cone_slope: float = 0.2  # ... widening by this many metres per metre of height
    climb_mps: float = 0.3  # target lost: hold horizontally and climb this fast ...
    final_height_m: float = 1.0  # ... but below this keep going straight down, slowly
    # the touchdown band: below commit_height_m (feet) and centred within commit_radius_m, go
    # down at touchdown_mps without stopping: lower, a tilted camera loses the pad, and hovering
    # blind there drifts with the wind (the autopilots' LAND keeps descending too)
    commit_height_m: float = 0.3
    commit_radius_m: float = 0.05
    touchdown_mps: float = 0.4
    max_height_m: float = 10.0  # never climbs above this when lost
    # yaw to the pad's orientation (the image top, the nose, toward the pad's top edge)
    k_yaw: float = 1.0  # 1/s
    max_yaw_rate_dps: float = 45.0
    # seed 002's motor cut, on the height of the feet: the estimate's height (the vehicle's
    # centre) less gear_height_m, the centre's height when standing on the pad
    gear_height_m: float = 0.1
    cut_height_m: float = 0.08
    cut_radius_m: float = 0.1
    lock_fixes: int = 3
    max_stale_s: float = 0.5  # older states count as lost


def servo_config(options: dict | None) -> ServoConfig:
    """A ServoConfig from ``{name: value}`` (text or numbers); one InputError naming the bad
    one."""
    names = {f.name: f for f in fields(ServoConfig)}
    values = {}
    for key, raw in (options or {}).items():
        if key not in names:
            raise InputError(f"unknown servo option {key!r} (known: {', '.join(names)})",
                             field="--servo")
        if key == "law":
            if str(raw) not in LAWS:
                raise InputError(f"law={raw!r} is not one of {', '.join(LAWS)}",
                                 field="--servo")
            values[key] = str(raw)
            continue
        try:
            value = int(raw) if key == "lock_fixes" else float(raw)
        except (TypeError, ValueError):
            raise InputError(f"{key}={raw!r} is not a number", field="--servo") from None
        top = _servo_maximum(key)
        if not math.isfinite(value) or not 0 <= value <= top:
            raise InputError(f"{key}={raw!r} must be a finite number >= 0 and at most {top:g}",
                             field="--servo")
        values[key] = value
    config = ServoConfig(**values)
    if config.max_descent_mps < config.min_descent_mps:
        raise InputError(f"max_descent_mps={config.max_descent_mps:g} is below "
                         f"min_descent_mps={config.min_descent_mps:g}", field="--servo")
    return config


def _servo_maximum(name: str) -> float:
    """The largest value a servo option may take, by its unit: speeds 10 m/s, lengths the
    highest vl flies, rates a turn a second, gains and the rest 1000."""
    from vlcli.land import MAX_HEIGHT_M

    for suffix, top in (("_mps", 10.0), ("_m", MAX_HEIGHT_M), ("_dps", 360.0)):
        if name.endswith(suffix):
            return top
    return 1000.0


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class ServoController:
    """``step(state, telemetry) -> Command`` ("velocity", or "disarm" for the cut)."""

    wants = "velocity"  # the runner flies it in GUIDED (PX4: OFFBOARD)

    def __init__(self, config: dict | ServoConfig | None = None):
        self.config = config if isinstance(config, ServoConfig) else servo_config(config)
        self._fixes = 0
        self._last_fix_t_s: float | None = None
        self._last_t_s: float | None = None
        self._i_pos = np.zeros(2)
        self._i_vel = np.zeros(2)
        self._last_height_m: float | None = None
        self.committed = False  # in the touchdown band: down at touchdown_mps, come what may
        self._pad_local_m: np.ndarray | None = None  # the pad in the autopilot's local frame

    def locked(self) -> bool:
        return self._fixes >= self.config.lock_fixes

    def reset(self) -> None:
        self._i_pos[:] = 0.0
        self._i_vel[:] = 0.0
        self._last_t_s = None

    def lost_command(self, t_s: float, height_m: float | None, reason: str,
                     telemetry=None) -> Command:
        """Hold horizontally and climb slowly (not above ``max_height_m``); last seen below
        ``final_height_m``: straight down at the slowest descent, as an autopilot's LAND; in
        the touchdown band: on down at ``touchdown_mps``, steering onto where the pad was last
        seen in the autopilot's local frame (its own odometry carries the vehicle through the
        blind centimetres)."""
        c = self.config
        last = self._last_height_m
        self.reset()
        if height_m is not None and height_m - c.gear_height_m > c.commit_height_m + 0.1:
            self.committed = False
        if self.committed:
            v_xy = np.zeros(2)
            lp = getattr(telemetry, "local_position", None)
            if lp is not None and self._pad_local_m is not None:
                v_xy = c.kp_pos * (self._pad_local_m - np.array([lp.x_m, lp.y_m]))
                speed = float(np.hypot(*v_xy))
                if speed > c.max_speed_mps:
                    v_xy = v_xy * (c.max_speed_mps / speed)
            return Command("velocity", t_s, velocity_ned_mps=np.array(
                [v_xy[0], v_xy[1], c.touchdown_mps]), yaw_rate_radps=0.0,
                reason=reason.replace("hold and climb", "touchdown, on down over where the "
                                      "pad was last seen"))
        if last is not None and last < c.final_height_m:
            return Command("velocity", t_s, velocity_ned_mps=np.array(
                [0.0, 0.0, c.min_descent_mps]), yaw_rate_radps=0.0,
                reason=reason.replace("hold and climb", "straight down"))
        climb = c.climb_mps if height_m is None or height_m < c.max_height_m else 0.0
        return Command("velocity", t_s, velocity_ned_mps=np.array([0.0, 0.0, -climb]),
                       yaw_rate_radps=0.0, reason=reason)

    def step(self, state: TargetState, telemetry) -> Command:
        c = self.config
        fresh = state.valid and state.stale_s <= c.max_stale_s
        if not fresh:
            self._fixes = 0
            return self.lost_command(state.t_s, None, "target lost: hold and climb", telemetry)
        if state.stale_s == 0.0 and state.t_s != self._last_fix_t_s:
            self._fixes += 1
            self._last_fix_t_s = state.t_s
        p = np.asarray(state.position_ned_m, dtype=float)
        self._remember_pad(state, p, telemetry)
        lp = getattr(telemetry, "local_position", None)
        reason = ""
        if self.committed and state.stale_s > 0.0 and lp is not None and \
                self._pad_local_m is not None:
            # a stale fix in the touchdown band: the pad from the autopilot's odometry
            p = np.array([*(self._pad_local_m - np.array([lp.x_m, lp.y_m])), p[2]])
            reason = f"touchdown band: fix {state.stale_s:.2f} s old, on down over where the " \
                "pad was last seen"
        height = float(p[2]) - c.gear_height_m
        self._last_height_m = height
        error = float(math.hypot(p[0], p[1]))
        if height < c.cut_height_m and error < c.cut_radius_m:
            return Command("disarm", state.t_s, reason=f"motor cut: height {height:.3f} m, "
                           f"{error:.3f} m from the centre")
        dt = 0.0 if self._last_t_s is None else min(0.5, max(0.0, state.t_s - self._last_t_s))
        self._last_t_s = state.t_s
        if c.law == "p":
            v_xy = c.kp * p[:2]
        else:
            v_xy = self._cascade(p[:2], self._vehicle_velocity(state, telemetry), dt)
        speed = float(np.hypot(*v_xy))
        if speed > c.max_speed_mps:
            v_xy = v_xy * (c.max_speed_mps / speed)
        if height > c.commit_height_m + 0.1:
            self.committed = False  # back above the band (a hold climbed)
        elif height < c.commit_height_m and error < c.commit_radius_m:
            self.committed = True
        v_down = c.touchdown_mps if self.committed else self._descent(height, error)
        if self.committed and not reason:
            reason = f"touchdown band: down at {c.touchdown_mps:g} m/s"
        return Command("velocity", state.t_s,
                       velocity_ned_mps=np.array([v_xy[0], v_xy[1], v_down]),
                       yaw_rate_radps=self._yaw_rate(state, telemetry), reason=reason)

    def _remember_pad(self, state: TargetState, p: np.ndarray, telemetry) -> None:
        """The pad in the local frame: the vehicle's local position carried back to the fix's
        capture time, plus the fix."""
        lp = getattr(telemetry, "local_position", None)
        if lp is None or state.stale_s > 0.0:
            return
        dt = 0.0 if lp.time_boot_s is None else max(0.0, min(0.5, lp.time_boot_s - state.t_s))
        self._pad_local_m = np.array([lp.x_m - lp.vx_mps * dt + p[0],
                                      lp.y_m - lp.vy_mps * dt + p[1]])

    def _vehicle_velocity(self, state: TargetState, telemetry) -> np.ndarray | None:
        """The inner loop's feedback: the filter's (the pad is still, so the vehicle's velocity
        is minus the pad's relative one) when it estimates one, else the autopilot's own
        (LOCAL_POSITION_NED); None without either (the inner loop then adds nothing: integrating
        the wanted velocity with no feedback would wind up into a slow orbit)."""
        P = np.asarray(state.covariance, dtype=float)
        if P.shape == (6, 6) and max(P[3, 3], P[4, 4]) < VELOCITY_KNOWN_VAR:
            return -np.asarray(state.velocity_ned_mps[:2], dtype=float)
        lp = getattr(telemetry, "local_position", None)
        if lp is not None:
            return np.array([lp.vx_mps, lp.vy_mps])
        return None

    def _cascade(self, e_m: np.ndarray, v_vehicle_mps: np.ndarray | None,
                 dt: float) -> np.ndarray:
        c = self.config
        lim = c.i_limit_mps
        v_want = c.kp_pos * e_m + self._i_pos
        # anti-windup: integrate only near the pad (an approach from metres away would leave
        # the integrator pushing off the pad for many seconds) and while not saturated
        near = float(np.hypot(*e_m)) < c.i_zone_m
        saturated = float(np.hypot(*v_want)) >= c.max_speed_mps
        if near and not saturated:
            self._i_pos = np.clip(self._i_pos + c.ki_pos * e_m * dt, -lim, lim)
        v_want = c.kp_pos * e_m + self._i_pos
        e_v = np.zeros(2) if v_vehicle_mps is None else v_want - v_vehicle_mps
        out = v_want + c.kp_vel * e_v + self._i_vel
        if near and float(np.hypot(*out)) < c.max_speed_mps:
            self._i_vel = np.clip(self._i_vel + c.ki_vel * e_v * dt, -lim, lim)
        return v_want + c.kp_vel * e_v + self._i_vel

    def allowed_radius_m(self, height_m: float) -> float:
        c = self.config
        return c.cone_radius_m + c.cone_slope * max(0.0, height_m)

    def _descent(self, height_m: float, error_m: float) -> float:
        """Down speed: proportional to the height (slower near the ground), only inside the
        cone, fading toward its edge."""
        c = self.config
        radius = self.allowed_radius_m(height_m)
        if error_m >= radius:
            return 0.0
        speed = min(c.max_descent_mps, max(c.min_descent_mps, c.kp_z * height_m))
        return speed * min(1.0, 2.0 * (1.0 - error_m / radius))

    def _yaw_rate(self, state: TargetState, telemetry) -> float:
        c = self.config
        attitude = getattr(telemetry, "attitude", None)
        if state.yaw_pad_rad is None or attitude is None:
            return 0.0
        error = wrap_pi(state.yaw_pad_rad - attitude.yaw_rad)
        limit = math.radians(c.max_yaw_rate_dps)
        return float(min(limit, max(-limit, c.k_yaw * error)))
