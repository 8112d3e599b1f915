"""Both custom-mode encodings: ArduPilot's Copter mode numbers, PX4's main/sub mode packing."""

import pytest

from vlcli.errors import InputError
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.modes import (ARDUPILOT, PX4, custom_mode_from_params, mode_name, mode_number,
                                 px4_custom_mode, set_mode_params)
from vlcli.mavlink.telemetry import TelemetryStore

mav = mavlink()


def test_ardupilot_modes_by_name_and_number():
    assert mode_number("guided") == 4 and mode_number("LAND") == 9 and mode_number(5) == 5
    assert mode_name(9) == "LAND" and mode_name(4, ARDUPILOT) == "GUIDED"
    assert set_mode_params("LAND") == (1, 9, 0)
    assert custom_mode_from_params(1, 9, 0) == 9
    assert custom_mode_from_params(0, 9, 0) is None  # no custom-mode flag
    with pytest.raises(InputError, match="unknown Copter mode 'AUTO.PRECLAND'"):
        mode_number("AUTO.PRECLAND")


def test_px4_packs_main_mode_and_sub_mode():
    # px4_custom_mode.h: main_mode in byte 2, sub_mode in byte 3
    assert mode_number("AUTO.PRECLAND", autopilot=PX4) == 0x09040000
    assert mode_number("AUTO.LOITER", autopilot=PX4) == 0x03040000
    assert mode_number("hold", autopilot=PX4) == 0x03040000
    assert mode_number("AUTO.LAND", autopilot=PX4) == 0x06040000
    assert mode_number("AUTO.TAKEOFF", autopilot=PX4) == 0x02040000
    assert mode_number("POSCTL", autopilot=PX4) == 0x00030000
    assert mode_number("OFFBOARD", autopilot=PX4) == 0x00060000
    assert mode_number("MANUAL", autopilot=PX4) == 0x00010000
    assert set_mode_params("AUTO.PRECLAND", PX4) == (1, 4, 9)
    assert set_mode_params("OFFBOARD", PX4) == (1, 6, 0)
    assert set_mode_params(0x03040000, PX4) == (1, 4, 3)
    assert custom_mode_from_params(1, 4, 9, PX4) == 0x09040000
    assert mode_name(0x09040000, PX4) == "AUTO.PRECLAND"
    assert mode_name(0x00060000, PX4) == "OFFBOARD"
    assert mode_name(px4_custom_mode(4, 77), PX4) == "PX4(4.77)"
    assert mode_name(0x09040000 | 0x1234, PX4) == "AUTO.PRECLAND"  # reserved bits ignored
    with pytest.raises(InputError, match="unknown PX4 mode 'GUIDED'"):
        mode_number("GUIDED", autopilot=PX4)


def test_telemetry_names_the_mode_by_the_heartbeats_autopilot():
    store = TelemetryStore()
    store.update(mav.MAVLink_heartbeat_message(2, mav.MAV_AUTOPILOT_PX4, 129, 0x09040000, 4, 3),
                 t_s=1.0)
    assert store.snapshot().mode == "AUTO.PRECLAND" and store.snapshot().armed
    store.update(mav.MAVLink_heartbeat_message(2, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 9, 3, 3),
                 t_s=2.0)
    assert store.snapshot().mode == "LAND" and not store.snapshot().armed

