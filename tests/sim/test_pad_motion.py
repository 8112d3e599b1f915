"""The moving pad (vlcli.sim.pad_motion): its path, its sea, its surface."""

import math

import numpy as np
import pytest

from vlcli.sim.pad_motion import PadGround, PadMotion, from_scenario
from vlcli.sim.scenario import load_scenario


def test_a_still_pad_is_where_the_scenario_puts_it_at_any_time():
    m = PadMotion(3.0, -2.0, 0.1, 30.0)
    for t in (0.0, 5.0, 1e4):
        pose = m.at(t)
        assert np.allclose(pose.origin_ned_m, [3.0, -2.0, 0.1])
        assert np.allclose(pose.v_ned_mps, 0.0)
        assert pose.yaw_deg == 30.0 and pose.tilt_deg == pytest.approx(0.0, abs=1e-9)


def test_straight_stands_until_start_then_ramps_up_to_its_speed_on_its_course():
    m = PadMotion(1.0, 2.0, 0.1, 10.0, kind="straight", speed_mps=4.0, course_deg=90.0,
                  accel_mps2=2.0, start_s=5.0)
    assert np.allclose(m.at(4.9).origin_ned_m, [1.0, 2.0, 0.1])
    # 2 s of ramp (4 m), then 4 m/s: at t = 10 s, 4 + 4 * 3 = 16 m east
    assert np.allclose(m.at(10.0).origin_ned_m, [1.0, 18.0, 0.1], atol=1e-9)
    assert np.allclose(m.at(10.0).v_ned_mps, [0.0, 4.0, 0.0], atol=1e-6)
    assert np.allclose(m.at(6.0).v_ned_mps, [0.0, 2.0, 0.0], atol=1e-6)
    assert m.at(10.0).yaw_deg == 10.0  # a truck's bed does not turn on a straight road


@pytest.mark.parametrize("clockwise", [True, False])
def test_circle_keeps_its_radius_and_turns_the_pad_with_the_course(clockwise):
    r, v = 8.0, 2.0
    m = PadMotion(0.0, 0.0, 0.1, 0.0, kind="circle", speed_mps=v, radius_m=r,
                  course_deg=0.0, accel_mps2=0.0, clockwise=clockwise)
    centre = np.array([0.0, r if clockwise else -r])
    quarter = math.pi * r / 2 / v  # a quarter turn
    for t in (1.0, quarter, 3 * quarter):
        p = m.at(t).origin_ned_m
        assert math.hypot(*(p[:2] - centre)) == pytest.approx(r, abs=1e-9)
        assert np.linalg.norm(m.at(t).v_ned_mps[:2]) == pytest.approx(v, abs=1e-5)
    sign = 1 if clockwise else -1
    assert np.allclose(m.at(quarter).origin_ned_m[:2], [r, sign * r], atol=1e-9)
    assert m.at(quarter).yaw_deg == pytest.approx(sign * 90.0)
    # heading east (clockwise) or west after the quarter turn
    assert np.allclose(m.at(quarter).v_ned_mps[:2], [0.0, sign * v], atol=1e-5)


def test_stop_go_stops_for_its_stop_and_covers_a_leg_each_cycle():
    m = PadMotion(kind="stop-go", speed_mps=2.0, accel_mps2=1.0, go_s=6.0, stop_s=3.0)
    leg = 1.0 * 2 ** 2 + 2.0 * (6.0 - 4.0)  # up 2 s, 2 s at 2 m/s, down 2 s: 8 m
    assert m.distance_m(6.0) == pytest.approx(leg)
    assert m.distance_m(7.5) == pytest.approx(leg)  # stopped
    assert np.allclose(m.at(7.5).v_ned_mps, 0.0, atol=1e-9)
    assert m.distance_m(9.0 * 3) == pytest.approx(3 * leg)
    assert m.at(9.0 + 3.0).v_ned_mps[0] == pytest.approx(2.0, abs=1e-6)


