"""The validity gate (issue 8 item 1): markers that disagree are rejected and named, a frame
with no consistent set is refused, and good frames pass, with every estimator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlcli.estimation import noise
from vlcli.estimation.attitude import attitude_of
from vlcli.estimation.gate import PoseGate, chi2_limit
from vlcli.geometry import look_down_pose
from vlcli.pad.board import CHARUCO, Board
from vlcli.synth.render import project
from vlcli.synth.target import PlanarTarget
from vlcli.types import Detection

POSE = look_down_pose(0.05, -0.1, 1.5, yaw_deg=25.0, tilt_x_deg=8.0, tilt_y_deg=-5.0)


def _noisy(dets, seed=0, scale=1.0, min_side_px=0.0):
    """The detections with corner noise drawn as the noise model's prior says (seeded), those
    at least ``min_side_px`` across."""
    rng = np.random.default_rng(seed)
    out = []
    for d in dets:
        if noise.side_px(d.corners_px) < min_side_px:
            continue
        sigma = scale * noise.prior_sigma_px(noise.side_px(d.corners_px))
        out.append(Detection(d.marker_id, d.corners_px + rng.normal(0, sigma, d.corners_px.shape),
                             d.points_pad_m, d.size_m, d.kind, d.dictionary))
    return out


def _seen_as(pad, camera, pose, printed_markers) -> list[Detection]:
    """What a detector reports for ``printed_markers`` (where they are really printed) read
    as ``pad``'s markers of the same ids: the print's corners, the pad file's points."""
    out = []
    for m in printed_markers:
        px = project(m.corners_pad_m(), camera, pose)
        if px.min() < 0 or px[:, 0].max() > camera.width_px - 1 \
                or px[:, 1].max() > camera.height_px - 1:
            continue
        cam = pose.pad_to_cam(m.corners_pad_m())
        if (cam[:, 2] <= 0).any() or not np.allclose(  # behind, or folded back by distortion
                camera.undistort_points(px), cam[:, :2] / cam[:, 2:3], atol=1e-6):
            continue
        on_file = pad.marker(m.id)
        out.append(Detection(m.id, px, on_file.corners_pad_m(), on_file.size_m, "aruco",
                             on_file.dictionary))
    return out


def _gate(scenes, pad, camera, name="joint"):
    return PoseGate(scenes.estimator(name, pad, camera), camera, name)


def test_a_charuco_board_with_the_pads_ids_is_refused(pad, camera, scenes):
    """A ChArUco board (DICT_6X6_250, ids 0-16) carries aruco-8's ids 1-7: same ids, another
    layout. Today: found, 25+ px reprojection error."""
    board = Board(CHARUCO, 5, 7, 0.04, 0.02, "DICT_6X6_250")
    printed = [m for m in PlanarTarget.from_board(board).markers if pad.marker(m.id)]
    pose = look_down_pose(0.0, 0.0, 0.45, yaw_deg=10.0, tilt_x_deg=15.0)
    dets = _noisy(_seen_as(pad, camera, pose, printed))
    assert sorted(d.marker_id for d in dets) == [1, 2, 3, 4, 6, 7]
    result = _gate(scenes, pad, camera).estimate(dets)
    assert not result.found and result.pose is None
    assert sorted(result.rejected_ids) == [1, 2, 3, 4, 6, 7]
    assert result.reason.startswith("no consistent pose: markers ")
    assert all(str(i) in result.reason for i in (1, 2, 3, 4, 6, 7))
    assert "px RMS" in result.reason  # the error, against what the noise allows


@pytest.mark.parametrize("name", ["joint", "lmve", "ippe", "area"])
def test_a_marker_printed_at_the_wrong_size_is_rejected_and_named(pad, camera, scenes, name):
    """Marker 2 printed 90 mm instead of 110 mm: dropped, named, and the pose from the others
    is the true one."""
    printed = [m if m.id != 2 else type(m)(m.id, 0.09, m.center_m, m.dictionary)
               for m in pad.markers]
    dets = _noisy(_seen_as(pad, camera, POSE, printed), seed=1)
    assert 2 in [d.marker_id for d in dets]
    attitude = attitude_of(POSE.R_pad_cam)  # area needs it when tilted
    result = _gate(scenes, pad, camera, name).estimate(dets, attitude=attitude)
    assert result.found and result.rejected_ids == (2,)
    assert 2 not in result.used_ids and 2 not in result.pose.marker_ids
    assert any(n.startswith("marker 2 rejected: it disagrees with markers") for n in
               result.pose.notes)
    tolerance = 0.005 if name == "joint" else 0.05  # lmve, ippe, area: less accurate
    np.testing.assert_allclose(result.pose.t_pad_cam_m, POSE.t_pad_cam_m, atol=tolerance)


