"""What vl leaves the vehicle doing when its landing loop cannot go on (pure).

An internal error (an exception in a plugin, the controller, the recorder) or a signal
(Ctrl-C, SIGTERM) ends vl's control the way a loss or a pilot's abort does: vl stops
commanding and leaves the vehicle in a mode the autopilot flies by itself. Above the final
height that is a hold (ArduPilot LOITER, PX4 AUTO.LOITER), which needs no setpoint from vl; in
the final metre an internal error lets the autopilot land straight down (LAND), as a lost
target does there, while a signal is the pilot's abort and holds. A mode the pilot chose
(with ``--engage auto``, every mode but vl's take-off) stays; with ``--vision-position`` vl's
position stream ends with vl, so the hold is the autopilot's LAND. Where vl was flying
setpoints (GUIDED, OFFBOARD) a zero-velocity setpoint goes first, so no descending setpoint
stays in place while the mode changes.
"""

from __future__ import annotations

from dataclasses import dataclass

from vlcli.land import machine as sm
from vlcli.mavlink.modes import GUIDED, LOITER, PX4_LOITER, PX4_OFFBOARD

INTERNAL_ERROR, SIGNAL = "internal_error", "signal"
ABORT = "abort"  # asked for (the web view's ABORT): a signal's stop, the pilot's abort


@dataclass(frozen=True)
class StopPlan:
    mode: int | None  # the mode to switch to; None: the mode stays as it is
    zero_velocity: bool  # a zero-velocity setpoint first
    says: str  # what happens, as the pilot reads it ("{mode}" is the mode's name)


def plan(cause: str, state: str, *, mode: int | None, vl_has_mode: bool, armed: bool,
         flavour, vision_position: bool = False) -> StopPlan:
    """The stop for ``cause`` (:data:`INTERNAL_ERROR`, :data:`SIGNAL` or :data:`ABORT`) in
    machine ``state``;
    ``mode`` is the vehicle's mode now, ``vl_has_mode`` whether vl put it there."""
    name = flavour.mode_name(mode)
    if state in sm.TERMINAL:
        return StopPlan(None, False, "vl had already stopped commanding")
    if not armed:
        return StopPlan(None, False, "the vehicle is not armed; nothing was commanded")
    if state == sm.LINK_LOST:
        return StopPlan(None, False, "the link is lost, nothing can be sent: the autopilot's "
                        "LAND and failsafes carry on")
    setpoints = mode in (PX4_OFFBOARD if flavour.is_px4 else GUIDED,)
    if not vl_has_mode:
        return StopPlan(None, False, f"vl sends nothing more; the pilot's {name} stays")
    land = flavour.land_mode
    if state == sm.LANDED:
        if setpoints:
            return StopPlan(land, True, f"on the ground: {flavour.mode_name(land)}, which "
                            "disarms")
        return StopPlan(None, False, f"on the ground: {name} disarms")
    if state == sm.FINAL and cause == INTERNAL_ERROR or vision_position:
        why = "below the final height" if state == sm.FINAL and cause == INTERNAL_ERROR else \
            "vl's vision position ends with vl"
        if mode == land:
            return StopPlan(None, False, f"{why}: {name} lands straight down")
        return StopPlan(land, setpoints, f"{why}: {flavour.mode_name(land)}, straight down")
    hold = PX4_LOITER if flavour.is_px4 else LOITER
    return StopPlan(hold, setpoints, f"vl stops commanding: {flavour.mode_name(hold)} holds "
                    "position; the pilot takes over")
