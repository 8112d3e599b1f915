"""The precland controller: the parameters it refuses, and LANDING_TARGET as ArduPilot reads it."""

import math

import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.land.precland import PrecLandController, check_params, lag_advice
from vlcli.mavlink.telemetry import Attitude, Telemetry
from vlcli.types import TargetState

GOOD = {"PLND_ENABLED": 1.0, "PLND_TYPE": 1.0, "PLND_EST_TYPE": 1.0, "PLND_LAG": 0.02,
        "RNGFND1_TYPE": 10.0}


@pytest.mark.parametrize("params, says", [
    ({**GOOD, "PLND_ENABLED": 0.0}, "PLND_ENABLED=0"),
    ({**GOOD, "PLND_TYPE": 2.0}, "PLND_TYPE=2 (IRLock)"),
    ({**GOOD, "PLND_ENABLED": None}, "without precision landing"),
])
def test_refuses_unless_precision_landing_takes_landing_target(params, says):
    with pytest.raises(InputError) as info:
        check_params(params, "/dev/ttyACM0")
    text = str(info.value)
    assert says in text and "--device /dev/ttyACM0" in text
    if "without" not in says:
        assert "PLND_ENABLED=1 and PLND_TYPE=1" in text and "reboot" in text


def test_accepts_and_notes_the_estimator_and_a_missing_rangefinder():
    report = check_params({**GOOD, "RNGFND1_TYPE": 0.0})
    assert report.lag_s == 0.02 and not report.rangefinder
    assert any("Kalman" in n for n in report.notes)
    assert any("RNGFND1_TYPE=0" in n for n in report.notes)


def test_lag_advice():
    assert lag_advice(0.07, 0.02).endswith("set PLND_LAG=0.070")
    assert lag_advice(0.025, 0.02) is None
    assert lag_advice(0.07, None) is None


def _state(p_ned, t=1.0):
    return TargetState(t, np.array(p_ned, float), np.zeros(3), np.eye(6) * 1e-4, None, 0.0, True)


def test_landing_target_is_the_body_frd_vector_and_angles_give_ardupilots_line_of_sight():
    att = Attitude(0.0, None, math.radians(8), math.radians(-5), math.radians(30))
    tel = Telemetry(attitude=att)
    p_ned = np.array([0.7, -0.4, 4.2])
    ctl = PrecLandController({"lock_fixes": 2})
    cmd = ctl.step(_state(p_ned, 1.0), tel)
    assert cmd.kind == "landing_target" and not ctl.locked()
    np.testing.assert_allclose(att.R_ned_body @ cmd.position_body_frd_m, p_ned, atol=1e-12)
    assert cmd.distance_m == pytest.approx(np.linalg.norm(p_ned))
    # AC_PrecLand_MAVLink: the angle form's line of sight is (-tan(angle_y), tan(angle_x), 1)
    los = np.array([-math.tan(cmd.angle_y_rad), math.tan(cmd.angle_x_rad), 1.0])
    np.testing.assert_allclose(los / np.linalg.norm(los),
                               cmd.position_body_frd_m / cmd.distance_m, atol=1e-12)
    ctl.step(_state(p_ned, 1.1), tel)
    assert ctl.locked()


def test_nothing_is_sent_for_a_stale_state_and_the_lock_is_lost():
    ctl = PrecLandController({"lock_fixes": 1})
    tel = Telemetry(attitude=Attitude(0.0, None, 0.0, 0.0, 0.0))
    assert ctl.step(_state([0, 0, 3]), tel).kind == "landing_target" and ctl.locked()
    stale = TargetState(2.0, np.array([0.0, 0, 3]), np.zeros(3), np.eye(6), None, 0.9, True)
    assert ctl.step(stale, tel).kind == "none" and not ctl.locked()
