"""An ArduPilot Copter stand-in: modes, arming, takeoff, GUIDED targets, LAND with precision
landing on LANDING_TARGET, land detection and auto-disarm. Pure: no clock, no I/O.

The server calls :meth:`Vehicle.step` at a fixed rate and hands it what arrived on the link;
replies (COMMAND_ACK results) are return values, STATUSTEXTs queue in :attr:`statustexts`.
What it copies from ArduPilot (parameter names in comments) and what it leaves out is in
docs/sim.md.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.geometry import rot_z
from vlcli.mavlink.modes import GUIDED, LAND, LOITER, RTL, STABILIZE, mode_name
from vlcli.sim.dynamics import (Airframe, InnerLoops, Limits, RigidBody, Setpoint, State, Wind,
                                norm)

SIMULATED_MODES = (STABILIZE, GUIDED, LOITER, RTL, LAND)
NEEDS_POSITION = (GUIDED, LOITER, RTL)
NOT_ARMABLE = (RTL, LAND)
ARM_FORCE_MAGIC = 21196

# LANDED_STATE values of EXTENDED_SYS_STATE
ON_GROUND, IN_AIR, TAKEOFF, LANDING = (mav.MAV_LANDED_STATE_ON_GROUND, mav.MAV_LANDED_STATE_IN_AIR,
                                       mav.MAV_LANDED_STATE_TAKEOFF, mav.MAV_LANDED_STATE_LANDING)
# SET_POSITION_TARGET_LOCAL_NED type_mask bits
_IGNORE_POS, _IGNORE_VEL, _IGNORE_YAW, _IGNORE_YAW_RATE = 0b111, 0b111 << 3, 1 << 10, 1 << 11


@dataclass(frozen=True)
class Params:
    """ArduPilot's behaviour, by its parameter names where it has one."""

    ekf_ready_s: float = 3.0  # the EKF reports a position this long after boot
    land_speed_mps: float = 0.5  # LAND_SPEED
    land_speed_high_mps: float = 1.5  # LAND_SPEED_HIGH, above LAND_ALT_LOW
    land_alt_low_m: float = 10.0  # LAND_ALT_LOW
    rtl_alt_m: float = 15.0  # RTL_ALT
    disarm_delay_s: float = 10.0  # DISARM_DELAY: armed on the ground this long -> disarm
    guided_timeout_s: float = 3.0  # GUIDED velocity target dropped after this without a new one
    land_detect_s: float = 1.0  # LAND_DETECTOR_TRIGGER_SEC
    plnd_enabled: bool = True  # PLND_ENABLED (PLND_TYPE 1: MAVLink)
    plnd_lag_s: float = 0.02  # PLND_LAG
    plnd_timeout_s: float = 2.0  # target lost after this without a LANDING_TARGET
    plnd_xy_dist_max_m: float = 2.5  # PLND_XY_DIST_MAX: no descent while farther (0: always)


@dataclass
class PrecLand:
    """The precision-landing target as the vehicle estimates it (PLND_EST_TYPE 0, raw)."""

    target_ned_m: np.ndarray | None = None
    last_update_s: float = -math.inf
    measurements: int = 0
    rejected: int = 0
    wrong_frame_said: bool = False

    def acquired(self, t_s: float, timeout_s: float) -> bool:
        return self.target_ned_m is not None and t_s - self.last_update_s <= timeout_s


@dataclass
class Guided:
    kind: str = "hold"  # "hold" | "takeoff" | "position" | "velocity"
    position_ned_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity_ned_mps: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw_rad: float = 0.0
    yaw_rate_radps: float | None = None
    last_command_s: float = 0.0


