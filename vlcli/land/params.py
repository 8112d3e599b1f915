"""Reading the autopilot's parameters over the link (PARAM_REQUEST_READ -> PARAM_VALUE)."""

from __future__ import annotations

import struct

from vlcli.land.clock import wait_until
from vlcli.mavlink.dialect import mavlink

mav = mavlink()
PX4 = 12
INT_TYPES = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}  # MAV_PARAM_TYPE_*


def param_value(msg, bytewise: bool) -> float:
    """PARAM_VALUE's value: PX4 sends integer parameters bytewise in the float (its
    MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), ArduPilot as the number itself."""
    value = float(msg.param_value)
    fmt = INT_TYPES.get(int(msg.param_type))
    if not bytewise or fmt is None:
        return value
    raw = struct.pack("<f", value)
    return float(struct.unpack(fmt, raw[:struct.calcsize(fmt)])[0])


def read_params(link, clock, names, *, timeout_s: float = 2.0) -> dict[str, float | None]:
    """The values of ``names``; ``None`` for those the autopilot did not answer (ArduPilot
    says nothing about a parameter it does not have)."""
    got: dict[str, float] = {}
    bytewise = getattr(link, "autopilot", None) == PX4
    sub = link.subscribe("PARAM_VALUE", maxlen=500)
    try:
        def ask(which):
            system, component = link.target_system, link.target_component
            for name in which:
                link.send(mav.MAVLink_param_request_read_message(system, component,
                                                                 name.encode(), -1))

        def collect() -> bool:
            for item in sub.drain():
                pid = item.msg.param_id
                pid = pid.decode(errors="replace") if isinstance(pid, bytes) else pid
                got[pid.rstrip("\x00")] = param_value(item.msg, bytewise)
            return all(n in got for n in names)

        ask(names)
        if not wait_until(clock, collect, timeout_s / 2):
            ask([n for n in names if n not in got])
            wait_until(clock, collect, timeout_s / 2)
    finally:
        link.unsubscribe(sub)
    return {n: got.get(n) for n in names}
