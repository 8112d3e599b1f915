"""Precision landing as ArduCopter does it (vlcli.sim.precland, Vehicle's LAND): the estimators,
their STATUSTEXTs, LAND's descent profile over the target, the retry state machine."""

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from support.vehicle_steps import run
from vlcli.sim.precland import PosVelEKF, PrecLandParams
from vlcli.sim.vehicle import GUIDED, LAND, Params, Vehicle

POSITION_MASK = 0b110111111000


def hovering(height_m=5.0, **plnd):
    v = Vehicle(params=Params(ekf_ready_s=0.5, plnd=PrecLandParams(**plnd)))
    run(v, 0.6)
    v.set_mode(GUIDED)
    v.arm()
    v.takeoff(height_m)
    run(v, 3.0 + height_m)
    return v


def camera(target_ned, stop_at_s=math.inf):
    """LANDING_TARGET from the true state each step (until ``stop_at_s``): BODY_FRD, x/y/z."""
    target = np.asarray(target_ned, dtype=float)

    def send(v):
        if v.t_s < stop_at_s:
            rel = v.state.R_ned_body.T @ (target - v.state.p_ned_m)
            v.landing_target(mav.MAV_FRAME_BODY_FRD, True, *rel, 0, 0, float(np.linalg.norm(rel)))
    return send


def texts(v):
    return [(round(t, 2), e) for t, e in v.events if e.startswith("PrecLand")]


@pytest.mark.parametrize("est_type, init_s", [(1, 2.0), (0, 0.0)])
def test_the_kalman_filter_waits_two_seconds_the_raw_estimator_none(est_type, init_s):
    v = hovering(est_type=est_type)
    t0 = v.t_s
    acquired = []
    run(v, 3.0, lambda veh: (camera((1.0, 0.5, 0.1))(veh),
                             acquired.append(veh.precland.target_acquired(veh.t_s))))
    first = acquired.index(True) * v.dt_s
    assert first == pytest.approx(init_s, abs=0.03)  # EKF_INIT_TIME_MS
    said = [e for _, e in texts(v)]
    assert said[0] == "PrecLand: Target Found"
    assert ("PrecLand: Init Complete" in said) == (est_type == 1)
    target = v.precland.target_position_ne(v.t_s, v.nav.p_ned_m)
    assert target == pytest.approx([1.0, 0.5], abs=0.02)
    assert [t for t, e in texts(v)][0] == pytest.approx(t0, abs=0.02)


def test_posvel_ekf_is_arducopters_filter():
    f = PosVelEKF()
    f.init(1.0, 0.04, 0.0, 4.0)
    f.predict(0.1, 0.2, 0.25)
    assert f.x == pytest.approx([1.0, 0.2]) and f.P == pytest.approx([0.08, 0.4, 4.0625])
    f.fuse(1.5, 0.04)
    assert f.x[0] == pytest.approx(1.0 + 0.08 * 0.5 / 0.12)
    assert f.nis(1.0, 0.04) == pytest.approx((1.0 - f.x[0]) ** 2 / (f.P[0] + 0.04))


def test_land_descends_at_land_speed_then_slows_over_the_target():
    """Mode::land_run_vertical_control: LAND_SPEED; with the target measured 0.35-2 m below,
    half LAND_SPEED when centred, slower with the horizontal error, 0.10 m/s at 15 cm."""
    v = hovering(5.0, est_type=0)
    v.set_mode(LAND)
    rates = []
    run(v, 22.0, lambda veh: (camera((0.0, 0.0, 0.1))(veh),
                              rates.append((veh.state.height_m, veh.state.v_ned_mps[2]))))
    assert not v.armed
    high = [r for h, r in rates if 3.0 < h < 4.0]
    low = [r for h, r in rates if 0.6 < h < 1.6]
    assert np.mean(high) == pytest.approx(0.5, abs=0.02)
    assert np.mean(low) == pytest.approx(0.25, abs=0.02)
    # the slowdown itself, for a target 15 cm (and 5 cm) off, 1.5 m below
    v = hovering(1.6, est_type=0)
    v.set_mode(LAND)
    for off in (0.3, 0.05):
        run(v, 0.05, camera((off, 0.0, 0.1)))
        target = v.precland.target_position_ne(v.t_s, v.nav.p_ned_m)
        error = np.hypot(*(target - v.nav.p_ned_m[:2]))
        climb, _ = v._land_climb_rate(False, target)
        assert -climb == pytest.approx(max(0.10, 0.25 - error * 0.25 / 0.15), abs=1e-9)
        assert (-climb == 0.10) == (off == 0.3)


