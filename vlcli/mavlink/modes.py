"""ArduPilot Copter flight modes: the custom_mode numbers in HEARTBEAT and DO_SET_MODE."""

from __future__ import annotations

from vlcli.errors import InputError
from vlcli.mavlink.dialect import mavutil

STABILIZE, GUIDED, LOITER, RTL, LAND = 0, 4, 5, 6, 9

# ArduCopter's Mode::Number, as pymavlink knows it.
COPTER_MODES: dict[int, str] = dict(mavutil().mode_mapping_acm)
MODE_NUMBERS = {name: number for number, name in COPTER_MODES.items()}


def mode_name(custom_mode: int) -> str:
    return COPTER_MODES.get(int(custom_mode), f"MODE({int(custom_mode)})")


def mode_number(mode: str | int, *, field: str = "mode") -> int:
    """A Copter mode given by name (``guided``, ``LAND``) or number."""
    if isinstance(mode, int):
        return mode
    text = str(mode).strip().upper()
    if text.isdigit():
        return int(text)
    if text not in MODE_NUMBERS:
        raise InputError(f"unknown Copter mode {mode!r} (known: {', '.join(MODE_NUMBERS)})",
                         field=field)
    return MODE_NUMBERS[text]
