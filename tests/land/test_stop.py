"""An internal error in flight ends in the safe stop (vlcli/land/stop.py), said and recorded:
flown in `vl land --sim` with a detector plugin that fails on a given frame, in each phase."""

import pytest

from support.faulty_plugins import PHASE_FRAME, land_cli, stop_events
from vlcli.land import machine as sm
from vlcli.land import stop
from vlcli.land.autopilot import flavour
from vlcli.mavlink.modes import ARDUPILOT, GUIDED, LAND, LOITER, PX4, PX4_LOITER, PX4_OFFBOARD

ARDU, PX4_PRECLAND = flavour(ARDUPILOT, False), flavour(PX4, False)
ARDU_SERVO = flavour(ARDUPILOT, True)


@pytest.mark.parametrize("cause, state, mode, fl, expected, zero", [
    # above the final metre: a hold the autopilot flies alone; setpoints zeroed first
    (stop.INTERNAL_ERROR, sm.DESCEND, LAND, ARDU, LOITER, False),
    (stop.INTERNAL_ERROR, sm.SEARCH, GUIDED, ARDU, LOITER, True),
    (stop.SIGNAL, sm.DESCEND, GUIDED, ARDU_SERVO, LOITER, True),
    (stop.SIGNAL, sm.HOLD, PX4_OFFBOARD, flavour(PX4, True), PX4_LOITER, True),
    # the final metre: an error lets the autopilot land; a signal is the pilot's abort
    (stop.INTERNAL_ERROR, sm.FINAL, LAND, ARDU, None, False),
    (stop.INTERNAL_ERROR, sm.FINAL, GUIDED, ARDU_SERVO, LAND, True),
    (stop.SIGNAL, sm.FINAL, LAND, ARDU, LOITER, False),
    (stop.SIGNAL, sm.FINAL, PX4_PRECLAND.landing_mode, PX4_PRECLAND, PX4_LOITER, False),
])
def test_the_stop_holds_or_lands_as_the_phase_says(cause, state, mode, fl, expected, zero):
    plan = stop.plan(cause, state, mode=mode, vl_has_mode=True, armed=True, flavour=fl)
    assert (plan.mode, plan.zero_velocity) == (expected, zero)


def test_the_pilots_mode_a_lost_link_and_the_ground_are_left_alone():
    for state, has_mode, armed in ((sm.DESCEND, False, True), (sm.LINK_LOST, True, True),
                                   (sm.RELEASED, True, True), (sm.SEARCH, True, False)):
        plan = stop.plan(stop.SIGNAL, state, mode=LOITER, vl_has_mode=has_mode, armed=armed,
                         flavour=ARDU)
        assert (plan.mode, plan.zero_velocity) == (None, False), state
    assert "pilot's LOITER stays" in stop.plan(stop.SIGNAL, sm.DESCEND, mode=LOITER,
                                               vl_has_mode=False, armed=True,
                                               flavour=ARDU).says
    # servo on the ground still in GUIDED: LAND disarms it
    assert stop.plan(stop.SIGNAL, sm.LANDED, mode=GUIDED, vl_has_mode=True, armed=True,
                     flavour=ARDU_SERVO).mode == LAND


def test_without_gps_the_stop_lands_since_vls_position_ends_with_vl():
    plan = stop.plan(stop.SIGNAL, sm.DESCEND, mode=GUIDED, vl_has_mode=True, armed=True,
                     flavour=ARDU_SERVO, vision_position=True)
    assert plan.mode == LAND and plan.zero_velocity


def _check_recorded(result, log, phase, mode, cause="internal_error"):
    abort, after = stop_events(log)
    assert abort.previous == phase and abort.state == sm.RELEASED
    assert abort.data["cause"] == cause and abort.data["mode"] == mode
    summary = after[-1]
    assert summary.kind == "summary" and summary.data["mode"] == mode  # the simulator's truth
    assert not summary.data["landed"]
    assert log.complete and log.end["stopped_by"]["cause"] == cause
    assert log.end["stopped_by"]["reason"] == abort.reason
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1
    return abort, errors[0]


@pytest.mark.parametrize("phase, how, mode, says, args", [
    ("search", "none", "LOITER", "returned None, not a list of Detection", []),
    ("descend", "raise", "LOITER", "raised RuntimeError: boom at frame 100", []),
    ("final", "wrong", "LAND", "returned a str ('markers'), not a list of Detection", []),
    # PX4's precland final metre is frames 133-166: from AUTO.PRECLAND to AUTO.LAND
    ("final", "raise", "AUTO.LAND", "raised RuntimeError: boom at frame 150",
     ["--autopilot", "px4"]),
])
def test_a_failing_detector_stops_the_flight_safely(tmp_path, monkeypatch, phase, how, mode,
                                                    says, args):
    at = 150 if args else PHASE_FRAME[phase]
    result, log = land_cli(tmp_path, monkeypatch, at, how, *args)
    assert result.exit_code == 1, result.output
    abort, line = _check_recorded(result, log, phase, mode)
    assert f"detector plugin 'faulty': detect() {says}" in abort.reason
    assert f"detector plugin 'faulty': detect() {says}" in line
    assert log.end["errors"] == [abort.reason]
    if how == "raise":  # the plugin's own traceback is in the log, not on the console
        assert f"boom at frame {at}" in abort.data["traceback"]
    if mode != "LAND":  # a mode change vl asked for, confirmed by the autopilot
        assert after_is_confirmed(log, mode)


def after_is_confirmed(log, mode):
    _, after = stop_events(log)
    return any(e.kind == "info" and e.reason == f"the vehicle is in {mode}" for e in after)


class BrokenRecorder:
    """A sink that fails on the 50th record it is given (as a recorder with a bug would)."""

    def __init__(self):
        self.records = 0
        self.events = []

    def event(self, event):
        self.events.append(event)

    def record(self, stream, t_s, item):
        self.records += 1
        if self.records == 50:
            raise ZeroDivisionError("division by zero")

    def status(self, status):
        pass

    def frame(self, frame):
        pass

    def close(self):
        pass


def test_a_sink_that_raises_mid_flight_is_an_internal_error_named_with_where(fly):
    from vlcli.errors import InternalError

    sink = BrokenRecorder()
    with pytest.raises(InternalError) as ended:
        fly({"seed": 2, "pad.north_m": 0.8, "pad.east_m": 0.5}, sink=sink)
    message = str(ended.value)
    assert message.startswith("internal error: ZeroDivisionError: division by zero (")
    assert "test_stop.py" in message and "LOITER holds position" in message
    abort = next(e for e in sink.events if e.kind == "abort")
    assert abort.data["cause"] == "internal_error" and "ZeroDivisionError" in abort.reason
    assert ended.value.summary["mode"] == "LOITER"  # the simulator's mode after the stop
    assert sink.events[-1].kind == "summary"
