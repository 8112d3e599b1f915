"""An in-process `vl sim` on a loopback port picked by the OS, and a pymavlink ground station."""

import time

import pytest

from pymavlink.dialects.v20 import ardupilotmega as mav

from vlcli.mavlink.dialect import mavutil
from vlcli.sim.scenario import load_scenario
from vlcli.sim.server import SimServer


@pytest.fixture
def drivers():
    """``drivers(overrides)`` -> a stepped vl sim (:class:`support.sim_client.Driver`), closed
    after the test."""
    from support.sim_client import Driver

    made = []

    def start(overrides):
        d = Driver(overrides)
        made.append(d)
        return d

    yield start
    for d in made:
        d.close()


@pytest.fixture
def start_sim():
    """``start_sim(overrides, speedup=10, endpoints=...)`` -> a running SimServer, closed after."""
    servers = []

    def start(overrides=None, *, speedup=10.0, endpoints=("tcpin:127.0.0.1:0",), **kwargs):
        base = {"vehicle.ekf_ready_s": 1.0}
        base.update(overrides or {})
        server = SimServer(load_scenario(overrides=base), list(endpoints), speedup=speedup,
                           **kwargs)
        servers.append(server)
        return server.start()

    yield start
    for server in servers:
        server.close()


class Gcs:
    """A ground station made of pymavlink alone."""

    def __init__(self, address, timeout_s=5.0):
        self.m = mavutil().mavlink_connection(address, source_system=255, source_component=190)
        # like every ground station: a heartbeat first (a udpin: server learns its clients so)
        self.m.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert self.m.wait_heartbeat(timeout=timeout_s) is not None, f"no heartbeat on {address}"

    def request_all(self, rate_hz=10):
        """What MAVProxy asks on connecting: every REQUEST_DATA_STREAM group at one rate
        (vl sim, like ArduPilot, sends only HEARTBEAT and STATUSTEXT until asked)."""
        self.m.mav.request_data_stream_send(self.m.target_system, self.m.target_component,
                                            mav.MAV_DATA_STREAM_ALL, rate_hz, 1)

    def wait(self, kind, cond=lambda m: True, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.m.recv_match(type=kind, blocking=True, timeout=0.1)
            if msg is not None and cond(msg):
                return msg
        return None

    def command(self, command, *params, timeout_s=3.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.m.mav.command_long_send(self.m.target_system, self.m.target_component, command, 0,
                                     *p)
        ack = self.wait("COMMAND_ACK", lambda a: a.command == command, timeout_s)
        return None if ack is None else ack.result

    def close(self):
        self.m.close()


@pytest.fixture
def gcs():
    made = []

    def connect(address, **kwargs):
        g = Gcs(address, **kwargs)
        made.append(g)
        return g

    yield connect
    for g in made:
        g.close()
