"""Controller ``servo`` on a moving pad: the pad's velocity as feed-forward, the descent gated
on the relative velocity, a loss followed along the predicted path, a heaving deck's timed
touchdown (synthetic states; the filter's side: tests/filtering/test_kf_moving.py)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from vlcli.land.servo import ServoConfig, ServoController
from vlcli.types import TargetState

TEL = SimpleNamespace(attitude=SimpleNamespace(yaw_rad=0.0))


def _state(north, east, height, t=1.0, *, pad_v=(2.0, 0.0, 0.0), rel_v=None, sigma=0.05,
           stale=0.0, valid=True):
    pad_v = None if pad_v is None else np.array(pad_v, dtype=float)
    rel = np.zeros(3) if rel_v is None else np.array(rel_v, dtype=float)
    return TargetState(t, np.array([north, east, height]), rel, np.eye(6) * 1e-4, None, stale,
                       valid, pad_velocity_ned_mps=pad_v,
                       pad_velocity_sigma_mps=None if pad_v is None else np.full(3, sigma))


def _tel(x=0.0, y=0.0, z=-3.0, vx=0.0, vy=0.0, vz=0.0, t=1.0):
    lp = SimpleNamespace(x_m=x, y_m=y, z_m=z, vx_mps=vx, vy_mps=vy, vz_mps=vz, time_boot_s=t)
    return SimpleNamespace(attitude=TEL.attitude, local_position=lp)


@pytest.mark.parametrize("law", ["p", "pid"])
def test_the_pads_velocity_is_fed_forward(law):
    c = ServoController({"law": law, "gear_height_m": 0.0})
    cmd = c.step(_state(0.0, 0.0, 3.0, pad_v=(2.0, -1.0, 0.0)), TEL)
    np.testing.assert_allclose(cmd.velocity_ned_mps[:2], [2.0, -1.0])
    # the correction toward the pad comes on top of it
    cmd = ServoController({"law": "p", "kp": 0.5}).step(_state(0.4, 0.0, 3.0), TEL)
    np.testing.assert_allclose(cmd.velocity_ned_mps[:2], [2.2, 0.0])


def test_an_unsure_or_absent_pad_velocity_is_not_fed_forward():
    for state in (_state(0.0, 0.0, 3.0, sigma=0.8), _state(0.0, 0.0, 3.0, pad_v=None)):
        cmd = ServoController({"law": "p"}).step(state, TEL)
        np.testing.assert_allclose(cmd.velocity_ned_mps[:2], [0.0, 0.0])


def test_the_whole_command_is_held_to_the_vehicles_ground_speed():
    c = ServoController({"law": "p", "kp": 1.0, "max_speed_mps": 1.5, "max_ground_speed_mps": 5})
    cmd = c.step(_state(3.0, 0.0, 3.0, pad_v=(4.2, 0.0, 0.0)), TEL)
    assert cmd.velocity_ned_mps[0] == pytest.approx(5.0)  # 4.2 + 1.5, held to 5
    cmd = c.step(_state(3.0, 0.0, 3.0, pad_v=(0.0, 4.0, 0.0)), TEL)  # (1.5, 4): 4.27 m/s
    np.testing.assert_allclose(cmd.velocity_ned_mps[:2], [1.5, 4.0])
    cmd = c.step(_state(3.0, 0.0, 3.0, pad_v=(0.0, 6.0, 0.0)), TEL)  # (1.5, 6): held to 5
    assert math.hypot(*cmd.velocity_ned_mps[:2]) == pytest.approx(5.0)


def test_no_descent_while_not_keeping_up_with_the_pad():
    c = ServoController({"law": "p", "gear_height_m": 0.0})
    still = ServoController({"law": "p", "gear_height_m": 0.0}).step(
        _state(0.05, 0.0, 3.0, pad_v=None), TEL).velocity_ned_mps[2]
    assert still > 0
    # centred, but falling behind at 1 m/s (the limit at 3 m: 0.3 + 0.15 * 3 = 0.75 m/s)
    cmd = c.step(_state(0.05, 0.0, 3.0, rel_v=(1.0, 0.0, 0.0)), TEL)
    assert cmd.velocity_ned_mps[2] == 0.0 and "not keeping up" in cmd.reason
    # keeping up within 0.1 m/s: the same descent as over a still pad
    cmd = c.step(_state(0.05, 0.0, 3.0, rel_v=(0.1, 0.0, 0.0)), TEL)
    assert cmd.velocity_ned_mps[2] == pytest.approx(still)
    # half-way to the limit: slower, and the touchdown band is not entered at speed
    half = c.step(_state(0.05, 0.0, 3.0, rel_v=(0.5, 0.0, 0.0)), TEL).velocity_ned_mps[2]
    assert 0 < half < still
    c.step(_state(0.01, 0.0, 0.2, rel_v=(0.4, 0.0, 0.0)), TEL)
    assert not c.committed
    c.step(_state(0.01, 0.0, 0.2, rel_v=(0.1, 0.0, 0.0)), TEL)
    assert c.committed


def test_a_lost_moving_pad_is_followed_along_its_predicted_path_while_climbing():
    c = ServoController()
    c.step(_state(0.1, 0.0, 3.0, pad_v=(2.0, 1.0, 0.0)), _tel())
    cmd = c.step(_state(0.1, 0.0, 3.0, t=1.8, stale=0.8, pad_v=(2.0, 1.0, 0.0)), _tel())
    np.testing.assert_allclose(cmd.velocity_ned_mps, [2.0, 1.0, -ServoConfig().climb_mps])
    assert "predicted path" in cmd.reason
    cmd = c.lost_command(2.5, 3.5, "no frame: hold and climb")
    np.testing.assert_allclose(cmd.velocity_ned_mps, [2.0, 1.0, -ServoConfig().climb_mps])
    # a still pad (its velocity estimated at about 0): the hold and climb of old
    c = ServoController()
    c.step(_state(0.1, 0.0, 3.0, pad_v=(0.05, -0.02, 0.0)), _tel())
    cmd = c.step(_state(0.1, 0.0, 3.0, t=1.8, stale=0.8), _tel())
    np.testing.assert_allclose(cmd.velocity_ned_mps, [0.0, 0.0, -ServoConfig().climb_mps])


def test_lost_in_the_touchdown_band_steers_onto_where_the_moving_pad_is_now():
    c = ServoController({"gear_height_m": 0.0, "kp_pos": 1.0})
    c.step(_state(0.02, 0.01, 0.2, t=1.0, rel_v=(0.0, 0.0, 0.0)), _tel(x=5.0, y=-2.0, t=1.0))
    assert c.committed
    np.testing.assert_allclose(c.predicted_pad_local_m(1.5), [5.02 + 1.0, -1.99])
    # blind 0.5 s later, the vehicle 0.9 m on: the pad 1.0 m on (2 m/s): follow and close in
    cmd = c.lost_command(1.5, 0.2, "target lost: hold and climb", _tel(x=5.9, y=-2.0, t=1.5))
    np.testing.assert_allclose(cmd.velocity_ned_mps,
                               [2.0 + 0.12, 0.01, ServoConfig().touchdown_mps], atol=1e-9)


def _deck_landing(phase_rad: float, deck_aware: bool, period_s=6.0, heave_m=0.3):
    """The servo over a deck heaving ``heave_m`` (period ``period_s``), the vehicle's vertical
    speed exactly the commanded one; returns the deck's down speed and the vehicle's speed
    relative to it at contact (or at the motor cut)."""
    config = {"gear_height_m": 0.1} if deck_aware else {"gear_height_m": 0.1,
                                                         "deck_heave_m": 10.0}
    c = ServoController(config)
    w = 2 * math.pi / period_s
    dt = 1 / 30
    vehicle_down = -2.0  # 2 m over the deck's mean level (down 0)
    v_vehicle = 0.0
    for k in range(30 * 60):
        t = k * dt
        deck = heave_m * math.sin(w * t + phase_rad)  # down of the deck
        v_deck = heave_m * w * math.cos(w * t + phase_rad)
        feet = vehicle_down + 0.1
        if feet >= deck:
            return v_deck, v_vehicle - v_deck
        state = _state(0.0, 0.0, deck - vehicle_down, t=t, pad_v=(0.0, 0.0, v_deck))
        cmd = c.step(state, _tel(z=vehicle_down, vz=v_vehicle, t=t))
        if cmd.kind == "disarm":
            return v_deck, v_vehicle - v_deck
        v_vehicle = float(cmd.velocity_ned_mps[2])
        vehicle_down += v_vehicle * dt
    raise AssertionError("no touchdown in 60 s")


def test_a_heaving_deck_is_met_past_its_top_never_on_its_way_up():
    phases = np.linspace(0, 2 * math.pi, 12, endpoint=False)
    aware = [_deck_landing(ph, True) for ph in phases]
    for v_deck, v_rel in aware:
        assert v_deck >= -0.05  # the deck is not coming up
        assert 0 < v_rel <= 0.7  # the committed 0.6 m/s relative, no more
    naive = [_deck_landing(ph, False) for ph in phases]
    assert min(v for v, _ in naive) < -0.15  # without the timing it meets a rising deck


def test_a_still_pad_is_no_deck():
    c = ServoController({"gear_height_m": 0.0})
    for k in range(60):
        cmd = c.step(_state(0.0, 0.0, 2.0 - k * 0.01, t=k / 30, pad_v=(0.0, 0.0, 0.0)),
                     _tel(z=-2.0 + k * 0.01, t=k / 30))
        assert "deck" not in cmd.reason


def test_a_lost_circling_pad_is_predicted_round_its_circle():
    """A truck on a 10 m circle at 4 m/s (0.4 rad/s): lost for 1 s, the prediction turns with
    it; a straight one would be 0.8 m off (half its 1.6 m/s^2 times 1 s squared)."""
    r, speed = 10.0, 4.0
    w = speed / r

    def pad(t):  # from north toward east: centre at (0, r)... the pad starts at the origin
        return np.array([r * math.sin(w * t), r * (1 - math.cos(w * t))]), \
            np.array([speed * math.cos(w * t), speed * math.sin(w * t), 0.0])

    c = ServoController({"gear_height_m": 0.0})
    for k in range(61):
        t = k / 30
        (n, e), v = pad(t)
        c.step(_state(0.0, 0.0, 2.0, t=t, pad_v=v), _tel(x=n, y=e, z=-2.0, vx=v[0], vy=v[1],
                                                         t=t))
    seen = 60 / 30
    predicted = c.predicted_pad_local_m(seen + 1.0)
    truth, v_then = pad(seen + 1.0)
    straight = pad(seen)[0] + pad(seen)[1][:2] * 1.0
    assert np.hypot(*(straight - truth)) > 0.7
    assert np.hypot(*(predicted - truth)) < 0.1
    # and a loss follows the turning velocity
    cmd = c.lost_command(seen + 1.0, 3.0, "target lost: hold and climb")
    np.testing.assert_allclose(cmd.velocity_ned_mps[:2], v_then[:2], atol=0.1)


def _circling(seen_s: float, r=10.0, speed=4.0, clockwise=True):
    """A servo that saw a pad circling (radius ``r``, ``speed``) for ``seen_s``, then lost it;
    and the pad's position at a time."""
    w = (1 if clockwise else -1) * speed / r

    def pad(t):
        return np.array([r * math.sin(abs(w) * t), np.sign(w) * r * (1 - math.cos(w * t))])

    c = ServoController({"gear_height_m": 0.0})
    for k in range(round(seen_s * 30) + 1):
        t = k / 30
        v = np.array([speed * math.cos(w * t), speed * math.sin(w * t), 0.0])
        (n, e) = pad(t)
        c.step(_state(0.0, 0.0, 2.0, t=t, pad_v=v), _tel(x=n, y=e, z=-2.0, vx=v[0], vy=v[1],
                                                         t=t))
    return c, pad


