"""PX4's own SDK flies `vl sim`: MAVSDK from PyPI (its native library, as users run it) arms,
takes off to 5 m, lands and disarms both flavours, with a finite position and health armable
before arming, and sees PX4's refusal to arm while its estimator settles as it would on PX4."""

import json
import math
import time

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk, log_subscribe
from mavsdk.plugins.action import Action, ActionError, ActionResult
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
from mavsdk.plugins.param import Param
from mavsdk.plugins.telemetry import FlightMode, Telemetry
from pymavlink.dialects.v20 import ardupilotmega as mav

TAKEOFF_M = 5.0
READY_S = 12.0  # PX4's estimator settling (35 s by default)
SPEEDUP = 4.0  # MAVSDK's own time-outs are wall-clock: a few times real time keeps it happy

statustexts: list[str] = []  # as MAVSDK's Telemetry hands them over

log_subscribe(lambda level, message, file, line: True)  # MAVSDK's log kept out of the output


def wait_for(cond, timeout_s, what):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"no {what} within {timeout_s} s (wall)")


@pytest.fixture
def mavsdk_on():
    """``mavsdk_on(server)`` -> (Action, Telemetry, System) of a MAVSDK ground station
    connected to the server's first endpoint."""
    made = []

    def connect(server):
        statustexts.clear()
        address = server.endpoints[0].address  # tcp:127.0.0.1:PORT
        _, host, port = address.split(":")
        m = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        made.append(m)
        m.add_any_connection(f"tcpout://{host}:{port}")
        system = m.first_autopilot(10.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel = Telemetry(system)
        tel.subscribe_status_text(lambda text, _: statustexts.append(text.text))
        return Action(system), tel, system

    yield connect
    for m in made:
        m.destroy()


def armable(tel):
    h = tel.health()
    p = tel.position()
    return (h.is_global_position_ok and h.is_home_position_ok and h.is_armable
            and all(math.isfinite(x) for x in (p.latitude_deg, p.longitude_deg,
                                                p.absolute_altitude_m)))


def fly(server, act, tel, *, takeoff_mode):
    """Arm, take off to 5 m, land, disarm, checking each step against MAVSDK and the truth."""
    origin = server.scenario.origin
    wait_for(lambda: armable(tel), 30, "armable health and a finite position")
    p = tel.position()
    assert p.latitude_deg == pytest.approx(origin.lat_deg, abs=1e-6)
    assert p.longitude_deg == pytest.approx(origin.lon_deg, abs=1e-6)
    assert tel.home().absolute_altitude_m == pytest.approx(origin.alt_m, abs=0.2)
    act.set_takeoff_altitude(TAKEOFF_M)
    act.arm()
    wait_for(tel.armed, 5, "armed")
    act.takeoff()
    wait_for(lambda: tel.flight_mode() == takeoff_mode or tel.in_air(), 5, "the takeoff")
    wait_for(lambda: tel.position().relative_altitude_m > TAKEOFF_M - 0.3, 30, "5 m")
    time.sleep(2.0)  # several simulated seconds holding at the top
    assert tel.position().relative_altitude_m == pytest.approx(TAKEOFF_M, abs=0.3)
    assert -server.vehicle.state.p_ned_m[2] == pytest.approx(TAKEOFF_M, abs=0.3)
    act.land()
    wait_for(lambda: not tel.in_air(), 40, "the landing")
    assert tel.position().relative_altitude_m == pytest.approx(0.0, abs=0.3)
    act.disarm()  # the autopilot may have disarmed itself already: then it is acknowledged
    wait_for(lambda: not tel.armed(), 5, "disarmed")
    assert not server.vehicle.armed and server.vehicle.land_complete
    touchdown, *settling = server.vehicle.body.touchdowns
    assert math.hypot(*touchdown["p_ned_m"][:2]) < 0.5  # straight up and down
    assert touchdown["speed_mps"] < 1.0
    assert all(t["speed_mps"] < 0.05 for t in settling)  # at most the legs settling, no bounce


def test_mavsdk_flies_the_ardupilot_flavour(start_sim, mavsdk_on):
    server = start_sim(speedup=SPEEDUP)
    act, tel, system = mavsdk_on(server)
    # ArduCopter streams nothing unasked on SITL's ports (SRn_* 0): a MAVSDK script asks for
    # its streams as MAVProxy does (ArduPilot's REQUEST_DATA_STREAM groups)
    MavlinkDirect(system).send_message(MavlinkMessage(
        "REQUEST_DATA_STREAM", 255, 190, 1, 1, json.dumps({
            "target_system": 1, "target_component": 1,
            "req_stream_id": mav.MAV_DATA_STREAM_ALL, "req_message_rate": 4,
            "start_stop": 1})))
    fly(server, act, tel, takeoff_mode=None)
    assert "Arming motors" in statustexts


def test_mavsdk_flies_the_px4_flavour_once_it_is_ready(start_sim, mavsdk_on):
    server = start_sim({"vehicle.autopilot": "px4", "vehicle.ekf_ready_s": READY_S},
                       speedup=SPEEDUP)
    act, tel, system = mavsdk_on(server)
    # PX4 streams its onboard set from boot; before its estimator is ready it has a position
    # (from 3 s) but refuses to arm, and says so the way MAVSDK reads it
    wait_for(lambda: tel.health().is_global_position_ok, 10, "a global position")
    assert not tel.health().is_armable
    with pytest.raises(ActionError) as refused:
        act.arm()
    assert server.t_s < READY_S  # refused for not being ready, not for anything else
    assert refused.value.result == ActionResult.COMMAND_DENIED
    wait_for(lambda: "Arming denied: Resolve system health failures first" in statustexts, 3,
             "the arming refusal's STATUSTEXT")
    # PX4's parameter protocol as MAVSDK reads it: integers bytewise in INT32, floats REAL32
    param = Param(system)
    assert param.get_param_int("PLD_MAX_SRCH") == 3
    assert param.get_param_float("MPC_LAND_SPEED") == pytest.approx(0.7)
    param.set_param_int("PLD_MAX_SRCH", 2)
    assert server.vehicle.px4.pld_max_srch == 2
    # MIS_TAKEOFF_ALT as MAVSDK sets it: a REAL32 PARAM_SET answered with its PARAM_VALUE
    fly(server, act, tel, takeoff_mode=FlightMode.TAKEOFF)
    assert server.params["MIS_TAKEOFF_ALT"] == TAKEOFF_M
    events = [e for _, e in server.vehicle.events]
    assert "mode AUTO.LOITER (takeoff complete)" in events
    assert "Takeoff detected" in statustexts and "Landing detected" in statustexts
