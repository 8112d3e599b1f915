"""How time passes for the landing loop: the wall clock for a real vehicle, or the simulated
clock in lockstep with the built-in simulator (vlcli.sim.lockstep), where waiting *is* letting
the simulation run, so that results do not depend on the machine's speed."""

from __future__ import annotations

import math
import time

from vlcli.land import interrupt
from vlcli.sim.lockstep import Lockstep

TICK_S = 0.01  # the simulator's link tick


class WallClock:
    lockstep = False

    def now_s(self) -> float:
        return time.monotonic()

    def sleep(self, dt_s: float) -> None:
        time.sleep(max(0.0, dt_s))

    def charge(self, dt_s: float) -> None:
        """Processing time: on the wall clock it has passed already."""


class LockstepClock:
    lockstep = True

    def __init__(self, lockstep: Lockstep, link):
        self.ls = lockstep
        self.link = link

    def now_s(self) -> float:
        return self.ls.sim_t_s

    def sleep(self, dt_s: float) -> None:
        target = math.ceil((self.ls.sim_t_s + max(dt_s, TICK_S)) / TICK_S - 1e-6) * TICK_S
        self.ls.advance_to(target, sent_bytes=self.link.tx_bytes,
                           received_bytes=lambda: self.link.rx_bytes_handled)

    def charge(self, dt_s: float) -> None:
        """The pipeline's modelled time, charged to the simulated clock."""
        if dt_s > 0:
            self.sleep(dt_s)


def wait_until(clock, predicate, timeout_s: float, poll_s: float = TICK_S) -> bool:
    """Let time pass on ``clock`` until ``predicate()`` or ``timeout_s``; a signal noted
    meanwhile (vlcli.land.interrupt) ends the wait."""
    deadline = clock.now_s() + timeout_s
    while True:
        interrupt.check()
        if predicate():
            return True
        if clock.now_s() >= deadline:
            return False
        clock.sleep(poll_s)