@pytest.mark.parametrize("clockwise", [True, False])
def test_a_pad_seen_circling_is_predicted_round_its_circle_as_long_as_it_was_seen_turning(
        clockwise):
    """The circle misses (issue 22): a pad seen 8 s on a 10 m circle at 4 m/s (0.4 rad/s) is
    predicted round it for 8 s blind (3.2 rad: past the quarter turn the prediction used to
    stop at, where it was 9 m off, and the straight line at its last velocity 20 m off)."""
    c, pad = _circling(8.0, clockwise=clockwise)
    seen, later = 8.0, 8.0 + 7.5
    truth = pad(later)
    straight = pad(seen) + np.array([math.cos(3.2), (1 if clockwise else -1) * math.sin(3.2)]) \
        * 4.0 * 7.5
    assert np.hypot(*(straight - truth)) > 15.0
    assert np.hypot(*(c.predicted_pad_local_m(later) - truth)) < 0.6
    v = c.lost_command(later, 3.0, "target lost: hold and climb").velocity_ned_mps[:2]
    w = (1 if clockwise else -1) * 0.4
    np.testing.assert_allclose(v, [4 * math.cos(w * later), 4 * math.sin(w * later)], atol=0.2)


def test_a_brief_turn_is_predicted_only_as_far_as_it_was_seen():
    """A pad seen turning only 1 s (a lane change, a noisy estimate) is not predicted round
    a circle: the turn goes on at most as far as it had gone, then straight."""
    c, pad = _circling(1.0)
    a = c.predicted_pad_local_m(1.0 + 6.0) - c.predicted_pad_local_m(1.0 + 5.0)
    b = c.predicted_pad_local_m(1.0 + 10.0) - c.predicted_pad_local_m(1.0 + 9.0)
    np.testing.assert_allclose(a, b, atol=1e-9)  # straight on by then
    # heading 0.4 rad when lost; on by at most the 0.4 rad it was seen turning (a quarter
    # turn on, as before, would be 1.97)
    heading = math.atan2(a[1], a[0])
    assert 0.4 + 0.1 < heading < 0.8 + 0.02


