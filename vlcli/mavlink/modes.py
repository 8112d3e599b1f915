"""Flight modes as HEARTBEAT.custom_mode carries them, for ArduPilot Copter and for PX4.

ArduPilot: custom_mode is Copter's Mode::Number (GUIDED 4, LAND 9), set with
MAV_CMD_DO_SET_MODE(1, number). PX4 (commander/px4_custom_mode.h): custom_mode packs
``main_mode << 16 | sub_mode << 24`` (AUTO.PRECLAND = 4 << 16 | 9 << 24 = 0x09040000), set with
MAV_CMD_DO_SET_MODE(1, main, sub). Which encoding applies is the heartbeat's ``autopilot``
field (MAV_AUTOPILOT_ARDUPILOTMEGA 3, MAV_AUTOPILOT_PX4 12).
"""

from __future__ import annotations

from vlcli.errors import InputError
from vlcli.mavlink.dialect import mavutil

ARDUPILOT, PX4 = 3, 12  # MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4

STABILIZE, GUIDED, LOITER, RTL, LAND = 0, 4, 5, 6, 9

# ArduCopter's Mode::Number, as pymavlink knows it.
COPTER_MODES: dict[int, str] = dict(mavutil().mode_mapping_acm)
MODE_NUMBERS = {name: number for number, name in COPTER_MODES.items()}

# PX4_CUSTOM_MAIN_MODE and PX4_CUSTOM_SUB_MODE_AUTO / _POSCTL
PX4_MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6,
            "STABILIZED": 7, "RATTITUDE": 8, "TERMINATION": 9}
PX4_AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6,
                "RTGS": 7, "FOLLOW_TARGET": 8, "PRECLAND": 9, "VTOL_TAKEOFF": 10}
PX4_POSCTL_SUB = {"POSCTL": 0, "ORBIT": 1, "SLOW": 2}


def px4_custom_mode(main: int, sub: int = 0) -> int:
    return (int(main) & 0xFF) << 16 | (int(sub) & 0xFF) << 24


def px4_main_sub(custom_mode: int) -> tuple[int, int]:
    return (int(custom_mode) >> 16) & 0xFF, (int(custom_mode) >> 24) & 0xFF


def _px4_modes() -> dict[int, str]:
    modes = {px4_custom_mode(main): name for name, main in PX4_MAIN.items() if name != "AUTO"}
    modes.update({px4_custom_mode(PX4_MAIN["AUTO"], sub): f"AUTO.{name}"
                  for name, sub in PX4_AUTO_SUB.items()})
    modes.update({px4_custom_mode(PX4_MAIN["POSCTL"], sub): f"POSCTL.{name}"
                  for name, sub in PX4_POSCTL_SUB.items() if sub})
    return modes


PX4_MODES: dict[int, str] = _px4_modes()
PX4_MODE_NUMBERS = {name: number for number, name in PX4_MODES.items()}
PX4_MODE_NUMBERS["POSCTL.POSCTL"] = px4_custom_mode(PX4_MAIN["POSCTL"])
# The names QGroundControl shows, as aliases
PX4_ALIASES = {"HOLD": "AUTO.LOITER", "LOITER": "AUTO.LOITER", "LAND": "AUTO.LAND",
               "PRECLAND": "AUTO.PRECLAND", "TAKEOFF": "AUTO.TAKEOFF", "RTL": "AUTO.RTL",
               "RETURN": "AUTO.RTL", "MISSION": "AUTO.MISSION", "POSITION": "POSCTL",
               "ALTITUDE": "ALTCTL"}

PX4_POSCTL = PX4_MODE_NUMBERS["POSCTL"]
PX4_OFFBOARD = PX4_MODE_NUMBERS["OFFBOARD"]
PX4_LOITER = PX4_MODE_NUMBERS["AUTO.LOITER"]
PX4_LAND = PX4_MODE_NUMBERS["AUTO.LAND"]
PX4_PRECLAND = PX4_MODE_NUMBERS["AUTO.PRECLAND"]
PX4_TAKEOFF = PX4_MODE_NUMBERS["AUTO.TAKEOFF"]
PX4_RTL = PX4_MODE_NUMBERS["AUTO.RTL"]


def is_px4(autopilot: int | None) -> bool:
    return autopilot == PX4


def mode_name(custom_mode: int, autopilot: int | None = ARDUPILOT) -> str:
    """The mode's name in the heartbeat's encoding (ArduPilot unless ``autopilot`` is PX4)."""
    if is_px4(autopilot):
        main, sub = px4_main_sub(custom_mode)
        name = PX4_MODES.get(px4_custom_mode(main, sub))
        return name if name is not None else f"PX4({main}.{sub})"
    return COPTER_MODES.get(int(custom_mode), f"MODE({int(custom_mode)})")


def mode_number(mode: str | int, *, autopilot: int | None = ARDUPILOT,
                field: str = "mode") -> int:
    """The custom_mode of a mode given by name (``guided``, ``LAND``, ``AUTO.PRECLAND``) or
    number, in the ``autopilot``'s encoding."""
    if isinstance(mode, int):
        return mode
    text = str(mode).strip().upper()
    if text.isdigit():
        return int(text)
    if is_px4(autopilot):
        text = PX4_ALIASES.get(text, text)
        if text not in PX4_MODE_NUMBERS:
            known = ", ".join([*PX4_MODE_NUMBERS, *PX4_ALIASES])
            raise InputError(f"unknown PX4 mode {mode!r} (known: {known})", field=field)
        return PX4_MODE_NUMBERS[text]
    if text not in MODE_NUMBERS:
        raise InputError(f"unknown Copter mode {mode!r} (known: {', '.join(MODE_NUMBERS)})",
                         field=field)
    return MODE_NUMBERS[text]


def set_mode_params(mode: str | int, autopilot: int | None = ARDUPILOT) -> tuple[int, int, int]:
    """MAV_CMD_DO_SET_MODE's param1..3 for ``mode``: (1, number, 0) for ArduPilot, (1, main,
    sub) for PX4 (param1 1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)."""
    custom = mode_number(mode, autopilot=autopilot)
    if is_px4(autopilot):
        main, sub = px4_main_sub(custom)
        return 1, main, sub
    return 1, custom, 0


def custom_mode_from_params(param1: float, param2: float, param3: float,
                            autopilot: int | None = ARDUPILOT) -> int | None:
    """The custom_mode a DO_SET_MODE asks for, or ``None`` without the custom-mode flag."""
    if not int(param1) & 1:
        return None
    if is_px4(autopilot):
        return px4_custom_mode(int(round(param2)), int(round(param3)))
    return int(round(param2))