def test_a_pad_file_that_does_not_match_the_print(pad, camera, scenes):
    """The print has the outer markers on a 500 mm circle, the file says 380 mm: the outer
    markers disagree with the centre pair (and with one another) and are rejected; the pose
    from the centre pair is the true one."""
    printed = [type(m)(m.id, m.size_m, tuple(np.asarray(m.center_m) * 500 / 380), m.dictionary,
                       nested_in=m.nested_in) for m in pad.markers]
    pose = look_down_pose(0.0, 0.05, 1.6, yaw_deg=-40.0, tilt_x_deg=5.0)
    dets = _noisy(_seen_as(pad, camera, pose, printed), seed=2)
    assert len(dets) >= 6
    result = _gate(scenes, pad, camera).estimate(dets)
    outer = sorted(d.marker_id for d in dets if d.marker_id not in (164, 246))
    if result.found:
        assert sorted(result.used_ids) == [164, 246]
        assert sorted(result.rejected_ids) == outer
        e = result.pose.t_pad_cam_m - pose.t_pad_cam_m  # within its sigma (two concentric markers)
        assert e @ np.linalg.solve(result.pose.covariance[:3, :3], e) < chi2_limit(3, 1e-3)
    else:
        assert sorted(result.rejected_ids) == sorted(d.marker_id for d in dets)


def test_the_same_id_twice_in_view(pad, camera, scenes):
    """A second print of marker 3 beside the pad: both detections carry id 3; the one that
    disagrees with the pad is dropped and named, the pose is the true one."""
    m3 = pad.marker(3)
    stray = type(m3)(3, m3.size_m, (-0.62, -0.4), m3.dictionary)
    dets = _noisy(_seen_as(pad, camera, POSE, [*pad.markers, stray]), seed=3)
    assert [d.marker_id for d in dets].count(3) == 2
    result = _gate(scenes, pad, camera).estimate(dets)
    assert result.found and result.rejected_ids == (3,)
    assert result.used_ids.count(3) == 1 and len(result.used_ids) == len(dets) - 1
    np.testing.assert_allclose(result.pose.t_pad_cam_m, POSE.t_pad_cam_m, atol=0.003)


def test_two_markers_that_disagree_are_refused(pad, camera, scenes):
    printed = [m if m.id != 2 else type(m)(m.id, 0.06, m.center_m, m.dictionary)
               for m in pad.markers if m.id in (1, 2)]
    dets = _noisy(_seen_as(pad, camera, POSE, printed), seed=4)
    result = _gate(scenes, pad, camera).estimate(dets)
    assert not result.found
    assert "markers 1 and 2: no two of them agree on a pose" in result.reason


def test_a_pose_below_the_pad_is_refused(pad, camera, scenes):
    """Corners as a camera under the pad would see them (the print mirrored): the camera is
    not in front of the pad."""
    below = look_down_pose(0.0, 0.0, 1.2, yaw_deg=15.0)
    mirror = np.diag([1.0, 1.0, -1.0])
    under = type(below)(mirror @ below.R_pad_cam @ np.diag([-1.0, 1.0, 1.0]),
                        mirror @ below.t_pad_cam_m)
    dets = []
    for m in pad.markers:
        px = project(m.corners_pad_m(), camera, under)
        dets.append(Detection(m.id, px, m.corners_pad_m(), m.size_m))
    result = _gate(scenes, pad, camera).estimate(dets)
    assert not result.found


