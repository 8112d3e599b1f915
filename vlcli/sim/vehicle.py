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
from dataclasses import dataclass, field, replace

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.geometry import rot_z
from vlcli.mavlink.modes import GUIDED, LAND, LOITER, RTL, STABILIZE, mode_name
from vlcli.sim.dynamics import Airframe, InnerLoops, RigidBody, Setpoint, State, Wind, norm
from vlcli.sim.ekf import NavEstimate
from vlcli.sim.poscontrol import PscParams, sqrt_controller
from vlcli.sim.precland import PrecLand, PrecLandParams, PrecLandStateMachine

SIMULATED_MODES = (STABILIZE, GUIDED, LOITER, RTL, LAND)
# ArduCopter 4.x's Mode::Number (8, POSITION, and 10, OF_LOITER, are long gone)
ARDUCOPTER_MODES = (0, 1, 2, 3, 4, 5, 6, 7, 9, 11, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23,
                    24, 25, 26, 27, 28)
NEEDS_POSITION = (GUIDED, LOITER, RTL)
NOT_ARMABLE = (RTL, LAND)
ARM_FORCE_MAGIC = 21196
HISTORY_PLAUSIBLE_S = 1.0  # a message timestamp older than this is taken as its arrival
# The ArduPilot parameters a PARAM_SET changes the behaviour of: name -> (Params field, factor
# from the parameter's unit to the field's)
PARAM_FIELDS = {"DISARM_DELAY": ("disarm_delay_s", 1.0), "LAND_SPEED": ("land_speed_mps", 0.01),
                "LAND_SPEED_HIGH": ("land_speed_high_mps", 0.01),
                "LAND_ALT_LOW": ("land_alt_low_m", 0.01), "RTL_ALT": ("rtl_alt_m", 0.01),
                "MOT_SPOOL_TIME": ("spool_time_s", 1.0),
                "TKOFF_SLEW_TIME": ("takeoff_slew_s", 1.0)}
# PLND_* a PARAM_SET changes the behaviour of (PrecLandParams fields, whole numbers)
PLND_FIELDS = {"PLND_OPTIONS": "options", "PLND_EST_TYPE": "est_type"}

# LANDED_STATE values of EXTENDED_SYS_STATE
ON_GROUND, IN_AIR, TAKEOFF, LANDING = (mav.MAV_LANDED_STATE_ON_GROUND, mav.MAV_LANDED_STATE_IN_AIR,
                                       mav.MAV_LANDED_STATE_TAKEOFF, mav.MAV_LANDED_STATE_LANDING)
# SET_POSITION_TARGET_LOCAL_NED type_mask bits
_IGNORE_POS, _IGNORE_VEL, _IGNORE_YAW, _IGNORE_YAW_RATE = 0b111, 0b111 << 3, 1 << 10, 1 << 11


