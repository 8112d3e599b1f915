"""Reading the autopilot's parameters over the link (PARAM_REQUEST_READ -> PARAM_VALUE)."""

from __future__ import annotations

from vlcli.land.clock import wait_until
from vlcli.mavlink.dialect import mavlink

mav = mavlink()


def read_params(link, clock, names, *, timeout_s: float = 2.0) -> dict[str, float | None]:
    """The values of ``names``; ``None`` for those the autopilot did not answer (ArduPilot
    says nothing about a parameter it does not have)."""
    got: dict[str, float] = {}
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
                got[pid.rstrip("\x00")] = float(item.msg.param_value)
            return all(n in got for n in names)

        ask(names)
        if not wait_until(clock, collect, timeout_s / 2):
            ask([n for n in names if n not in got])
            wait_until(clock, collect, timeout_s / 2)
    finally:
        link.unsubscribe(sub)
    return {n: got.get(n) for n in names}
