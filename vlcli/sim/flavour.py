"""Which autopilot `vl sim` speaks: ArduPilot Copter (the default) or PX4. One object the server,
the sensors and the scenario consult for everything that differs on the wire: the heartbeat's
autopilot, the custom-mode encoding, the parameter table, what is streamed unasked, the boot
messages, and the vehicle class that flies the modes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.mavlink import modes
from vlcli.sim.scenario import Scenario

ARDUPILOT_VERSION = (4, 5, 0)
PX4_VERSION = (1, 15, 0)


@dataclass(frozen=True)
class Flavour:
    name: str
    autopilot: int  # MAV_AUTOPILOT_*
    version: tuple[int, int, int]
    boot_texts: tuple[str, ...]
    unasked_hz: dict[str, float]  # streamed to every client before any request
    default_ekf_ready_s: float  # arming refused this long after boot
    vision_sigma_m: float  # assumed vision noise without a covariance (VISO_POS_M_NSE, ...)
    vision_delay_s: float  # subtracted from a vision fix's timestamp (VISO_DELAY_MS, ...)
    int_params: frozenset[str] = field(default_factory=frozenset)  # sent as INT32, bytewise
    capabilities: int = 0

    @property
    def is_px4(self) -> bool:
        return self.autopilot == modes.PX4

    def mode_name(self, custom_mode: int) -> str:
        return modes.mode_name(custom_mode, self.autopilot)

    def mode_number(self, mode: str | int, field: str = "mode") -> int:
        return modes.mode_number(mode, autopilot=self.autopilot, field=field)

    def do_set_mode(self, p1: float, p2: float, p3: float) -> int | None:
        return modes.custom_mode_from_params(p1, p2, p3, self.autopilot)

    def params(self, scenario: Scenario) -> dict[str, float]:
        return px4_params(scenario) if self.is_px4 else ardupilot_params(scenario)


ARDUPILOT = Flavour(
    "ardupilot", mav.MAV_AUTOPILOT_ARDUPILOTMEGA, ARDUPILOT_VERSION,
    (f"ArduCopter V{'.'.join(map(str, ARDUPILOT_VERSION))} (vl sim)", "Frame: QUAD/X"),
    {"HEARTBEAT": 1.0}, 3.0, 0.2, 0.01,
    # GCS_MAVLINK::capabilities: ArduPilot's parameter values are C casts to float
    capabilities=mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)

# PX4's onboard MAVLink instance (mavlink start -m onboard) streams these from boot.
PX4 = Flavour(
    "px4", mav.MAV_AUTOPILOT_PX4, PX4_VERSION, (),
    {"HEARTBEAT": 1.0, "SYS_STATUS": 5.0, "EXTENDED_SYS_STATE": 5.0, "ATTITUDE": 100.0,
     "LOCAL_POSITION_NED": 30.0, "ODOMETRY": 30.0, "GLOBAL_POSITION_INT": 50.0,
     "GPS_RAW_INT": 10.0, "ALTITUDE": 10.0, "ESTIMATOR_STATUS": 1.0, "HOME_POSITION": 0.5},
    35.0, 0.1, 0.0,
    frozenset({"PLD_MAX_SRCH", "LTEST_MODE", "LTEST_SENS_ROT", "EKF2_EV_CTRL", "EKF2_HGT_REF",
               "EKF2_GPS_CTRL", "COM_OBL_RC_ACT", "MAV_SYS_ID", "SYS_AUTOSTART",
               "RTL_TYPE", "SENS_EN_SF1XX", "EKF2_RNG_CTRL"}),
    mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE)

FLAVOURS = {"ardupilot": ARDUPILOT, "px4": PX4}


def flavour_for(scenario: Scenario) -> Flavour:
    return FLAVOURS[scenario.vehicle.autopilot]


def _or(value: float, default: float) -> float:
    return default if math.isnan(value) else value


def ekf_ready_s(scenario: Scenario) -> float:
    return _or(scenario.vehicle.ekf_ready_s, flavour_for(scenario).default_ekf_ready_s)


def vision_sigma_m(scenario: Scenario) -> float:
    return _or(scenario.vision.sigma_m, flavour_for(scenario).vision_sigma_m)


def vision_delay_s(scenario: Scenario) -> float:
    return _or(scenario.vision.delay_s, flavour_for(scenario).vision_delay_s)


def ardupilot_params(scenario: Scenario) -> dict[str, float]:
    """The parameters a ground station reads, in ArduPilot's units, with the scenario's
    values (PARAM_SET: vlcli.sim.vehicle.PARAM_FIELDS change the behaviour)."""
    from vlcli.sim.vehicle import Params

    v, rf = scenario.vehicle, scenario.rangefinder
    p = Params()
    psc = p.psc
    gps = v.gps
    return {
        "SYSID_THISMAV": 1.0, "SYSID_MYGCS": 255.0, "FRAME_CLASS": 1.0,
        "FRAME_TYPE": 1.0, "ARMING_CHECK": 1.0, "FENCE_ENABLE": 0.0, "BATT_MONITOR": 4.0,
        "ANGLE_MAX": psc.angle_max_deg * 100, "DISARM_DELAY": v.disarm_delay_s,
        "LAND_SPEED": v.land_speed_mps * 100, "LAND_SPEED_HIGH": v.land_speed_high_mps * 100,
        "LAND_ALT_LOW": v.land_alt_low_m * 100, "RTL_ALT": v.rtl_alt_m * 100,
        "WPNAV_SPEED": psc.speed_xy_mps * 100, "WPNAV_ACCEL": psc.accel_xy_mps2 * 100,
        "WPNAV_SPEED_UP": psc.speed_up_mps * 100, "WPNAV_SPEED_DN": psc.speed_down_mps * 100,
        "WPNAV_ACCEL_Z": psc.accel_z_mps2 * 100, "PSC_JERK_XY": psc.jerk_xy_mps3,
        "PSC_JERK_Z": psc.jerk_z_mps3, "PSC_POSXY_P": psc.pos_xy_p, "PSC_VELXY_P": psc.vel_xy_p,
        "PSC_VELXY_I": psc.vel_xy_i, "PSC_VELXY_D": psc.vel_xy_d, "PSC_POSZ_P": psc.pos_z_p,
        "PSC_VELZ_P": psc.vel_z_p, "PSC_ACCZ_P": psc.accel_z_p, "PSC_ACCZ_I": psc.accel_z_i,
        "MOT_SPOOL_TIME": p.spool_time_s, "TKOFF_SLEW_TIME": p.takeoff_slew_s,
        "PLND_ENABLED": float(v.plnd_enabled), "PLND_TYPE": 1.0,
        "PLND_EST_TYPE": float(v.plnd_est_type), "PLND_LAG": v.plnd_lag_s,
        "PLND_XY_DIST_MAX": v.plnd_xy_dist_max_m, "PLND_STRICT": float(v.plnd_strict),
        "PLND_RET_MAX": float(v.plnd_ret_max), "PLND_TIMEOUT": v.plnd_timeout_s,
        "PLND_ALT_MIN": v.plnd_alt_min_m, "PLND_ALT_MAX": v.plnd_alt_max_m,
        "PLND_ORIENT": 25.0, "PLND_OPTIONS": float(v.plnd_options),
        "RNGFND1_TYPE": 10.0 if rf.enabled else 0.0, "RNGFND1_ORIENT": 25.0,
        "RNGFND1_MIN_CM": rf.min_m * 100, "RNGFND1_MAX_CM": rf.max_m * 100,
        # GPS-denied: no GPS, MAVLink vision (VISO_TYPE 1) as EKF3's horizontal source (6)
        "GPS1_TYPE": 1.0 if gps else 0.0, "VISO_TYPE": 0.0 if gps else 1.0,
        "VISO_POS_M_NSE": vision_sigma_m(scenario),
        "VISO_DELAY_MS": vision_delay_s(scenario) * 1000,
        "EK3_SRC1_POSXY": 3.0 if gps else 6.0, "EK3_SRC1_VELXY": 3.0 if gps else 6.0,
        "EK3_SRC1_POSZ": 1.0, "EK3_SRC1_VELZ": 3.0 if gps else 0.0, "EK3_SRC1_YAW": 1.0,
        "SIM_WIND_SPD": scenario.wind.speed_mps, "SIM_WIND_DIR": scenario.wind.from_deg,
        "SIM_WIND_TURB": scenario.wind.gust_mps,
    }


def px4_params(scenario: Scenario) -> dict[str, float]:
    """PX4 v1.15's names and defaults for what the simulated vehicle does (PARAM_SET:
    vlcli.sim.px4.PX4_PARAM_FIELDS change the behaviour)."""
    from vlcli.sim.px4 import Px4Params

    v, rf, p = scenario.vehicle, scenario.rangefinder, Px4Params()
    gps = v.gps
    return {
        "MAV_SYS_ID": 1, "SYS_AUTOSTART": 10040,  # SIH quadcopter
        "PLD_BTOUT": p.pld_btout_s, "PLD_HACC_RAD": p.pld_hacc_rad_m,
        "PLD_FAPPR_ALT": p.pld_fappr_alt_m, "PLD_SRCH_ALT": p.pld_srch_alt_m,
        "PLD_SRCH_TOUT": p.pld_srch_tout_s, "PLD_MAX_SRCH": p.pld_max_srch,
        "LTEST_MODE": v.ltest_mode, "LTEST_ACC_UNC": 10.0, "LTEST_MEAS_UNC": 0.005,
        "LTEST_POS_UNC_IN": 0.1, "LTEST_VEL_UNC_IN": 0.1, "LTEST_SCALE_X": 1.0,
        "LTEST_SCALE_Y": 1.0, "LTEST_SENS_ROT": 2,
        "MPC_LAND_SPEED": p.mpc_land_speed_mps, "MPC_LAND_ALT1": p.mpc_land_alt1_m,
        "MPC_LAND_ALT2": p.mpc_land_alt2_m, "MPC_LAND_ALT3": p.mpc_land_alt3_m,
        "MPC_LAND_CRWL": p.mpc_land_crwl_mps, "MPC_Z_V_AUTO_DN": p.mpc_z_v_auto_dn_mps,
        "MPC_XY_CRUISE": p.mpc_xy_cruise_mps, "MPC_ACC_HOR": p.mpc_acc_hor_mps2,
        "MIS_TAKEOFF_ALT": p.mis_takeoff_alt_m, "NAV_ACC_RAD": p.nav_acc_rad_m,
        "NAV_MC_ALT_RAD": p.nav_mc_alt_rad_m,
        "COM_OF_LOSS_T": p.com_of_loss_t_s, "COM_OBL_RC_ACT": 0,
        "COM_DISARM_LAND": p.com_disarm_land_s, "COM_DISARM_PRFLT": v.disarm_delay_s,
        "RTL_RETURN_ALT": v.rtl_alt_m, "RTL_TYPE": 0,
        "EKF2_GPS_CTRL": 7 if gps else 0, "EKF2_EV_CTRL": 0 if gps else 15,
        "EKF2_HGT_REF": 1 if gps else 3, "EKF2_EVP_NOISE": vision_sigma_m(scenario),
        "EKF2_EV_DELAY": vision_delay_s(scenario) * 1000,
        "SENS_EN_SF1XX": 0, "EKF2_RNG_CTRL": 1 if rf.enabled else 0,
    }
