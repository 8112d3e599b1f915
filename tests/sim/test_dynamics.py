"""The rigid body against seed 002's equations of motion, and the inner loops that fly it."""

import math

import numpy as np
import pytest

from vlcli.geometry import matrix_from_rpy
from vlcli.sim.dynamics import G_MPS2, Airframe, InnerLoops, RigidBody, Setpoint, State, Wind
from vlcli.sim.poscontrol import PscParams

DT = 1 / 200


def airborne(R=np.eye(3), thrust_n=0.0, omega=(0, 0, 0), down_m=-50.0, airframe=Airframe()):
    s = State(p_ned_m=np.array([0.0, 0.0, down_m]), R_ned_body=np.array(R, dtype=float),
              omega_body_radps=np.array(omega, dtype=float), thrust_n=thrust_n, on_ground=False)
    return RigidBody(airframe, s)


@pytest.mark.parametrize("roll_deg, pitch_deg, yaw_deg", [(10, -5, 30), (-20, 15, -120), (0, 0, 0)])
def test_translational_acceleration_is_seed_002_eq_22_to_24(roll_deg, pitch_deg, yaw_deg):
    phi, theta, psi = (math.radians(a) for a in (roll_deg, pitch_deg, yaw_deg))
    f, m = 20.0, Airframe().mass_kg
    body = airborne(matrix_from_rpy(phi, theta, psi), thrust_n=f)
    body.step(DT, f, np.zeros(3), np.zeros(3))  # at rest: no drag
    s, c = math.sin, math.cos
    expected = np.array([
        -(f / m) * (s(phi) * s(psi) + c(phi) * s(theta) * c(psi)),  # (22)
        -(f / m) * (-s(phi) * c(psi) + c(phi) * s(theta) * s(psi)),  # (23)
        G_MPS2 - (f / m) * c(phi) * c(theta),  # (24)
    ])
    assert body.state.accel_ned_mps2 == pytest.approx(expected, abs=1e-9)
    assert body.state.v_ned_mps == pytest.approx(expected * DT, abs=1e-12)  # eq. 19-20 integrated


def test_rotation_follows_eq_21_euler_equations():
    J = np.diag(Airframe().inertia_kgm2)
    w0 = np.array([1.0, -2.0, 3.0])
    body = airborne(omega=w0)
    body.step(1e-4, 0.0, np.zeros(3), np.zeros(3))
    w_dot = (body.state.omega_body_radps - w0) / 1e-4
    assert w_dot == pytest.approx(np.linalg.solve(J, -np.cross(w0, J @ w0)), rel=1e-9)
    tau = np.array([0.1, -0.2, 0.05])
    body = airborne()
    body.step(1e-3, 0.0, tau, np.zeros(3))
    assert body.state.omega_body_radps == pytest.approx(np.linalg.solve(J, tau) * 1e-3, rel=1e-9)


def test_free_fall_from_two_metres_touches_down_as_physics_says():
    body = airborne(down_m=-2.0, airframe=Airframe(drag_kg_per_m=0.0))
    t = 0.0
    while not body.state.on_ground:
        body.step(DT, 0.0, np.zeros(3), np.zeros(3))
        t += DT
    [touchdown] = body.touchdowns
    assert t == pytest.approx(math.sqrt(2 * 2.0 / G_MPS2), abs=2 * DT)
    assert touchdown["speed_mps"] == pytest.approx(math.sqrt(2 * G_MPS2 * 2.0), rel=0.02)
    for _ in range(100):  # resting: no sinking, no bouncing
        body.step(DT, 0.0, np.zeros(3), np.zeros(3))
    assert body.state.p_ned_m[2] == 0.0 and not body.state.v_ned_mps.any()
    assert len(body.touchdowns) == 1


def fly(body, loops, sp, seconds, wind=None):
    wind = wind or Wind()
    for _ in range(int(round(seconds / DT))):
        f, tau = loops.control(body.state, sp, DT)
        body.step(DT, f, tau, wind.step(DT))


def test_hover_holds_position_with_the_weight_as_thrust():
    body, loops = airborne(down_m=-5.0, thrust_n=15.0), InnerLoops(Airframe())
    fly(body, loops, Setpoint("position", (1.0, -2.0, -6.0), yaw_rad=0.5), 15.0)
    s = body.state
    assert s.p_ned_m == pytest.approx([1.0, -2.0, -6.0], abs=0.01)
    assert s.thrust_n == pytest.approx(Airframe().mass_kg * G_MPS2, rel=0.01)
    assert s.yaw_rad == pytest.approx(0.5, abs=0.01)


