"""A Measurement turned into the pad relative to the vehicle: exact without noise, and a
covariance that matches the spread of the noise it came from."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vlcli.filtering.measurement import measurement_at, pad_fix, rangefinder_height_m
from vlcli.frames import PadPlacement, camera_pose_in_pad
from vlcli.geometry import matrix_from_rpy
from vlcli.types import Measurement, PoseEstimate

from support.filter_flights import MOUNT, noisy_pose


def exact(p_vehicle, R_ned_body, pad, mount=MOUNT, rangefinder_m=None):
    cam = camera_pose_in_pad(p_vehicle, R_ned_body, mount, pad)
    pose = PoseEstimate(cam.R_pad_cam, cam.t_pad_cam_m, np.eye(6) * 1e-6, (3,), 0.0, "exact")
    return Measurement(1.0, pose, R_ned_body, mount.R_body_cam, mount.t_body_cam_m,
                       rangefinder_m)


@pytest.mark.parametrize("pad_yaw_deg", [0.0, 30.0, 179.0, -120.0])
def test_exact_pose_gives_the_true_relative_position_and_pad_heading(pad_yaw_deg):
    pad = PadPlacement(2.0, -1.0, 0.3, pad_yaw_deg)
    p_vehicle = np.array([1.2, 0.5, -4.0])
    R = matrix_from_rpy(math.radians(8), math.radians(-5), math.radians(-100))
    fix = pad_fix(exact(p_vehicle, R, pad))
    assert fix.position_ned_m == pytest.approx(pad.origin_ned_m - p_vehicle, abs=1e-12)
    assert math.remainder(fix.yaw_pad_rad - math.radians(pad_yaw_deg), 2 * math.pi) == \
        pytest.approx(0.0, abs=1e-12)


def test_nothing_to_fix_without_a_pose_or_an_attitude():
    m = exact(np.array([0.0, 0.0, -2.0]), np.eye(3), PadPlacement())
    assert pad_fix(Measurement(1.0, None, np.eye(3), m.R_body_cam, m.t_body_cam_m)) is None
    assert pad_fix(Measurement(1.0, m.pose, None, m.R_body_cam, m.t_body_cam_m)) is None


def test_covariance_matches_the_monte_carlo_spread():
    rng = np.random.default_rng(7)
    pad = PadPlacement(0.0, 0.0, 0.0, 40.0)
    p_vehicle = np.array([-0.7, 0.4, -5.0])
    R_true = matrix_from_rpy(math.radians(10), math.radians(6), math.radians(20))
    cam = camera_pose_in_pad(p_vehicle, R_true, MOUNT, pad)
    sigma_att = math.radians(1.0)
    fixes = []
    for _ in range(4000):
        pose = noisy_pose(cam.R_pad_cam, cam.t_pad_cam_m, rng, sigma_xy_m=0.02, sigma_z_m=0.06,
                          sigma_rad=0.02)
        tilt = np.append(rng.standard_normal(2) * sigma_att, 0.0)
        R = Rotation.from_rotvec(tilt).as_matrix() @ R_true
        fixes.append(pad_fix(Measurement(0.0, pose, R, MOUNT.R_body_cam, MOUNT.t_body_cam_m),
                             sigma_att))
    err = np.array([f.position_ned_m for f in fixes]) - (pad.origin_ned_m - p_vehicle)
    predicted = np.mean([f.covariance for f in fixes], axis=0)
    sample = np.cov(err.T)
    # each entry within a few standard errors of its Monte Carlo estimate (n = 4000)
    scale = np.sqrt(np.outer(np.diag(predicted), np.diag(predicted)))
    assert np.abs(sample - predicted) / scale == pytest.approx(np.zeros((3, 3)), abs=0.08)
    assert (np.abs(err.mean(axis=0)) < 3 * np.sqrt(np.diag(predicted) / len(err))).all()
    yaw_err = [math.remainder(f.yaw_pad_rad - math.radians(40.0), 2 * math.pi) for f in fixes]
    assert np.var(yaw_err) == pytest.approx(np.mean([f.yaw_variance for f in fixes]), rel=0.08)


def test_rangefinder_height_is_tilt_corrected():
    R = matrix_from_rpy(math.radians(20), math.radians(-10), 1.0)
    m = Measurement(0.0, None, R, np.eye(3), np.zeros(3), rangefinder_m=0.6)
    assert rangefinder_height_m(m) == pytest.approx(0.6 * math.cos(math.radians(20))
                                                    * math.cos(math.radians(10)))
    steep = matrix_from_rpy(math.radians(50), 0.0, 0.0)
    assert rangefinder_height_m(Measurement(0.0, None, steep, np.eye(3), np.zeros(3), 0.6)) \
        is None
    assert rangefinder_height_m(Measurement(0.0, None, R, np.eye(3), np.zeros(3), None)) is None
    assert rangefinder_height_m(Measurement(0.0, None, None, np.eye(3), np.zeros(3), 0.6)) is None


def test_measurement_at_takes_the_telemetry_at_the_capture_time():
    from vlcli.mavlink.dialect import mavlink
    from vlcli.mavlink.telemetry import TelemetryStore

    mav = mavlink()
    store = TelemetryStore()
    store.update(mav.MAVLink_attitude_message(1000, 0.0, 0.1, 1.0, 0, 0, 0), t_s=50.0)
    store.update(mav.MAVLink_attitude_message(1020, 0.0, 0.2, 1.0, 0, 0, 0), t_s=50.02)
    for t_ms, cm in ((1000, 100), (1050, 90)):
        store.update(mav.MAVLink_distance_sensor_message(t_ms, 20, 700, cm, 1, 0, 25, 255, 0, 0,
                                                         [0.0] * 4, 0), t_s=50.0)
    m = measurement_at(store, 1.010, None, MOUNT)
    assert m.R_ned_body == pytest.approx(matrix_from_rpy(0.0, 0.15, 1.0))
    assert m.rangefinder_m == pytest.approx(0.98)
    assert m.t_s == 1.010 and np.allclose(m.R_body_cam, MOUNT.R_body_cam)
    late = measurement_at(store, 1.5, None, MOUNT)  # the telemetry stopped long before
    assert late.R_ned_body is None and late.rangefinder_m is None