def _committed_over_a_still_pad(gear_height_m=0.0):
    """A servo committed to the touchdown over a pad standing still (speed 0.05 m/s)."""
    c = ServoController({"gear_height_m": gear_height_m, "kp_pos": 1.0})
    c.step(_state(0.02, 0.0, 0.25, t=1.0, pad_v=(0.05, 0.0, 0.0)), _tel(x=5.0, t=1.0))
    assert c.committed and not c.driven_off
    return c


def test_a_still_pad_driving_off_under_the_touchdown_ends_the_commitment_climbing_after_it():
    c = _committed_over_a_still_pad()
    # its velocity changes by 0.1 m/s: noise, still committed, on down
    cmd = c.step(_state(0.02, 0.0, 0.24, t=1.1, pad_v=(0.15, 0.0, 0.0)), _tel(x=5.0, t=1.1))
    assert c.committed and cmd.velocity_ned_mps[2] == ServoConfig().touchdown_mps
    # 0.2 m/s faster 0.2 s after the commit: it drives off (1 m/s^2): up and after it
    cmd = c.step(_state(0.03, 0.0, 0.24, t=1.2, pad_v=(0.25, 0.0, 0.0)), _tel(x=5.0, t=1.2))
    assert not c.committed and c.driven_off
    assert cmd.velocity_ned_mps[2] == -ServoConfig().max_descent_mps
    assert cmd.velocity_ned_mps[0] > 0.25 and "drove off" in cmd.reason
    np.testing.assert_allclose(c._drive_off_accel, [1.0, 0.0])
    # not committed again while it is driven off, however centred and low
    c.step(_state(0.0, 0.0, 0.2, t=1.3, pad_v=(0.35, 0.0, 0.0)), _tel(x=5.0, t=1.3))
    assert not c.committed and c.driven_off


