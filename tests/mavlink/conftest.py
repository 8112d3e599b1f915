"""An in-process `vl sim` to talk to, on a loopback port the OS picks."""

import pytest

from vlcli.sim.scenario import load_scenario
from vlcli.sim.server import SimServer


@pytest.fixture
def sim():
    """``sim(overrides=None, speedup=5, **server_kwargs)`` -> a running SimServer."""
    servers = []

    def start(overrides=None, *, speedup=5.0, endpoints=("tcpin:127.0.0.1:0",), **kwargs):
        server = SimServer(load_scenario(overrides={"vehicle.ekf_ready_s": 1.0,
                                                    **(overrides or {})}),
                           list(endpoints), speedup=speedup, **kwargs)
        servers.append(server)
        return server.start()

    yield start
    for server in servers:
        server.close()
