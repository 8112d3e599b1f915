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


def _v(value) -> str:
    return "absent" if value is None else f"{value:g}"
