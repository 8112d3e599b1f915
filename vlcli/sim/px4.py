"""A PX4 stand-in: PX4's modes (main/sub custom modes), its arming and mode refusals, OFFBOARD
with its setpoint-stream precondition and loss failsafe, AUTO.TAKEOFF / LAND / PRECLAND with
PX4's landing speeds and precision-landing state machine, LANDING_TARGET as PX4's MAVLink
receiver reads it, and PX4's land-detector and disarm messages. It flies with the same airframe
and (ArduCopter's) position controller as the ArduPilot flavour: PX4's own multicopter
controllers are not modelled (docs/sim.md). Pure: no clock, no I/O."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.frames import Origin, global_to_ned
from vlcli.mavlink import modes as m
from vlcli.sim.dynamics import Setpoint
from vlcli.sim.px4_precland import Px4PrecLand, TargetPose
from vlcli.sim.vehicle import GUIDED, LOITER, RTL, STABILIZE, Guided, Vehicle

# The vehicle's behaviours beyond ArduPilot's modes (Vehicle.mode holds the behaviour)
AUTO_TAKEOFF, AUTO_LAND, AUTO_PRECLAND = 102, 106, 109

# PX4 custom mode -> (behaviour, the name PX4 uses in its messages, needs a position)
PX4_BEHAVIOURS = {
    m.mode_number("MANUAL", autopilot=m.PX4): (STABILIZE, "Manual", False),
    m.mode_number("STABILIZED", autopilot=m.PX4): (STABILIZE, "Stabilized", False),
    m.mode_number("ALTCTL", autopilot=m.PX4): (STABILIZE, "Altitude", False),
    m.PX4_POSCTL: (LOITER, "Position", True),
    m.PX4_LOITER: (LOITER, "Hold", True),
    m.PX4_OFFBOARD: (GUIDED, "Offboard", True),
    m.PX4_TAKEOFF: (AUTO_TAKEOFF, "Takeoff", True),
    m.PX4_LAND: (AUTO_LAND, "Land", True),
    m.PX4_PRECLAND: (AUTO_PRECLAND, "Precision Land", True),
    m.PX4_RTL: (RTL, "Return", True),
}
SIMULATED_PX4_MODES = tuple(PX4_BEHAVIOURS)
TEMPORARILY_REJECTED = mav.MAV_RESULT_TEMPORARILY_REJECTED
WARNING, CRITICAL, INFO = mav.MAV_SEVERITY_WARNING, mav.MAV_SEVERITY_CRITICAL, \
    mav.MAV_SEVERITY_INFO


@dataclass(frozen=True)
class Px4Params:
    """PX4 v1.15's parameters for what is simulated, with its defaults."""

    pld_btout_s: float = 5.0  # PLD_BTOUT: the landing target is lost after this
    pld_hacc_rad_m: float = 0.2  # PLD_HACC_RAD: per axis, to start descending
    pld_fappr_alt_m: float = 0.1  # PLD_FAPPR_ALT: final approach below this
    pld_srch_alt_m: float = 10.0  # PLD_SRCH_ALT
    pld_srch_tout_s: float = 10.0  # PLD_SRCH_TOUT
    pld_max_srch: int = 3  # PLD_MAX_SRCH
    mpc_land_speed_mps: float = 0.7  # MPC_LAND_SPEED below MPC_LAND_ALT2
    mpc_land_alt1_m: float = 10.0  # MPC_LAND_ALT1: MPC_Z_V_AUTO_DN above it
    mpc_land_alt2_m: float = 5.0  # MPC_LAND_ALT2
    mpc_land_alt3_m: float = 1.0  # MPC_LAND_ALT3: crawl below it (distance sensor only)
    mpc_land_crwl_mps: float = 0.3  # MPC_LAND_CRWL
    mpc_z_v_auto_dn_mps: float = 1.5  # MPC_Z_V_AUTO_DN
    mpc_xy_cruise_mps: float = 5.0  # MPC_XY_CRUISE
    mpc_acc_hor_mps2: float = 3.0  # MPC_ACC_HOR
    mis_takeoff_alt_m: float = 2.5  # MIS_TAKEOFF_ALT
    nav_acc_rad_m: float = 2.0  # NAV_ACC_RAD
    nav_mc_alt_rad_m: float = 0.8  # NAV_MC_ALT_RAD: a takeoff is done this far below its altitude
    com_of_loss_t_s: float = 1.0  # COM_OF_LOSS_T: offboard signal lost after this
    com_disarm_land_s: float = 2.0  # COM_DISARM_LAND
    ltest_mode: int = 0  # LTEST_MODE: 0 the target may move, 1 stationary (EKF2 aux velocity)


