"""The runner's preflight against a simulator that is slow to be ready, and what it reports
(vl land --sim, in lockstep)."""

import pytest

from vlcli.errors import InputError
from vlcli.land.runner import LandOptions
from vlcli.sim.sensors import STREAMABLE


def test_a_cold_start_waits_for_the_ekf_origin_then_lands(fly):
    """ArduPilot SITL has its EKF origin ~19 s after boot; the sim camera needs it to place the
    pad: vl waits, says so, and lands."""
    summary, sink = fly({"vehicle.origin_after_s": 20.0, "pad.north_m": 0.5},
                        options=LandOptions(camera_timeout_s=15.0))
    phases = {e.data.get("phase"): e for e in sink.events if "phase" in e.data}
    assert phases["origin_wait"].t_s < 1.0
    assert "waiting for the EKF origin (GPS_GLOBAL_ORIGIN)" in phases["origin_wait"].reason
    assert phases["origin_known"].t_s >= 20.0
    assert summary["landed"] and summary["touchdown_error_m"] < 0.05
    budget = summary["latency_budget_ms"]
    # lockstep: the scenario's 50 ms camera latency (up to a 10 ms tick), the modelled 10 ms
    # pipeline, nothing queued
    assert 50.0 <= budget["camera"] <= 60.0 and budget["queue"] == 0.0
    assert budget["pipeline"] == pytest.approx(10.0, abs=0.01) and budget["render"] > 0
    assert budget["camera"] + budget["pipeline"] + budget["send"] == pytest.approx(
        summary["latency_ms_median"], abs=10.0)
    assert summary["outcome"].startswith("landed") or "disarm" in summary["outcome"]


def test_no_origin_within_the_ready_timeout_says_that_is_why(fly):
    with pytest.raises(InputError) as err:
        fly({"vehicle.origin_after_s": 100.0}, options=LandOptions(ready_timeout_s=8.0))
    text = str(err.value)
    assert "no frame from the camera within 8 s (--ready-timeout-s)" in text
    assert "no EKF origin yet (GPS_GLOBAL_ORIGIN" in text


def test_without_the_simulators_truth_the_camera_renders_the_estimate_and_says_so(
        fly, monkeypatch):
    monkeypatch.setitem(STREAMABLE, "SIM_STATE", lambda sensors: None)  # SITL without it
    summary, sink = fly({"pad.north_m": 0.3})
    notes = [e.reason for e in sink.events if e.reason.startswith("sim camera: rendering")]
    assert notes == ["sim camera: rendering from LOCAL_POSITION_NED + ATTITUDE: the vehicle's "
                     "estimate, not the truth (the simulator sends neither SIM_STATE nor "
                     "HIL_STATE_QUATERNION)"]
    assert summary["landed"] and summary["touchdown_error_m"] < 0.1