def test_a_lost_target_is_said_and_retried_with_a_rangefinder():
    """PLND_STRICT 1: target lost (LANDING_TARGET_TIMEOUT 2 s), descend PLND_TIMEOUT, then
    "PrecLand: Retrying": back up to where it last saw the target, 1.5 m higher."""
    v = hovering(5.0, est_type=0, timeout_s=2.0)
    v.rangefinder_m = v.state.height_m + 0.1
    v.set_mode(LAND)

    def step(veh):
        veh.rangefinder_m = veh.state.height_m + 0.1
        camera((0.5, 0.0, 0.1), stop_at_s=t_lose)(veh)
    t_lose = v.t_s + 2.0
    heights = []
    run(v, 9.0, lambda veh: (step(veh), heights.append(veh.state.height_m)))
    said = dict((e, t) for t, e in reversed(texts(v)))
    assert said["PrecLand: Target Lost"] == pytest.approx(t_lose + 2.0, abs=0.05)
    # PLND_TIMEOUT after the last estimate, which runs on until the target is lost
    assert said["PrecLand: Retrying"] == pytest.approx(t_lose + 2.0 + 2.0, abs=0.05)
    low = min(heights[:int(6.0 / v.dt_s)])
    assert max(heights) > low + 1.0  # climbed back for the retry
    assert v.armed


def test_without_a_rangefinder_a_lost_target_just_lands():
    v = hovering(3.0, est_type=0)
    v.set_mode(LAND)
    run(v, 12.0, camera((0.5, 0.0, 0.1), stop_at_s=v.t_s + 1.0))
    assert not v.armed  # PLND_ALT_MIN/MAX need a rangefinder: "out of range", descend
    assert "PrecLand: Target Lost" in [e for _, e in texts(v)]


def test_very_strict_never_lands_without_the_target():
    v = hovering(3.0, est_type=0, strict=2)
    v.rangefinder_m = 3.1
    v.set_mode(LAND)

    def step(veh):
        veh.rangefinder_m = veh.state.height_m + 0.1
    run(v, 10.0, step)
    assert v.armed and v.state.height_m == pytest.approx(3.0, abs=0.1)  # holds
    assert "PrecLand: Failsafe Measures" in [e for _, e in texts(v)]


def test_takeoff_spools_up_then_climbs_and_arming_speaks_ardupilot():
    v = Vehicle(params=Params(ekf_ready_s=0.0))
    v.set_mode(LAND)
    assert v.arm() == mav.MAV_RESULT_FAILED
    assert v.statustexts[-1] == (mav.MAV_SEVERITY_CRITICAL, "Arm: LAND mode not armable")
    assert v.set_mode(8) == mav.MAV_RESULT_FAILED
    assert v.statustexts[-1][1] == "No such mode 8"
    v.set_mode(GUIDED)
    v.arm()
    assert v.takeoff(8.0) == mav.MAV_RESULT_ACCEPTED
    heights = []
    run(v, 10.0, lambda veh: heights.append(veh.state.height_m))
    lift = next(i for i, h in enumerate(heights) if h > 0.01) * v.dt_s
    assert 0.8 <= lift <= 1.5  # MOT_SPOOL_TIME, then the TKOFF_SLEW_TIME throttle ramp
    climb = np.diff(heights) / v.dt_s
    assert climb.max() == pytest.approx(v.params.psc.speed_up_mps, abs=0.2)  # WPNAV_SPEED_UP
    assert heights[-1] == pytest.approx(8.0, abs=0.05)


def moving_camera(v0_ned, speed_ne, t0_s):
    """LANDING_TARGET of a target moving at ``speed_ne`` from ``v0_ned`` at ``t0_s``."""
    def send(v):
        target = np.asarray(v0_ned, dtype=float) + np.array([*speed_ne, 0.0]) * (v.t_s - t0_s)
        camera(target)(v)
    return send


def trail_after_land(options, seconds=10.0, param_set=False):
    """(horizontal distance from the moving target, the target velocity LAND feeds forward)
    after ``seconds`` of LAND over a target driving north-east at 1.5 m/s."""
    v = hovering(height_m=8.0, options=0 if param_set else options)
    if param_set:
        v.param_set("PLND_OPTIONS", options)
    speed = (1.2, 0.9)
    send = moving_camera((0.0, 0.0, 0.1), speed, v.t_s)
    run(v, 3.0, send)  # the filter finds it, learns its velocity
    v.set_mode(LAND)
    run(v, seconds, send)
    target = np.array(speed) * (v.t_s - (v.t_s - 3.0 - seconds))
    return (float(np.hypot(*(target - v.state.p_ned_m[:2]))),
            v.precland.target_velocity_ne(v.t_s, v.nav.v_ned_mps))


def test_plnd_options_bit_0_feeds_the_moving_targets_velocity_to_land():
    still_error, still_v = trail_after_land(0)
    moving_error, moving_v = trail_after_land(1)
    assert not still_v.any()  # a still target: no feed-forward, the vehicle trails
    assert moving_v == pytest.approx([1.2, 0.9], abs=0.1)  # AC_PrecLand's velocity, absolute
    assert still_error > 0.5 and moving_error < 0.1


def test_plnd_options_set_over_mavlink_changes_land_and_the_raw_estimator_has_no_velocity():
    error, v = trail_after_land(1, param_set=True)
    assert error < 0.1 and v.any()
    raw = hovering(est_type=0, options=1)
    run(raw, 1.0, moving_camera((0.0, 0.0, 0.1), (1.0, 0.0), raw.t_s))
    assert raw.precland.target_acquired(raw.t_s)
    assert not raw.precland.target_velocity_ne(raw.t_s, raw.nav.v_ned_mps).any()
