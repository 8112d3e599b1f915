"""Reading the autopilot's parameters over the link (PARAM_REQUEST_READ -> PARAM_VALUE)."""

from __future__ import annotations

import struct

from vlcli.errors import VlError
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


def read_params(link, clock, names, *, timeout_s: float = 3.0,
                tries: int = 3) -> dict[str, float | None]:
    """The values of ``names``; ``None`` for a parameter the autopilot does not have.

    Each unanswered name is asked again up to ``tries`` times over ``timeout_s``, with the
    first parameter by index as a probe every firmware answers. A name counts as absent when
    the autopilot answered other requests but never this one (ArduPilot says nothing about a
    parameter it lacks) or said so with PARAM_ERROR (MAV_PARAM_ERROR_DOES_NOT_EXIST). A
    vehicle that answers nothing at all is a link or parameter-protocol problem, not a missing
    parameter: :class:`VlError`."""
    got: dict[str, float] = {}
    absent: set[str] = set()
    heard = [False]  # any PARAM_VALUE or PARAM_ERROR at all
    bytewise = getattr(link, "autopilot", None) == PX4
    sub = link.subscribe("PARAM_VALUE", "PARAM_ERROR", maxlen=500)
    system, component = link.target_system, link.target_component
    try:
        def ask(which) -> None:
            for name in which:
                link.send(mav.MAVLink_param_request_read_message(system, component,
                                                                 name.encode(), -1))
            if not heard[0]:
                link.send(mav.MAVLink_param_request_read_message(system, component, b"", 0))

        def collect() -> bool:
            for item in sub.drain():
                msg = item.msg
                heard[0] = True
                pid = _name(msg.param_id)
                if msg.get_type() == "PARAM_ERROR":
                    if msg.error == mav.MAV_PARAM_ERROR_DOES_NOT_EXIST:
                        absent.add(pid)
                else:
                    got[pid] = param_value(msg, bytewise)
            return all(n in got or n in absent for n in names)

        for _ in range(max(1, tries)):
            ask([n for n in names if n not in got and n not in absent])
            if wait_until(clock, collect, timeout_s / max(1, tries)):
                break
    finally:
        link.unsubscribe(sub)
    if not heard[0]:
        raise VlError(f"the autopilot answered none of {tries} rounds of parameter requests "
                      f"(PARAM_REQUEST_READ) in {timeout_s:g} s though it sends heartbeats: no "
                      "answer, a link or parameter-protocol problem (a one-way link, a router "
                      "or a --device that drops PARAM_*, the wrong system id?), not a missing "
                      "parameter")
    return {n: got.get(n) for n in names}


def _name(pid) -> str:
    pid = pid.decode(errors="replace") if isinstance(pid, bytes) else pid
    return pid.rstrip("\x00")
