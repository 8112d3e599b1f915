"""The state machine alone: observations in, events and actions out."""

from dataclasses import replace

from vlcli.land.machine import Limits, Machine, Observation
from vlcli.mavlink.modes import GUIDED, LAND, LOITER

FLYING = Observation(t_s=10.0, mode=GUIDED, armed=True, on_ground=False, height_m=4.0,
                     horizontal_error_m=0.1, target_age_s=0.05, camera_age_s=0.05,
                     link_age_s=0.05, locked=True, sigma_m=0.05)


def _landing(limits=Limits()):
    m = Machine(limits=limits)
    m.start(0.0, GUIDED, "go")
    _, actions = m.step(FLYING)
    assert m.state == "approach" and actions[0].kind == "set_mode" and actions[0].mode == LAND
    m.step(replace(FLYING, t_s=13.0, mode=LAND))
    assert m.state == "descend"
    return m


def test_rc_override_releases_at_once_and_nothing_more_is_asked():
    m = _landing()
    events, actions = m.step(replace(FLYING, t_s=14.0, mode=LAND, rc_override=True))
    assert m.state == "released" and actions == [] and "RC" in events[0].reason
    assert m.step(replace(FLYING, t_s=15.0, mode=LAND)) == ([], [])
    assert not m.sends_targets


def test_a_mode_vl_did_not_choose_releases():
    m = _landing()
    events, actions = m.step(replace(FLYING, t_s=14.0, mode=LOITER))
    assert m.state == "released" and actions == [] and "LOITER" in events[0].reason


def test_target_loss_in_final_keeps_landing_above_it_climbs():
    m = _landing()
    events, actions = m.step(replace(FLYING, t_s=14.0, mode=LAND, height_m=0.4,
                                     target_age_s=3.0, horizontal_error_m=None))
    assert m.state == "final" and actions == []
    m = _landing()
    events, actions = m.step(replace(FLYING, t_s=14.0, mode=LAND, height_m=3.0,
                                     target_age_s=3.0, horizontal_error_m=None))
    assert m.state == "hold" and [a.kind for a in actions] == ["set_mode", "hold"]
    assert actions[0].mode == GUIDED and actions[1].climb_m == 1.0


def test_retries_are_bounded_then_vl_holds_and_stops():
    m = _landing(Limits(max_retries=2))
    t = 14.0
    lost = dict(height_m=3.0, target_age_s=3.0, horizontal_error_m=None)
    for retry in (1, 2):
        m.step(replace(FLYING, t_s=t, mode=LAND, **lost))
        assert m.state == "hold" and m.retries == retry
        m.step(replace(FLYING, t_s=t + 3.0, mode=GUIDED))
        assert m.state == "approach"
        t += 5.0
    events, actions = m.step(replace(FLYING, t_s=t, mode=LAND, **lost))
    assert m.state == "released" and "after 2 retries" in events[0].reason
    assert actions[0].mode == GUIDED


def test_link_loss_sends_nothing_and_resumes_with_the_autopilots_landing():
    m = _landing()
    events, actions = m.step(replace(FLYING, t_s=14.0, mode=LAND, link_age_s=2.5))
    assert m.state == "link_lost" and actions == [] and not m.sends_targets
    events, actions = m.step(replace(FLYING, t_s=16.0, mode=LAND, link_age_s=0.01))
    assert m.state == "descend" and m.sends_targets


def test_engage_auto_never_changes_the_mode():
    m = Machine(engage="auto")
    m.start(0.0, LOITER, "go")
    _, actions = m.step(replace(FLYING, mode=LOITER))
    assert m.state == "search" and actions == []
    m.step(replace(FLYING, t_s=11.0, mode=LAND))
    assert m.state == "approach"
    _, actions = m.step(replace(FLYING, t_s=12.0, mode=LAND, target_age_s=5.0,
                                horizontal_error_m=None))
    assert actions == []


def test_engage_auto_tells_the_pilot_once_to_switch_to_land():
    m = Machine(engage="auto")
    m.start(0.0, LOITER, "go")
    events, actions = m.step(replace(FLYING, mode=LOITER))
    assert [e.reason for e in events] == [
        "target locked: switch to LAND to land (--engage auto: vl never changes the mode)"]
    assert actions == []
    assert m.step(replace(FLYING, t_s=10.5, mode=LOITER)) == ([], [])


def test_taking_control_is_a_transition_from_the_hand_over():
    m = Machine()
    assert m.state == "handover"
    (event,) = m.start(0.0, GUIDED, "vl in control")
    assert (event.previous, event.state) == ("handover", "search")


def test_search_climbs_in_steps_to_see_more_of_the_ground_then_stops_climbing():
    m = Machine(hold_climbs=False, limits=Limits(search_climb_s=3.0, climb_m=1.0,
                                                 search_height_m=6.5))
    m.start(0.0, LOITER, "go")
    nothing = replace(FLYING, mode=LOITER, horizontal_error_m=None, target_age_s=float("inf"),
                      locked=False, height_m=4.0)
    assert m.step(replace(nothing, t_s=2.9)) == ([], [])  # not yet
    events, actions = m.step(replace(nothing, t_s=3.0))
    assert [(a.kind, a.mode) for a in actions] == [("set_mode", GUIDED), ("hold", None)]
    assert actions[1].climb_m == 1.0 and "climbing 1.0 m" in events[0].reason
    assert m.state == "search"
    assert m.step(replace(nothing, t_s=5.0, mode=GUIDED, height_m=5.0)) == ([], [])
    _, actions = m.step(replace(nothing, t_s=6.0, mode=GUIDED, height_m=5.0))
    assert [a.kind for a in actions] == ["hold"] and actions[0].climb_m == 1.0
    _, actions = m.step(replace(nothing, t_s=9.0, mode=GUIDED, height_m=6.0))
    assert actions[0].climb_m == 0.5  # up to search_height_m, no further
    assert m.step(replace(nothing, t_s=12.0, mode=GUIDED, height_m=6.5)) == ([], [])
    _, actions = m.step(replace(FLYING, t_s=13.0, height_m=6.5))  # seen: land
    assert m.state == "approach" and actions[0].mode == LAND


def test_search_does_not_climb_while_the_pad_is_seen_nor_when_the_pilot_lands():
    m = Machine(limits=Limits(search_climb_s=3.0))
    m.start(0.0, GUIDED, "go")
    seen_not_locked = replace(FLYING, t_s=10.0, locked=False)
    assert m.step(seen_not_locked) == ([], [])
    auto = Machine(engage="auto", limits=Limits(search_climb_s=3.0))
    auto.start(0.0, LOITER, "go")
    nothing = replace(FLYING, t_s=10.0, mode=LOITER, horizontal_error_m=None,
                      target_age_s=float("inf"), locked=False)
    assert auto.step(nothing) == ([], [])  # --engage auto: vl never changes the mode
    waits = Machine(search_mode=None, limits=Limits(search_climb_s=3.0))
    waits.start(0.0, LOITER, "go")
    assert waits.step(nothing) == ([], [])  # nowhere to steer a climb: the search waits
