"""The ``kf`` filter against exact synthetic truth (tests/filtering/conftest.py)."""

import copy
import math

import numpy as np
import pytest
from scipy.stats import chi2

from vlcli.errors import InputError
from vlcli.filtering import FilterConfig
from vlcli.filtering.kf import KalmanTargetFilter
from vlcli.filtering.measurement import pad_fix
from vlcli.frames import PadPlacement
from vlcli.types import Measurement, PoseEstimate


def nees(state, x_true):
    e = np.concatenate([state.position_ned_m, state.velocity_ned_mps]) - x_true
    return float(e @ np.linalg.solve(state.covariance, e))


def test_before_any_fix_the_state_is_not_valid():
    f = KalmanTargetFilter()
    f.predict(3.0)
    s = f.state
    assert not s.valid and s.stale_s == math.inf and s.yaw_pad_rad is None and s.t_s == 3.0


def test_converges_and_beats_the_raw_measurements(flight):
    steps = flight(seed=1, n=150, accel_sigma_mps2=0.3, v0_sigma_mps=0.2)
    f = KalmanTargetFilter(FilterConfig(init_velocity_sigma_mps=0.2, accel_sigma_mps2=0.3))
    raw, filtered, refused = [], [], 0
    for k, step in enumerate(steps):
        refused += not f.update(step.measurement)  # the 0.999 gate refuses 1 in 1000 good ones
        s = f.state
        assert s.valid and s.stale_s < 0.1 and s.t_s == step.t_s and s.marker_ids == (0,)
        if k >= 60:
            filtered.append(s.position_ned_m - step.x_true[:3])
            raw.append(pad_fix(step.measurement).position_ned_m - step.x_true[:3])
    assert refused <= 2
    rms_f = np.sqrt(np.mean(np.square(filtered)))
    rms_raw = np.sqrt(np.mean(np.square(raw)))
    assert rms_f < 0.6 * rms_raw
    final = f.state
    assert np.abs(final.position_ned_m - steps[-1].x_true[:3]) == \
        pytest.approx(np.zeros(3), abs=0.05)
    assert np.abs(final.velocity_ned_mps - steps[-1].x_true[3:]) == \
        pytest.approx(np.zeros(3), abs=0.3)


def test_covariance_is_consistent_nees_within_chi_square_bounds(flight):
    runs, n = 40, 90
    per_step = np.zeros((runs, n))
    cfg = FilterConfig(init_velocity_sigma_mps=0.5)
    for r in range(runs):
        f = KalmanTargetFilter(cfg)
        for k, step in enumerate(flight(seed=100 + r, n=n)):
            f.update(step.measurement)
            per_step[r, k] = nees(f.state, step.x_true)
    anees = per_step.mean(axis=0)  # average over runs, per step: chi2(6 runs) / runs
    lo, hi = chi2.ppf([0.025, 0.975], 6 * runs) / runs
    inside = np.mean((anees >= lo) & (anees <= hi))
    assert inside >= 0.85
    lo99, hi99 = chi2.ppf([0.005, 0.995], 6 * runs) / runs
    assert lo99 <= anees.mean() <= hi99


def test_an_overconfident_filter_fails_the_same_nees_check(flight):
    # the check above can fail: the same runs with too little process noise do
    per_step = []
    for r in range(10):
        f = KalmanTargetFilter(FilterConfig(init_velocity_sigma_mps=0.5, accel_sigma_mps2=0.1))
        for step in flight(seed=100 + r, n=90, accel_sigma_mps2=1.5):
            f.update(step.measurement)
            per_step.append(nees(f.state, step.x_true))
    assert np.mean(per_step) > chi2.ppf(0.995, 6 * 10 * 90) / (10 * 90)


def test_an_outlier_is_rejected_and_the_next_good_one_taken(flight):
    steps = flight(seed=3, n=80)
    f = KalmanTargetFilter()
    for step in steps[:60]:
        f.update(step.measurement)
    before = f.state
    untouched = copy.deepcopy(f)
    untouched.predict(steps[60].t_s)
    m = steps[60].measurement
    shifted = PoseEstimate(m.pose.R_pad_cam, m.pose.t_pad_cam_m + [0.6, -0.4, 0.0],
                           m.pose.covariance, m.pose.marker_ids, 0.1, "outlier")
    assert not f.update(Measurement(m.t_s, shifted, m.R_ned_body, m.R_body_cam,
                                    m.t_body_cam_m))
    assert f.last_mahalanobis2 > chi2.ppf(0.999, 3)
    after = f.state  # predicted to the outlier's time, not pulled toward it
    assert after.position_ned_m == pytest.approx(untouched.state.position_ned_m, abs=1e-12)
    assert after.covariance == pytest.approx(untouched.state.covariance, abs=1e-15)
    assert after.stale_s == pytest.approx(steps[60].t_s - before.t_s)
    assert f.update(steps[61].measurement) and f.state.stale_s == 0.0


