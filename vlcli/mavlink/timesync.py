"""The vehicle's boot clock from this computer's monotonic clock (pure: samples in, time out).

TIMESYNC: we send ``tc1 = 0, ts1 = our monotonic time (ns)``; ArduPilot and PX4 both answer
with ``ts1`` echoed and ``tc1`` their time since boot in nanoseconds
(``GCS_MAVLINK::handle_timesync``: ``AP_HAL::micros64() * 1000``; PX4's ``MavlinkTimesync``:
``hrt_absolute_time() * 1000``). The vehicle read its clock somewhere between our send and our
receive, so ``tc1 - (send + receive) / 2`` is the offset to within half the round trip: the
shortest round trips in a sliding window win.

SYSTEM_TIME (``time_boot_ms``) is the fallback: stamped before it was sent, it bounds the
offset from below (``time_boot - receive``), the tightest bound being the fastest message.

The vehicle clock is taken to run at the host's rate unless the samples clearly say otherwise
(``vl sim --speedup`` runs it faster: fitted from the first few samples) or the window spans
``rate_fit_min_span_s`` (then crystal drift, tens of ppm, is fitted too); the line is anchored
at the best sample.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClockSample:
    host_s: float  # host monotonic time the vehicle's reading belongs to
    vehicle_s: float  # the vehicle's boot clock then
    uncertainty_s: float  # half the round trip (TIMESYNC); the quantum (SYSTEM_TIME)
    source: str  # "timesync" | "system_time"


@dataclass(frozen=True)
class ClockFit:
    offset_s: float  # vehicle_s = anchor_vehicle_s + rate * (host_s - anchor_host_s)
    rate: float
    anchor_host_s: float
    anchor_vehicle_s: float
    uncertainty_s: float
    source: str
    samples: int

    def vehicle_s(self, host_s: float) -> float:
        return self.anchor_vehicle_s + self.rate * (host_s - self.anchor_host_s)

    def host_s(self, vehicle_s: float) -> float:
        return self.anchor_host_s + (vehicle_s - self.anchor_vehicle_s) / self.rate


class ClockSync:
    """Keeps the recent samples of both kinds; :meth:`fit` gives the current estimate."""

    def __init__(self, window_s: float = 60.0, rate_fit_min_span_s: float = 20.0,
                 max_samples: int = 200, reboot_jump_s: float = 1.0):
        self.window_s = window_s
        self.rate_fit_min_span_s = rate_fit_min_span_s
        self.reboot_jump_s = reboot_jump_s
        self._samples: dict[str, deque[ClockSample]] = {
            "timesync": deque(maxlen=max_samples), "system_time": deque(maxlen=max_samples)}
        self._pending: dict[int, float] = {}  # ts1 (ns) of requests not yet answered
        self.resets = 0

    # --- TIMESYNC ---

    def request(self, host_s: float) -> tuple[int, int]:
        """(tc1, ts1) for a TIMESYNC request sent at ``host_s``."""
        ts1 = int(round(host_s * 1e9))
        self._pending[ts1] = host_s
        if len(self._pending) > 50:
            del self._pending[min(self._pending)]
        return 0, ts1

    def on_timesync(self, tc1: int, ts1: int, host_s: float) -> ClockSample | None:
        """An answer received at ``host_s``; ``None`` unless it answers one of our requests."""
        sent = self._pending.pop(int(ts1), None)
        if tc1 <= 0 or sent is None or host_s < sent:
            return None
        rtt = host_s - sent
        sample = ClockSample(0.5 * (sent + host_s), tc1 * 1e-9, 0.5 * rtt, "timesync")
        self._add(sample)
        return sample

    # --- SYSTEM_TIME ---

    def on_system_time(self, time_boot_ms: int, host_s: float) -> ClockSample:
        sample = ClockSample(host_s, time_boot_ms * 1e-3, 0.5e-3, "system_time")
        self._add(sample)
        return sample

    # --- the estimate ---

    def _add(self, sample: ClockSample) -> None:
        for kind in self._samples.values():
            if kind and sample.vehicle_s < kind[-1].vehicle_s - self.reboot_jump_s:
                self._reset()  # the vehicle's clock went back: it rebooted
                break
        q = self._samples[sample.source]
        q.append(sample)
        while q and q[0].host_s < sample.host_s - self.window_s:
            q.popleft()

    def _reset(self) -> None:
        for q in self._samples.values():
            q.clear()
        self.resets += 1

    def fit(self) -> ClockFit | None:
        """TIMESYNC when there are answers, else SYSTEM_TIME; ``None`` with neither."""
        if self._samples["timesync"]:
            return self._fit(list(self._samples["timesync"]), lower_bound=False)
        if self._samples["system_time"]:
            return self._fit(list(self._samples["system_time"]), lower_bound=True)
        return None

    def _fit(self, samples: list[ClockSample], *, lower_bound: bool) -> ClockFit:
        host = np.array([s.host_s for s in samples])
        vehicle = np.array([s.vehicle_s for s in samples])
        rate = 1.0
        if len(samples) >= 3 and host[-1] > host[0]:
            fitted, stderr = self._rate(samples, host, vehicle, lower_bound)
            # a rate clearly off 1 (a simulator's speedup) at once; crystal drift (tens of
            # ppm, below what a short window resolves) once the window is long enough
            if abs(fitted - 1.0) > 5.0 * stderr or host[-1] - host[0] >= self.rate_fit_min_span_s:
                rate = fitted
        offsets = vehicle - rate * host
        if lower_bound:
            best = int(np.argmax(offsets))  # the least delayed message
            uncertainty = samples[best].uncertainty_s + float(np.median(offsets[best] - offsets))
        else:
            best = min(range(len(samples)), key=lambda i: samples[i].uncertainty_s)
            uncertainty = samples[best].uncertainty_s
        return ClockFit(float(offsets[best]), rate, float(host[best]), float(vehicle[best]),
                        uncertainty, samples[best].source, len(samples))

    @staticmethod
    def _rate(samples, host, vehicle, lower_bound: bool) -> tuple[float, float]:
        """(rate, its standard error). TIMESYNC: least squares through the samples with
        near-shortest round trips. SYSTEM_TIME: the slope between the least delayed message of
        each half of the window."""
        unc = np.array([s.uncertainty_s for s in samples])
        if not lower_bound:
            good = unc <= unc.min() + max(unc.min(), 0.5e-3)
            if good.sum() >= 3 and np.ptp(host[good]) > 0:
                h, v = host[good], vehicle[good]
                dh = h - h.mean()
                sxx = float(dh @ dh)
                slope = float(dh @ (v - v.mean()) / sxx)
                resid = v - v.mean() - slope * dh
                sigma = max(math.sqrt(float(resid @ resid) / max(1, len(h) - 2)),
                            float(unc[good].mean()), 1e-4)
                return slope, sigma / math.sqrt(sxx)
        mid = 0.5 * (host[0] + host[-1])
        ends = []
        for part in (host < mid, host >= mid):
            idx = np.flatnonzero(part)
            ends.append(idx[np.argmax(vehicle[idx] - host[idx])])
        a, b = ends
        if host[b] <= host[a]:
            return 1.0, math.inf
        span = host[b] - host[a]
        return float((vehicle[b] - vehicle[a]) / span), float(unc[a] + unc[b] + 2e-3) / span