# PARAM_SET of these changes the behaviour (Px4Params fields; COM_DISARM_PRFLT is Params'
# disarm_delay_s); the other parameters are only stored by the server
PX4_PARAM_FIELDS = {
    "PLD_BTOUT": "pld_btout_s", "PLD_HACC_RAD": "pld_hacc_rad_m",
    "PLD_FAPPR_ALT": "pld_fappr_alt_m", "PLD_SRCH_ALT": "pld_srch_alt_m",
    "PLD_SRCH_TOUT": "pld_srch_tout_s", "PLD_MAX_SRCH": "pld_max_srch",
    "MPC_LAND_SPEED": "mpc_land_speed_mps", "MPC_LAND_ALT1": "mpc_land_alt1_m",
    "MPC_LAND_ALT2": "mpc_land_alt2_m", "MPC_LAND_ALT3": "mpc_land_alt3_m",
    "MPC_LAND_CRWL": "mpc_land_crwl_mps", "MPC_Z_V_AUTO_DN": "mpc_z_v_auto_dn_mps",
    "MPC_XY_CRUISE": "mpc_xy_cruise_mps", "MPC_ACC_HOR": "mpc_acc_hor_mps2",
    "MIS_TAKEOFF_ALT": "mis_takeoff_alt_m", "NAV_ACC_RAD": "nav_acc_rad_m",
    "NAV_MC_ALT_RAD": "nav_mc_alt_rad_m", "COM_OF_LOSS_T": "com_of_loss_t_s",
    "COM_DISARM_LAND": "com_disarm_land_s", "LTEST_MODE": "ltest_mode",
}
AUX_VEL_TIMEOUT_S = 0.5  # EKF2 stops fusing the landing target's velocity this long after it
assert set(PX4_PARAM_FIELDS.values()) <= {f.name for f in fields(Px4Params)}


@dataclass(frozen=True)
class TakeoffRequest:
    """MAV_CMD_NAV_TAKEOFF as Navigator keeps it (its takeoff triplet) until the takeoff runs."""

    alt_amsl_m: float  # param7; NaN: MIS_TAKEOFF_ALT above where the vehicle is
    north_east_m: tuple[float, float] | None  # param5/param6 (lat/lon) in the local frame
    yaw_rad: float  # param4; NaN: the current heading


def gradual(x: float, x_lo: float, x_hi: float, y_lo: float, y_hi: float) -> float:
    """PX4's math::gradual: y_lo below x_lo, y_hi above x_hi, linear between."""
    if x <= x_lo:
        return y_lo
    if x >= x_hi:
        return y_hi
    return y_lo + (x - x_lo) / (x_hi - x_lo) * (y_hi - y_lo)


