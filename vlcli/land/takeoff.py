"""Arming and taking off, only when told to (``--arm --takeoff``): the vehicle's readiness
first (its pre-arm checks as SYS_STATUS reports them, its STATUSTEXTs shown meanwhile), then
the arming, then the take-off as each autopilot takes the command.

- ArduPilot: GUIDED, arm, MAV_CMD_NAV_TAKEOFF with param7 the height above home.
- PX4: AUTO.LOITER, arm, MAV_CMD_NAV_TAKEOFF as MAVSDK sends it: params 1-6 NaN ("keep the
  default": the navigator takes off where the vehicle is; a finite param5/param6 is a latitude
  and longitude to fly to, and 0, 0 is a point in the Gulf of Guinea), param7 the *AMSL*
  altitude, HOME_POSITION's altitude plus the height (without a valid home PX4 climbs to
  MIS_TAKEOFF_ALT). Commander switches to AUTO.TAKEOFF; once up, PX4 holds in AUTO.LOITER.
  PX4 disarms by itself COM_DISARM_PRFLT (10 s) after an arming without a take-off, so the
  command follows the arming at once; "Arming denied: Resolve system health failures first"
  while its estimator settles (~35 s after boot) is waited out, not fought.
"""

from __future__ import annotations

import math
import time

from vlcli.errors import VlError
from vlcli.land.clock import wait_until
from vlcli.mavlink.dialect import mavlink
from vlcli.mavlink.modes import GUIDED, PX4_LOITER, PX4_TAKEOFF

mav = mavlink()

PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK
ARM_RETRY_S = 2.0
NO_SYS_STATUS_S = 3.0  # a vehicle that sends no SYS_STATUS: arm without its word
HOME_WAIT_S = 3.0


def result_name(result: int) -> str:
    entry = mav.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else str(result)


def prearm_ok(link, px4: bool) -> bool | None:
    """SYS_STATUS's pre-arm check bit: True passing, False failing, None not reported. PX4 sets
    only its health bit (streams/SYS_STATUS.hpp: can_arm), ArduPilot present, enabled and
    health."""
    got = link.last("SYS_STATUS")
    if got is None or not (px4 or got.msg.onboard_control_sensors_present & PREARM):
        return None
    return bool(got.msg.onboard_control_sensors_health & PREARM)