def test_uncalibrated_planar_is_gated_too(pad, scenes):
    """No camera file: the markers vote with their homographies (marker 2 printed 90 mm
    instead of 110 mm)."""
    from vlcli.camera import CameraModel

    ideal = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
    pose = look_down_pose(0.0, -0.5, 1.3, yaw_deg=20.0, tilt_x_deg=30.0)
    printed = [m if m.id != 2 else type(m)(m.id, 0.09, m.center_m, m.dictionary)
               for m in pad.markers]
    dets = _noisy(_seen_as(pad, ideal, pose, printed), seed=5)
    gate = PoseGate(scenes.estimator("planar", pad, None), None, "planar")
    result = gate.estimate(dets, image_size_px=(1280, 720))
    assert result.found and result.rejected_ids == (2,)
    np.testing.assert_allclose(result.pose.t_pad_cam_m, pose.t_pad_cam_m, atol=0.03)
    good = gate.estimate(_noisy(_seen_as(pad, ideal, pose, pad.markers), seed=5),
                         image_size_px=(1280, 720))
    assert good.found and good.rejected_ids == ()


def _bench_pose(rng, pad, height_m, tilt_max_deg):
    """bench/locate.py's pose: any yaw, tilt up to the maximum in any direction, the optical
    axis aimed near a random marker."""
    yaw = rng.uniform(0.0, 360.0)
    tilt = tilt_max_deg * math.sqrt(rng.uniform())
    marker = pad.markers[rng.integers(len(pad.markers))]
    r, a = 0.25 * height_m * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    aim = np.asarray(marker.center_m) + r * np.array([math.cos(a), math.sin(a)])
    direction = rng.uniform(0, 2 * math.pi)
    pose = look_down_pose(0.0, 0.0, height_m, yaw, tilt * math.cos(direction),
                          tilt * math.sin(direction))
    axis = pose.R_pad_cam[:, 2]
    hit = pose.t_pad_cam_m[:2] - pose.t_pad_cam_m[2] / axis[2] * axis[:2]
    return type(pose)(pose.R_pad_cam, pose.t_pad_cam_m + np.append(aim - hit, 0.0))


@pytest.mark.parametrize("height_m", [0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0])
def test_good_poses_pass_at_every_height_and_tilt_of_the_bench(pad, camera, scenes, height_m):
    """The bench's grid (tilt up to 25 deg), the markers the detector can find (12 px and up),
    corner noise as the noise model says: nothing refused, nothing rejected."""
    rng = np.random.default_rng(int(height_m * 10))
    gate = _gate(scenes, pad, camera)
    seen = 0
    for k in range(40):
        pose = _bench_pose(rng, pad, height_m, 25.0)
        dets = _noisy(scenes.projected(pad, camera, pose), seed=k, min_side_px=12.0)
        if not dets:
            continue
        seen += 1
        result = gate.estimate(dets)
        assert result.found, (k, result.reason)
        assert result.rejected_ids == (), (k, result.pose.notes)
    assert seen >= 30


@pytest.mark.parametrize("height_m, tilt_deg", [(0.5, 20.0), (2.0, 0.0), (2.0, 25.0),
                                                (5.0, 20.0), (8.0, 20.0)])
def test_good_rendered_frames_pass(pad, camera, scenes, height_m, tilt_deg):
    """Rendered as the bench renders them (blur 1 px, noise sigma 3), found by the aruco
    detector: nothing refused, nothing rejected."""
    rng = np.random.default_rng(int(height_m * 100 + tilt_deg))
    gate = _gate(scenes, pad, camera)
    for k in range(3):
        pose = _bench_pose(rng, pad, height_m, tilt_deg)
        dets = scenes.detect(pad, scenes.rendered(pad, camera, pose, seed=k))
        if not dets:
            continue
        result = gate.estimate(dets)
        assert result.found and result.rejected_ids == (), (k, result.reason)


def test_chi2_limit():
    from scipy.stats import chi2

    assert chi2_limit(8) == pytest.approx(chi2.ppf(1 - 1e-6, 8))
    assert chi2_limit(2, 0.05) == pytest.approx(-2 * math.log(0.05))


def test_joint_hands_the_gate_its_residuals(pad, camera, scenes):
    """The fast path reads joint's residuals instead of projecting again: they must be exactly
    where its pose projects the corners, minus the detected corners."""
    from vlcli.estimation.refine import stack

    dets = _noisy(scenes.projected(pad, camera, POSE), seed=7)
    est = scenes.estimator("joint", pad, camera).estimate(dets)
    points, corners = stack(dets)
    projected = camera.project((points - est.t_pad_cam_m) @ est.R_pad_cam)
    np.testing.assert_allclose(est.residuals_px, projected - corners, atol=1e-6)
    assert math.sqrt(np.mean(np.sum(est.residuals_px**2, axis=1))) == \
        pytest.approx(est.reprojection_px, rel=1e-6)


