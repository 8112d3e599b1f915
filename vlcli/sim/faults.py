"""Link faults on demand, per endpoint and both ways, on the simulation clock (seeded).

- ``latency_s``: every packet is held this long before it is sent, or handled;
- ``packet_loss``: that fraction of packets vanish;
- ``dropout_at_s`` + ``dropout_s``: the link is dead (nothing in or out) for that window;
- ``garbage_hz``: bursts of 1-64 random bytes are written between packets, at that mean rate.

(The pilot's mode change at a time is a vehicle fault; the server applies it.)
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vlcli.sim.scenario import FaultsSection


class LinkFaults:
    def __init__(self, faults: FaultsSection, rng: np.random.Generator):
        self.faults = faults
        self.rng = rng
        self._out: deque[tuple[float, bytes]] = deque()
        self._in: deque[tuple[float, object]] = deque()
        self.dropped_out = 0
        self.dropped_in = 0
        self.garbage_bytes = 0

    def dead(self, t_s: float) -> bool:
        f = self.faults
        return (not math.isnan(f.dropout_at_s)) and f.dropout_at_s <= t_s < f.dropout_at_s + \
            f.dropout_s

    def _lost(self, t_s: float) -> bool:
        if self.dead(t_s):
            return True
        return self.faults.packet_loss > 0 and self.rng.random() < self.faults.packet_loss

    def send(self, buf: bytes, t_s: float) -> None:
        if self._lost(t_s):
            self.dropped_out += 1
            return
        self._out.append((t_s + self.faults.latency_s, buf))

    def receive(self, msg, t_s: float) -> None:
        if self._lost(t_s):
            self.dropped_in += 1
            return
        self._in.append((t_s + self.faults.latency_s, msg))

    def due_out(self, t_s: float) -> list[bytes]:
        """Packets to write now (their latency served); during a dropout they are lost."""
        out = []
        while self._out and self._out[0][0] <= t_s:
            out.append(self._out.popleft()[1])
        if out and self.dead(t_s):
            self.dropped_out += len(out)
            return []
        return out

    def garbage(self, t_s: float, dt_s: float) -> list[bytes]:
        rate = self.faults.garbage_hz
        if rate <= 0 or self.dead(t_s):
            return []
        bursts = []
        for _ in range(int(self.rng.poisson(rate * dt_s))):
            n = int(self.rng.integers(1, 65))
            bursts.append(self.rng.integers(0, 256, n, dtype=np.uint8).tobytes())
            self.garbage_bytes += n
        return bursts

    def due_in(self, t_s: float) -> list:
        """Messages to handle now (their latency served); during a dropout they are lost."""
        msgs = []
        while self._in and self._in[0][0] <= t_s:
            msgs.append(self._in.popleft()[1])
        if msgs and self.dead(t_s):
            self.dropped_in += len(msgs)
            return []
        return msgs
