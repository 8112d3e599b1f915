"""The ``kf`` filter on a moving pad: with the vehicle's own velocity it estimates the pad's
velocity over ground (exact synthetic truth: tests/support/filter_flights.fly_moving).

The flights: 30 Hz poses 3 m above the pad with 0.3 % (across) and 1 % (along the line of
sight) of the range as noise, the attitude 0.2 deg off, the vehicle chasing and weaving."""

import dataclasses
import math

import numpy as np
import pytest

from support.filter_flights import fly_moving
from vlcli.filtering.kf import KalmanTargetFilter
from vlcli.types import PoseEstimate

FLIGHT = dict(start_rel=(0.3, 0.2, 3.0), attitude_sigma_rad=math.radians(0.2))


def run(steps, config=None):
    f = KalmanTargetFilter(config)
    states = []
    for step in steps:
        f.update(step.measurement)
        states.append(f.state)
    return states


def rms(errors) -> np.ndarray:
    return np.sqrt(np.mean(np.square(errors), axis=0))


@pytest.mark.parametrize("pad_velocity", [(2.0, 1.0, 0.0), (-4.2, 0.0, 0.0), (0.0, 0.5, 0.0)])
def test_a_pad_at_constant_velocity_is_estimated_within_two_seconds(pad_velocity):
    steps = fly_moving(seed=3, n=150, pad_velocity=pad_velocity, vehicle_velocity_sigma_mps=0.02,
                       **FLIGHT)
    states = run(steps)
    errors = []
    for step, s in list(zip(steps, states))[60:]:  # from 2 s on (30 Hz)
        error = s.pad_velocity_ned_mps - step.pad_velocity_true
        errors.append(error)
        assert np.all(s.pad_velocity_sigma_mps[:2] < 0.25)
        assert np.all(np.abs(error) < 3 * s.pad_velocity_sigma_mps)
        # the relative velocity is the pad's less the vehicle's (as reported)
        np.testing.assert_allclose(s.velocity_ned_mps, s.pad_velocity_ned_mps -
                                   step.measurement.vehicle_velocity_ned_mps, atol=1e-12)
        # within 1 % of the range and 2 cm (the chase falls behind a 4.2 m/s pad: 7 m)
        range_m = float(np.linalg.norm(step.x_true[:3]))
        np.testing.assert_allclose(s.position_ned_m, step.x_true[:3], atol=0.02 + 0.01 * range_m)
    assert np.all(rms(errors)[:2] < 0.1)  # m/s, over 2-5 s


def test_a_still_pad_under_a_moving_vehicle_estimates_about_zero():
    steps = fly_moving(seed=5, n=150, pad_velocity=(0.0, 0.0, 0.0), vehicle_lag=0.0,
                       vehicle_velocity_sigma_mps=0.02, **FLIGHT)
    states = run(steps)
    late = np.array([s.pad_velocity_ned_mps for s in states[60:]])
    assert np.all(rms(late)[:2] < 0.1) and rms(late)[2] < 0.15
    assert np.all(np.abs(np.mean(late, axis=0)) < 0.05)
    # the vehicle weaves at 0.3 m/s: the relative velocity is minus the vehicle's
    v_vehicle = np.array([s.measurement.vehicle_velocity_ned_mps for s in steps[60:]])
    assert np.max(np.abs(v_vehicle[:, :2])) > 0.25
    rel = np.array([s.velocity_ned_mps for s in states[60:]])
    assert np.all(rms(rel[:, :2] + v_vehicle[:, :2]) < 0.1)


def test_without_the_vehicles_velocity_the_pads_is_not_estimated():
    steps = fly_moving(seed=1, n=40, with_velocity=False, **FLIGHT)
    s = run(steps)[-1]
    assert s.valid and s.pad_velocity_ned_mps is None and s.pad_velocity_sigma_mps is None


def test_the_first_velocity_turns_the_rate_into_the_pads_velocity():
    plain = fly_moving(seed=2, n=150, pad_velocity=(1.5, 0.0, 0.0), with_velocity=False,
                       **FLIGHT)
    full = fly_moving(seed=2, n=150, pad_velocity=(1.5, 0.0, 0.0), **FLIGHT)
    steps = plain[:30] + full[30:]
    states = run(steps)
    assert states[29].pad_velocity_ned_mps is None
    assert states[30].pad_velocity_ned_mps is not None
    late = np.array([s.pad_velocity_ned_mps for s in states[90:]])
    assert abs(np.mean(late[:, 0]) - 1.5) < 0.05


def test_outliers_are_refused_and_the_estimate_holds():
    steps = fly_moving(seed=7, n=150, pad_velocity=(2.0, 0.0, 0.0), **FLIGHT)
    bad = {70, 71, 95, 120}
    f = KalmanTargetFilter()
    errors = []
    for k, step in enumerate(steps):
        m = step.measurement
        if k in bad:  # the camera 2 m off: a marker mistaken for another
            p = m.pose
            m = dataclasses.replace(m, pose=PoseEstimate(
                p.R_pad_cam, p.t_pad_cam_m + [2.0, -1.5, 0.0], p.covariance, p.marker_ids, 0.1,
                "outlier"))
        accepted = f.update(m)
        assert accepted == (k not in bad)
        if k >= 60:
            s = f.state
            errors.append(s.pad_velocity_ned_mps - step.pad_velocity_true)
            assert np.hypot(*(s.position_ned_m - step.x_true[:3])[:2]) < 0.05
    assert np.all(rms(errors)[:2] < 0.1)


def test_a_heaving_deck_gives_its_heave_rate():
    # 0.3 m amplitude, 6 s period: up to 0.31 m/s up and down
    steps = fly_moving(seed=11, n=300, pad_velocity=(1.0, 0.0, 0.0), heave_m=0.3, **FLIGHT)
    states = run(steps)
    truth = np.array([step.pad_velocity_true[2] for step in steps[60:]])
    est = np.array([s.pad_velocity_ned_mps[2] for s in states[60:]])
    assert np.max(np.abs(truth)) > 0.3
    assert rms(est - truth) < 0.15
    # whether it rises or sinks is right whenever it does so faster than 0.2 m/s
    fast = np.abs(truth) > 0.2
    assert np.mean(np.sign(est[fast]) == np.sign(truth[fast])) > 0.95


def test_the_reported_state_is_predicted_with_the_vehicles_last_velocity():
    steps = fly_moving(seed=4, n=90, pad_velocity=(2.0, 0.0, 0.0), **FLIGHT)
    f = KalmanTargetFilter()
    for step in steps:
        f.update(step.measurement)
    s0 = f.state
    f.predict(s0.t_s + 0.5)
    s1 = f.state
    expected = s0.position_ned_m + 0.5 * (s0.pad_velocity_ned_mps -
                                          steps[-1].measurement.vehicle_velocity_ned_mps)
    np.testing.assert_allclose(s1.position_ned_m, expected, atol=1e-9)
    np.testing.assert_allclose(s1.pad_velocity_ned_mps, s0.pad_velocity_ned_mps)
    assert np.all(s1.pad_velocity_sigma_mps > s0.pad_velocity_sigma_mps)
