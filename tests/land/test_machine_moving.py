"""The state machine on a moving pad: a pad faster than the vehicle can follow ends the
landing with its reason; a moving pad lost low is searched for, not landed blind."""

from dataclasses import replace

from vlcli.land.machine import Limits, Machine, Observation
from vlcli.mavlink.modes import GUIDED, LAND

FAST = Limits(max_pad_speed_mps=3.0, max_pad_speed_why="WPNAV_SPEED 4 m/s less 1 m/s for "
              "the wind")
FLYING = Observation(t_s=10.0, mode=GUIDED, armed=True, on_ground=False, height_m=4.0,
                     horizontal_error_m=0.1, target_age_s=0.05, camera_age_s=0.05,
                     link_age_s=0.05, locked=True, sigma_m=0.05, pad_speed_mps=2.0,
                     pad_moving=True)


def _servo(limits=FAST):
    m = Machine(limits=limits, landing_mode=GUIDED, velocity=True)
    m.start(0.0, GUIDED, "go")
    m.step(FLYING)
    assert m.state == "approach"
    m.step(replace(FLYING, t_s=10.5))
    assert m.state == "descend"
    return m


def test_a_pad_too_fast_to_follow_ends_the_landing_with_the_reason():
    m = _servo()
    # a second of estimates above the limit: one noisy one is not enough
    assert m.step(replace(FLYING, t_s=11.0, pad_speed_mps=3.6)) == ([], [])
    m.step(replace(FLYING, t_s=11.2, pad_speed_mps=2.8))  # back under: the clock restarts
    m.step(replace(FLYING, t_s=11.5, pad_speed_mps=3.6))
    assert m.state == "descend"
    events, actions = m.step(replace(FLYING, t_s=12.6, pad_speed_mps=3.7))
    assert m.state == "released"
    abort = events[-1]
    assert abort.kind == "abort" and abort.state == "released"
    assert "the pad moves at 3.7 m/s, faster than the vehicle can follow (3.0 m/s: " \
        "WPNAV_SPEED 4 m/s less 1 m/s for the wind)" in abort.reason
    assert [a.kind for a in actions] == ["hold"] and actions[0].climb_m == 0.0


def test_a_pad_too_fast_is_refused_before_vl_engages():
    m = Machine(limits=FAST, landing_mode=GUIDED, velocity=True)
    m.start(0.0, GUIDED, "go")
    m.step(replace(FLYING, t_s=1.0, locked=False, pad_speed_mps=4.2))
    events, actions = m.step(replace(FLYING, t_s=2.1, locked=False, pad_speed_mps=4.2))
    assert m.state == "released" and "faster than the vehicle can follow" in events[-1].reason
    assert not any(a.kind == "set_mode" and a.mode == GUIDED and m.state == "approach"
                   for a in actions)


def test_without_a_limit_or_a_pad_velocity_nothing_is_too_fast():
    m = _servo(Limits())
    m.step(replace(FLYING, t_s=11.0, pad_speed_mps=9.0))
    m.step(replace(FLYING, t_s=13.0, pad_speed_mps=9.0))
    assert m.state == "descend"
    m = _servo()
    m.step(replace(FLYING, t_s=11.0, pad_speed_mps=None))
    m.step(replace(FLYING, t_s=13.0, pad_speed_mps=None))
    assert m.state == "descend"


def test_a_moving_pad_lost_low_climbs_and_searches_instead_of_landing_blind():
    # the runner's verdict: last seen moving (at 2 m/s), through the loss
    lost = dict(height_m=0.6, target_age_s=2.0, horizontal_error_m=None, pad_speed_mps=None)
    m = _servo()
    m.step(replace(FLYING, t_s=11.0, height_m=0.8))
    events, actions = m.step(replace(FLYING, t_s=13.0, **lost))
    assert m.state == "hold" and "climb 1.0 m" in events[-1].reason
    assert any(a.kind == "hold" and a.climb_m == 1.0 for a in actions)
    # a still pad (its speed about 0) lost as low: the autopilot's LAND, as before
    m = _servo()
    m.step(replace(FLYING, t_s=11.0, height_m=0.8, pad_speed_mps=0.05, pad_moving=False))
    events, actions = m.step(replace(FLYING, t_s=13.0, **lost, pad_moving=False))
    assert m.state == "final" and "lands straight down (LAND)" in events[-1].reason
    assert any(a.kind == "set_mode" and a.mode == LAND for a in actions)


def test_the_machine_takes_the_runners_verdict_on_moving_not_the_speed_it_is_told():
    # one threshold (the controller's moving_mps, the runner's verdict): a pad estimated at
    # 2 m/s the runner does not call moving (e.g. --servo moving_mps=5) is lost low as a still
    # one, and vice versa
    lost = dict(height_m=0.6, target_age_s=2.0, horizontal_error_m=None, pad_speed_mps=None)
    m = _servo()
    m.step(replace(FLYING, t_s=11.0, height_m=0.8, pad_moving=False))
    m.step(replace(FLYING, t_s=13.0, **lost, pad_moving=False))
    assert m.state == "final"
    m = _servo()
    m.step(replace(FLYING, t_s=11.0, height_m=0.8, pad_speed_mps=0.05))
    m.step(replace(FLYING, t_s=13.0, **lost))
    assert m.state == "hold"
