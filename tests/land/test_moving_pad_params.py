"""--moving-pad's parameter checks (vlcli/land/autopilot.py), value by value."""

import pytest

from vlcli.errors import InputError
from vlcli.land import autopilot as ap
from vlcli.mavlink.modes import ARDUPILOT, PX4


@pytest.mark.parametrize("params, words", [
    ({"PLND_OPTIONS": None, "PLND_EST_TYPE": 1}, "the autopilot has no PLND_OPTIONS"),
    ({"PLND_OPTIONS": 0, "PLND_EST_TYPE": 1}, "PLND_OPTIONS is 0: set bit 0 (PLND_OPTIONS=1)"),
    ({"PLND_OPTIONS": 6, "PLND_EST_TYPE": 1}, "PLND_OPTIONS is 6: set bit 0 (PLND_OPTIONS=7)"),
    ({"PLND_OPTIONS": 1, "PLND_EST_TYPE": 0}, "PLND_EST_TYPE is 0 (raw sensor)"),
])
def test_ardupilot_precland_needs_the_moving_target_bit_and_its_kalman_filter(params, words):
    with pytest.raises(InputError, match=None) as got:
        ap.check_moving_pad(ARDUPILOT, False, params, "tcp:127.0.0.1:5760")
    assert words in str(got.value) and got.value.field == "--device tcp:127.0.0.1:5760"


def test_what_passes_and_what_is_not_checked():
    ap.check_moving_pad(ARDUPILOT, False, {"PLND_OPTIONS": 5, "PLND_EST_TYPE": 1})
    ap.check_moving_pad(PX4, False, {"LTEST_MODE": 0})
    # the servo flies the chase itself: the autopilot's moving-target settings do not matter
    ap.check_moving_pad(ARDUPILOT, True, {"PLND_OPTIONS": 0})
    ap.check_moving_pad(PX4, True, {"LTEST_MODE": 1})
    with pytest.raises(InputError, match=r"LTEST_MODE is 1 \(Stationary\).*LTEST_MODE=0"):
        ap.check_moving_pad(PX4, False, {"LTEST_MODE": 1})


def test_the_parameters_read_and_the_speed_in_metres_per_second():
    assert ap.moving_pad_param_names(ARDUPILOT, False, True) == ("PLND_OPTIONS", "WPNAV_SPEED")
    assert ap.moving_pad_param_names(ARDUPILOT, True, True) == ("WPNAV_SPEED",)
    assert ap.moving_pad_param_names(PX4, False, False) == ()
    assert ap.moving_pad_param_names(PX4, True, True) == ("MPC_XY_VEL_MAX",)
    assert ap.max_speed_mps(ARDUPILOT, {"WPNAV_SPEED": 1250.0}) == (12.5, "WPNAV_SPEED")
    assert ap.max_speed_mps(PX4, {"MPC_XY_VEL_MAX": 12.0}) == (12.0, "MPC_XY_VEL_MAX")
    assert ap.max_speed_mps(PX4, {"MPC_XY_VEL_MAX": None}) is None
    assert ap.max_speed_mps(ARDUPILOT, {"WPNAV_SPEED": 0.0}) is None
