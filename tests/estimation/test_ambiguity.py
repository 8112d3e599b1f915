"""The planar two-fold ambiguity is resolved by evidence (corners, attitude, other markers)
and reported when the evidence is not enough; it is never settled by a coin toss."""

from __future__ import annotations

import math

import numpy as np

from vlcli.estimation import fit
from vlcli.estimation.attitude import Attitude, attitude_of
from vlcli.estimation.ippe import marker_fits
from vlcli.geometry import look_down_pose


def _angle_deg(R1, R2) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R1.T @ R2) - 1) / 2))))


def _close_call(pad, camera, scenes):
    """Marker 4 (70 mm, ~43 px) from 1.5 m, seen almost square-on, corner noise 0.05 px: the
    first seeded draw where the better-fitting of IPPE's two poses is the wrong one."""
    m = pad.marker(4)
    pose = look_down_pose(m.center_m[0] + 0.15, m.center_m[1] - 0.075, 1.5, yaw_deg=30.0)
    for seed in range(200):
        dets = scenes.projected(pad, camera, pose, 0.05, seed, ids={4})
        alone = fit.solve(camera, dets)
        other = alone.choice.other
        if other is not None and _angle_deg(alone.pose.R_pad_cam, pose.R_pad_cam) > \
                _angle_deg(other.pose.R_pad_cam, pose.R_pad_cam):
            return pose, seed, dets, alone
    raise AssertionError("no close call found in 200 draws")


def test_close_call_is_reported_not_guessed(pad, camera, scenes):
    pose, _, _, alone = _close_call(pad, camera, scenes)
    assert alone.choice.resolved_by == "unresolved"
    assert alone.choice.evidence < 2 * math.log(1000)
    assert 1.0 <= alone.choice.error_ratio < 2.0
    assert "planar ambiguity unresolved for marker 4" in alone.choice.note("marker 4")


def test_attitude_resolves_the_close_call(pad, camera, scenes):
    pose, _, dets, alone = _close_call(pad, camera, scenes)
    truth = attitude_of(pose.R_pad_cam)
    autopilot = Attitude(truth.roll_rad + math.radians(0.3), truth.pitch_rad - math.radians(0.3),
                         sigma_rad=math.radians(0.5))
    with_attitude = fit.solve(camera, dets, autopilot)
    assert with_attitude.choice.resolved_by == "attitude"
    right = _angle_deg(with_attitude.pose.R_pad_cam, pose.R_pad_cam)
    wrong = _angle_deg(with_attitude.choice.other.pose.R_pad_cam, pose.R_pad_cam)
    sigma_deg = math.degrees(with_attitude.rotation_sigma_rad)
    assert right < 3 * sigma_deg < wrong
    assert with_attitude.choice.note("marker 4") == \
        "planar ambiguity of marker 4 resolved by the attitude"


def test_other_markers_resolve_the_close_call(pad, camera, scenes):
    pose, seed, _, _ = _close_call(pad, camera, scenes)
    dets = scenes.projected(pad, camera, pose, 0.05, seed, ids={4, 3, 6})
    fits = {mf.detection.marker_id: mf.fit for mf in marker_fits(camera, dets)}
    assert fits[4].choice.resolved_by == "other markers"
    assert _angle_deg(fits[4].pose.R_pad_cam, pose.R_pad_cam) < \
        _angle_deg(fits[4].choice.other.pose.R_pad_cam, pose.R_pad_cam)


def test_a_large_oblique_marker_is_decided_by_its_own_corners(pad, camera, scenes):
    m = pad.marker(1)
    pose = look_down_pose(m.center_m[0] - 0.2, m.center_m[1] - 0.3, 0.5, yaw_deg=-20.0,
                          tilt_x_deg=25.0)
    dets = scenes.projected(pad, camera, pose, 0.05, 0, ids={1})
    assert [d.marker_id for d in dets] == [1]
    result = fit.solve(camera, dets)
    assert result.choice.resolved_by in ("reprojection", "unique")
    assert result.choice.note("marker 1") is None
    assert _angle_deg(result.pose.R_pad_cam, pose.R_pad_cam) < 0.5


def test_an_unresolved_ambiguity_is_covered_by_the_covariance(camera, scenes):
    """aruco-nested's 241.7 mm marker alone (its host not found) from 9 and 12 m, corner noise
    as the noise model says: the two poses fit alike and the one kept is often the wrong one,
    metres off. The reported covariance must cover both: the position error's normalised
    square follows chi-square(3) or better (before: a median of ~25, errors 5 sigma off)."""
    from scipy.stats import chi2

    from vlcli.estimation import noise
    from vlcli.pad.resolve import resolve_pad
    from vlcli.types import Detection

    pad = resolve_pad("aruco-nested")
    rng = np.random.default_rng(11)
    scores, far = [], 0
    for k in range(120):
        h = (9.0, 12.0)[k % 2]
        pose = look_down_pose(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), h,
                              rng.uniform(0, 360), rng.uniform(-10, 10), rng.uniform(-10, 10))
        (d,) = scenes.projected(pad, camera, pose, ids={21})
        sigma = noise.prior_sigma_px(noise.side_px(d.corners_px))
        noisy = Detection(d.marker_id, d.corners_px + rng.normal(0, sigma, (4, 2)),
                          d.points_pad_m, d.size_m)
        result = fit.solve(camera, [noisy])
        if result.choice.resolved_by != "unresolved":
            continue
        e = result.pose.t_pad_cam_m - pose.t_pad_cam_m
        far += np.linalg.norm(e) > 1.0
        scores.append(float(e @ np.linalg.solve(result.covariance[:3, :3], e)))
        other = result.choice.other.pose.t_pad_cam_m - result.pose.t_pad_cam_m
        assert other @ np.linalg.solve(result.covariance[:3, :3], other) <= 1.0 + 1e-6
    assert len(scores) >= 80 and far >= 10  # the case the issue reports: metres off
    assert np.median(scores) <= chi2.ppf(0.5, 3)
    assert np.quantile(scores, 0.95) <= chi2.ppf(0.99, 3)
