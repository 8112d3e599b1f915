"""Which autopilot vl lands with, the modes each strategy uses there, and the parameters that
must be right before anything flies (each wrong one named in one InputError, exit 2).

ArduPilot: precland lands in LAND (its precision landing), servo flies GUIDED velocity
setpoints, a hold is GUIDED with a position target. PX4: precland engages AUTO.PRECLAND
(MAV_CMD_DO_SET_MODE(1, 4, 9)) on LANDING_TARGET in MAV_FRAME_LOCAL_NED, servo flies OFFBOARD
with its setpoint stream started before the switch (as PX4 requires), a precland hold is
AUTO.LOITER (PX4's own search climbs), a servo hold is OFFBOARD position setpoints.
"""

from __future__ import annotations

from dataclasses import dataclass

from vlcli.errors import InputError
from vlcli.mavlink import modes as m

AUTOPILOTS = ("auto", "ardupilot", "px4")
NAMES = {m.ARDUPILOT: "ardupilot", m.PX4: "px4"}


@dataclass(frozen=True)
class Flavour:
    name: str
    autopilot: int
    landing_mode: int  # the mode vl lands in for the strategy
    hold_mode: int  # a hold after a loss
    land_mode: int  # the autopilot's plain landing (servo's last resort, below 1 m)
    hold_takes_setpoints: bool  # the hold is flown on vl's position setpoints
    search_mode: int  # where a search climbs, on vl's position setpoints

    @property
    def is_px4(self) -> bool:
        return self.autopilot == m.PX4

    def mode_name(self, custom_mode: int | None) -> str:
        return "?" if custom_mode is None else m.mode_name(custom_mode, self.autopilot)


def flavour(autopilot: int, by_velocity: bool) -> Flavour:
    if autopilot == m.PX4:
        if by_velocity:
            return Flavour("px4", m.PX4, m.PX4_OFFBOARD, m.PX4_OFFBOARD, m.PX4_LAND, True,
                           m.PX4_OFFBOARD)
        return Flavour("px4", m.PX4, m.PX4_PRECLAND, m.PX4_LOITER, m.PX4_LAND, False,
                       m.PX4_OFFBOARD)
    landing = m.GUIDED if by_velocity else m.LAND
    return Flavour("ardupilot", m.ARDUPILOT, landing, m.GUIDED, m.LAND, True, m.GUIDED)


def resolve(asked: str, heartbeat_autopilot: int | None, device: str = "") -> int:
    """The autopilot from the heartbeat, checked against ``--autopilot``."""
    if asked not in AUTOPILOTS:
        raise InputError(f"{asked!r} is not one of {', '.join(AUTOPILOTS)}", field="--autopilot")
    seen = NAMES.get(heartbeat_autopilot)
    if seen is None:
        raise InputError(f"the vehicle's heartbeat names autopilot {heartbeat_autopilot}, "
                         "neither ArduPilot (3) nor PX4 (12): vl lands with those only",
                         field=f"--device {device}" if device else "--autopilot")
    if asked != "auto" and asked != seen:
        raise InputError(f"--autopilot {asked}, but the vehicle's heartbeat says {seen}",
                         field="--autopilot")
    return heartbeat_autopilot


def param_names(autopilot: int, strategy_by_velocity: bool, vision: bool) -> tuple[str, ...]:
    if autopilot == m.PX4:
        names = () if strategy_by_velocity else PX4_PRECLAND_PARAMS
        return names + (("EKF2_EV_CTRL", "EKF2_HGT_REF", "EKF2_GPS_CTRL") if vision else ())
    return ("VISO_TYPE", "EK3_SRC1_POSXY", "EK3_SRC1_VELXY", "EK3_SRC1_YAW") if vision else ()


PX4_PRECLAND_PARAMS = ("PLD_BTOUT", "PLD_HACC_RAD", "PLD_FAPPR_ALT", "PLD_SRCH_ALT",
                       "PLD_SRCH_TOUT", "PLD_MAX_SRCH", "LTEST_MODE")


def check_px4_precland(params: dict[str, float | None], device: str = "") -> list[str]:
    """Refuse unless PX4 has precision landing (the PLD_* parameters come with the precland
    flight task; LTEST_* with the landing-target estimator); returns notes for the pilot."""
    where = f"--device {device}" if device else None
    missing = [n for n in PX4_PRECLAND_PARAMS if params.get(n) is None]
    if missing:
        raise InputError(f"PX4 has no {', '.join(missing)}: its firmware lacks precision "
                         "landing (AUTO.PRECLAND and the landing_target_estimator module)",
                         field=where)
    notes = [f"PX4 precision landing: PLD_HACC_RAD={params['PLD_HACC_RAD']:g} m, "
             f"PLD_BTOUT={params['PLD_BTOUT']:g} s, PLD_SRCH_ALT={params['PLD_SRCH_ALT']:g} m"]
    return notes