class Px4Vehicle(Vehicle):
    origin = Origin(0.0, 0.0, 0.0)  # the local origin (the server sets the scenario's)

    def __init__(self, *, px4: Px4Params = Px4Params(), **kwargs):
        super().__init__(**kwargs)
        self.px4 = px4
        self._custom_mode = m.mode_number("MANUAL", autopilot=m.PX4)
        self.precland_px4 = Px4PrecLand(px4, self.say)
        self.offboard_last_s = -math.inf
        self._offboard_setpoint: tuple | None = None
        self._takeoff_request: TakeoffRequest | None = None
        self._taken_off_since_arming = False
        self._takeoff_from_m = 0.0  # the AMSL altitude the takeoff started from
        self._land_xy = np.zeros(2)
        self._said: dict[str, float] = {}
        self._irlock_s = -math.inf  # the last IR-LOCK report through landing_target_estimator

    @property
    def origin_alt_m(self) -> float:
        return self.origin.alt_m

    def param_set(self, name: str, value: float) -> None:
        if name in PX4_PARAM_FIELDS:
            self.px4 = replace(self.px4, **{PX4_PARAM_FIELDS[name]: value})
            self.precland_px4.p = self.px4
        elif name == "COM_DISARM_PRFLT":
            self.params = replace(self.params, disarm_delay_s=value)

    @property
    def custom_mode(self) -> int:
        return self._custom_mode

    def is_landing(self) -> bool:
        return self.mode in (AUTO_LAND, AUTO_PRECLAND) or super().is_landing()

    @property
    def landed_state(self) -> int:
        if not self.land_complete and self.mode == AUTO_TAKEOFF:
            return mav.MAV_LANDED_STATE_TAKEOFF
        return super().landed_state

    def prearm_failure(self) -> str | None:
        needs = PX4_BEHAVIOURS.get(self._custom_mode, (None, "", False))[2]
        if not self.ekf_ready or (needs and not self.position_ok):
            return "Resolve system health failures first"
        if self._custom_mode == m.PX4_OFFBOARD and not self._offboard_signal():
            return "Resolve system health failures first"
        return None

    def _prearm_report(self) -> None:  # PX4 reports through its health events instead
        return

    # --- commands ---

    def set_mode(self, mode: int, reason: str = "GCS") -> int:
        key = m.px4_custom_mode(*m.px4_main_sub(mode))
        if key not in PX4_BEHAVIOURS:
            self.say(f"vl sim: mode {m.mode_name(mode, m.PX4)} is not simulated", WARNING)
            return mav.MAV_RESULT_FAILED
        behaviour, label, needs_position = PX4_BEHAVIOURS[key]
        offboard_missing = key == m.PX4_OFFBOARD and not self._offboard_signal()
        if (needs_position and not self.position_ok) or offboard_missing:
            self.say(f"Switching to {label} is currently not available", CRITICAL)
            return TEMPORARILY_REJECTED
        if key != self._custom_mode:
            self._custom_mode = key
            self._enter(behaviour)
            self.events.append((self.t_s, f"mode {m.mode_name(key, m.PX4)} ({reason})"))
        return mav.MAV_RESULT_ACCEPTED

    def _enter(self, mode: int) -> None:
        super()._enter(mode)
        self._land_xy = self.nav.p_ned_m[:2].copy()
        if mode == AUTO_PRECLAND:
            self.precland_px4.activate(self.t_s, self.nav.p_ned_m, self.px4.nav_acc_rad_m)
        if mode == AUTO_TAKEOFF and self.armed:  # Navigator runs no mode while disarmed
            self._start_takeoff()
        if mode == GUIDED and self._offboard_setpoint is not None:
            self._apply_offboard(*self._offboard_setpoint)  # the stream already running

    def _amsl_m(self) -> float:
        return self.origin_alt_m - float(self.nav.p_ned_m[2])

    def _start_takeoff(self) -> None:
        """Takeoff::set_takeoff_position: the request's AMSL altitude, or MIS_TAKEOFF_ALT above
        the current altitude without one; never lower than where the vehicle is; towards the
        request's latitude/longitude if it had them, else straight up."""
        req, self._takeoff_request = self._takeoff_request, None
        here_m = self._amsl_m()
        if req is not None and math.isfinite(req.alt_amsl_m):
            alt_m = req.alt_amsl_m
        else:
            alt_m = here_m + self.px4.mis_takeoff_alt_m
            self.say(f"Using default takeoff altitude: {self.px4.mis_takeoff_alt_m:.1f} m")
        if alt_m < here_m:
            alt_m = here_m
            self.say("Already higher than takeoff altitude", CRITICAL)
        s = self.nav
        north, east = (req.north_east_m if req is not None and req.north_east_m is not None
                       else (s.p_ned_m[0], s.p_ned_m[1]))
        yaw = req.yaw_rad if req is not None and math.isfinite(req.yaw_rad) else \
            self.state.yaw_rad
        self.guided = Guided("takeoff", np.array([north, east, self.origin_alt_m - alt_m]),
                             yaw_rad=yaw, last_command_s=self.t_s)
        self._takeoff_from_m = here_m
        self._takeoff_throttle = 0.0
        self.events.append((self.t_s, f"takeoff to {alt_m:.2f} m AMSL"))

    def _takeoff_reached(self) -> bool:
        """MissionBlock::is_mission_item_reached for a multicopter's takeoff: the altitude
        alone, within NAV_MC_ALT_RAD (at most half the climb, for a low takeoff)."""
        target_m = self.origin_alt_m - float(self.guided.position_ned_m[2])
        radius = min(self.px4.nav_mc_alt_rad_m, 0.5 * (target_m - self._takeoff_from_m))
        return self._amsl_m() >= target_m - max(radius, 0.0)

    def arm(self, force: bool = False) -> int:
        if self.armed:
            return mav.MAV_RESULT_ACCEPTED
        if not force:
            failure = self.prearm_failure()
            if failure is not None:
                self.say(f"Arming denied: {failure}", CRITICAL)
                return TEMPORARILY_REJECTED
        self.armed = True
        self.spool = "ground_idle"
        self.home_ned_m = self.nav.p_ned_m.copy()
        if self.nav_estimate.gps:
            self.home_ned_m[2] = self.state.p_ned_m[2]
        self._disarm_timer_s = 0.0
        self._taken_off_since_arming = False
        self.say("Armed by external command")
        self._enter(self.mode)
        return mav.MAV_RESULT_ACCEPTED

    def disarm(self, force: bool = False, why: str = "") -> int:
        if self.armed and not force and not self.land_complete:
            self.say("Disarming denied: not landed", CRITICAL)
            return TEMPORARILY_REJECTED
        return super().disarm(True, why)

    def _say_disarmed(self, why: str) -> None:
        self.say({"landed": "Disarmed by landing",
                  "auto-disarm": "Disarmed by auto preflight disarming"}.get(
            why, "Disarmed by external command"))

    def takeoff(self, altitude_m: float, *, yaw_deg: float = math.nan,
                lat_deg: float = math.nan, lon_deg: float = math.nan) -> int:
        """MAV_CMD_NAV_TAKEOFF as PX4 v1.15 takes it. Navigator keeps the request whatever the
        mode: param7 an AMSL altitude, param5/param6 a latitude/longitude (both finite: the
        takeoff flies there), param4 a yaw (NaN: not given). Commander only switches to
        AUTO.TAKEOFF (accepted again while in it); the takeoff itself starts once armed
        (Navigator runs no mode while disarmed), or at once if already armed."""
        north_east = None
        if math.isfinite(lat_deg) and math.isfinite(lon_deg):
            ned = global_to_ned(self.origin, int(round(lat_deg * 1e7)),
                                int(round(lon_deg * 1e7)), self.origin_alt_m)
            north_east = (float(ned[0]), float(ned[1]))
        self._takeoff_request = TakeoffRequest(
            altitude_m, north_east, math.radians(yaw_deg) if math.isfinite(yaw_deg) else math.nan)
        if self._custom_mode == m.PX4_TAKEOFF:
            if self.armed:  # Takeoff::on_active: a new request resets the takeoff
                self._start_takeoff()
            return mav.MAV_RESULT_ACCEPTED
        return self.set_mode(m.PX4_TAKEOFF)

    def command_land(self, precision_mode: int | None = None) -> int:
        """MAV_CMD_NAV_LAND: AUTO.LAND, or AUTO.PRECLAND with param2 (precision land) 2."""
        return self.set_mode(m.PX4_PRECLAND if precision_mode == 2 else m.PX4_LAND)

    def position_target(self, frame: int, type_mask: int, position, velocity, yaw: float,
                        yaw_rate: float) -> bool:
        """OFFBOARD setpoints: they keep the offboard signal alive in any mode; flown only in
        OFFBOARD."""
        if frame not in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED,
                         mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED):
            return False
        self.offboard_last_s = self.t_s
        self._offboard_setpoint = (frame, type_mask, position, velocity, yaw, yaw_rate)
        if self.mode != GUIDED:
            return False
        return self._apply_offboard(*self._offboard_setpoint)

    def _apply_offboard(self, *setpoint) -> bool:
        return super().position_target(*setpoint)

    def _offboard_signal(self) -> bool:
        return self.t_s - self.offboard_last_s <= self.px4.com_of_loss_t_s

    def landing_target(self, frame: int, position_valid: bool, x: float, y: float, z: float,
                       angle_x: float, angle_y: float, distance: float,
                       time_usec: int = 0) -> bool:
        """MavlinkReceiver::handle_message_landing_target: a position only in
        MAV_FRAME_LOCAL_NED; angles as an IR-LOCK report, scaled by the distance sensor."""
        t = self.stamp_s(time_usec)
        if position_valid and frame == mav.MAV_FRAME_LOCAL_NED:
            pose = np.array([x, y, z], dtype=float)
        elif position_valid:
            self.landing_targets_rejected += 1
            self._say_rate_limited(f"landing target: coordinate frame {frame} unsupported",
                                   CRITICAL)
            return False
        else:
            pose = self._irlock_pose(angle_x, angle_y)
            if pose is None:
                self.landing_targets_rejected += 1
                return False
            self._irlock_s = self.t_s
        if not np.all(np.isfinite(pose)):
            self.landing_targets_rejected += 1
            return False
        self.landing_targets += 1
        self.precland_px4.on_target(TargetPose(t, pose))
        return True

    def _irlock_pose(self, angle_x: float, angle_y: float) -> np.ndarray | None:
        """landing_target_estimator: the sensor ray (LTEST_SENS_ROT yaw 90: image right is
        body right) into NED, to the ground at the distance sensor's height."""
        if self.rangefinder_m is None or not self.position_ok:
            return None
        ray_body = np.array([-angle_y, angle_x, 1.0])
        ray = self.state.R_ned_body @ ray_body
        if not ray[2] > 0:
            return None
        rel = ray * (self.rangefinder_m / ray[2])
        return self.nav.p_ned_m + rel

    def _aux_velocity(self) -> None:
        """LTEST_MODE 1 (stationary): landing_target_estimator publishes its target as static
        and EKF2 fuses minus its relative velocity as the vehicle's own (auxiliary velocity).
        Right for a still pad; on a moving one the estimate becomes the velocity relative to
        the pad, and the position controller flies on it. Taken as fully trusted (its variance
        is small); only the IR-LOCK path runs the estimator (a LOCAL_NED position does not)."""
        if self.px4.ltest_mode != 1 or self.t_s - self._irlock_s > AUX_VEL_TIMEOUT_S:
            return
        ground = self.body.ground
        if ground is None or not ground.motion.moves:
            return
        pad_v = ground.motion.at(self.t_s).v_ned_mps
        v = self.nav.v_ned_mps.copy()
        v[:2] -= pad_v[:2]
        self.nav = replace(self.nav, v_ned_mps=v)

    def _say_rate_limited(self, text: str, severity: int, period_s: float = 1.0) -> None:
        if self.t_s - self._said.get(text, -math.inf) >= period_s:
            self._said[text] = self.t_s
            self.say(text, severity)

    # --- time ---

    def step(self) -> None:
        super().step()
        self._aux_velocity()
        if self.armed and self.mode == GUIDED and not self._offboard_signal():
            # the offboard-loss failsafe (COM_OBL_RC_ACT, no RC: Hold; no position: Land)
            target = m.PX4_LOITER if self.position_ok else m.PX4_LAND
            self.say("Failsafe activated: offboard signal lost", WARNING,
                     event="offboard lost")
            self._custom_mode = target
            self._enter(PX4_BEHAVIOURS[target][0])
            self.events.append((self.t_s, f"mode {m.mode_name(target, m.PX4)} (failsafe)"))

    def _on_took_off(self) -> None:
        super()._on_took_off()
        self._taken_off_since_arming = True
        self.say("Takeoff detected")

    def _on_landed(self) -> None:
        super()._on_landed()
        self.say("Landing detected")

    def _auto_disarm(self, dt: float) -> None:
        """Commander's auto-disarm, in any mode: COM_DISARM_LAND after landing once it has
        taken off since arming, else COM_DISARM_PRFLT after arming without taking off."""
        if self._taken_off_since_arming:
            delay_s, why = self.px4.com_disarm_land_s, "landed"
            counting = self.land_complete
        else:
            delay_s, why = self.params.disarm_delay_s, "auto-disarm"
            counting = True
        if delay_s > 0 and counting:
            self._disarm_timer_s += dt
            if self._disarm_timer_s >= delay_s:
                self.disarm(why=why)
        else:
            self._disarm_timer_s = 0.0

    def _wants_takeoff(self) -> bool:
        return self.mode == AUTO_TAKEOFF or super()._wants_takeoff()

    # --- the modes ---

    def _mode_setpoint(self) -> Setpoint:
        if self.land_complete and not self._wants_takeoff():
            return Setpoint()
        if self.mode == AUTO_TAKEOFF:
            if self._takeoff_reached():  # done: Commander goes on to Hold, at the takeoff point
                target = self.guided.position_ned_m.copy()
                self._custom_mode = m.PX4_LOITER
                self._enter(LOITER)
                self.hold_ned_m = target
                self.events.append((self.t_s, "mode AUTO.LOITER (takeoff complete)"))
                return super()._mode_setpoint()
            self.guided.kind = "takeoff"  # the whole way: reached is decided above
            return self._guided_setpoint()
        if self.mode == AUTO_LAND:
            return self._px4_land(self._land_xy)
        if self.mode == AUTO_PRECLAND:
            out = self.precland_px4.run(self.t_s, self.nav.p_ned_m, self.nav.v_ned_mps,
                                        self.land_complete)
            if out[0] == "land":
                return self._px4_land(np.array(out[1:3]))
            return Setpoint("position", out[1:4], yaw_rad=self.hold_yaw_rad)
        return super()._mode_setpoint()

    def _land_setpoint(self) -> Setpoint:  # AUTO.RTL's last stage
        return self._px4_land(self.hold_ned_m[:2])

    def _px4_land(self, xy) -> Setpoint:
        """A LAND setpoint: MPC_Z_V_AUTO_DN high up, MPC_LAND_SPEED below MPC_LAND_ALT2
        (FlightTaskAuto::_getLandSpeed), MPC_LAND_CRWL below MPC_LAND_ALT3 with a rangefinder."""
        p = self.px4
        alt = self._alt_above_ground_m()
        speed = gradual(alt, p.mpc_land_alt2_m, p.mpc_land_alt1_m, p.mpc_land_speed_mps,
                        p.mpc_z_v_auto_dn_mps)
        if self.rangefinder_m is not None and alt < p.mpc_land_alt3_m:
            speed = p.mpc_land_crwl_mps
        return Setpoint("position", (float(xy[0]), float(xy[1]), math.nan), (0.0, 0.0, speed),
                        yaw_rad=self.hold_yaw_rad, ignore_descent_limit=True)
