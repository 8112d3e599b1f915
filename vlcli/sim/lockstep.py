"""Lockstep: the simulation advances only as far as its one in-process client allows.

``vl land --sim`` runs the simulator and the landing loop in one process. For the result not to
depend on the machine or ``--speedup``, the loop decides how far simulated time may run
(:meth:`Lockstep.advance_to`) and the simulator pauses there until every byte the client has sent
has been read and handled, while the client waits until it has read every byte the simulator
wrote before pausing. Frames, telemetry and commands then meet at the same simulated times
whatever the wall clock does. Commands sent while the simulator is paused are handled at once
(their acks go out during the pause), so a client may wait for an ack without advancing time.

Not covered: bytes the simulator writes as garbage may leave the client's parser waiting for a
packet that never completes; the wait then ends after ``settle_timeout_s`` of wall time.
"""

from __future__ import annotations

import threading
import time

EPS_S = 1e-9


class LockstepTimeout(RuntimeError):
    """The simulator did not reach the allowed time (stopped or stuck)."""


class Lockstep:
    def __init__(self, *, settle_timeout_s: float = 0.2, stall_timeout_s: float = 30.0):
        self._cv = threading.Condition()
        self.allowed_s = 0.0
        self.need_rx_bytes = 0  # the simulator may not step before reading this many bytes
        self.sim_t_s = 0.0
        self.tx_bytes = 0  # what the simulator has written to the client, at the last pause
        self.paused = False
        self.closed = False
        self.settle_timeout_s = settle_timeout_s
        self.stall_timeout_s = stall_timeout_s

    # --- the client's side ---

    def advance_to(self, t_s: float, *, sent_bytes: int, received_bytes) -> None:
        """Let the simulator run to ``t_s`` (after reading ``sent_bytes`` from the client) and
        wait until it has, and until ``received_bytes()`` has caught up with what it wrote."""
        with self._cv:
            if t_s > self.allowed_s:
                self.allowed_s = t_s
            self.need_rx_bytes = max(self.need_rx_bytes, sent_bytes)
            self.paused = False
            self._cv.notify_all()
            deadline = time.monotonic() + self.stall_timeout_s
            while not (self.closed or (self.paused and self.sim_t_s + EPS_S >= self.allowed_s)):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise LockstepTimeout(f"the simulator did not reach t = {t_s:.3f} s")
                self._cv.wait(min(remaining, 0.05))
            tx = self.tx_bytes
        settle = time.monotonic() + self.settle_timeout_s
        while received_bytes() < tx and time.monotonic() < settle:
            time.sleep(0.0002)

    def close(self) -> None:
        """Release the simulator: it runs freely from now on."""
        with self._cv:
            self.closed = True
            self._cv.notify_all()

    # --- the simulator's side ---

    def may_step(self, t_next_s: float, rx_bytes: int) -> bool:
        with self._cv:
            return self.closed or (t_next_s <= self.allowed_s + EPS_S
                                   and rx_bytes >= self.need_rx_bytes)

    def pause(self, t_s: float, tx_bytes: int, wait_s: float) -> None:
        """The simulator cannot step: publish where it is and wait a little for the client."""
        with self._cv:
            self.sim_t_s = t_s
            self.tx_bytes = tx_bytes
            self.paused = True
            self._cv.notify_all()
            self._cv.wait(wait_s)

    def stepped(self, t_s: float) -> None:
        with self._cv:
            self.sim_t_s = t_s
