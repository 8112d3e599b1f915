"""Controller ``servo``: the two laws, the descent cone, the yaw, the motor cut, the options."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from vlcli.errors import InputError
from vlcli.land.servo import ServoConfig, ServoController, servo_config
from vlcli.land.strategy import controller_config
from vlcli.types import TargetState


def _state(north, east, height, t=1.0, *, v=(0.0, 0.0, 0.0), yaw_pad=None, stale=0.0,
           valid=True):
    return TargetState(t, np.array([north, east, height]), np.array(v), np.eye(6) * 1e-4,
                       yaw_pad, stale, valid)


TEL = SimpleNamespace(attitude=SimpleNamespace(yaw_rad=0.3))


def test_p_law_is_seed_001s_v_equals_k_e():
    c = ServoController({"law": "p", "kp": 0.5, "kp_z": 0.4, "gear_height_m": 0.0})
    cmd = c.step(_state(0.4, -0.2, 3.0), TEL)
    assert cmd.kind == "velocity"
    np.testing.assert_allclose(cmd.velocity_ned_mps[:2], [0.2, -0.1])  # toward the pad
    # 0.447 m off at 3 m is inside the cone (0.06 + 0.2 * 3 = 0.66 m) but past its middle
    radius = 0.06 + 0.2 * 3.0
    expected = min(0.8, 0.4 * 3.0) * min(1.0, 2 * (1 - math.hypot(0.4, 0.2) / radius))
    assert cmd.velocity_ned_mps[2] == pytest.approx(expected)


def test_no_descent_outside_the_cone_and_the_cone_narrows_with_height():
    c = ServoController({"law": "p", "gear_height_m": 0.0})
    assert c.step(_state(0.5, 0.0, 1.0), TEL).velocity_ned_mps[2] == 0.0  # 0.26 m allowed
    assert c.step(_state(0.5, 0.0, 4.0), TEL).velocity_ned_mps[2] > 0.0  # 0.86 m allowed
    assert c.allowed_radius_m(0.0) < c.allowed_radius_m(1.0) < c.allowed_radius_m(5.0)


def test_descent_is_slower_near_the_ground():
    c = ServoController({"law": "p", "gear_height_m": 0.0})
    speeds = [c.step(_state(0.0, 0.0, h), TEL).velocity_ned_mps[2] for h in (4.0, 1.0, 0.3)]
    assert speeds[0] > speeds[1] > speeds[2] >= ServoConfig().min_descent_mps


def test_pid_integrators_remove_a_steady_offset_and_are_clamped():
    c = ServoController({"law": "pid", "ki_pos": 0.5, "i_limit_mps": 0.2})
    first = c.step(_state(0.25, 0.0, 3.0, t=0.0), TEL).velocity_ned_mps[0]
    for k in range(1, 200):  # a steady 0.25 m offset the vehicle never closes (a wind)
        last = c.step(_state(0.25, 0.0, 3.0, t=k * 0.1), TEL).velocity_ned_mps[0]
    assert last > first
    np.testing.assert_allclose(c._i_pos, [0.2, 0.0])  # clamped at i_limit_mps


def test_pid_integrators_wait_for_the_pad_to_be_near():
    c = ServoController({"law": "pid", "i_zone_m": 0.3})
    for k in range(100):  # 10 s of a 1 m approach: nothing is integrated
        c.step(_state(-1.0, 0.6, 3.0, t=k * 0.1), TEL)
    np.testing.assert_allclose(c._i_pos, [0.0, 0.0])
    np.testing.assert_allclose(c._i_vel, [0.0, 0.0])
    c.step(_state(0.2, 0.0, 3.0, t=10.0), TEL)
    c.step(_state(0.2, 0.0, 3.0, t=10.1), TEL)
    assert c._i_pos[0] > 0.0


def test_pid_anti_windup_freezes_the_integrator_while_saturated():
    c = ServoController({"law": "pid", "max_speed_mps": 0.5})
    for k in range(100):  # 5 m off: the output saturates at once
        cmd = c.step(_state(5.0, 0.0, 3.0, t=k * 0.1), TEL)
    assert np.hypot(*cmd.velocity_ned_mps[:2]) == pytest.approx(0.5)
    np.testing.assert_allclose(c._i_pos, [0.0, 0.0])


def test_yaw_turns_to_the_pads_orientation_within_the_rate_limit():
    c = ServoController({"k_yaw": 1.0, "max_yaw_rate_dps": 45})
    assert c.step(_state(0, 0, 2, yaw_pad=0.5), TEL).yaw_rate_radps == pytest.approx(0.2)
    assert c.step(_state(0, 0, 2, yaw_pad=-2.5), TEL).yaw_rate_radps == \
        pytest.approx(-math.radians(45))
    # the short way round through +-180 degrees
    tel = SimpleNamespace(attitude=SimpleNamespace(yaw_rad=3.0))
    assert c.step(_state(0, 0, 2, yaw_pad=-3.0), tel).yaw_rate_radps == \
        pytest.approx(2 * math.pi - 6.0)
    assert c.step(_state(0, 0, 2, yaw_pad=None), TEL).yaw_rate_radps == 0.0


def test_motor_cut_under_8_cm_within_10_cm_and_only_then():
    c = ServoController({"gear_height_m": 0.1})
    assert c.step(_state(0.05, 0.05, 0.17), TEL).kind == "disarm"  # feet 7 cm up, 7 cm off
    assert c.step(_state(0.09, 0.05, 0.17), TEL).kind == "velocity"  # 10.3 cm off
    assert c.step(_state(0.0, 0.0, 0.19), TEL).kind == "velocity"  # feet 9 cm up


def test_lost_or_stale_target_holds_and_climbs():
    c = ServoController()
    for state in (_state(0.2, 0.1, 3.0, valid=False), _state(0.2, 0.1, 3.0, stale=0.8)):
        cmd = c.step(state, TEL)
        assert cmd.kind == "velocity"
        np.testing.assert_allclose(cmd.velocity_ned_mps, [0.0, 0.0, -0.3])
    assert not c.locked()
    top = c.lost_command(0.0, 10.5, "lost")
    np.testing.assert_allclose(top.velocity_ned_mps, [0.0, 0.0, 0.0])  # not above 10 m


def test_lost_below_the_final_height_keeps_going_straight_down_slowly():
    c = ServoController({"gear_height_m": 0.0})
    c.step(_state(0.02, 0.01, 0.6), TEL)
    cmd = c.step(_state(0.02, 0.01, 0.6, stale=0.8), TEL)
    np.testing.assert_allclose(cmd.velocity_ned_mps, [0.0, 0.0, ServoConfig().min_descent_mps])


def _tel(x=0.0, y=0.0, vx=0.0, vy=0.0, t=1.0):
    lp = SimpleNamespace(x_m=x, y_m=y, z_m=-0.3, vx_mps=vx, vy_mps=vy, vz_mps=0.0, time_boot_s=t)
    return SimpleNamespace(attitude=TEL.attitude, local_position=lp)


def test_touchdown_band_commits_to_a_steady_descent_that_a_drift_does_not_stop():
    c = ServoController({"gear_height_m": 0.0})
    touchdown = ServoConfig().touchdown_mps
    # in the band but 8 cm off: not committed, the cone (0.06 + 0.2 * 0.25 m) slows the descent
    assert c.step(_state(0.08, 0.0, 0.25), TEL).velocity_ned_mps[2] < touchdown
    assert not c.committed
    cmd = c.step(_state(0.03, 0.0, 0.25), TEL)  # centred within 5 cm: committed
    assert c.committed and cmd.velocity_ned_mps[2] == pytest.approx(touchdown)
    # a gust pushes it 9 cm off, outside the cone at 0.15 m: it keeps going down regardless
    cmd = c.step(_state(0.09, 0.0, 0.15), TEL)
    assert cmd.velocity_ned_mps[2] == pytest.approx(touchdown) and cmd.velocity_ned_mps[0] > 0
    # above the band (a hold climbed it out) the cone rules again
    assert c.step(_state(0.3, 0.0, 0.5), TEL).velocity_ned_mps[2] == 0.0
    assert not c.committed


def test_lost_in_the_touchdown_band_keeps_descending_onto_the_pads_last_local_position():
    c = ServoController({"gear_height_m": 0.0, "kp_pos": 1.0})
    c.step(_state(0.02, 0.01, 0.2, t=1.0), _tel(x=5.0, y=-2.0, t=1.0))  # pad at (5.02, -1.99)
    assert c.committed
    # blind: the autopilot's odometry says the wind pushed the vehicle 6 cm south, 3 cm west
    cmd = c.step(_state(0.02, 0.01, 0.2, t=1.6, valid=False), _tel(x=4.94, y=-2.03, t=1.6))
    np.testing.assert_allclose(cmd.velocity_ned_mps, [0.08, 0.04, ServoConfig().touchdown_mps])
    assert "last seen" in cmd.reason
    # a stale fix in the band steers on the odometry too, not on the stale vector
    c2 = ServoController({"gear_height_m": 0.0, "law": "p", "kp": 1.0})
    c2.step(_state(0.0, 0.0, 0.2, t=1.0), _tel(x=1.0, y=1.0, t=1.0))
    cmd = c2.step(_state(0.0, 0.0, 0.2, t=1.2, stale=0.2), _tel(x=0.9, y=1.0, t=1.2))
    assert cmd.velocity_ned_mps[0] == pytest.approx(0.1)
    # without a local position: straight down at the touchdown speed
    c3 = ServoController({"gear_height_m": 0.0})
    c3.step(_state(0.0, 0.0, 0.2), TEL)
    cmd = c3.lost_command(2.0, None, "no frame: hold and climb")
    np.testing.assert_allclose(cmd.velocity_ned_mps, [0.0, 0.0, ServoConfig().touchdown_mps])


def test_lost_after_leaving_the_band_is_no_longer_a_committed_touchdown():
    c = ServoController({"gear_height_m": 0.0})
    c.step(_state(0.0, 0.0, 0.2), TEL)
    assert c.committed
    cmd = c.lost_command(2.0, 2.0, "no frame: hold and climb")  # the vehicle is 2 m up now
    assert not c.committed  # last seen below 1 m: the slow straight-down of a final descent
    np.testing.assert_allclose(cmd.velocity_ned_mps, [0.0, 0.0, ServoConfig().min_descent_mps])


def test_pid_inner_loop_takes_the_autopilots_velocity_when_the_filter_has_none():
    unknown = np.eye(6) * 1e6  # the ``none`` filter: velocity not estimated
    state = TargetState(1.0, np.array([0.1, 0.0, 3.0]), np.zeros(3), unknown, None, 0.0, True)
    c = ServoController({"law": "pid", "kp_pos": 1.0, "ki_pos": 0.0, "kp_vel": 0.5})
    cmd = c.step(state, _tel(vx=-0.2))  # drifting away at 0.2 m/s: push harder
    assert cmd.velocity_ned_mps[0] == pytest.approx(0.1 + 0.5 * (0.1 + 0.2))
    # with no velocity at all the inner loop adds nothing and integrates nothing
    c = ServoController({"law": "pid", "kp_pos": 1.0, "ki_pos": 0.0})
    for k in range(50):
        cmd = c.step(TargetState(k * 0.1, np.array([0.1, 0.0, 3.0]), np.zeros(3), unknown,
                                 None, 0.0, True), TEL)
    assert cmd.velocity_ned_mps[0] == pytest.approx(0.1)


def test_lock_needs_consecutive_fresh_fixes():
    c = ServoController({"lock_fixes": 3})
    for k in range(3):
        assert not c.locked()
        c.step(_state(0.2, 0.1, 3.0, t=k * 0.1), TEL)
    assert c.locked()


@pytest.mark.parametrize("options, field, words", [
    ({"nonsense": "1"}, "--servo", "unknown servo option 'nonsense'"),
    ({"kp": "fast"}, "--servo", "kp='fast' is not a number"),
    ({"kp": "-1"}, "--servo", ">= 0"),
    ({"kp": "nan"}, "--servo", "kp='nan' must be a finite number"),
    ({"max_descent_mps": "1e9"}, "--servo", "max_descent_mps='1e9' must be a finite number >= 0 "
                                            "and at most 10"),
    ({"max_height_m": "5000"}, "--servo", "at most 120"),
    ({"max_yaw_rate_dps": "1000"}, "--servo", "at most 360"),
    ({"kp_pos": "1e6"}, "--servo", "at most 1000"),
    ({"law": "lqr"}, "--servo", "law='lqr'"),
    ({"min_descent_mps": "1.0", "max_descent_mps": "0.5"}, "--servo", "below"),
])
def test_bad_servo_options_are_refused_naming_them(options, field, words):
    with pytest.raises(InputError) as err:
        servo_config(options)
    assert err.value.field == field and words in str(err.value)


def test_strategy_options_checked_against_the_strategy():
    assert controller_config("servo", law="p", servo=["kp=0.6"]) == {"kp": "0.6", "law": "p"}
    with pytest.raises(InputError, match="only with --strategy servo"):
        controller_config("precland", law="p")
    with pytest.raises(InputError, match="--engage land"):
        controller_config("servo", engage="auto")
    with pytest.raises(InputError, match="NAME=VALUE"):
        controller_config("servo", servo=["kp"])
