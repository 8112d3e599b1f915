"""ArduPilot's kinematic shaping and position controller (vlcli.sim.poscontrol)."""

import math

import numpy as np
import pytest

from vlcli.sim.poscontrol import (PosControl, PscParams, shape_vel_accel, sqrt_controller)

DT = 1 / 200


def test_sqrt_controller_is_linear_near_and_square_root_far():
    assert sqrt_controller(0.5, 1.0, 2.5) == pytest.approx(0.5)
    assert sqrt_controller(-1.0, 1.0, 2.5) == pytest.approx(-1.0)
    assert sqrt_controller(10.0, 1.0, 2.5) == pytest.approx(math.sqrt(2 * 2.5 * (10.0 - 1.25)))
    assert sqrt_controller(0.001, 10.0, 2.5, dt=DT) == pytest.approx(0.001 / DT * 0.05)


def test_a_step_of_the_target_is_shaped_within_the_acceleration_and_jerk_limits():
    """A 1.5 m step (the precision-landing approach): WPNAV_ACCEL and PSC_JERK_XY bound the
    path, which arrives without overshoot."""
    p = PscParams()
    pc = PosControl(p)
    pc.init_xy(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    accels, positions = [], []
    for _ in range(int(6 / DT)):
        pc.input_pos_xy((1.5, 0.0), DT)
        accels.append(pc.accel_desired.copy())
        positions.append(pc.pos_target[0])
    accels = np.array(accels)
    jerk = np.linalg.norm(np.diff(accels, axis=0), axis=1) / DT
    assert np.linalg.norm(accels, axis=1).max() <= p.accel_xy_mps2 + 1e-9
    assert jerk.max() <= p.jerk_xy_mps3 + 1e-6
    assert max(positions) <= 1.5 + 0.01 and positions[-1] == pytest.approx(1.5, abs=0.005)


def test_vertical_velocity_is_shaped_from_rest():
    a, v = 0.0, 0.0
    for _ in range(int(3 / DT)):
        a = shape_vel_accel(-0.5, 0.0, v, a, -1.0, 1.0, 5.0, DT)
        v += a * DT
    assert v == pytest.approx(-0.5, abs=0.01) and abs(a) < 0.05