def test_position_hold_leans_into_a_steady_wind_as_sitl_does():
    """Quadratic drag: 5 m/s of wind takes a 12 degree lean to hold station (ArduCopter SITL's
    figure); the velocity integrator, not a drag model in the controller, holds the point."""
    body, loops = airborne(down_m=-5.0, thrust_n=15.0), InnerLoops(Airframe())
    wind = Wind(speed_mps=5.0, from_deg=270.0)  # from the west: blows east
    fly(body, loops, Setpoint("position", (0.0, 0.0, -5.0)), 20.0, wind)
    s = body.state
    assert np.hypot(*s.p_ned_m[:2]) < 0.02
    assert math.degrees(s.tilt_rad) == pytest.approx(12.0, abs=0.3)
    b3 = s.R_ned_body @ np.array([0.0, 0.0, 1.0])
    drag = Airframe().drag_kg_per_m * 5.0 ** 2
    assert b3[1] * s.thrust_n == pytest.approx(drag, rel=0.03)  # tilt balances the drag


def test_level_attitude_drifts_with_the_wind_and_turbulence_is_sitls():
    body, loops = airborne(down_m=-5.0, thrust_n=15.7), InnerLoops(Airframe())
    fly(body, loops, Setpoint("attitude"), 8.0, Wind(4.0, 270.0))
    assert body.state.v_ned_mps[1] > 2.0  # carried east
    winds = [Wind(0, 0, 2.0, rng=np.random.default_rng(s)) for s in (1, 1, 2)]
    series, speeds = [], []
    for w in winds:
        steps = []
        for _ in range(20000):
            steps.append(w.step(DT))
            speeds.append(w._h)
        series.append(np.array(steps))
    assert np.array_equal(series[0], series[1]) and not np.array_equal(series[0], series[2])
    # SIM_WIND_TURB 2: the IIR-filtered speed has a standard deviation of about 2 m/s ...
    assert np.std(speeds) == pytest.approx(2.0, rel=0.15)
    # ... in a fresh direction each 400 Hz frame, so the horizontal gust averages out
    assert np.abs(series[0][:, :2].mean(axis=0)).max() < 0.05
    assert not Wind(0, 0, 2.0).step(DT, on_ground=True).any()


def test_velocity_target_is_tracked_within_the_limits():
    body, loops = airborne(down_m=-10.0, thrust_n=15.7), InnerLoops(Airframe())
    fly(body, loops, Setpoint("velocity", (0, 0, -10.0), (3.0, -2.0, 0.5)), 10.0)
    assert body.state.v_ned_mps == pytest.approx([3.0, -2.0, 0.5], abs=0.05)
    fly(body, loops, Setpoint("velocity", (0, 0, -10.0), (0.0, 0.0, -9.0)), 6.0)
    assert body.state.v_ned_mps[2] == pytest.approx(-PscParams().speed_up_mps, abs=0.1)
    fly(body, loops, Setpoint("velocity", (0, 0, -10.0), (30.0, 0.0, 0.0)), 8.0)
    tilt = math.degrees(body.state.tilt_rad)
    assert tilt <= PscParams().angle_max_deg + 1.0  # ANGLE_MAX holds against the drag


def test_a_body_dropped_on_a_heaving_moving_deck_meets_its_surface_and_rides_it():
    from vlcli.sim.pad_motion import PadGround, PadMotion

    deck = PadMotion(0.0, 0.0, 0.1, 0.0, kind="deck", speed_mps=1.5, accel_mps2=0.0,
                     heave_m=0.4, roll_deg=5.0, pitch_deg=3.0, period_s=5.0,
                     bounds_m=(-2.0, -2.0, 2.0, 2.0), seed=2)
    ground = PadGround(deck, 0.1, (-0.5, -0.5, 0.5, 0.5))
    s = State(p_ned_m=np.array([0.0, 0.0, -1.5]), v_ned_mps=np.array([1.5, 0.0, 0.0]),
              on_ground=False)
    body = RigidBody(Airframe(drag_kg_per_m=0.0), s, ground)
    t = 0.0
    while not s.on_ground:
        t += DT
        body.step(DT, 0.0, np.zeros(3), np.zeros(3), t)
    [td] = body.touchdowns
    # first contact on the deck's surface where it was then, not on the plane down = 0
    surface = deck.surface_point(td["p_ned_m"][0], td["p_ned_m"][1], t)
    assert td["p_ned_m"][2] == pytest.approx(surface[0] - 0.1, abs=0.02)
    assert td["on_pad"] and td["error_m"] < 0.05  # it fell with the deck's speed
    assert td["contact_speed_mps"] == pytest.approx(
        math.sqrt(2 * G_MPS2 * (1.5 + td["p_ned_m"][2])) - surface[1][2], abs=0.08)
    for _ in range(400):  # two seconds riding: with the deck, on it, at its speed
        t += DT
        body.step(DT, 0.0, np.zeros(3), np.zeros(3), t)
    now = deck.surface_point(s.p_ned_m[0], s.p_ned_m[1], t)
    assert now is not None and s.p_ned_m[2] == pytest.approx(now[0] - 0.1, abs=0.01)
    assert s.p_ned_m[0] == pytest.approx(td["p_ned_m"][0] + 1.5 * 2.0, abs=0.02)
    assert s.v_ned_mps[:2] == pytest.approx([1.5, 0.0], abs=0.05)
    assert len(body.touchdowns) == 1
