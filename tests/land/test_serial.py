"""vl land over a serial device: a pseudo-terminal pair bridged to vl sim, as a Pixhawk on USB
appears (/dev/ttyACM0), on the wall clock like a real flight."""

import os
import select
import socket
import threading
import tty

import pytest

from vlcli.frames import CameraMount
from vlcli.land.device_run import land_device
from vlcli.land.events import Sinks
from vlcli.land.runner import LandOptions
from vlcli.pad.resolve import resolve_pad
from vlcli.sim.scenario import load_scenario
from vlcli.sim.server import SimServer

from .conftest import ListSink


def _bridge(master: int, sock: socket.socket, stop: threading.Event) -> None:
    while not stop.is_set():
        ready, _, _ = select.select([master, sock], [], [], 0.05)
        try:
            if master in ready:
                sock.sendall(os.read(master, 4096))
            if sock in ready:
                data = sock.recv(4096)
                if not data:
                    return
                os.write(master, data)
        except OSError:
            return


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="no pseudo-terminals on this system")
def test_land_over_a_serial_device():
    scenario = load_scenario(None, {"seed": 4, "pad.north_m": 0.5})
    master, slave = os.openpty()
    tty.setraw(slave)
    stop = threading.Event()
    with SimServer(scenario, ["tcpin:127.0.0.1:0"], speedup=2.0) as server:
        server.start()
        host, port = server.endpoints[0].address.split(":")[1:]
        sock = socket.create_connection((host, int(port)))
        bridge = threading.Thread(target=_bridge, args=(master, sock, stop), daemon=True)
        bridge.start()
        try:
            sink = ListSink()
            summary = land_device(os.ttyname(slave), "sim", pad=resolve_pad("aruco-8"),
                                  camera=None, mount=CameraMount(), sinks=Sinks(sink),
                                  options=LandOptions(arm=True, takeoff_m=2.0), baud=115200,
                                  scenario=scenario)
            truth = server.summary()
        finally:
            stop.set()
            bridge.join(timeout=2)
            sock.close()
            os.close(master)
            os.close(slave)
    assert summary["landed"], [e.reason for e in sink.events]
    assert truth["landed"] and truth["touchdowns"]
    assert truth["landing_targets"] > 5  # wall clock: a loaded machine drops frames
    n, e, _ = truth["touchdowns"][-1]["position_ned_m"]  # where it came to rest
    # nearer the pad than the start (accuracy is the lockstep tests; this one is the wall clock)
    assert ((n - 0.5) ** 2 + e ** 2) ** 0.5 < 0.45


def test_without_arm_vl_waits_for_the_pilot_and_never_arms():
    from vlcli.errors import VlError

    scenario = load_scenario(None, {"seed": 4, "camera.width_px": 640, "camera.height_px": 360})
    with SimServer(scenario, ["tcpin:127.0.0.1:0"], speedup=4.0) as server:
        server.start()
        sink = ListSink()
        with pytest.raises(VlError, match="never became airborne"):
            land_device(server.endpoints[0].address, "sim", pad=resolve_pad("aruco-8"),
                        camera=None, mount=CameraMount(), sinks=Sinks(sink),
                        options=LandOptions(handover_timeout_s=3.0), scenario=scenario)
        events = [e for _, e in server.vehicle.events]
        assert not server.vehicle.armed
        assert not any("Arming" in e or "takeoff" in e or "(GCS)" in e for e in events), events
    assert any("waiting for the pilot" in e.reason for e in sink.events)