@dataclass(frozen=True)
class Params:
    """ArduPilot's behaviour, by its parameter names where it has one."""

    ekf_ready_s: float = 3.0  # arming is refused until this long after boot
    position_ready_s: float | None = None  # the EKF has a position from then (None: ekf_ready_s)
    land_speed_mps: float = 0.5  # LAND_SPEED
    land_speed_high_mps: float = 0.0  # LAND_SPEED_HIGH above LAND_ALT_LOW (0: WPNAV_SPEED_DN)
    land_alt_low_m: float = 10.0  # LAND_ALT_LOW
    rtl_alt_m: float = 15.0  # RTL_ALT
    disarm_delay_s: float = 10.0  # DISARM_DELAY: armed on the ground this long -> disarm
    guided_timeout_s: float = 3.0  # GUIDED velocity target dropped after this without a new one
    land_detect_s: float = 1.0  # LAND_DETECTOR_TRIGGER_SEC
    land_detect_maybe_s: float = 0.2  # LAND_DETECTOR_MAYBE_TRIGGER_SEC
    land_detect_accel_max_mps2: float = 1.0  # LAND_DETECTOR_ACCEL_MAX (1 Hz filtered)
    spool_time_s: float = 0.5  # MOT_SPOOL_TIME (MOT_SPOOL_TIM_DN 0: the same)
    takeoff_slew_s: float = 2.0  # TKOFF_SLEW_TIME: the takeoff throttle ramp, 0 to 1
    vision_delay_s: float = 0.01  # VISO_DELAY_MS: subtracted from a vision fix's timestamp
    plnd: PrecLandParams = PrecLandParams()
    psc: PscParams = PscParams()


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
                 wind: Wind | None = None, nav: NavEstimate | None = None,
                 start_ned_m=(0.0, 0.0, 0.0), start_yaw_rad: float = 0.0,
                 dt_s: float = 1 / 200, ground=None):
        """``ground``: a moving pad's surface (:class:`vlcli.sim.pad_motion.PadGround`);
        default the plane down = 0."""
        self.params = params
        self.dt_s = dt_s
        state = State()
        state.p_ned_m = np.array(start_ned_m, dtype=float)
        state.p_ned_m[2] = 0.0  # starts on the ground
        state.R_ned_body = rot_z(start_yaw_rad)
        self.body = RigidBody(airframe, state, ground)
        self.loops = InnerLoops(airframe, params.psc)
        self.wind = wind if wind is not None else Wind()
        self.nav_estimate = nav if nav is not None else NavEstimate()
        self.nav = self.nav_estimate.update(state, 0.0)
        self.wind_ned_mps = np.zeros(3)
        self.t_s = 0.0
        self.steps = 0
        self.mode = STABILIZE
        self.armed = False
        self.land_complete = True
        self.land_complete_maybe = True
        self.spool = "shut_down"  # AP_Motors SpoolState
        self._spool_s = 0.0
        self.home_ned_m = state.p_ned_m.copy()
        self.guided = Guided()
        self.hold_ned_m = state.p_ned_m.copy()  # LOITER / LAND horizontal target
        self.hold_yaw_rad = start_yaw_rad
        self.rtl_stage = "climb"
        self.rtl_down_m = -params.rtl_alt_m
        self.precland = PrecLand(params.plnd, self.say, 1.0 / dt_s)
        self.precland_sm = PrecLandStateMachine(self.precland)
        self.landing_targets = 0
        self.landing_targets_rejected = 0
        self._wrong_frame_said = False
        self.rangefinder_m = None  # tilt-corrected height from the rangefinder, set by the server
        self.statustexts: deque[tuple[int, str]] = deque(maxlen=50)
        self.events: list[tuple[float, str]] = []
        self.vision_estimates = 0
        self._land_count_s = 0.0
        self._accel_filt = np.zeros(3)
        self._disarm_timer_s = 0.0
        self._takeoff_throttle = 0.0
        self._prearm_said_s = 0.0
        self._last_v = state.v_ned_mps.copy()
        self._setpoint = Setpoint()

    # --- what the autopilot reports ---

    @property
    def state(self) -> State:
        return self.body.state

    @property
    def ekf_ready(self) -> bool:
        """Past the boot-time settling that refuses arming."""
        return self.t_s >= self.params.ekf_ready_s

    @property
    def estimator_started(self) -> bool:
        """Past the EKF's start-up (its origin known), whether or not it has a position."""
        p = self.params
        return self.t_s >= (p.ekf_ready_s if p.position_ready_s is None else p.position_ready_s)

    @property
    def position_ok(self) -> bool:
        """The EKF has a position (started, and from GPS or fresh vision fixes)."""
        return self.estimator_started and self.nav_estimate.has_position()

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode: ArduPilot's mode number is the mode itself."""
        return self.mode

    def is_landing(self) -> bool:
        return self.mode == LAND or (self.mode == RTL and self.rtl_stage == "land")

    @property
    def landed_state(self) -> int:
        """EXTENDED_SYS_STATE as GCS_MAVLINK_Copter::landed_state says it."""
        if self.land_complete:
            return ON_GROUND
        if self.is_landing():
            return LANDING
        if self.mode == GUIDED and self.guided.kind == "takeoff":
            return TAKEOFF
        return IN_AIR

    def say(self, text: str, severity: int = mav.MAV_SEVERITY_INFO, event: str | None = None
            ) -> None:
        self.statustexts.append((severity, text))
        self.events.append((self.t_s, event or text))

    def prearm_failure(self) -> str | None:
        """The first failing pre-arm check, in ArduPilot's words (without the prefix)."""
        if not self.ekf_ready or (self.mode in NEEDS_POSITION and not self.position_ok):
            return "Need Position Estimate"
        return None

    def param_set(self, name: str, value: float) -> None:
        """A PARAM_SET the server accepted: the parameters in :data:`PARAM_FIELDS` change the
        behaviour from now on (the others are only stored by the server)."""
        if name in PARAM_FIELDS:
            field_name, factor = PARAM_FIELDS[name]
            self.params = replace(self.params, **{field_name: value * factor})
        elif name in PLND_FIELDS:
            plnd = replace(self.params.plnd, **{PLND_FIELDS[name]: int(value)})
            self.params = replace(self.params, plnd=plnd)
            self.precland.p = plnd

    # --- commands (return a MAV_RESULT, as the COMMAND_ACK says) ---

    def set_mode(self, mode: int, reason: str = "GCS") -> int:
        if mode not in SIMULATED_MODES:
            if mode not in ARDUCOPTER_MODES:  # Copter::set_mode -> notify_no_such_mode
                self.say(f"No such mode {mode}", mav.MAV_SEVERITY_WARNING)
            else:
                self.say(f"vl sim: mode {mode_name(mode)} is not simulated",
                         mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_FAILED
        # ArduPilot allows any mode while disarmed and leaves it to the arming checks.
        if self.armed and mode in NEEDS_POSITION and not self.position_ok:
            self.say(f"Mode change to {mode_name(mode)} failed: requires position",
                     mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_FAILED
        if mode != self.mode:
            self._enter(mode)
            self.events.append((self.t_s, f"mode {mode_name(mode)} ({reason})"))
        return mav.MAV_RESULT_ACCEPTED

    def _enter(self, mode: int) -> None:
        s = self.nav
        self.mode = mode
        self.hold_ned_m = s.p_ned_m.copy()
        self.hold_yaw_rad = self.state.yaw_rad
        self.guided = Guided(position_ned_m=s.p_ned_m.copy(), yaw_rad=self.state.yaw_rad,
                             last_command_s=self.t_s)
        self.rtl_stage = "climb"
        self.rtl_down_m = min(float(s.p_ned_m[2]),
                              float(self.home_ned_m[2] - self.params.rtl_alt_m))
        self.precland_sm.init()  # a new mode, a new count of retries

    def arm(self, force: bool = False) -> int:
        if self.armed:
            return mav.MAV_RESULT_ACCEPTED
        if not force:
            failure = self.prearm_failure()
            if failure is not None:  # AP_Arming::check_failed while arming: "Arm: ..."
                self.say(f"Arm: {failure}", mav.MAV_SEVERITY_CRITICAL)
                return mav.MAV_RESULT_FAILED
            if self.mode in NOT_ARMABLE:
                self.say(f"Arm: {mode_name(self.mode)} mode not armable",
                         mav.MAV_SEVERITY_CRITICAL)
                return mav.MAV_RESULT_FAILED
        self.armed = True
        self.spool = "ground_idle"
        self.home_ned_m = self.nav.p_ned_m.copy()  # ArduPilot sets home on arming
        if self.nav_estimate.gps:
            self.home_ned_m[2] = self.state.p_ned_m[2]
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
        self.spool = "shut_down"
        self._say_disarmed(why)
        return mav.MAV_RESULT_ACCEPTED

    def _say_disarmed(self, why: str) -> None:
        self.say("Disarming motors", event="Disarming motors" + (f" ({why})" if why else ""))

    def takeoff(self, altitude_m: float) -> int:
        if self.mode != GUIDED or not self.armed or not self.land_complete \
                or not (altitude_m > 0):
            return mav.MAV_RESULT_FAILED
        s = self.nav
        self.guided = Guided("takeoff", np.array([s.p_ned_m[0], s.p_ned_m[1],
                                                   self.home_ned_m[2] - altitude_m]),
                             yaw_rad=self.state.yaw_rad, last_command_s=self.t_s)
        self._takeoff_throttle = 0.0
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
        s = self.nav
        p, v = np.array(position, dtype=float), np.array(velocity, dtype=float)
        if frame in (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            Rz = rot_z(self.state.yaw_rad)
            p, v = Rz @ p, Rz @ v
        if frame in (mav.MAV_FRAME_LOCAL_OFFSET_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            p = p + s.p_ned_m
        if self.land_complete and not (use_pos and p[2] < s.p_ned_m[2] - 0.1) and not (
                use_vel and v[2] < -0.05):
            return False  # on the ground only a climb takes off
        if self.land_complete and not self._wants_takeoff():  # a stream keeps its ramp
            self._takeoff_throttle = 0.0
        g = Guided("position" if use_pos else "velocity", p if use_pos else s.p_ned_m.copy(),
                   v if use_vel else np.zeros(3), last_command_s=self.t_s)
        g.yaw_rad = yaw if not type_mask & _IGNORE_YAW else self.state.yaw_rad
        g.yaw_rate_radps = yaw_rate if (type_mask & _IGNORE_YAW and
                                        not type_mask & _IGNORE_YAW_RATE) else None
        self.guided = g
        return True

    def landing_target(self, frame: int, position_valid: bool, x: float, y: float, z: float,
                       angle_x: float, angle_y: float, distance: float,
                       time_usec: int = 0) -> bool:
        """LANDING_TARGET as ArduPilot's AC_PrecLand_MAVLink reads it (DESIGN.md)."""
        if not self.params.plnd.enabled:
            return False
        if frame not in (mav.MAV_FRAME_BODY_FRD, mav.MAV_FRAME_LOCAL_FRD):
            if not self._wrong_frame_said:
                self._wrong_frame_said = True
                self.say("Plnd: Frame not supported")
            self.landing_targets_rejected += 1
            return False
        if position_valid:
            if not distance > 0:
                self.landing_targets_rejected += 1
                return False
            los = np.array([x, y, z]) / distance
        else:
            los = np.array([-math.tan(angle_y), math.tan(angle_x), 1.0])
            los /= norm(los)
            distance = max(float(distance), 0.0)
        if frame == mav.MAV_FRAME_LOCAL_FRD:  # heading-aligned and level: into body axes
            R = self.state.R_ned_body
            los = R.T @ rot_z(self.state.yaw_rad) @ los
        self.landing_targets += 1
        self.precland.handle_los(los, distance)
        return True

    def stamp_s(self, time_usec: int, default_delay_s: float = 0.0) -> float:
        """When a message's measurement was taken, on this clock: its timestamp if that is a
        plausible time since boot (a companion on the vehicle's clock, as `vl land` stamps),
        else its arrival; less the autopilot's own delay parameter."""
        t = time_usec * 1e-6
        if not (self.t_s - HISTORY_PLAUSIBLE_S <= t <= self.t_s + 0.05) or time_usec <= 0:
            t = self.t_s
        return min(t, self.t_s) - default_delay_s

    def vision_position(self, time_usec: int, position_m, variance_m2=None) -> bool:
        """VISION_POSITION_ESTIMATE / ODOMETRY: fused when there is no GPS (:mod:`ekf`)."""
        self.vision_estimates += 1
        t = self.stamp_s(time_usec, self.params.vision_delay_s)
        return self.nav_estimate.fuse_vision(t, position_m, variance_m2)

    # --- time ---

    def step(self) -> None:
        dt = self.dt_s
        self._spool_logic(dt)
        sp = self._mode_setpoint() if self.armed else Setpoint()
        self._setpoint = sp
        thrust, torque = self.loops.control(self.state, sp, dt, self.nav)
        if self.spool != "unlimited":  # the motors' throttle ceiling while they spool
            thrust = min(thrust, self._spool_fraction() * self.body.airframe.max_thrust_n)
        self.wind_ned_mps = self.wind.step(dt, self.state.on_ground)
        self.body.step(dt, thrust, torque, self.wind_ned_mps, (self.steps + 1) * dt)
        self.steps += 1
        self.t_s = self.steps * dt
        s = self.state
        self.nav = self.nav_estimate.update(s, dt)
        dv = s.v_ned_mps - self._last_v
        self._last_v = s.v_ned_mps.copy()
        self.precland.update(self.t_s, s.R_ned_body, self.nav.v_ned_mps, dv, dt, self.nav.p_ned_m,
                             norm(s.omega_body_radps), self.rangefinder_m)
        self._land_detector(dt)
        self._prearm_report()

    PREARM_DISPLAY_PERIOD_S = 30.0  # AP_Arming: failing pre-arm checks are reported this often

    def _prearm_report(self) -> None:
        if self.armed or self.t_s - self._prearm_said_s < self.PREARM_DISPLAY_PERIOD_S:
            return
        self._prearm_said_s = self.t_s
        failure = self.prearm_failure()
        if failure is not None:
            self.say(f"PreArm: {failure}", mav.MAV_SEVERITY_CRITICAL)

    def _spool_fraction(self) -> float:
        return min(1.0, self._spool_s / self.params.spool_time_s) \
            if self.params.spool_time_s > 0 else 1.0

    def _spool_logic(self, dt: float) -> None:
        """AP_MotorsMulticopter::output_logic, reduced to the time each change takes."""
        if not self.armed:
            self.spool, self._spool_s = "shut_down", 0.0
            return
        want_up = not (self.land_complete and not self._wants_takeoff())
        if want_up:
            if self.spool in ("ground_idle", "spooling_down", "spooling_up"):
                self.spool = "spooling_up"
                self._spool_s += dt
                if self._spool_s >= self.params.spool_time_s:
                    self.spool, self._spool_s = "unlimited", self.params.spool_time_s
        elif self.spool in ("unlimited", "spooling_up", "spooling_down"):
            self.spool = "spooling_down"
            self._spool_s -= dt
            if self._spool_s <= 0:
                self.spool, self._spool_s = "ground_idle", 0.0

    def _wants_takeoff(self) -> bool:
        return self.mode == GUIDED and self.guided.kind != "hold" and (
            self.guided.kind == "takeoff" or self.guided.position_ned_m[2] <
            self.state.p_ned_m[2] - 0.1 or self.guided.velocity_ned_mps[2] < -0.05)

    def _land_detector(self, dt: float) -> None:
        """Copter::update_land_detector, then the automatic disarms."""
        p, s = self.params, self.state
        a = s.accel_ned_mps2  # the 1 Hz filtered acceleration, gravity removed
        self._accel_filt += (a - self._accel_filt) * (dt / (dt + 1 / (2 * math.pi)))
        if not self.armed:
            self.land_complete = self.land_complete_maybe = True
            self._land_count_s = 0.0
            return
        throttle = self.loops.throttle
        if self.land_complete:
            if throttle > self.body.airframe.hover_throttle / 2 and \
                    self._setpoint.kind != "idle":  # get_non_takeoff_throttle
                self.land_complete = False
                self._on_took_off()
        else:
            at_lower_limit = self.loops.psc.throttle_lower or self._setpoint.kind == "idle"
            stationary = norm(self._accel_filt) <= p.land_detect_accel_max_mps2
            slow = abs(self.nav.v_ned_mps[2]) < 1.0
            rf = self.rangefinder_m is None or self.rangefinder_m < 2.0
            if at_lower_limit and stationary and slow and rf:
                self._land_count_s += dt
                if self._land_count_s >= p.land_detect_s:
                    self.land_complete = True
                    self._land_count_s = 0.0
                    self._on_landed()
            else:
                self._land_count_s = 0.0
        self.land_complete_maybe = self.land_complete or self._land_count_s >= \
            p.land_detect_maybe_s
        self._auto_disarm(dt)

    def _auto_disarm(self, dt: float) -> None:
        """Copter's disarms: LAND's once the motors are at ground idle, DISARM_DELAY's after
        that long landed at ground idle in any other mode (Copter::auto_disarm_check)."""
        p = self.params
        if self.land_complete and self.is_landing():
            self._landed_disarm(dt)
            return
        if self.land_complete and self.spool == "ground_idle" and p.disarm_delay_s > 0:
            self._disarm_timer_s += dt
            if self._disarm_timer_s >= p.disarm_delay_s:
                self.disarm(why="auto-disarm")
        else:
            self._disarm_timer_s = 0.0

    def _on_took_off(self) -> None:
        self.events.append((self.t_s, "took off"))

    def _on_landed(self) -> None:
        self.events.append((self.t_s, "landed"))

    def _landed_disarm(self, dt: float) -> None:
        """LAND's disarm: once the motors are at ground idle."""
        if self.spool == "ground_idle":
            self.disarm(why="landed")

    # --- the flight modes ---

    def _mode_setpoint(self) -> Setpoint:
        if self.land_complete and not self._wants_takeoff():
            return Setpoint()  # make_safe_ground_handling: ground idle, no lift
        if self.mode == STABILIZE:
            return Setpoint("attitude", yaw_rad=self.hold_yaw_rad)
        if self.mode == LOITER:
            return Setpoint("position", tuple(self.hold_ned_m), yaw_rad=self.hold_yaw_rad)
        if self.mode == GUIDED:
            return self._guided_setpoint()
        if self.mode == RTL:
            return self._rtl_setpoint()
        return self._land_setpoint()

    def _takeoff_ramp(self) -> Setpoint | None:
        """Mode::auto_takeoff_run while still landed: the throttle ramps over TKOFF_SLEW_TIME
        until 90 %, half the vertical acceleration limit, or a climb is seen."""
        if not self.land_complete:
            return None
        p = self.params
        if self.spool == "unlimited" or self.spool == "spooling_up":
            self._takeoff_throttle = min(1.0, self._takeoff_throttle + self.dt_s / p.takeoff_slew_s)
        climb = -self.nav.v_ned_mps[2]
        if self._takeoff_throttle >= 0.9 or -self.state.accel_ned_mps2[2] >= \
                0.5 * p.psc.accel_z_mps2 or climb >= min(max(p.psc.speed_up_mps, 0.1), 0.5):
            self.land_complete = False
            self.loops.throttle = self._takeoff_throttle
            self._on_took_off()
            return None
        return Setpoint("throttle", throttle=self._takeoff_throttle, yaw_rad=self.guided.yaw_rad)

    def _guided_setpoint(self) -> Setpoint:
        g, s = self.guided, self.nav
        ramp = self._takeoff_ramp()
        if ramp is not None:
            return ramp
        if g.kind == "takeoff":
            if s.p_ned_m[2] <= g.position_ned_m[2] + 0.1:
                g.kind = "position"
            return Setpoint("position", tuple(g.position_ned_m), yaw_rad=g.yaw_rad)
        if g.kind == "velocity":
            if self.t_s - g.last_command_s > self.params.guided_timeout_s:
                self.guided = g = Guided("position", s.p_ned_m.copy(), yaw_rad=self.state.yaw_rad,
                                         last_command_s=self.t_s)  # stop and hold
            else:
                return Setpoint("velocity", tuple(s.p_ned_m), tuple(g.velocity_ned_mps),
                                yaw_rad=g.yaw_rad, yaw_rate_radps=g.yaw_rate_radps)
        if g.kind == "hold":
            return Setpoint("position", tuple(self.hold_ned_m), yaw_rad=self.hold_yaw_rad)
        return Setpoint("position", tuple(g.position_ned_m), tuple(g.velocity_ned_mps),
                        yaw_rad=g.yaw_rad, yaw_rate_radps=g.yaw_rate_radps)

    def _alt_above_ground_m(self) -> float:
        """Mode::get_alt_above_ground_cm: the rangefinder, else the height above home."""
        if self.rangefinder_m is not None:
            return self.rangefinder_m
        return float(self.home_ned_m[2] - self.nav.p_ned_m[2])

    def _land_setpoint(self) -> Setpoint:
        """ModeLand::gps_run -> Mode::land_run_normal_or_precland -> precland_run."""
        if not self.params.plnd.enabled:
            return self._land_horiz_and_vert(False)
        status, retry_pos = self.precland_sm.update(self.t_s, self.nav.p_ned_m)
        if status == "retry":  # Mode::precland_retry_position
            return Setpoint("position", tuple(retry_pos), yaw_rad=self.hold_yaw_rad)
        if status == "failsafe":
            hold = self.precland_sm.failsafe_action(self.t_s) == "hold"
            return self._land_horiz_and_vert(hold)
        return self._land_horiz_and_vert(False)

    def _land_horiz_and_vert(self, pause: bool) -> Setpoint:
        """Mode::land_run_horizontal_control and Mode::land_run_vertical_control."""
        target = self.precland.target_position_ne(self.t_s, self.nav.p_ned_m)
        climb, ignore_limit = self._land_climb_rate(pause, target)
        if target is not None:  # prec_land_active: fly the shaped path onto the target
            # with PLND_OPTIONS bit 0 at the target's own velocity (input_pos_vel_accel_NE)
            v = self.precland.target_velocity_ne(self.t_s, self.nav.v_ned_mps)
            return Setpoint("position", (target[0], target[1], math.nan), (v[0], v[1], -climb),
                            yaw_rad=self.hold_yaw_rad, ignore_descent_limit=ignore_limit)
        return Setpoint("velocity", tuple(self.nav.p_ned_m), (0.0, 0.0, -climb),
                        yaw_rad=self.hold_yaw_rad, ignore_descent_limit=ignore_limit)

    def _land_climb_rate(self, pause: bool, target) -> tuple[float, bool]:
        """Mode::land_run_vertical_control: (climb rate m/s, ignore_descent_limit)."""
        if pause:
            return 0.0, False
        p, psc = self.params, self.params.psc
        alt = self._alt_above_ground_m()
        alt_low = max(p.land_alt_low_m, 1.0)
        ignore_limit = alt_low > alt or self.land_complete_maybe
        fastest = -p.land_speed_high_mps if p.land_speed_high_mps > 0 else -psc.speed_down_mps
        fastest = min(fastest, -abs(p.land_speed_mps))  # don't speed up for landing
        climb = sqrt_controller(alt_low - alt, psc.pos_z_p, psc.accel_z_mps2, self.dt_s)
        climb = min(max(climb, fastest), -abs(p.land_speed_mps))
        if target is not None:  # doing_precision_landing
            error = math.hypot(*(target - self.nav.p_ned_m[:2]))
            meas_down = float(self.precland.meas_rel_ned_m[2])
            xy_max = p.plnd.xy_dist_max_m
            if xy_max > 0 and error > xy_max:
                climb = 0.0  # too far from the target: do not descend
            elif 0.35 < meas_down < 2.0:  # close to the ground: slow down onto the target
                acceptable, min_descent = 0.15, 0.10
                max_descent = abs(p.land_speed_mps) / 2
                slowdown = max(0.0, error * (max_descent / acceptable))
                climb = min(-min_descent, -max_descent + slowdown)
        return climb, ignore_limit

    def _rtl_setpoint(self) -> Setpoint:
        s, home = self.nav, self.home_ned_m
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
                self.precland_sm.init()
            return Setpoint("position", (home[0], home[1], self.rtl_down_m),
                            yaw_rad=self.hold_yaw_rad)
        return self._land_setpoint()
