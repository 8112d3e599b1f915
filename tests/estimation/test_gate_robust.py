"""The validity gate's robust step (issue 17): one marker whose corners the detector got wrong
is dropped and named, and the pose from the rest is the true one; two such markers, or a wrong
pad file, are still refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vlcli.estimation.gate import PoseGate, chi2_limit
from vlcli.geometry import look_down_pose

from estimation.test_gate import _noisy, _seen_as

POSE = look_down_pose(0.05, -0.1, 1.5, yaw_deg=25.0, tilt_x_deg=8.0, tilt_y_deg=-5.0)


def _frame(scenes, pad, camera, ids, broken=(), corner_px=0.0, shift_px=(0.0, 0.0)):
    """The markers ``ids`` at ``POSE`` with the gate's prior corner noise; of those in
    ``broken``, corner 0 moved ``corner_px`` (OpenCV's quadrilateral wrong) and every corner
    ``shift_px``."""
    out = []
    for d in _noisy(scenes.projected(pad, camera, POSE, ids=ids), seed=7):
        if d.marker_id in broken:
            c = d.corners_px + np.asarray(shift_px)
            c[0] += corner_px * np.array([0.8, 0.6])
            d = dataclasses.replace(d, corners_px=c)
        out.append(d)
    assert sorted(d.marker_id for d in out) == sorted(ids)
    return out


def _truth_within_sigma(pose) -> bool:
    e = pose.t_pad_cam_m - POSE.t_pad_cam_m
    return float(e @ np.linalg.solve(pose.covariance[:3, :3], e)) < chi2_limit(3, 1e-3)


@pytest.mark.parametrize("corner_px", [10.0, 20.0, 30.0])
@pytest.mark.parametrize("ids, bad", [((1, 6), 1), ((1, 6), 6), ((4, 246), 246)])
def test_a_marker_whose_corners_fit_no_pose_is_dropped(pad, camera, scenes, ids, bad,
                                                       corner_px):
    """Two markers, one corner of one of them 10-30 px off: alone, its corners are no square's
    image, the other's are: it is dropped, named with the reason, and the pose is the
    truth (within its covariance). The gate before the robust step refused these frames."""
    gate = PoseGate.from_registry("joint", pad, camera)
    result = gate.estimate(_frame(scenes, pad, camera, ids, (bad,), corner_px))
    assert result.found, result.reason
    assert result.dropped_id == bad and result.rejected_ids == (bad,)
    assert result.used_ids == tuple(i for i in ids if i != bad)
    note = [n for n in result.pose.notes if n.startswith(f"marker {bad} dropped: ")]
    assert len(note) == 1 and "fit no pose even alone" in note[0] and "px RMS" in note[0]
    assert _truth_within_sigma(result.pose)


@pytest.mark.parametrize("corner_px", [10.0, 20.0, 30.0])
def test_two_markers_with_wrong_corners_are_refused(pad, camera, scenes, corner_px):
    """Never more than one marker dropped: with two broken, no pose."""
    gate = PoseGate.from_registry("joint", pad, camera)
    for ids in [(1, 6), (1, 2, 3), (1, 2, 3, 4)]:
        result = gate.estimate(_frame(scenes, pad, camera, ids, ids[:2], corner_px))
        assert not result.found and result.dropped_id is None
        assert sorted(result.rejected_ids) == sorted(ids)


@pytest.mark.parametrize("corner_px", [10.0, 20.0, 30.0])
def test_a_marker_and_its_nested_marker_broken_alike_are_refused(pad, camera, scenes,
                                                                 corner_px):
    """Markers 246, 164 (nested in it) and 1, the same corner of 246 and 164 moved (the
    detector's blunder at both: the same noise blob): 164's quadrilateral then crosses
    itself, which once made it look 0.7 px across and its allowance 100 px, and 164 and 1
    fitted a pose 0.5 m off (tilted 22 deg) that the gate took. Refused, with or without the
    attitude."""
    from vlcli.estimation.attitude import attitude_of

    dets = _frame(scenes, pad, camera, (246, 164, 1), (246, 164), corner_px)
    truth = attitude_of(POSE.R_pad_cam)
    for attitude in (None, truth):
        result = PoseGate.from_registry("joint", pad, camera).estimate(dets, attitude=attitude)
        assert not result.found, result.pose.t_pad_cam_m - POSE.t_pad_cam_m
        assert sorted(result.rejected_ids) == [1, 164, 246]


def test_a_marker_the_others_outvote_is_dropped(pad, camera, scenes):
    """Markers 1-4, marker 3's corners 4 px off together: each marker's vote takes it in (one
    marker's pose is loose), but the four do not fit one pose. It adds most to the chi-square,
    the other three without it pass: dropped, the pose the truth. With marker 4 not in view
    two would be left, too few (a wrong layout at 8 m slipped through with two)."""
    gate = PoseGate.from_registry("joint", pad, camera)
    result = gate.estimate(_frame(scenes, pad, camera, (1, 2, 3, 4), (3,), shift_px=(4.0, 0.0)))
    assert result.found, result.reason
    assert result.dropped_id == 3 and result.rejected_ids == (3,)
    assert any(n.startswith("marker 3 dropped: ") and "without it markers 1, 2 and 4 pass" in n
               for n in result.pose.notes)
    assert _truth_within_sigma(result.pose)
    np.testing.assert_allclose(result.pose.t_pad_cam_m, POSE.t_pad_cam_m, atol=0.005)
    three = gate.estimate(_frame(scenes, pad, camera, (1, 2, 3), (3,), shift_px=(4.0, -2.0)))
    assert not three.found and three.dropped_id is None


def test_a_wrong_size_or_a_swapped_pair_is_not_fixed_by_a_drop(pad, camera, scenes):
    """Markers that are real squares where the file is wrong fit alone, so a lone drop does
    not apply; two of them with one right marker: dropping one leaves one wrong, refused."""
    from vlcli.synth.wrong_pads import wrong_pad

    gate = PoseGate.from_registry("joint", pad, camera)
    for kind, ids in [("size", (1, 246)), ("swapped", (2, 6)), ("swapped", (2, 6, 1))]:
        wrong = wrong_pad(pad, kind)
        printed = [m for m in wrong.printed.markers if m.id in ids]
        dets = _noisy(_seen_as(wrong.pad_file, camera, POSE, printed), seed=8)
        assert sorted(d.marker_id for d in dets) == sorted(ids)
        result = PoseGate.from_registry("joint", wrong.pad_file, camera).estimate(dets)
        assert result.dropped_id is None and wrong.caught(result), (kind, ids)
    assert gate.estimate(_frame(scenes, pad, camera, (1, 6))).rejected_ids == ()