def test_consistently_refused_measurements_restart_the_filter(flight):
    steps = flight(seed=4, n=60)
    f = KalmanTargetFilter(FilterConfig(reset_after_rejections=3))
    for step in steps[:40]:
        f.update(step.measurement)
    jump = np.array([1.0, 0.0, 0.0])  # the pad really is elsewhere (e.g. it was moved)
    results = []
    for step in steps[40:45]:
        m = step.measurement
        moved = PoseEstimate(m.pose.R_pad_cam, m.pose.t_pad_cam_m + jump, m.pose.covariance,
                             m.pose.marker_ids, 0.1, "moved")
        results.append(f.update(Measurement(m.t_s, moved, m.R_ned_body, m.R_body_cam,
                                            m.t_body_cam_m)))
    assert results == [False, False, True, True, True]
    assert np.linalg.norm(f.state.position_ned_m - pad_fix(steps[44].measurement).position_ned_m)\
        > 0.5


def test_a_dropout_is_predicted_with_growing_covariance_and_staleness(flight):
    steps = flight(seed=5, n=150)
    cfg = FilterConfig(stale_limit_s=1.0)
    f = KalmanTargetFilter(cfg)
    for step in steps[:60]:
        f.update(step.measurement)
    t_last = steps[59].t_s
    traces, stales = [], []
    for step in steps[60:120]:  # two seconds without vision
        f.predict(step.t_s)
        s = f.state
        traces.append(np.trace(s.covariance[:3, :3]))
        stales.append(s.stale_s)
        assert s.stale_s == pytest.approx(step.t_s - t_last)
        assert s.valid == (s.stale_s <= cfg.stale_limit_s)
        e = s.position_ned_m - step.x_true[:3]
        assert e @ np.linalg.solve(s.covariance[:3, :3], e) < chi2.ppf(0.9999, 3)
    assert np.all(np.diff(traces) > 0) and np.all(np.diff(stales) > 0)
    assert not f.state.valid and f.state.stale_s > 1.9
    assert f.update(steps[120].measurement)  # a fresh start after too long a gap
    s = f.state
    assert s.valid and s.stale_s == 0.0 and np.trace(s.covariance[:3, :3]) < traces[-1]


def test_a_frame_captured_before_the_last_predict_still_fuses_at_its_own_time(flight):
    steps = flight(seed=6, n=40)
    f = KalmanTargetFilter()
    for step in steps[:30]:
        f.update(step.measurement)
    f.predict(steps[31].t_s + 0.05)  # the loop asks for "now", the next frame is older
    assert f.update(steps[31].measurement)
    assert f.state.t_s == pytest.approx(steps[31].t_s + 0.05)
    assert f.state.stale_s == pytest.approx(0.05)
    assert not f.update(steps[30].measurement)  # older than what is fused: refused


def test_rangefinder_takes_over_the_height_below_half_a_metre(flight):
    # vision reads 4 cm too high close up; the rangefinder is right, seen through the tilt
    steps = flight(seed=7, n=240, start=(0.1, 0.1, 1.5), v0=(0.0, 0.0, -0.3), v0_sigma_mps=0.0,
                   accel_sigma_mps2=0.05, rangefinder_sigma_m=0.01, height_bias_m=0.04,
                   pose_rel=(0.002, 0.004))
    f = KalmanTargetFilter(FilterConfig(rangefinder_sigma_m=0.01))
    above, below = [], []
    for step in steps:
        f.update(step.measurement)
        s = f.state
        if s.height_m > 0.7:
            above.append((s.height_source, s.height_m - step.x_true[2]))
        elif s.height_m < 0.45 and step.x_true[2] > 0.05:
            below.append((s.height_source, s.height_m - step.x_true[2]))
    assert len(above) > 20 and len(below) > 20
    assert {src for src, _ in above} == {"vision"}
    assert {src for src, _ in below} == {"rangefinder"}
    # vision's bias shows above (the camera seems higher), the rangefinder removes it below
    assert np.mean([e for _, e in above]) > 0.02
    assert abs(np.mean([e for _, e in below])) < 0.006