def test_a_quarter_turn_the_detector_could_not_resolve_reaches_the_pose(pad, camera, scenes):
    """A nested-squares pattern close up: the detector says the yaw is known only up to a
    quarter turn; the pose must say so too (land's filter then keeps its heading)."""
    from dataclasses import replace

    dets = _noisy(_seen_as(pad, camera, POSE, pad.markers))
    resolved = _gate(scenes, pad, camera).estimate(dets)
    assert resolved.found and resolved.pose.yaw_resolved
    dets[0] = replace(dets[0], yaw_resolved=False)
    result = _gate(scenes, pad, camera).estimate(dets)
    assert result.found and not result.pose.yaw_resolved
    assert any("quarter turn" in n for n in result.pose.notes)
    np.testing.assert_allclose(result.pose.t_pad_cam_m, resolved.pose.t_pad_cam_m)


# --- the noise model: the camera model's error and the pad as built (issue 17) -------------

HEIGHTS_M = (0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0)  # bench/locate.py's target heights


def _as_built(pad, tolerance_m, seed):
    """``pad``'s markers as assembled by hand: each moved and turned by a seeded error, its
    corners ``tolerance_m`` (1 sigma per axis) from where the file puts them: 0.8 of it the
    move, 0.6 the turn."""
    import dataclasses

    rng = np.random.default_rng(seed)
    return tuple(dataclasses.replace(
        m, center_m=tuple(np.asarray(m.center_m) + rng.normal(0, 0.8 * tolerance_m, 2)),
        rotation_rad=m.rotation_rad + rng.normal(0, 0.6 * tolerance_m / (m.size_m / 2)))
        for m in pad.markers)


def _calibration_of(camera, off_px, rms_px=None):
    """The estimator's camera: a calibration of ``camera`` off by about ``off_px`` (focal
    lengths, principal point, k1), stating ``rms_px`` as vl calibrate writes it."""
    import dataclasses

    k = off_px
    return dataclasses.replace(camera, fx=camera.fx * (1 + 0.002 * k),
                               fy=camera.fy * (1 - 0.002 * k), cx=camera.cx + k,
                               cy=camera.cy - k,
                               distortion=(camera.distortion[0] + 0.004 * k,)
                               + camera.distortion[1:],
                               metadata={} if rms_px is None else {"rms_px": rms_px})


def _detector_noise(dets, seed):
    rng = np.random.default_rng(seed)
    return [Detection(d.marker_id, d.corners_px + rng.normal(
        0, noise.prior_sigma_px(noise.side_px(d.corners_px)), d.corners_px.shape),
        d.points_pad_m, d.size_m, d.kind, d.dictionary) for d in dets]


def _imperfect_frames(pad, camera, built, height_m, n=40, seed=0):
    """Detections of the pad as ``built``, seen by the true ``camera`` from the bench's
    poses at ``height_m``, with the detector's noise: markers 12 px and up."""
    rng = np.random.default_rng(int(height_m * 10) + seed)
    for k in range(n):
        pose = _bench_pose(rng, pad, height_m, 20.0)
        dets = [d for d in _seen_as(pad, camera, pose, built)
                if noise.side_px(d.corners_px) >= 12.0]
        if dets:
            yield pose, _detector_noise(dets, k)


@pytest.mark.parametrize("height_m", HEIGHTS_M)
def test_a_pad_built_within_its_tolerance_and_a_calibrated_camera_pass(pad, camera, height_m):
    """Markers 1 mm (1 sigma) from where the file puts them, a calibration 1 px off the true
    camera: with the file's tolerance_mm 1 and the camera file's rms_px 0.8 nothing is refused
    or rejected at any height. Without them (tolerance 0, no rms) the same frames are refused
    low down, where 1 mm is several pixels."""
    import dataclasses

    from vlcli.estimation.gate import PoseGate

    built = _as_built(pad, 0.001, seed=int(height_m * 10))
    stated = PoseGate.from_registry("joint", dataclasses.replace(pad, tolerance_m=0.001),
                                    _calibration_of(camera, 1.0, rms_px=0.8))
    unstated = PoseGate.from_registry("joint", dataclasses.replace(pad, tolerance_m=0.0),
                                      _calibration_of(camera, 1.0))
    frames = list(_imperfect_frames(pad, camera, built, height_m))
    assert len(frames) >= 30
    refused_unstated = 0
    for pose, dets in frames:
        result = stated.estimate(dets)
        assert result.found and result.rejected_ids == (), result.reason or result.pose.notes
        refused_unstated += not unstated.estimate(dets).found
    if height_m <= 1.0:
        assert refused_unstated >= 0.1 * len(frames)