def test_a_short_stop_go_leg_peaks_below_its_speed():
    m = PadMotion(kind="stop-go", speed_mps=5.0, accel_mps2=1.0, go_s=4.0, stop_s=1.0)
    assert m.at(1.5).v_ned_mps[0] == pytest.approx(1.5, abs=1e-5)
    assert m.at(3.0).v_ned_mps[0] == pytest.approx(1.0, abs=1e-5)
    assert m.distance_m(4.0) == pytest.approx(4.0)  # a triangle: 2 s up, 2 s down at 1 m/s2


def test_the_deck_heaves_rolls_and_pitches_within_its_amplitudes_seeded():
    kw = dict(kind="deck", heave_m=0.5, roll_deg=6.0, pitch_deg=3.0, period_s=5.0)
    a, b, c = PadMotion(seed=3, **kw), PadMotion(seed=3, **kw), PadMotion(seed=4, **kw)
    ts = np.linspace(0, 60, 601)
    heave = np.array([-a.at(t).origin_ned_m[2] for t in ts])
    tilt = np.array([a.at(t).tilt_deg for t in ts])
    assert heave.max() <= 0.5 + 1e-9 and heave.min() >= -0.5 - 1e-9
    assert heave.max() - heave.min() > 0.6  # it does move, most of its range
    assert tilt.max() <= math.hypot(6.0, 3.0) + 1e-6 and tilt.max() > 4.0
    assert all(np.allclose(a.at(t).R_ned_pad, b.at(t).R_ned_pad) for t in ts[:20])
    assert not np.allclose(a.at(7.0).origin_ned_m, c.at(7.0).origin_ned_m)
    # its vertical velocity is the heave's derivative
    t, h = 13.0, 1e-4
    dz = (a.at(t + h).origin_ned_m[2] - a.at(t - h).origin_ned_m[2]) / (2 * h)
    assert a.at(t).v_ned_mps[2] == pytest.approx(dz, abs=1e-4)


def test_the_surface_under_a_point_lies_in_the_tilted_deck_plane():
    m = PadMotion(0.0, 0.0, 0.1, 0.0, kind="deck", heave_m=0.3, roll_deg=8.0, pitch_deg=4.0,
                  bounds_m=(-1.0, -1.0, 1.0, 1.0), seed=1)
    for t in (0.5, 2.0, 4.7):
        down, v, q = m.surface_point(0.4, -0.3, t)
        pose = m.at(t)
        on_plane = pose.ned_to_pad([0.4, -0.3, down])
        assert on_plane[2] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(on_plane[:2], q)
    assert m.surface_point(1.6, 0.0, 1.0) is None  # off the deck


def test_the_ground_carries_a_touchdown_truth_against_the_pad_then():
    m = PadMotion(0.0, 0.0, 0.1, 0.0, kind="straight", speed_mps=2.0, accel_mps2=0.0,
                  bounds_m=(-1.0, -1.0, 1.0, 1.0))
    ground = PadGround(m, 0.1, (-0.3, -0.3, 0.3, 0.3))
    down, v, over = ground.contact(np.array([10.2, 0.0, 0.0]), 5.0)  # pad centre at N 10 m
    assert over and down == pytest.approx(0.0) and np.allclose(v, [2.0, 0.0, 0.0], atol=1e-6)
    td = ground.touchdown(np.array([10.2, 0.1, 0.0]), np.array([2.0, 0.0, 0.4]), 5.0)
    assert td["error_m"] == pytest.approx(math.hypot(0.2, 0.1))
    assert td["on_pad"] and td["contact_speed_mps"] == pytest.approx(0.4)
    assert not ground.touchdown(np.array([10.5, 0.0, 0.0]), np.zeros(3), 5.0)["on_pad"]
    assert ground.contact(np.array([0.0, 0.0, 0.0]), 5.0)[2] is False  # the pad has gone


def test_from_scenario_reads_pad_motion_and_the_pads_extent():
    s = load_scenario(None, {"pad.motion.kind": "circle", "pad.motion.speed_mps": 3,
                             "pad.motion.radius_m": 12, "pad.north_m": 2})
    m = from_scenario(s)
    assert m.kind == "circle" and m.radius_m == 12 and m.moves
    assert m.at(0.0).origin_ned_m[0] == 2.0 and m.at(0.0).origin_ned_m[2] == 0.1
    assert m.bounds_m[2] - m.bounds_m[0] > 0.5  # aruco-8's extent, not a default square
