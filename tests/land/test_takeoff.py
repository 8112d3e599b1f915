"""--arm --takeoff: the vehicle's readiness waited for with its reasons shown, then the take-off
as each autopilot takes it (vl land --sim, in lockstep)."""

import math

import pytest

from vlcli.errors import VlError
from vlcli.land.runner import LandOptions
from vlcli.mavlink.dialect import mavlink
from vlcli.sim.server import SimServer

mav = mavlink()


@pytest.fixture
def commands(monkeypatch):
    """Every COMMAND_LONG/INT the simulator handles: (command, params)."""
    seen = []
    handle = SimServer._command

    def recorded(self, ep, command, params, replies):
        seen.append((command, list(params)))
        return handle(self, ep, command, params, replies)

    monkeypatch.setattr(SimServer, "_command", recorded)
    return seen


def test_px4_waits_until_ready_then_takes_off_as_px4_takes_nav_takeoff(fly, commands):
    """PX4 refuses to arm ~35 s after boot; vl waits, says why (PX4's own words), arms and
    sends NAV_TAKEOFF as MAVSDK does: params 1-6 NaN, param7 the AMSL altitude. Then it lands,
    rendering from HIL_STATE_QUATERNION, PX4 SIH's truth."""
    summary, sink = fly({"vehicle.autopilot": "px4", "pad.north_m": 0.4}, start_height_m=5.0)
    assert summary["landed"] and summary["touchdown_error_m"] < 0.05
    reasons = [e.reason for e in sink.events]
    assert any(r.startswith("waiting for the vehicle to be ready to arm") for r in reasons)
    texts = [e.data["statustext"] for e in sink.events if "statustext" in e.data]
    assert "Arming denied: Resolve system health failures first" in texts
    assert texts.index("Armed by external command") < texts.index("Takeoff detected")
    armed_t = next(e.t_s for e in sink.events if e.data.get("statustext") ==
                   "Armed by external command")
    assert armed_t >= 35.0  # PX4's estimator settling, waited out
    assert any("rendering from HIL_STATE_QUATERNION" in r for r in reasons)
    (takeoff,) = [p for c, p in commands if c == mav.MAV_CMD_NAV_TAKEOFF]
    assert all(math.isnan(x) for x in takeoff[:6])
    assert takeoff[6] == pytest.approx(584.0 + 5.0, abs=0.05)  # the scenario's origin AMSL


def test_a_vehicle_never_ready_is_refused_with_its_own_reason(fly):
    world = {"vehicle.autopilot": "px4", "vehicle.ekf_ready_s": 100.0}
    with pytest.raises(VlError) as err:
        fly(world, options=LandOptions(ready_timeout_s=5.0))
    assert "not ready to arm within 5 s" in str(err.value)
    assert "Arming denied: Resolve system health failures first" in str(err.value)


def test_ardupilot_takes_off_with_the_height_above_home(fly, commands):
    summary, sink = fly({"seed": 3}, start_height_m=4.0)
    assert summary["landed"]
    (takeoff,) = [p for c, p in commands if c == mav.MAV_CMD_NAV_TAKEOFF]
    assert takeoff[6] == 4.0