class Takeoff:
    """One arming and take-off for :class:`vlcli.land.runner.Runner` (its link, clock,
    reporting and pilot guard)."""

    def __init__(self, runner):
        self.r = runner
        self.link = runner.link
        self.clock = runner.clock
        self.timeout_s = runner.opt.ready_timeout_s

    def _wait(self, predicate, timeout_s: float) -> bool:
        def step() -> bool:
            self.r._pump()
            self.r._relay_statustexts()
            return predicate()

        return wait_until(self.clock, step, timeout_s)

    def _why(self, since_s: float | None = None) -> str:
        return self.r._last_statustext(since_s)

    def run(self, alt: float) -> None:
        r, link = self.r, self.link
        px4 = r.flavour.is_px4
        r._event("info", f"arming in {'AUTO.LOITER' if px4 else 'GUIDED'} and taking off to "
                 f"{alt:g} m (asked to)")
        r._set_mode_blocking(PX4_LOITER if px4 else GUIDED)
        self.wait_ready()
        amsl = self._ground_amsl_m() if px4 else None  # before arming: the take-off follows it
        self.arm()
        tel = link.telemetry
        home_d = tel().local_position.z_m if tel().local_position else 0.0
        if px4:
            param7 = math.nan if amsl is None else amsl + alt
            if amsl is None:
                r._event("info", "no HOME_POSITION or GLOBAL_POSITION_INT from PX4: it climbs "
                         "to its MIS_TAKEOFF_ALT")
            else:
                r._event("info", f"take-off to {param7:.2f} m AMSL (home {amsl:.2f} m + "
                         f"{alt:g} m), NAV_TAKEOFF as PX4 takes it")
            sent_s = time.monotonic()
            link.command_long(mav.MAV_CMD_NAV_TAKEOFF, *([math.nan] * 6), param7, wait_s=None)
        else:
            sent_s = time.monotonic()
            link.takeoff(alt, wait_s=None)
        allowed = (PX4_TAKEOFF, PX4_LOITER) if px4 else (GUIDED,)

        def up() -> bool:
            r._guard_pilot(allowed)
            ack = link.last_ack(mav.MAV_CMD_NAV_TAKEOFF)
            if ack is not None and ack.t_s >= sent_s and ack.msg.result not in (
                    mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_IN_PROGRESS):
                raise VlError(f"the autopilot refused the take-off "
                              f"({result_name(ack.msg.result)})" + self._why(sent_s))
            if not tel().armed:
                raise VlError(f"the vehicle disarmed before reaching {alt:g} m"
                              + self._why(sent_s))
            lp = tel().local_position
            done = lp is not None and home_d - lp.z_m >= alt - 0.3
            return done and (not px4 or r._mode() == PX4_LOITER)  # PX4: takeoff complete

        if not self._wait(up, 30.0 + alt):
            raise VlError(f"the vehicle did not reach {alt:g} m" + self._why(sent_s))

    def wait_ready(self) -> None:
        """Until the pre-arm checks pass (within ``ready_timeout_s``), the vehicle's messages
        shown meanwhile; a vehicle that reports no pre-arm state is armed without its word."""
        t0 = self.clock.now_s()

        def ready() -> bool:
            if self.link.telemetry().armed:
                return True
            state = prearm_ok(self.link, self.r.flavour.is_px4)
            if state is None:
                return self.link.last("SYS_STATUS") is not None or \
                    self.clock.now_s() - t0 >= NO_SYS_STATUS_S
            return state

        if ready():
            return
        self.r._event("info", f"waiting for the vehicle to be ready to arm (its pre-arm checks, "
                      f"SYS_STATUS), at most {self.timeout_s:g} s (--ready-timeout-s); its "
                      "messages follow", phase="ready_wait")
        # one attempt now, for the vehicle's reason in words (PX4 says it only when asked)
        self.link.arm(wait_s=None)
        if not self._wait(ready, self.timeout_s):
            raise VlError(f"the vehicle was not ready to arm within {self.timeout_s:g} s "
                          "(its pre-arm checks fail)" + self._why())
        self.r._event("info", "the vehicle's pre-arm checks pass", phase="ready")

    def arm(self) -> None:
        link, tel = self.link, self.link.telemetry
        sent = [-math.inf, None]  # clock time, host time of the last attempt
        first = [None]
        refusals: list[str] = []

        def armed() -> bool:
            if tel().armed:
                return True
            ack = link.last_ack(mav.MAV_CMD_COMPONENT_ARM_DISARM)
            if sent[1] is not None and ack is not None and ack.t_s >= sent[1] and \
                    ack.msg.result != mav.MAV_RESULT_ACCEPTED and not refusals[-1:] == [
                        result_name(ack.msg.result)]:
                refusals.append(result_name(ack.msg.result))
            if self.clock.now_s() - sent[0] >= ARM_RETRY_S:
                link.arm(wait_s=None)
                sent[0], sent[1] = self.clock.now_s(), time.monotonic()
                first[0] = first[0] or sent[1]
            return False

        if not self._wait(armed, self.timeout_s):
            said = f" ({refusals[-1]})" if refusals else ""
            raise VlError(f"the autopilot refused to arm{said} within {self.timeout_s:g} s"
                          + self._why(first[0]))

    def _ground_amsl_m(self) -> float | None:
        """The ground's AMSL altitude: the home's (HOME_POSITION, asked for if none came; PX4
        sets it once it has a global position, again at arming, on the ground either way),
        else where the vehicle is now (GLOBAL_POSITION_INT), else None."""
        link = self.link
        if link.last("HOME_POSITION") is None:
            link.request_message("HOME_POSITION")
            self._wait(lambda: link.last("HOME_POSITION") is not None, HOME_WAIT_S)
        home = link.last("HOME_POSITION")
        if home is not None:
            return home.msg.altitude / 1000.0
        here = link.last("GLOBAL_POSITION_INT")
        return None if here is None else here.msg.alt / 1000.0
