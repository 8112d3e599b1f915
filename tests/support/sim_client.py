"""A pymavlink client that drives an in-process `vl sim` tick by tick (as fast as the machine
goes, the same flight for a seed): it reads after every tick and keeps what tests look at."""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.mavlink.dialect import mavutil
from vlcli.sim.scenario import load_scenario
from vlcli.sim.server import PHYSICS_HZ, TICK_STEPS, SimServer

TICK_S = TICK_STEPS / PHYSICS_HZ


class Driver:
    def __init__(self, overrides: dict):
        self.server = SimServer(load_scenario(overrides=overrides), ["tcpin:127.0.0.1:0"])
        self.m = mavutil().mavlink_connection(self.server.endpoints[0].address,
                                              source_system=255, source_component=190)
        self.acks: dict[int, int] = {}
        self.texts: list[str] = []
        self.counts: dict[str, int] = {}
        self.heartbeat = None
        self._chunks: list = []
        self.last: dict[str, object] = {}
        self.m.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def close(self) -> None:
        self.m.close()
        self.server.close()

    @property
    def vehicle(self):
        return self.server.vehicle

    @property
    def t_s(self) -> float:
        return self.server.t_s

    def pump(self, seconds: float = TICK_S, each=None, until=None) -> bool:
        """Tick for ``seconds`` (``each()`` after every tick); ``until()`` ends it early."""
        for _ in range(max(1, int(round(seconds / TICK_S)))):
            self.server.tick()
            while (msg := self.m.recv_msg()) is not None:
                kind = msg.get_type()
                self.counts[kind] = self.counts.get(kind, 0) + 1
                self.last[kind] = msg
                if kind == "COMMAND_ACK":
                    self.acks[msg.command] = msg.result
                elif kind == "STATUSTEXT":
                    self._text(msg)
                elif kind == "HEARTBEAT":
                    self.heartbeat = msg
            if each is not None:
                each()
            if until is not None and until():
                return True
        return until is None

    def _text(self, msg) -> None:
        """Long texts come in chunks (id, chunk_seq): joined here, as a ground station does."""
        if msg.id == 0:
            self.texts.append(msg.text)
            return
        if msg.chunk_seq == 0 or not self._chunks or self._chunks[0] != msg.id:
            self._chunks = [msg.id, ""]
        self._chunks[1] += msg.text
        if len(msg.text) < 50:
            self.texts.append(self._chunks[1])
            self._chunks = []

    def command(self, command: int, *params: float) -> int | None:
        p = list(params) + [0.0] * (7 - len(params))
        self.acks.pop(command, None)
        self.m.mav.command_long_send(1, 1, command, 0, *p)
        self.pump(1.0, until=lambda: command in self.acks)
        return self.acks.get(command)

    def set_mode(self, p2: float, p3: float = 0.0) -> int | None:
        return self.command(mav.MAV_CMD_DO_SET_MODE, 1, p2, p3)

    def arm(self) -> int | None:
        return self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)

    def true_ned_m(self) -> np.ndarray:
        return self.vehicle.state.p_ned_m.copy()

    def pad_ned_m(self) -> np.ndarray:
        """The pad's centre on its surface, in the simulator's world NED."""
        pad = self.server.scenario.pad
        return np.array([pad.north_m, pad.east_m, self.server.scenario.vehicle.gear_height_m])

    def send_vision_from_truth(self, covariance_m2: float = 0.01 ** 2) -> None:
        """The companion's VISION_POSITION_ESTIMATE: the vehicle relative to the pad, NED
        axes, stamped on the vehicle clock."""
        rel = self.true_ned_m() - self.pad_ned_m()
        cov = [0.0] * 21
        cov[0] = cov[6] = cov[11] = covariance_m2
        self.m.mav.vision_position_estimate_send(int(self.t_s * 1e6), *rel, 0, 0, 0, cov, 0)

    def send_target_local_ned(self, target_ned_m) -> None:
        self.m.mav.landing_target_send(int(self.t_s * 1e6), 0, mav.MAV_FRAME_LOCAL_NED, 0, 0, 0,
                                       0, 0, *target_ned_m, [1, 0, 0, 0],
                                       mav.LANDING_TARGET_TYPE_VISION_FIDUCIAL, 1)

    def every(self, period_s: float, action):
        """``action`` at ``period_s`` on the simulated clock, for ``pump(each=...)``."""
        due = [self.t_s]

        def each():
            if self.t_s + 1e-9 >= due[0]:
                due[0] += period_s
                action()
        return each


def horizontal_m(a, b) -> float:
    return float(math.hypot(a[0] - b[0], a[1] - b[1]))