def test_a_pad_driven_off_out_of_sight_is_chased_speeding_up_as_it_did_not_landed_on_blind():
    c = _committed_over_a_still_pad()
    c.step(_state(0.03, 0.0, 0.24, t=1.2, pad_v=(0.25, 0.0, 0.0)), _tel(x=5.0, t=1.2))
    assert c.driven_off
    # 0.5 s unseen: predicted at 0.25 + 1.0 * 0.5 m/s, 0.25 * 0.5 + 0.5 * 0.5^2 m on
    np.testing.assert_allclose(c.predicted_pad_local_m(1.7), [5.03 + 0.125 + 0.125, 0.0])
    cmd = c.lost_command(1.7, 0.3, "target lost: hold and climb", _tel(x=5.1, t=1.7))
    np.testing.assert_allclose(cmd.velocity_ned_mps,
                               [0.75 + 1.0 * (5.28 - 5.1), 0.0, -ServoConfig().max_descent_mps])
    assert "drove off" in cmd.reason and "predicted path" in cmd.reason
    # up at the final height: level, still after it
    cmd = c.lost_command(1.7, 1.2, "target lost: hold and climb", _tel(x=5.1, t=1.7))
    assert cmd.velocity_ned_mps[2] == 0.0
    # the speeding up is predicted for at most DRIVE_OFF_S (3 s), then on at that speed
    assert c._follow_velocity(1.2 + 10.0)[0] == pytest.approx(0.25 + 3.0)
    # re-found over it and keeping up above the band: an ordinary landing on a moving pad
    c.step(_state(0.05, 0.0, 1.0, t=3.0, pad_v=(2.0, 0.0, 0.0)), _tel(x=8.0, t=3.0))
    assert not c.driven_off


