"""Each fault does what it says: on its own, and seen through the link by a client."""

import time

import numpy as np
import pytest

from vlcli.mavlink.link import Link
from vlcli.sim.faults import LinkFaults
from vlcli.sim.scenario import FaultsSection


def faults(**kwargs):
    return LinkFaults(FaultsSection(**kwargs), np.random.default_rng(1))


def test_latency_holds_packets_in_order():
    f = faults(latency_s=0.5)
    f.send(b"a", 1.0)
    f.send(b"b", 1.2)
    assert f.due_out(1.4) == [] and f.due_out(1.5) == [b"a"] and f.due_out(1.7) == [b"b"]
    f.receive("msg", 2.0)
    assert f.due_in(2.49) == [] and f.due_in(2.5) == ["msg"]


def test_dropout_window_is_dead_both_ways():
    f = faults(dropout_at_s=10.0, dropout_s=2.0)
    for t in (9.9, 10.0, 11.9, 12.0):
        f.send(b"x", t)
        f.receive("m", t)
    assert f.due_out(20) == [b"x", b"x"] and f.due_in(20) == ["m", "m"]
    assert f.dropped_out == 2 and f.dropped_in == 2


def test_loss_is_the_fraction_asked_and_seeded():
    def kept(seed):
        f = LinkFaults(FaultsSection(packet_loss=0.3), np.random.default_rng(seed))
        for i in range(5000):
            f.send(bytes([i % 256]), 0.0)
        return f.due_out(1.0)
    assert len(kept(1)) / 5000 == pytest.approx(0.7, abs=0.03)
    assert kept(1) == kept(1) and kept(1) != kept(2)


def test_garbage_rate():
    f = faults(garbage_hz=20.0)
    bursts = sum((f.garbage(t * 0.01, 0.01) for t in range(1000)), [])
    assert len(bursts) == pytest.approx(200, rel=0.2)  # 20 per second for 10 s
    assert all(1 <= len(b) <= 64 for b in bursts)
    assert f.garbage_bytes == sum(map(len, bursts))


def attitude_times(link, until_s=None, *, for_s=None, timeout_s=10.0):
    """Vehicle times of the ATTITUDEs received at 50 Hz until vehicle time ``until_s``, or for
    ``for_s`` after the rate was accepted."""
    sub = link.subscribe("ATTITUDE", maxlen=10000)
    assert link.request_message_interval("ATTITUDE", 50.0, wait_s=0.3, retries=20) == 0
    link.wait_for(lambda t: t.vehicle_time_s is not None, timeout_s)  # nothing came unasked
    start = link.telemetry().vehicle_time_s or 0.0
    if for_s is not None:
        until_s = start + for_s
    link.wait_for(lambda t: (t.vehicle_time_s or 0) >= until_s, timeout_s)
    link.unsubscribe(sub)
    times = np.array([r.msg.time_boot_ms / 1000 for r in sub.drain()])
    return times[times > start + 0.1]


def test_latency_delays_both_ways(start_sim):
    quick = start_sim(speedup=1.0)
    slow = start_sim({"faults.latency_s": 0.25}, speedup=1.0)
    rtt = {}
    for name, server in (("quick", quick), ("slow", slow)):
        with Link.open(server.endpoints[0].address) as link:
            t0 = time.monotonic()
            assert link.set_mode("LOITER") == 0
            rtt[name] = time.monotonic() - t0
    assert 0.45 <= rtt["slow"] - rtt["quick"] < 0.65  # 0.25 s each way (to the 10 ms tick)


def test_packet_loss_drops_that_share(start_sim):
    server = start_sim({"faults.packet_loss": 0.4}, speedup=5.0)
    with Link.open(server.endpoints[0].address, heartbeat_timeout_s=5) as link:
        times = attitude_times(link, for_s=3.1)
    span = times.max() - times.min()
    assert span > 2.5
    assert len(times) / (50 * span) == pytest.approx(0.6, abs=0.1)  # 50 Hz, 40 % lost


def test_dropout_loses_the_link_then_it_comes_back(start_sim):
    server = start_sim({"faults.dropout_at_s": 2.0, "faults.dropout_s": 3.0}, speedup=5.0)
    with Link.open(server.endpoints[0].address, lost_after_s=0.3) as link:
        times = attitude_times(link, 6.0)
        assert [e.kind for e in link.events] == ["lost", "regained"]
        assert not link.lost
    assert times.min() < 2.0 and times.max() > 5.5
    assert not ((times >= 2.0) & (times < 5.0)).any()


def test_garbage_on_the_link_never_crashes_the_client(start_sim):
    server = start_sim({"faults.garbage_hz": 50.0}, speedup=5.0)
    with Link.open(server.endpoints[0].address) as link:
        times = attitude_times(link, 3.0)
        assert link.bad_data > 0 and link.reader_errors == 0
        assert link.set_mode("GUIDED", wait_s=0.5, retries=10) == 0
        assert link.telemetry().mode == "GUIDED" or link.wait_for(lambda t: t.mode == "GUIDED", 2)
    assert len(times) > 40  # a burst that looks like a packet start costs the packets it swallows
    assert server.endpoints[0].faults.garbage_bytes > 1000


def test_pilot_mode_change_at_its_time(start_sim):
    server = start_sim({"faults.mode_change_at_s": 2.0, "faults.mode_change_to": "LOITER"},
                       speedup=5.0)
    with Link.open(server.endpoints[0].address) as link:
        link.request_streams()
        assert link.set_mode("GUIDED") == 0
        assert link.wait_for(lambda t: t.mode == "LOITER", timeout_s=3.0)
        assert link.telemetry().vehicle_time_s >= 1.9
    assert (2.0, "mode LOITER (pilot)") in [(round(t, 2), e) for t, e in server.vehicle.events]
