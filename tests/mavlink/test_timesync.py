"""The vehicle clock from TIMESYNC round trips and SYSTEM_TIME, against synthetic exchanges."""

import numpy as np
import pytest

from vlcli.mavlink.timesync import ClockSync

OFFSET_S = 1234.5678  # vehicle boot clock minus host monotonic


def exchange(sync, rng, t_send, *, rate=1.0, up_s=None, down_s=None, offset_s=OFFSET_S,
             t0=0.0):
    """One TIMESYNC round trip with random one-way delays; the vehicle answers honestly."""
    up = rng.exponential(0.004) + 0.0005 if up_s is None else up_s
    down = rng.exponential(0.004) + 0.0005 if down_s is None else down_s
    tc1_host = t_send + up
    vehicle = offset_s + t0 + rate * (tc1_host - t0)
    tc1, ts1 = sync.request(t_send)
    assert tc1 == 0
    return sync.on_timesync(int(round(vehicle * 1e9)), ts1, tc1_host + down)


def test_symmetric_round_trip_gives_the_offset_exactly():
    sync = ClockSync()
    assert sync.fit() is None
    sample = exchange(sync, None, 10.0, up_s=0.003, down_s=0.003)
    assert sample.uncertainty_s == pytest.approx(0.003)
    fit = sync.fit()
    assert fit.source == "timesync" and fit.rate == 1.0
    assert fit.vehicle_s(20.0) == pytest.approx(OFFSET_S + 20.0, abs=1e-6)
    assert fit.host_s(OFFSET_S + 20.0) == pytest.approx(20.0, abs=1e-6)


def test_the_shortest_round_trip_wins_over_slow_asymmetric_ones():
    rng = np.random.default_rng(0)
    sync = ClockSync()
    for i in range(30):
        exchange(sync, rng, 1.0 + 0.5 * i, up_s=0.040 * rng.random(), down_s=0.001)
    exchange(sync, rng, 17.0, up_s=0.0004, down_s=0.0006)  # the quick one
    fit = sync.fit()
    assert fit.uncertainty_s == pytest.approx(0.0005)
    assert abs(fit.vehicle_s(17.0) - (OFFSET_S + 17.0)) <= 0.0005
    mean_error = np.mean([s.vehicle_s - s.host_s for s in sync._samples["timesync"]]) - OFFSET_S
    assert abs(mean_error) > 0.005  # what averaging them all would have got wrong


def test_answers_to_requests_we_never_sent_are_ignored():
    sync = ClockSync()
    assert sync.on_timesync(5_000_000_000, 123, 1.0) is None
    _, ts1 = sync.request(2.0)
    assert sync.on_timesync(0, ts1, 2.01) is None  # a request, not an answer
    assert sync.fit() is None


def test_a_simulator_speedup_is_fitted_from_the_first_samples():
    rng = np.random.default_rng(1)
    sync = ClockSync(rate_fit_min_span_s=20.0)
    for i in range(5):  # the link's quick start: five requests 50 ms apart
        exchange(sync, rng, 100.0 + 0.05 * i, rate=8.0, t0=100.0)
    fit = sync.fit()
    assert fit.rate == pytest.approx(8.0, rel=0.1)
    for i in range(1, 40):
        exchange(sync, rng, 100.2 + i, rate=8.0, t0=100.0)
    fit = sync.fit()
    assert fit.rate == pytest.approx(8.0, rel=1e-3)
    assert fit.vehicle_s(140.0) == pytest.approx(OFFSET_S + 100.0 + 8.0 * 40.0, abs=0.05)


def test_drift_of_50_ppm_is_followed_once_the_window_resolves_it():
    rng = np.random.default_rng(2)
    sync = ClockSync(rate_fit_min_span_s=20.0)
    for i in range(10):
        exchange(sync, rng, float(i), rate=1.00005)
    assert sync.fit().rate == 1.0  # 10 s cannot tell 50 ppm from noise: not fitted
    for i in range(10, 120):  # two minutes, one exchange a second
        exchange(sync, rng, float(i), rate=1.00005)
    fit = sync.fit()
    assert fit.rate == pytest.approx(1.00005, abs=2e-5)
    assert fit.vehicle_s(120.0) == pytest.approx(OFFSET_S + 120.0 * 1.00005, abs=0.001)


def test_system_time_fallback_follows_a_speedup_too():
    sync = ClockSync()
    for i in range(6):
        host = 10.0 + 0.5 * i
        sync.on_system_time(int((OFFSET_S + 5.0 * host - 0.003) * 1000), host)
    assert sync.fit().rate == pytest.approx(5.0, rel=0.01)


def test_system_time_is_the_fallback_from_the_least_delayed_message():
    rng = np.random.default_rng(3)
    sync = ClockSync()
    for i in range(10):
        host = 50.0 + i
        delay = 0.0002 if i == 6 else 0.002 + 0.02 * rng.random()
        sync.on_system_time(int((OFFSET_S + host - delay) * 1000), host)
    fit = sync.fit()
    assert fit.source == "system_time"
    assert abs(fit.vehicle_s(60.0) - (OFFSET_S + 60.0)) < 0.0015
    exchange(sync, rng, 61.0, up_s=0.001, down_s=0.001)
    assert sync.fit().source == "timesync"  # preferred as soon as it answers


def test_a_vehicle_reboot_starts_over():
    rng = np.random.default_rng(4)
    sync = ClockSync()
    for i in range(5):
        exchange(sync, rng, float(i))
    exchange(sync, rng, 10.0, offset_s=-9.5)  # boot clock restarted near zero
    assert sync.resets == 1
    assert sync.fit().vehicle_s(10.0) == pytest.approx(0.5, abs=0.02)