def test_a_pad_moving_at_the_commit_is_no_drive_off():
    # committed on a pad moving at 2 m/s: its velocity's changes (a turn, braking) are the
    # feed-forward's, the commitment holds
    c = ServoController({"gear_height_m": 0.0})
    c.step(_state(0.02, 0.0, 0.25, t=1.0), _tel(t=1.0))
    assert c.committed
    c.step(_state(0.02, 0.0, 0.24, t=1.1, pad_v=(1.5, 0.5, 0.0)), _tel(t=1.1))
    assert c.committed and not c.driven_off


def test_on_a_moving_pads_surface_it_never_steers_back():
    c = ServoController({"gear_height_m": 0.0})
    c.step(_state(0.02, 0.0, 0.25, t=1.0), _tel(t=1.0, vx=2.0))
    cmd = c.step(_state(0.02, 0.0, 0.2, t=1.1), _tel(t=1.1, vx=2.0, vz=0.4))  # sinking
    assert not c.on_surface and "touchdown band" in cmd.reason
    # the feet on the pad (it stopped sinking), 0.3 m behind its centre, the pad pulling away:
    # the command is the vehicle's own velocity (the surface's), no steering back, on down
    for stale, t in ((0.0, 1.2), (0.3, 1.5)):
        cmd = c.step(_state(0.3, 0.0, 0.1, t=t, stale=stale), _tel(x=0.1, t=t, vx=1.8))
        np.testing.assert_allclose(cmd.velocity_ned_mps, [1.8, 0.0, ServoConfig().touchdown_mps])
        assert "surface" in cmd.reason
    cmd = c.lost_command(2.5, 0.1, "target lost: hold and climb", _tel(x=0.1, t=2.5, vx=1.5))
    np.testing.assert_allclose(cmd.velocity_ned_mps, [1.5, 0.0, ServoConfig().touchdown_mps])


def test_on_a_still_pad_the_touchdown_is_as_it_was():
    # a pad never seen moving: no surface rule, the blind touchdown steers as before
    c = ServoController({"gear_height_m": 0.0, "kp_pos": 1.0})
    c.step(_state(0.02, 0.0, 0.25, t=1.0, pad_v=None), _tel(t=1.0))
    c.step(_state(0.02, 0.0, 0.2, t=1.1, pad_v=None), _tel(t=1.1, vz=0.4))
    cmd = c.lost_command(1.8, 0.1, "target lost: hold and climb", _tel(x=-0.1, t=1.8))
    np.testing.assert_allclose(cmd.velocity_ned_mps, [0.12, 0.0, ServoConfig().touchdown_mps])
    assert not c.on_surface and not c.driven_off