def test_a_refusal_names_each_part_of_the_allowance(pad, camera, tmp_path):
    """Two markers that disagree: the reason gives the residual and the allowance part by
    part, with the file and field each part comes from, and what would explain it."""
    import dataclasses

    from vlcli.estimation.gate import PoseGate

    printed = [m if m.id != 2 else type(m)(m.id, 0.06, m.center_m, m.dictionary)
               for m in pad.markers if m.id in (1, 2)]
    file_pad = dataclasses.replace(pad, tolerance_m=0.001, source=str(tmp_path / "pad.yaml"))
    cam = dataclasses.replace(camera, name="camera", metadata={"rms_px": 1.27})
    dets = _noisy(_seen_as(pad, camera, POSE, printed), seed=4)
    result = PoseGate.from_registry("joint", file_pad, cam).estimate(dets)
    assert not result.found
    reason = result.reason
    assert "markers 1 and 2: no two of them agree on a pose" in reason
    assert "px RMS per axis; allowed" in reason
    camera_px = math.hypot(1.27 / math.sqrt(2), noise.DEFAULT_PROJECTION_PX)
    assert f"camera model {camera_px:.2g} (camera rms_px 1.27 and default projection 0.3)" \
        in reason
    assert "(pad.yaml tolerance_mm 1 mm)" in reason and "corner noise " in reason
    assert "to explain them it would take a pad off by " in reason
    allowances = [noise.NoiseModel(cam, file_pad).allowance(d) for d in dets]
    pad_px = math.sqrt(np.mean([a.pad_px**2 for a in allowances]))
    assert f"pad tolerance {pad_px:.2g} " in reason
    # tolerance * f / z: the markers' size in the image over their size on the pad
    for d, a in zip(dets, allowances):
        assert a.pad_px == pytest.approx(1.0 * noise.side_px(d.corners_px) / (d.size_m * 1000))


def test_a_rejected_marker_names_each_part_of_the_allowance(pad, camera):
    """Marker 2 printed 90 mm instead of 110 mm, read with a camera file that states nothing
    and a pad that states no tolerance: the note names the defaults."""
    from vlcli.estimation.gate import PoseGate

    printed = [m if m.id != 2 else type(m)(m.id, 0.09, m.center_m, m.dictionary)
               for m in pad.markers]
    dets = _noisy(_seen_as(pad, camera, POSE, printed), seed=1)
    result = PoseGate.from_registry("joint", pad, camera).estimate(dets)
    assert result.found and result.rejected_ids == (2,)
    (note,) = [n for n in result.pose.notes if n.startswith("marker 2 rejected")]
    assert "px RMS per axis from where they put them; allowed " in note
    assert "camera model 0.3 (seed-002 states no error: default 0.3)" in note
    assert f"states no tolerance_mm: default {noise.DEFAULT_TOLERANCE_MM:g} mm" in note
    assert "a camera model off by " in note


def test_without_a_camera_file_the_allowance_says_so(pad, scenes):
    """The uncalibrated path: the camera part is a fraction of the image diagonal."""
    from vlcli.camera import CameraModel

    ideal = CameraModel(1280, 720, 900.0, 900.0, 639.5, 359.5)
    pose = look_down_pose(0.0, -0.5, 1.3, yaw_deg=20.0, tilt_x_deg=30.0)
    printed = [m if m.id != 2 else type(m)(m.id, 0.05, m.center_m, m.dictionary)
               for m in pad.markers if m.id in (1, 2)]
    gate = PoseGate(scenes.estimator("planar", pad, None), None, "planar")
    result = gate.estimate(_noisy(_seen_as(pad, ideal, pose, printed), seed=5),
                           image_size_px=(1280, 720))
    assert not result.found
    diagonal = noise.UNCALIBRATED_MODEL_FRACTION * math.hypot(1280, 720)
    assert f"camera model {diagonal:.2g} (no camera file" in result.reason