def test_rangefinder_is_ignored_above_the_takeover_height(flight):
    steps = flight(seed=8, n=60, start=(0.0, 0.0, 2.0), rangefinder_sigma_m=0.0)
    f = KalmanTargetFilter()
    for step in steps:
        m = step.measurement  # a rangefinder reading 0.3 m short: not used up here
        f.update(Measurement(m.t_s, m.pose, m.R_ned_body, m.R_body_cam, m.t_body_cam_m,
                             m.rangefinder_m - 0.3))
    assert f.state.height_source == "vision"
    assert abs(f.state.height_m - steps[-1].x_true[2]) < 0.05


def test_a_range_alone_holds_the_height_below_takeover(flight):
    steps = flight(seed=9, n=30, start=(0.0, 0.0, 0.4), v0=(0, 0, 0), v0_sigma_mps=0.0,
                   accel_sigma_mps2=0.05, rangefinder_sigma_m=0.005)
    f = KalmanTargetFilter()
    for step in steps[:10]:
        f.update(step.measurement)
    for step in steps[10:]:
        m = step.measurement
        assert f.update(Measurement(m.t_s, None, m.R_ned_body, m.R_body_cam, m.t_body_cam_m,
                                    m.rangefinder_m))
    s = f.state
    assert s.height_source == "rangefinder" and s.stale_s == pytest.approx(20 / 30)
    assert abs(s.height_m - steps[-1].x_true[2]) < 0.02


@pytest.mark.parametrize("pad_yaw_deg", [179.5, -179.5, 180.0])
def test_pad_yaw_wraps_at_plus_minus_180_degrees(flight, pad_yaw_deg):
    # noise of ~1 deg puts the single measurements on both sides of the wrap
    steps = flight(seed=10, n=90, pad=PadPlacement(0.0, 0.0, 0.0, pad_yaw_deg),
                   sigma_rad=math.radians(1.0))
    raw = [pad_fix(s.measurement).yaw_pad_rad for s in steps]
    assert min(raw) < -3.0 and max(raw) > 3.0
    f = KalmanTargetFilter()
    for step in steps:
        f.update(step.measurement)
        yaw = f.state.yaw_pad_rad
        assert -math.pi <= yaw <= math.pi
        err = math.remainder(yaw - math.radians(pad_yaw_deg), 2 * math.pi)
        assert abs(err) < math.radians(3.0)
    assert abs(math.remainder(f.state.yaw_pad_rad - math.radians(pad_yaw_deg), 2 * math.pi)) \
        < math.radians(0.5)
    assert f.yaw_sigma_rad < math.radians(0.5)


def test_config_is_checked_and_taken_as_a_mapping():
    f = KalmanTargetFilter({"stale_limit_s": 0.3})
    assert f.config.stale_limit_s == 0.3
    class LandSettings:  # some other configuration object: the fields it shares are taken
        stale_limit_s = 0.7
        speed_mps = 2.0

    assert KalmanTargetFilter(LandSettings()).config == FilterConfig(stale_limit_s=0.7)
    with pytest.raises(InputError, match="gate_probability"):
        FilterConfig(gate_probability=1.0)
    with pytest.raises(InputError, match="unknown setting 'stale_s'"):
        KalmanTargetFilter({"stale_s": 1.0})


def test_an_unresolved_quarter_turn_leaves_the_heading_alone(flight):
    """Poses turned by 90 degrees about the pad's centre and flagged yaw_resolved=False (the
    squares detector close up) keep their position but must not move the pad's heading."""
    from dataclasses import replace

    from vlcli.geometry import rot_z

    steps = flight(seed=3, n=60, pad=PadPlacement(0.0, 0.0, 0.0, 30.0))
    f, plain = KalmanTargetFilter(), KalmanTargetFilter()
    turn = rot_z(math.pi / 2)
    for i, step in enumerate(steps):
        m = step.measurement
        plain.update(m)
        if i >= 20:
            p = m.pose
            T = np.kron(np.eye(2), turn)  # position and rotation vector turn alike
            m = replace(m, pose=replace(p, R_pad_cam=turn @ p.R_pad_cam,
                                        t_pad_cam_m=turn @ p.t_pad_cam_m,
                                        covariance=T @ p.covariance @ T.T, yaw_resolved=False))
            assert math.isinf(pad_fix(m).yaw_variance)
        assert f.update(m)
        err = math.remainder(f.state.yaw_pad_rad - math.radians(30.0), 2 * math.pi)
        assert abs(err) < math.radians(3.0)
        # the pad's centre relative to the vehicle does not depend on the turn
        np.testing.assert_allclose(f.state.position_ned_m, plain.state.position_ned_m, atol=1e-9)