class Vehicle:
    def __init__(self, *, params: Params = Params(), airframe: Airframe = Airframe(),
                 limits: Limits = Limits(), wind: Wind | None = None,
                 start_ned_m=(0.0, 0.0, 0.0), start_yaw_rad: float = 0.0,
                 dt_s: float = 1 / 200):
        self.params = params
        self.dt_s = dt_s
        state = State()
        state.p_ned_m = np.array(start_ned_m, dtype=float)
        state.p_ned_m[2] = 0.0  # starts on the ground
        state.R_ned_body = rot_z(start_yaw_rad)
        self.body = RigidBody(airframe, state)
        self.loops = InnerLoops(airframe, limits)
        self.wind = wind if wind is not None else Wind()
        self.wind_ned_mps = np.zeros(3)
        self.t_s = 0.0
        self.steps = 0
        self.mode = STABILIZE
        self.armed = False
        self.land_complete = True
        self.home_ned_m = state.p_ned_m.copy()
        self.guided = Guided()
        self.hold_ned_m = state.p_ned_m.copy()  # LOITER / LAND horizontal target
        self.hold_yaw_rad = start_yaw_rad
        self.rtl_stage = "climb"
        self.rtl_down_m = -params.rtl_alt_m
        self.precland = PrecLand()
        self.statustexts: deque[tuple[int, str]] = deque(maxlen=50)
        self.events: list[tuple[float, str]] = []
        self.vision_estimates = 0
        self._landed_for_s = 0.0
        self._disarm_timer_s = 0.0
        self._history: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self._setpoint = Setpoint()

    # --- what the autopilot reports ---

    @property
    def state(self) -> State:
        return self.body.state

    @property
    def ekf_ready(self) -> bool:
        return self.t_s >= self.params.ekf_ready_s

    @property
    def landed_state(self) -> int:
        if self.land_complete:
            return ON_GROUND
        if self.mode == GUIDED and self.guided.kind == "takeoff":
            return TAKEOFF
        if self.mode == LAND or (self.mode == RTL and self.rtl_stage == "land"):
            return LANDING
        return IN_AIR

    def say(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        self.statustexts.append((severity, text))
        self.events.append((self.t_s, text))

    # --- commands (return a MAV_RESULT, as the COMMAND_ACK says) ---

    def set_mode(self, mode: int, reason: str = "GCS") -> int:
        if mode not in SIMULATED_MODES:
            self.say(f"vl sim: mode {mode_name(mode)} is not simulated", mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_FAILED
        # ArduPilot allows any mode while disarmed and leaves it to the arming checks.
        if self.armed and mode in NEEDS_POSITION and not self.ekf_ready:
            self.say(f"Mode change to {mode_name(mode)} failed: requires position",
                     mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_FAILED
        if mode != self.mode:
            self._enter(mode)
            self.events.append((self.t_s, f"mode {mode_name(mode)} ({reason})"))
        return mav.MAV_RESULT_ACCEPTED

    def _enter(self, mode: int) -> None:
        s = self.state
        self.mode = mode
        self.hold_ned_m = s.p_ned_m.copy()
        self.hold_yaw_rad = s.yaw_rad
        self.guided = Guided(position_ned_m=s.p_ned_m.copy(), yaw_rad=s.yaw_rad,
                             last_command_s=self.t_s)
        self.rtl_stage = "climb"
        self.rtl_down_m = min(float(s.p_ned_m[2]),
                              float(self.home_ned_m[2] - self.params.rtl_alt_m))

    def arm(self, force: bool = False) -> int:
        if self.armed:
            return mav.MAV_RESULT_ACCEPTED
        if not force:
            if not self.ekf_ready:
                self.say("PreArm: Need Position Estimate", mav.MAV_SEVERITY_CRITICAL)
                return mav.MAV_RESULT_FAILED
            if self.mode in NOT_ARMABLE:
                self.say("Arm: Mode not armable", mav.MAV_SEVERITY_CRITICAL)
                return mav.MAV_RESULT_FAILED
        self.armed = True
        self.home_ned_m = self.state.p_ned_m.copy()  # ArduPilot sets home on arming
        self._disarm_timer_s = 0.0
        self._enter(self.mode)
        self.say("Arming motors")
        return mav.MAV_RESULT_ACCEPTED

    def disarm(self, force: bool = False, why: str = "") -> int:
        if not self.armed:
            return mav.MAV_RESULT_ACCEPTED
        if not force and not self.land_complete:
            self.say("Disarm: vehicle in the air (force to cut motors)", mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_FAILED
        self.armed = False
        self.say("Disarming motors" + (f" ({why})" if why else ""))
        return mav.MAV_RESULT_ACCEPTED

    def takeoff(self, altitude_m: float) -> int:
        if self.mode != GUIDED or not self.armed or not self.land_complete \
                or not (altitude_m > 0):
            return mav.MAV_RESULT_FAILED
        s = self.state
        self.guided = Guided("takeoff", np.array([s.p_ned_m[0], s.p_ned_m[1],
                                                   self.home_ned_m[2] - altitude_m]),
                             yaw_rad=s.yaw_rad, last_command_s=self.t_s)
        self.land_complete = False
        self.events.append((self.t_s, f"takeoff to {altitude_m:g} m"))
        return mav.MAV_RESULT_ACCEPTED

    def position_target(self, frame: int, type_mask: int, position, velocity, yaw: float,
                        yaw_rate: float) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED, honoured in GUIDED only (as ArduPilot)."""
        if self.mode != GUIDED or not self.armed:
            return False
        if frame not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED,
                         mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            return False
        use_pos = not type_mask & _IGNORE_POS
        use_vel = not type_mask & _IGNORE_VEL
        if not use_pos and not use_vel:
            return False
        s = self.state
        p, v = np.array(position, dtype=float), np.array(velocity, dtype=float)
        if frame in (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            Rz = rot_z(s.yaw_rad)
            p, v = Rz @ p, Rz @ v
        if frame in (mav.MAV_FRAME_LOCAL_OFFSET_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            p = p + s.p_ned_m
        if self.land_complete and not (use_pos and p[2] < s.p_ned_m[2] - 0.1) and not (
                use_vel and v[2] < -0.05):
            return False  # on the ground only a climb takes off
        g = Guided("position" if use_pos else "velocity", p if use_pos else s.p_ned_m.copy(),
                   v if use_vel else np.zeros(3), last_command_s=self.t_s)
        g.yaw_rad = yaw if not type_mask & _IGNORE_YAW else s.yaw_rad
        g.yaw_rate_radps = yaw_rate if (type_mask & _IGNORE_YAW and
                                        not type_mask & _IGNORE_YAW_RATE) else None
        self.guided = g
        self.land_complete = False
        return True

    def landing_target(self, frame: int, position_valid: bool, x: float, y: float, z: float,
                       angle_x: float, angle_y: float, distance: float,
                       rangefinder_m: float | None) -> bool:
        """LANDING_TARGET as ArduPilot's AC_PrecLand_MAVLink reads it (DESIGN.md)."""
        pl = self.precland
        if not self.params.plnd_enabled:
            return False
        if frame not in (mav.MAV_FRAME_BODY_FRD, mav.MAV_FRAME_LOCAL_FRD):
            if not pl.wrong_frame_said:
                pl.wrong_frame_said = True
                self.say("Plnd: Frame not supported")
            pl.rejected += 1
            return False
        if position_valid:
            if not distance > 0:
                pl.rejected += 1
                return False
            los = np.array([x, y, z]) / distance
        else:
            los = np.array([-math.tan(angle_y), math.tan(angle_x), 1.0])
            los /= norm(los)
        p_then, R_body_then = self._state_at(self.t_s - self.params.plnd_lag_s)
        R_then = R_body_then
        if frame == mav.MAV_FRAME_LOCAL_FRD:  # heading-aligned, level
            R_then = rot_z(math.atan2(R_then[1, 0], R_then[0, 0]))
        los_ned = R_then @ los
        if los_ned[2] <= 0:
            pl.rejected += 1
            return False
        if distance > 0:
            dist = distance
        else:
            # the rangefinder reads along body z: tilt-corrected into a height, as Copter does
            height = rangefinder_m * R_body_then[2, 2] if rangefinder_m is not None \
                else self.home_ned_m[2] - p_then[2]
            dist = max(height, 0.0) / los_ned[2]
        target = p_then + los_ned * dist
        target[2] = self.home_ned_m[2]
        pl.target_ned_m = target
        pl.last_update_s = self.t_s
        pl.measurements += 1
        return True

    def vision_position(self) -> None:
        self.vision_estimates += 1

    # --- time ---

    def step(self) -> None:
        dt = self.dt_s
        sp = self._mode_setpoint() if self.armed else Setpoint()
        self._setpoint = sp
        thrust, torque = self.loops.control(self.state, sp, dt)
        self.wind_ned_mps = self.wind.step(dt)
        self.body.step(dt, thrust, torque, self.wind_ned_mps)
        self.steps += 1
        self.t_s = self.steps * dt
        self._remember()
        self._land_detector(dt)

    def _remember(self) -> None:
        s = self.state
        self._history.append((self.t_s, s.p_ned_m.copy(), s.R_ned_body.copy()))
        while self._history and self._history[0][0] < self.t_s - 1.0:
            self._history.popleft()

    def _state_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        for t, p, R in reversed(self._history):
            if t <= t_s:
                return p, R
        return self.state.p_ned_m.copy(), self.state.R_ned_body.copy()

    def _land_detector(self, dt: float) -> None:
        s, sp = self.state, self._setpoint
        if not self.armed:
            self.land_complete = self.land_complete or s.on_ground
            return
        if not s.on_ground:
            if s.height_m > 0.05:
                self.land_complete = False
            self._landed_for_s = 0.0
        elif not self.land_complete:
            descending = sp.kind == "idle" or (sp.kind in ("position", "velocity") and (
                self.loops.velocity_target(s, sp)[2] > 0.0)) or sp.kind == "attitude"
            self._landed_for_s = self._landed_for_s + dt if descending else 0.0
            if self._landed_for_s >= self.params.land_detect_s:
                self.land_complete = True
                self.events.append((self.t_s, "landed"))
        if self.land_complete and self.armed:
            if self.mode == LAND or (self.mode == RTL and self.rtl_stage == "land"):
                self.disarm(why="landed")
                return
            if self.params.disarm_delay_s > 0:
                self._disarm_timer_s += dt
                if self._disarm_timer_s >= self.params.disarm_delay_s:
                    self.disarm(why="auto-disarm")
        else:
            self._disarm_timer_s = 0.0

    def _mode_setpoint(self) -> Setpoint:
        if self.land_complete and not (self.mode == GUIDED and self.guided.kind != "hold"):
            return Setpoint()  # armed on the ground: props at spin-arm, no lift
        if self.mode == STABILIZE:
            return Setpoint("attitude", yaw_rad=self.hold_yaw_rad)
        if self.mode == LOITER:
            return Setpoint("position", tuple(self.hold_ned_m), yaw_rad=self.hold_yaw_rad)
        if self.mode == GUIDED:
            return self._guided_setpoint()
        if self.mode == RTL:
            return self._rtl_setpoint()
        return self._land_setpoint()

    def _guided_setpoint(self) -> Setpoint:
        g, s = self.guided, self.state
        if g.kind == "takeoff":
            if s.p_ned_m[2] <= g.position_ned_m[2] + 0.1:
                g.kind = "position"
            return Setpoint("position", tuple(g.position_ned_m), yaw_rad=g.yaw_rad,
                            velocity_ned_mps=(0.0, 0.0, 0.0))
        if g.kind == "velocity":
            if self.t_s - g.last_command_s > self.params.guided_timeout_s:
                self.guided = g = Guided("position", s.p_ned_m.copy(), yaw_rad=s.yaw_rad,
                                         last_command_s=self.t_s)  # stop and hold
            else:
                return Setpoint("velocity", tuple(s.p_ned_m), tuple(g.velocity_ned_mps),
                                yaw_rad=g.yaw_rad, yaw_rate_radps=g.yaw_rate_radps)
        if g.kind == "hold":
            return Setpoint("position", tuple(self.hold_ned_m), yaw_rad=self.hold_yaw_rad)
        return Setpoint("position", tuple(g.position_ned_m), tuple(g.velocity_ned_mps),
                        yaw_rad=g.yaw_rad, yaw_rate_radps=g.yaw_rate_radps)

    def _land_setpoint(self) -> Setpoint:
        p, s = self.params, self.state
        height = self.home_ned_m[2] - s.p_ned_m[2]
        descent = p.land_speed_high_mps if height > p.land_alt_low_m else p.land_speed_mps
        xy = self.hold_ned_m[:2]
        if self.precland.acquired(self.t_s, p.plnd_timeout_s):
            xy = self.precland.target_ned_m[:2]
            off = math.hypot(*(xy - s.p_ned_m[:2]))
            if p.plnd_xy_dist_max_m > 0 and off > p.plnd_xy_dist_max_m:
                descent = 0.0  # pause the descent until over the target
        return Setpoint("position", (xy[0], xy[1], math.nan), (0.0, 0.0, descent),
                        yaw_rad=self.hold_yaw_rad, max_descent_mps=descent)

    def _rtl_setpoint(self) -> Setpoint:
        s, home = self.state, self.home_ned_m
        if self.rtl_stage == "climb":
            if s.p_ned_m[2] <= self.rtl_down_m + 0.2:
                self.rtl_stage = "return"
            return Setpoint("position", (self.hold_ned_m[0], self.hold_ned_m[1], self.rtl_down_m),
                            yaw_rad=self.hold_yaw_rad)
        if self.rtl_stage == "return":
            if math.hypot(home[0] - s.p_ned_m[0], home[1] - s.p_ned_m[1]) < 0.3 and \
                    norm(s.v_ned_mps) < 0.3:
                self.rtl_stage = "land"
                self.hold_ned_m = home.copy()
            return Setpoint("position", (home[0], home[1], self.rtl_down_m),
                            yaw_rad=self.hold_yaw_rad)
        return self._land_setpoint()