def _caught_frames(pad, camera, wrong, height_m, n=40):
    """How many of the frames that can show ``wrong`` the gate catches, and how many there
    are: the world as loose as the gate allows (detector noise, a 0.5 px calibration, the
    pad as make-pad's A4 tiling says)."""
    import dataclasses

    from vlcli.estimation.gate import PoseGate
    from vlcli.pad import pdf, tolerance

    layout = pdf.plan_layout(pdf.pad_artwork(pad), pdf.parse_page("a4"))
    file_pad = tolerance.tiled(wrong.pad_file, layout) if wrong.kind != "charuco" \
        else dataclasses.replace(wrong.pad_file, tolerance_m=0.001)
    cam = dataclasses.replace(camera, metadata={"rms_px": 0.5})
    gate = PoseGate.from_registry("joint", file_pad, cam)
    model = noise.NoiseModel(cam, file_pad)
    rng = np.random.default_rng(int(height_m * 10))
    caught = testable = 0
    for k in range(n):
        pose = _bench_pose(rng, wrong.printed, height_m, 20.0)
        seen = [m for m in wrong.printed.markers if file_pad.marker(m.id)]
        dets = [d for d in _seen_as(file_pad, camera, pose, seen)
                if noise.side_px(d.corners_px) >= 12.0]
        draw = np.random.default_rng(k)
        dets = [dataclasses.replace(d, corners_px=d.corners_px + draw.normal(
            0, model.allowance(d).total_px, (4, 2))) for d in dets]
        if wrong.testable(d.marker_id for d in dets):
            testable += 1
            caught += wrong.caught(gate.estimate(dets))
    return caught, testable


@pytest.mark.parametrize("kind, height_m", [(k, h) for k in ("layout", "size", "swapped")
                                            for h in HEIGHTS_M if (k, h) != ("layout", 8.0)]
                         + [("charuco", h) for h in (0.3, 0.5, 1.0)])
def test_wrong_pad_files_are_refused_at_every_height(pad, camera, kind, height_m):
    """vlcli/synth/wrong_pads.py's wrong files, with the allowance a real setup states: every
    frame that shows a wrong marker beside a right one is refused or the wrong markers are
    dropped. (A ChArUco board's 20 mm markers are under 12 px beyond 1.5 m: the detector finds
    none. At 8 m a wrong layout seen on two or three 12-16 px markers is not always caught,
    with or without the new allowance: bench/locate.py measures it.)"""
    from vlcli.synth.wrong_pads import wrong_pad

    caught, testable = _caught_frames(pad, camera, wrong_pad(pad, kind), height_m)
    assert testable >= 3
    assert caught == testable


def test_no_pose_when_as_many_markers_disagree_as_agree(pad, camera, scenes):
    """Markers 1, 2, 3 and 4 printed at sizes the file does not give, each its own: the four
    that are right (246, 164, 6, 7) agree, but a pose that drops as many markers as it keeps
    is not flown. With one marker wrong, it is dropped and the pose kept."""
    wrong = {1: 0.07, 2: 0.06, 3: 0.05, 4: 0.035}
    printed = [type(m)(m.id, wrong[m.id], m.center_m, m.dictionary) if m.id in wrong else m
               for m in pad.markers]
    dets = _noisy(_seen_as(pad, camera, POSE, printed), seed=6)
    assert sorted(d.marker_id for d in dets) == [1, 2, 3, 4, 6, 7, 164, 246]
    result = _gate(scenes, pad, camera).estimate(dets)
    assert not result.found
    assert "agree, but markers " in result.reason and "as many or more" in result.reason
    assert sorted(result.rejected_ids) == sorted(d.marker_id for d in dets)
    one = [m if m.id != 1 else printed[[p.id for p in printed].index(1)] for m in pad.markers]
    kept = _gate(scenes, pad, camera).estimate(_noisy(_seen_as(pad, camera, POSE, one), seed=6))
    assert kept.found and kept.rejected_ids == (1,)
