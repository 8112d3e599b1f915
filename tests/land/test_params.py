"""Reading the autopilot's parameters: a parameter the autopilot lacks is told from a vehicle
that answers nothing (vlcli/land/params.py)."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav
from typer.testing import CliRunner

from vlcli.cli import app
from vlcli.errors import VlError
from vlcli.land.params import read_params
from vlcli.mavlink.link import Received, Subscription


class FakeClock:
    lockstep = True

    def __init__(self):
        self.t_s = 0.0

    def now_s(self):
        return self.t_s

    def sleep(self, dt_s):
        self.t_s += max(dt_s, 0.01)


class FakeVehicle:
    """A link to a vehicle holding ``params``; ``answers`` decides whether a request (name,
    index, how many times that name was asked) gets its PARAM_VALUE; ``errors`` sends
    PARAM_ERROR DOES_NOT_EXIST for a parameter it lacks."""

    target_system, target_component, autopilot = 1, 1, 3

    def __init__(self, params, answers=lambda name, index, n: True, errors=False):
        self.params, self.answers, self.errors = params, answers, errors
        self.asked: dict[str, int] = {}
        self.subs: list[Subscription] = []

    def subscribe(self, *kinds, maxlen=200):
        sub = Subscription(kinds, maxlen)
        self.subs.append(sub)
        return sub

    def unsubscribe(self, sub):
        self.subs.remove(sub)

    def send(self, msg):
        name = msg.param_id.decode() if isinstance(msg.param_id, bytes) else msg.param_id
        names = list(self.params)
        if msg.param_index >= 0:
            name = names[msg.param_index]
        self.asked[name] = self.asked.get(name, 0) + 1
        if not self.answers(name, msg.param_index, self.asked[name]):
            return
        if name in self.params:
            reply = mav.MAVLink_param_value_message(name.encode(), self.params[name], 9,
                                                    len(names), names.index(name))
        elif self.errors:
            reply = mav.MAVLink_param_error_message(0, 0, name.encode(), -1,
                                                    mav.MAV_PARAM_ERROR_DOES_NOT_EXIST)
        else:
            return
        for sub in self.subs:
            if reply.get_type() in sub.types:
                sub.put(Received(reply, 0.0, None))


def test_a_vehicle_that_never_answers_is_no_answer_after_retries():
    vehicle = FakeVehicle({"SYSID_THISMAV": 1.0, "PLND_ENABLED": 1.0},
                          answers=lambda *_: False)
    with pytest.raises(VlError, match="no answer") as refused:
        read_params(vehicle, FakeClock(), ["PLND_ENABLED", "PLND_TYPE"])
    assert "not a missing parameter" in str(refused.value)
    assert vehicle.asked["PLND_ENABLED"] == 3 and vehicle.asked["PLND_TYPE"] == 3


def test_a_parameter_absent_while_others_answer_is_none():
    vehicle = FakeVehicle({"SYSID_THISMAV": 1.0, "RNGFND1_TYPE": 0.0})
    got = read_params(vehicle, FakeClock(), ["PLND_ENABLED", "RNGFND1_TYPE"])
    assert got == {"PLND_ENABLED": None, "RNGFND1_TYPE": 0.0}
    assert vehicle.asked["PLND_ENABLED"] == 3  # asked again before deciding


def test_all_asked_absent_but_the_probe_answered_is_absent_not_silence():
    vehicle = FakeVehicle({"SYSID_THISMAV": 1.0})
    assert read_params(vehicle, FakeClock(), ["PLD_BTOUT"]) == {"PLD_BTOUT": None}


def test_a_lost_request_is_asked_again():
    vehicle = FakeVehicle({"PLND_ENABLED": 1.0},
                          answers=lambda name, index, n: n >= 2)  # the first one is lost
    assert read_params(vehicle, FakeClock(), ["PLND_ENABLED"]) == {"PLND_ENABLED": 1.0}


def test_param_error_does_not_exist_decides_at_once():
    vehicle, clock = FakeVehicle({"MAV_SYS_ID": 1.0}, errors=True), FakeClock()
    assert read_params(vehicle, clock, ["PLD_BTOUT"]) == {"PLD_BTOUT": None}
    assert clock.t_s < 0.1 and vehicle.asked["PLD_BTOUT"] == 1


def test_vl_land_against_a_vehicle_deaf_to_parameter_requests(tmp_path, monkeypatch):
    """The simulator heartbeats but drops every PARAM_REQUEST_READ: not 'built without
    precision landing'."""
    from vlcli.sim.server import SimServer

    handle = SimServer._handle

    def deaf(self, ep, msg):
        if msg.get_type() != "PARAM_REQUEST_READ":
            handle(self, ep, msg)

    monkeypatch.setattr(SimServer, "_handle", deaf)
    result = CliRunner().invoke(app, ["land", "--sim", "--log-dir", str(tmp_path / "run")])
    assert result.exit_code == 1, result.output
    line = result.output.strip().splitlines()[-1]
    assert line.startswith("error: the autopilot answered none") and "no answer" in line
    assert "without precision landing" not in result.output