def check_vision(autopilot: int, params: dict[str, float | None], device: str = "") -> None:
    """--vision-position needs the autopilot's EKF to take external vision as its horizontal
    position."""
    where = f"--device {device}" if device else "--vision-position"
    if autopilot == m.PX4:
        ev = params.get("EKF2_EV_CTRL")
        if ev is None or not int(ev) & 1:
            raise InputError(f"--vision-position: PX4's EKF2_EV_CTRL={_v(ev)} does not fuse "
                             "external vision horizontal position (bit 0): set EKF2_EV_CTRL=15 "
                             "(position, height, velocity, yaw) or at least 1", field=where)
        return
    wrong = []
    if params.get("VISO_TYPE") is None or int(params["VISO_TYPE"]) == 0:
        wrong.append(f"VISO_TYPE={_v(params.get('VISO_TYPE'))} (set 1, MAVLink)")
    if params.get("EK3_SRC1_POSXY") is None or int(params["EK3_SRC1_POSXY"]) != 6:
        wrong.append(f"EK3_SRC1_POSXY={_v(params.get('EK3_SRC1_POSXY'))} (set 6, ExternalNav)")
    if wrong:
        raise InputError("--vision-position: ArduPilot does not take vision as its position: "
                         + "; ".join(wrong) + " (reboot after)", field=where)


# A moving pad (docs/land.md, "moving pad"). ArduPilot: AC_PrecLand feeds the target's
# velocity to the position controller only with PLND_OPTIONS bit 0 (PLND_OPTION_MOVING_TARGET)
# and its Kalman filter (PLND_EST_TYPE 1; the raw estimator gives no velocity); GUIDED and LAND
# fly at most WPNAV_SPEED (cm/s). PX4: the landing-target estimator's LTEST_MODE 0 (Moving)
# lets the target move (1, Stationary, takes it as still and aids the vehicle's velocity with
# it); MPC_XY_VEL_MAX (m/s) is the fastest horizontal speed.
PLND_OPTION_MOVING_TARGET = 1
SPEED_PARAMS = {m.ARDUPILOT: ("WPNAV_SPEED", 0.01), m.PX4: ("MPC_XY_VEL_MAX", 1.0)}


def speed_param(autopilot: int) -> str:
    return SPEED_PARAMS[m.PX4 if autopilot == m.PX4 else m.ARDUPILOT][0]


def moving_pad_param_names(autopilot: int, by_velocity: bool, speed: bool) -> tuple[str, ...]:
    """What ``--moving-pad`` reads beyond the strategy's own: the moving-target setting
    (precland on ArduPilot; PX4's LTEST_MODE is among its precland parameters already) and,
    with ``speed``, the maximum horizontal speed."""
    names = ("PLND_OPTIONS",) if autopilot != m.PX4 and not by_velocity else ()
    return names + ((speed_param(autopilot),) if speed else ())


def check_moving_pad(autopilot: int, by_velocity: bool, params: dict[str, float | None],
                     device: str = "") -> None:
    """Refuse ``--moving-pad`` with precland unless the autopilot lets its target move,
    naming the parameter to set."""
    if by_velocity:
        return  # vl flies the chase itself: nothing of the autopilot's to set
    where = f"--device {device}" if device else "--moving-pad"
    if autopilot == m.PX4:
        mode = params.get("LTEST_MODE")
        if mode is not None and int(mode) != 0:
            raise InputError(f"--moving-pad: LTEST_MODE is {int(mode)} (Stationary): PX4's "
                             "landing-target estimator takes the target as still; set "
                             "LTEST_MODE=0 (Moving) for a moving pad", field=where)
        return
    options = params.get("PLND_OPTIONS")
    if options is None:
        raise InputError("--moving-pad: the autopilot has no PLND_OPTIONS: its precision "
                         "landing cannot follow a moving target (update ArduCopter), or use "
                         "--strategy servo", field=where)
    if not int(options) & PLND_OPTION_MOVING_TARGET:
        raise InputError(f"--moving-pad: PLND_OPTIONS is {int(options)}: set bit 0 "
                         f"(PLND_OPTIONS={int(options) | PLND_OPTION_MOVING_TARGET}) for a "
                         "moving pad (ArduPilot then flies with the target's velocity)",
                         field=where)
    est = params.get("PLND_EST_TYPE")
    if est is not None and int(est) != 1:
        raise InputError(f"--moving-pad: PLND_EST_TYPE is {int(est)} (raw sensor): ArduPilot "
                         "estimates the target's velocity only with its Kalman filter; set "
                         "PLND_EST_TYPE=1", field=where)


def max_speed_mps(autopilot: int, params: dict[str, float | None]) -> tuple[float, str] | None:
    """The vehicle's maximum horizontal speed from its parameters, m/s, with its source."""
    name, scale = SPEED_PARAMS[m.PX4 if autopilot == m.PX4 else m.ARDUPILOT]
    value = params.get(name)
    if value is None or not value > 0:
        return None
    return float(value) * scale, name


def _v(value) -> str:
    return "absent" if value is None else f"{value:g}"
