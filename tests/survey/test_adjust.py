"""The bundle adjustment on exact corners: it recovers every marker's pose in either gauge,
and its sigmas are the scatter it shows under corner noise."""

import dataclasses
import math

import numpy as np
import pytest
from support.survey_photos import SURVEY_CAMERA, SURVEY_POSES, displaced_by_sheets, expected

from vlcli.pad.resolve import resolve_pad
from vlcli.survey.adjust import Observation, adjust, bodies_of

PAD = resolve_pad("aruco-8")


def observations(built, noise_px=0.0, rng=None, poses=SURVEY_POSES, scale=None):
    """Every marker's corners of ``built`` projected exactly in every photo (plus noise)."""
    bodies = bodies_of(PAD.markers)
    out = []
    for j, pose in enumerate(poses):
        for b, body in enumerate(bodies):
            for m in body.markers:
                corners = built.marker(m.id).corners_pad_m()
                if scale is not None:  # grow the body about its outer marker's centre
                    anchor = np.append(built.marker(body.markers[0].id).center_m, 0.0)
                    corners = anchor + (corners - anchor) * (1 + scale[b])
                px = SURVEY_CAMERA.project(pose.pad_to_cam(corners))
                if noise_px:
                    px = px + rng.normal(0.0, noise_px, px.shape)
                out.append(Observation(j, b, m, px))
    return bodies, out


def nudged(poses):
    """First camera poses a few centimetres and a degree off, as a fit to the nominal pad is."""
    from vlcli.geometry import rot_x

    return [dataclasses.replace(p, R_pad_cam=p.R_pad_cam @ rot_x(math.radians(1.0)),
                                t_pad_cam_m=p.t_pad_cam_m + [0.02, -0.01, 0.03]) for p in poses]


def test_bodies_keep_a_nested_marker_with_the_one_it_is_printed_in():
    assert [b.ids for b in bodies_of(PAD.markers)] == [(246, 164), (1,), (2,), (3,), (4,),
                                                      (6,), (7,)]


@pytest.mark.parametrize("reference", [None, 1, 246])
def test_exact_corners_give_every_marker_exactly(reference):
    built, _ = displaced_by_sheets(PAD, seed=3)
    bodies, obs = observations(built)
    ref = None if reference is None else next(b for b, body in enumerate(bodies)
                                               if reference in body.ids)
    result = adjust(SURVEY_CAMERA, bodies, obs, nudged(SURVEY_POSES), reference=ref)
    want = expected(PAD, built, reference)
    assert result.rms_px < 1e-6
    assert result.gauge == ("centroid" if reference is None else f"marker {reference}")
    for b, body in enumerate(bodies):
        shift, turn = want[body.markers[0].id]
        assert np.abs(result.shift_m[b] - shift).max() < 1e-8
        assert abs(result.turn_rad[b] - turn) < 1e-8
        assert np.abs(np.linalg.norm(shift)) > 0.5e-3 or reference in body.ids
    # the camera poses come out in the same gauge: the truth carried by it
    if reference is None:
        assert abs(np.mean(result.turn_rad)) < 1e-12 and np.abs(result.shift_m.mean(0)).max() < 1e-12


def test_a_fitted_scale_is_recovered_and_its_mean_held_at_the_files():
    built, _ = displaced_by_sheets(PAD, seed=4)
    scale = np.array([0.002, -0.001, 0.0015, 0.0, -0.002, 0.001, 0.0005])
    bodies, obs = observations(built, scale=scale)
    result = adjust(SURVEY_CAMERA, bodies, obs, nudged(SURVEY_POSES), fit_scale=True,
                    reference=0)
    assert result.rms_px < 1e-6
    # held at marker 246's size: every other marker's size relative to it
    assert np.abs((1 + result.scale) - (1 + scale) / (1 + scale[0])).max() < 1e-8
    centroid = adjust(SURVEY_CAMERA, bodies, obs, nudged(SURVEY_POSES), fit_scale=True)
    assert abs(centroid.scale.mean()) < 1e-12
    assert np.abs((1 + centroid.scale) - (1 + scale) / np.mean(1 + scale)).max() < 1e-8


def test_sigmas_are_the_scatter_under_corner_noise():
    built, _ = displaced_by_sheets(PAD, seed=5)
    rng = np.random.default_rng(11)
    poses = SURVEY_POSES[:4]
    errors, sigmas, sigma0 = [], [], []
    want = expected(PAD, built)
    for _ in range(16):
        bodies, obs = observations(built, 0.3, rng, poses)
        result = adjust(SURVEY_CAMERA, bodies, obs, nudged(poses))
        errors.append([result.shift_m[b] - want[body.markers[0].id][0]
                       for b, body in enumerate(bodies)])
        sigmas.append(np.sqrt(np.diag(result.covariance)).reshape(len(bodies), 3)[:, :2])
        sigma0.append(result.sigma0)
    errors, sigmas = np.array(errors), np.array(sigmas)
    # the residual per degree of freedom is the corner noise, and the sigmas it scales say
    # how far the shifts scatter (16 runs x 14 coordinates: within 20 %)
    assert abs(np.mean(sigma0) / 0.3 - 1) < 0.05
    ratio = np.sqrt(np.mean((errors / sigmas) ** 2))
    assert 0.8 < ratio < 1.2, ratio
    assert 0.03e-3 < sigmas.mean() < 0.3e-3
