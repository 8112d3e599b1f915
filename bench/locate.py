"""Locate benchmark (issue 3): detection rate, position error against the Cramer-Rao bound, and
time per 1280x720 frame against OpenCV's bare detectMarkers, on rendered frames with exact
ground truth (seed 002's camera, the aruco-8 pad).

    python bench/locate.py                # the imperfect world (bench/locate_world.py)
    python bench/locate.py --world ideal  # the default sweep in the exact world, a few minutes
    python bench/locate.py --quick        # a smoke run
    python bench/locate.py --full         # the whole sweep (several times the default)
    python bench/locate.py --world ideal --gate-only --frames-per-height 40   # the gate alone

The estimators' pad file states the tolerance ``vl make-pad --page PAGE`` writes for the pad
(``--page``, default a4). The validity gate's figures: on good frames, how often it refuses
(false refusals) and drops a marker; on wrong pad files (vlcli/synth/wrong_pads.py: the frames
of the height sweep read with a wrong layout, wrong marker sizes or swapped ids, and a ChArUco
board rendered and read as the pad), how often it catches them, per height.

Every frame: a random pose (height, tilt up to a maximum in a random direction, any yaw, the
optical axis aimed near a random marker), rendered exactly, blurred (Gaussian, sigma in px)
and noised (Gaussian, sigma in grey levels, seeded), rounded to 8 bits. Corner noise sigma is
measured from detected-vs-true corners of the same frames; the bound is the position block of
the inverse Fisher information sum J^T J / sigma^2 over the detected corners at the true pose.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

TARGET_HEIGHTS_M = (0.3, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0)
REPORT_HEIGHTS_M = TARGET_HEIGHTS_M + (10.0,)
ESTIMATORS = ("joint", "lmve", "ippe", "area", "planar")
ATTITUDE_SIGMA_DEG = 0.5  # noise on the roll/pitch handed to the estimators


@dataclass(frozen=True)
class Shot:
    """One frame to render: where the camera is and what the image suffers."""

    group: str
    height_m: float
    tilt_deg: float
    noise_sigma: float
    blur_px: float
    seed: int
    hover: bool = False
    tilt_min_deg: float | None = None  # oblique views aimed near the centre (uncalibrated)
    lens: str = "seed-002"  # or "pinhole": its K without distortion; "centred": and the
    #                          principal point at the image centre
    target: str = "pad"  # or "charuco": the board the wrong-pad sweep reads as the pad

    def pose(self, pad):
        return _random_pose(np.random.default_rng(self.seed), pad, self.height_m,
                            self.tilt_deg, self.hover, self.tilt_min_deg)


def _random_pose(rng, pad, height_m, tilt_max_deg, hover, tilt_min_deg=None):
    from vlcli.geometry import CameraPose, look_down_pose

    yaw = rng.uniform(0.0, 360.0)
    if hover:  # hovering over the pad centre, nearly level
        tilt, aim = rng.uniform(0.0, tilt_max_deg), rng.uniform(-0.1, 0.1, 2)
    elif tilt_min_deg is not None:
        tilt, aim = rng.uniform(tilt_min_deg, tilt_max_deg), rng.uniform(-0.2, 0.2, 2)
    else:
        tilt = tilt_max_deg * math.sqrt(rng.uniform())  # uniform over the disc of tilts
        marker = pad.markers[rng.integers(len(pad.markers))]
        r, a = 0.25 * height_m * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        aim = np.asarray(marker.center_m) + r * np.array([math.cos(a), math.sin(a)])
    direction = rng.uniform(0, 2 * math.pi)
    pose = look_down_pose(0.0, 0.0, height_m, yaw, tilt * math.cos(direction),
                          tilt * math.sin(direction))
    axis = pose.R_pad_cam[:, 2]
    hit = pose.t_pad_cam_m[:2] - pose.t_pad_cam_m[2] / axis[2] * axis[:2]
    return CameraPose(pose.R_pad_cam, pose.t_pad_cam_m + np.append(aim - hit, 0.0))


def _effects(image: np.ndarray, noise_sigma: float, blur_px: float, seed: int) -> np.ndarray:
    from vlcli.synth.effects import add_noise, gaussian_blur, quantize

    image = gaussian_blur(image, blur_px)
    if noise_sigma > 0:
        image = add_noise(image, np.random.default_rng(seed + 7919), noise_sigma)
    return quantize(image)


_CONTEXT: dict = {}


def _setup(oversample: int):
    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth.target import PlanarTarget
    from vlcli.synth.wrong_pads import wrong_pad

    pad = resolve_pad("aruco-8")
    camera = load_camera("seed-002")
    board = wrong_pad(pad, "charuco").printed
    _CONTEXT.update(pad=pad, camera=camera, oversample=oversample, lenses=_lenses(camera),
                    targets={"pad": PlanarTarget.from_pad(pad),
                             "charuco": PlanarTarget.from_pad(board)},
                    printed={"pad": pad, "charuco": board})


def _lenses(camera):
    pinhole = dataclasses.replace(camera, distortion=(), name="seed-002 K, no distortion")
    centred = dataclasses.replace(pinhole, cx=(camera.width_px - 1) / 2,
                                  cy=(camera.height_px - 1) / 2,
                                  name="seed-002 focal, central principal point, no distortion")
    return {"seed-002": camera, "pinhole": pinhole, "centred": centred}


def _render(shot: Shot) -> np.ndarray:
    import cv2

    cv2.setNumThreads(1)
    from vlcli.synth.render import render

    c = _CONTEXT
    camera = c["lenses"][shot.lens]
    ideal = render(c["targets"][shot.target], camera, shot.pose(c["printed"][shot.target]),
                   oversample=c["oversample"])
    return _effects(ideal, shot.noise_sigma, shot.blur_px, shot.seed)


def pool_map(fn, items, workers: int, setup, initargs: tuple, chunksize: int = 1) -> list:
    """``[fn(i) for i in items]`` after ``setup(*initargs)``, in ``workers`` forked processes
    when more than one."""
    if workers <= 1:
        setup(*initargs)
        return [fn(i) for i in items]
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(workers, initializer=setup, initargs=initargs) as pool:
        return pool.map(fn, items, chunksize=chunksize)


def render_all(shots: list[Shot], workers: int, oversample: int) -> list[np.ndarray]:
    return pool_map(_render, shots, workers, _setup, (oversample,))


def whole_marker_in_view(pad, camera, pose) -> bool:
    """Some marker, with a one-cell white margin around it, lies wholly inside the image.
    Points beyond the lens's field of view can land inside the image through the distortion
    polynomial folding back; they are recognised by not undistorting back to their ray."""
    from vlcli.synth.render import project

    for m in pad.markers:
        outline = m.outline_pad_m(m.cell_m)
        pts = np.column_stack([outline, np.zeros(4)])
        cam_pts = pose.pad_to_cam(pts)
        if np.any(cam_pts[:, 2] <= 0):
            continue
        px = project(pts, camera, pose)
        inside = px.min() >= 0 and px[:, 0].max() <= camera.width_px - 1 \
            and px[:, 1].max() <= camera.height_px - 1
        rays = cam_pts[:, :2] / cam_pts[:, 2:3]
        if inside and np.allclose(camera.undistort_points(px), rays, atol=1e-6):
            return True
    return False


@dataclass
class Record:
    """What happened on one frame."""

    shot: Shot
    in_view: bool
    detected: bool
    ids: tuple
    corner_errors_px: np.ndarray  # (N, 2) detected minus true
    corner_sides_px: np.ndarray  # (N,) the size in the image of each corner's marker
    crb_unit_trace_m2: float | None  # trace of the position bound for sigma = 1 px
    errors_m: dict = field(default_factory=dict)  # estimator -> position error vector
    nees: dict = field(default_factory=dict)  # estimator -> err^T C^-1 err / 3
    notes: dict = field(default_factory=dict)
    refused: dict = field(default_factory=dict)  # estimator -> the gate's reason
    rejected: dict = field(default_factory=dict)  # estimator -> marker ids the gate dropped


def make_detector(pad, camera):
    """The registered ``aruco`` detector, as ``vl locate`` runs it."""
    from vlcli import plugins

    return plugins.registry().get("detectors", "aruco").factory(pad, camera), "registered aruco"


def make_estimators(pad, camera, names=ESTIMATORS):
    """Each registered estimator behind the validity gate, as the pipeline runs it."""
    from vlcli import plugins
    from vlcli.estimation.gate import PoseGate

    registry = plugins.registry()
    return {name: PoseGate.from_registry(name, pad, camera, registry)
            for name in names if name in registry.names("estimators")}


def as_printed_on(pad, page: str):
    """``pad`` with the tolerance ``vl make-pad --page page`` writes into its pad file."""
    from vlcli.synth.as_built import printed_pad_file

    return printed_pad_file(pad, page)


def _attitude(shot, pose):
    """The autopilot's roll and pitch: the truth plus seeded noise."""
    from vlcli.estimation.attitude import Attitude, attitude_of

    true_att = attitude_of(pose.R_pad_cam)
    rng = np.random.default_rng(shot.seed + 104729)
    return Attitude(true_att.roll_rad + math.radians(rng.normal(0, ATTITUDE_SIGMA_DEG)),
                    true_att.pitch_rad + math.radians(rng.normal(0, ATTITUDE_SIGMA_DEG)),
                    sigma_rad=math.radians(ATTITUDE_SIGMA_DEG))


def gate_on_good_frames(shots, images, pad, camera, detector, gate) -> list[str]:
    """Per height: frames with a marker found, how many the gate refused (false refusals:
    every frame is good) and in how many it dropped a marker."""
    rows = {}
    for shot, image in zip(shots, images):
        dets = detector.detect(image)
        if not dets:
            continue
        result = gate.estimate(dets, attitude=_attitude(shot, shot.pose(pad)),
                               image_size_px=(camera.width_px, camera.height_px))
        n, refused, dropped = rows.get(shot.height_m, (0, 0, 0))
        rows[shot.height_m] = (n + 1, refused + (not result.found),
                               dropped + bool(result.rejected_ids))
    lines = [("| height m | frames with markers | refused | false refusals % | "
              "frames with a marker dropped % |"), "|---|---|---|---|---|"]
    for h, (n, refused, dropped) in sorted(rows.items()):
        lines.append(f"| {h:g} | {n} | {refused} | {100 * refused / n:.2f} | "
                     f"{100 * dropped / n:.2f} |")
    total = sum(r[0] for r in rows.values())
    refused = sum(r[1] for r in rows.values())
    lines.append(f"\nfalse refusals over all heights: {refused}/{total} = "
                 f"{100 * refused / max(total, 1):.2f} % (target <= 0.5 % at every height)")
    return lines


def gate_on_wrong_pads(pad, camera, page, frames) -> list[str]:
    """Per kind and height: of the frames that can show the file is wrong
    (:meth:`WrongPad.testable`), how many the gate caught (refused, or the pose rests on
    right markers only). ``frames``: kind -> [(shot, image)]."""
    from vlcli.synth.wrong_pads import KINDS, wrong_pad

    lines = ["| wrong pad file | " + " | ".join(f"{h:g} m" for h in REPORT_HEIGHTS_M)
             + " |", "|---|" + "---|" * len(REPORT_HEIGHTS_M)]
    for kind in KINDS:
        wrong = wrong_pad(pad, kind)
        file_pad = as_printed_on(wrong.pad_file, page)
        detector, _ = make_detector(file_pad, camera)
        (gate,) = make_estimators(file_pad, camera, ("joint",)).values()
        cells = {}
        for shot, image in frames[kind]:
            dets = detector.detect(image)
            if not wrong.testable(d.marker_id for d in dets):
                continue
            result = gate.estimate(dets, attitude=_attitude(shot, shot.pose(wrong.printed)),
                                   image_size_px=(camera.width_px, camera.height_px))
            n, caught = cells.get(shot.height_m, (0, 0))
            cells[shot.height_m] = (n + 1, caught + wrong.caught(result))
        row = [f"{cells[h][1]}/{cells[h][0]} = {100 * cells[h][1] / cells[h][0]:.0f} %"
               if cells.get(h, (0,))[0] else "-" for h in REPORT_HEIGHTS_M]
        lines.append(f"| {kind} | " + " | ".join(row) + " |")
    return lines


def report_gate(shots, images, pad, camera, detector, page, rms_px=None) -> list[str]:
    """The validity gate's two figures: false refusals and wrong pad files caught; ``rms_px``:
    the calibration RMS the estimators' camera file states (None: none)."""
    if rms_px is not None:
        camera = dataclasses.replace(camera, metadata={**camera.metadata, "rms_px": rms_px})
    height = [(s, im) for s, im in zip(shots, images) if s.group == "height"]
    (gate,) = make_estimators(pad, camera, ("joint",)).values()
    tolerances = sorted({round(m.tolerance_m * 1000, 3) for m in pad.markers})
    error = gate.noise.camera_error()
    out = [(f"## The validity gate (joint; the pad file as make-pad --page {page} writes it: "
            f"tolerance_mm {tolerances[0]:g}-{tolerances[-1]:g}; camera model "
            f"{error.px:.2g} px: {error.source})\n"),
           "### Good frames (the height sweep)\n"]
    out += gate_on_good_frames([s for s, _ in height], [im for _, im in height], pad, camera,
                               detector, gate)
    frames = {kind: height for kind in ("layout", "size", "swapped")}
    frames["charuco"] = [(s, im) for s, im in zip(shots, images) if s.group == "charuco"]
    out.append("\n### Wrong pad files caught (of the frames that show a wrong marker beside "
               "another; layout: beside a right one)\n")
    out += gate_on_wrong_pads(_CONTEXT["pad"], camera, page, frames)
    return out


def _rms_mm(errors) -> float:
    return 1000 * math.sqrt(np.mean(np.sum(np.square(errors), axis=1))) if errors else math.nan


def evaluate_uncalibrated(shots, images, pad, camera, detector) -> list[str]:
    """``planar`` without a camera file on a distortion-free lens: the focal length it
    estimates and the position error, beside ``planar`` with the camera file."""
    from vlcli.estimation.focal import FocalUnobservable
    from vlcli.estimation.planar_estimator import PlanarEstimator

    blind = PlanarEstimator(pad, None, (camera.width_px, camera.height_px))
    known = PlanarEstimator(pad, camera)
    lines = []
    for h in sorted({s.height_m for s in shots}):
        f_err, e_blind, e_known, refused = [], [], [], 0
        for shot, image in zip(shots, images):
            if shot.height_m != h:
                continue
            pose = shot.pose(pad)
            dets = detector.detect(image)
            solution = blind.solve(dets) if dets else None
            if solution is None:
                continue
            try:  # refused where the focal length is not observable (vlcli.estimation.focal)
                e_blind.append(blind.estimate(dets).t_pad_cam_m - pose.t_pad_cam_m)
            except FocalUnobservable:
                refused += 1
                continue
            f_err.append(100 * (solution.camera.focal_px / camera.fx - 1))
            e_known.append(known.estimate(dets).t_pad_cam_m - pose.t_pad_cam_m)
        lines.append(f"| {camera.name} | {h:g} | {len(f_err)} ({refused} refused) | "
                     f"{_fmt(math.sqrt(np.mean(np.square(f_err))), 2)} "
                     f"| {_fmt(_rms_mm(e_blind), 2)} | {_fmt(_rms_mm(e_known), 2)} |")
    return lines


def evaluate(shots, images, pad, camera, detector, estimators) -> list[Record]:
    from vlcli.estimation.jacobian import cramer_rao_position
    from vlcli.estimation.noise import side_px
    from vlcli.synth.render import project

    records = []
    for shot, image in zip(shots, images):
        pose = shot.pose(pad)
        detections = detector.detect(image)
        errors = [np.asarray(d.corners_px) - project(d.points_pad_m, camera, pose)
                  for d in detections]
        sides = [np.full(len(d.corners_px), side_px(d.corners_px)) for d in detections]
        rec = Record(shot, whole_marker_in_view(pad, camera, pose), bool(detections),
                     tuple(sorted(d.marker_id for d in detections)),
                     np.concatenate(errors) if errors else np.zeros((0, 2)),
                     np.concatenate(sides) if sides else np.zeros(0), None)
        if detections:
            points = np.concatenate([d.points_pad_m for d in detections])
            rec.crb_unit_trace_m2 = float(np.trace(cramer_rao_position(camera, pose, points, 1.0)))
        att = _attitude(shot, pose)
        size = (camera.width_px, camera.height_px)
        for name, gate in estimators.items():
            if not detections:
                continue
            result = gate.estimate(detections, attitude=att, image_size_px=size)
            if result.rejected_ids:
                rec.rejected[name] = result.rejected_ids
            est = result.pose
            if est is None:
                rec.refused[name] = result.reason
                continue
            err = est.t_pad_cam_m - pose.t_pad_cam_m
            rec.errors_m[name] = err
            try:
                rec.nees[name] = float(err @ np.linalg.solve(est.covariance[:3, :3], err)) / 3
            except np.linalg.LinAlgError:
                pass
            if est.notes:
                rec.notes[name] = est.notes
        records.append(rec)
    return records


# --- Summaries -----------------------------------------------------------------------------


def corner_sigma_px(records) -> float:
    e = np.concatenate([r.corner_errors_px for r in records]) if records else np.zeros((0, 2))
    return float(np.sqrt(np.mean(e**2))) if len(e) else float("nan")


def rmse_mm(records, name) -> tuple[float, int]:
    errs = [r.errors_m[name] for r in records if name in r.errors_m]
    if not errs:
        return float("nan"), 0
    return 1000 * float(np.sqrt(np.mean(np.sum(np.square(errs), axis=1)))), len(errs)


def crb_mm(records, sigma_px, name="joint") -> float:
    t = [r.crb_unit_trace_m2 for r in records if name in r.errors_m and r.crb_unit_trace_m2]
    return 1000 * sigma_px * math.sqrt(np.mean(t)) if t else float("nan")


def detection_rate(records) -> tuple[int, int]:
    seen = [r for r in records if r.in_view]
    return sum(r.detected for r in seen), len(seen)


def located_rate(records, name="joint") -> tuple[int, int]:
    """Frames with a whole marker in view where the gated estimator gave a pose."""
    seen = [r for r in records if r.in_view]
    return sum(name in r.errors_m for r in seen), len(seen)


def _fmt(x, digits=1):
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def report_heights(records, estimators) -> list[str]:
    lines = []
    names = [n for n in ESTIMATORS if n in estimators]
    head = ["height m", "frames", "in view", "detected %", "located %", "corner sigma px",
            "CRB mm",
            *[f"{n} mm" for n in names], "joint/CRB", "joint NEES"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    for h in sorted({r.shot.height_m for r in records}):
        rs = [r for r in records if r.shot.height_m == h]
        det, seen = detection_rate(rs)
        sigma = corner_sigma_px(rs)
        bound = crb_mm(rs, sigma)
        joint, _ = rmse_mm(rs, "joint")
        nees = [r.nees["joint"] for r in rs if "joint" in r.nees]
        located, _ = located_rate(rs)
        row = [f"{h:g}", str(len(rs)), str(seen), _fmt(100 * det / seen if seen else None),
               _fmt(100 * located / seen if seen else None), _fmt(sigma, 3), _fmt(bound, 2),
               *[_fmt(rmse_mm(rs, n)[0], 2) for n in names],
               _fmt(joint / bound if bound else None, 2), _fmt(np.mean(nees) if nees else None, 2)]
        lines.append("| " + " | ".join(row) + " |")
    return lines


def report_corner_noise(records) -> list[str]:
    """RMS corner error per axis against the marker's size in the image, beside the noise
    model's prior (vlcli/estimation/noise.py)."""
    from vlcli.estimation.noise import prior_sigma_px

    errors = np.concatenate([r.corner_errors_px for r in records])
    sides = np.concatenate([r.corner_sides_px for r in records])
    edges = (0, 20, 25, 30, 40, 50, 70, 100, 150, 250, 1000)
    lines = ["| side px | corners | RMS error px | median px | max px | model prior px |",
             "|---|---|---|---|---|---|"]
    for lo, hi in zip(edges[:-1], edges[1:]):
        k = (sides >= lo) & (sides < hi)
        if not k.any():
            continue
        e = errors[k]
        per = np.sqrt(np.mean(e**2, axis=1))
        mid = math.sqrt(max(lo, 10) * hi) if hi < 1000 else 2 * lo
        lines.append(f"| {lo}-{hi} | {k.sum()} | {np.sqrt(np.mean(e**2)):.3f} | "
                     f"{np.median(per):.3f} | {np.abs(e).max():.2f} | {prior_sigma_px(mid):.3f} |")
    return lines


def report_groups(records, estimators, key, label) -> list[str]:
    names = [n for n in ("joint", "lmve", "ippe") if n in estimators]
    head = [label, "frames", "detected %", "corner sigma px", "CRB mm", *[f"{n} mm" for n in names],
            "joint/CRB"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for value in sorted({key(r) for r in records}):
        rs = [r for r in records if key(r) == value]
        det, seen = detection_rate(rs)
        sigma = corner_sigma_px(rs)
        bound = crb_mm(rs, sigma)
        joint, _ = rmse_mm(rs, "joint")
        row = [f"{value:g}", str(len(rs)), _fmt(100 * det / seen if seen else None),
               _fmt(sigma, 3), _fmt(bound, 2), *[_fmt(rmse_mm(rs, n)[0], 2) for n in names],
               _fmt(joint / bound if bound else None, 2)]
        lines.append("| " + " | ".join(row) + " |")
    return lines


# --- Timing --------------------------------------------------------------------------------


def time_pipeline(images, pad, camera, detector, joint, repeats: int) -> dict:
    """Per-frame times (s) of OpenCV's bare detectMarkers (its default parameters, and vl's
    detector parameters) and of the whole pipeline (registered detector + joint), single
    thread, interleaved frame by frame so that both see the same machine state. The clock is
    this process's CPU time: other processes sharing the machine do not count."""
    import cv2

    from vlcli.pad import dictionaries

    cv2.setNumThreads(1)
    dictionary = dictionaries.get(pad.dictionaries[0])
    bare_default = cv2.aruco.ArucoDetector(dictionary, cv2.aruco.DetectorParameters())
    params = getattr(detector, "params", None)
    bare_same = cv2.aruco.ArucoDetector(dictionary, params) if params is not None else None

    size = (camera.width_px, camera.height_px)

    def pipeline(image):
        joint.estimate(detector.detect(image), image_size_px=size)

    def estimate_only(dets):
        joint.estimate(dets, image_size_px=size)

    ungated = getattr(joint, "estimator", joint)  # the estimator the gate wraps

    def without_gate(image):
        ungated.estimate(detector.detect(image), image_size_px=size)

    runs = {"bare (OpenCV defaults)": lambda im: bare_default.detectMarkers(im),
            "pipeline (detect + gated joint)": pipeline,
            "detect + joint without the gate": without_gate}
    if bare_same is not None:
        runs["bare (vl's detector parameters)"] = lambda im: bare_same.detectMarkers(im)
    totals = {k: 0.0 for k in runs}
    est_total = 0.0
    for image in images:
        dets = detector.detect(image)  # warm up
        best = {k: math.inf for k in runs}
        best_est = math.inf
        for _ in range(repeats):
            for k, fn in runs.items():
                t0 = time.process_time()
                fn(image)
                best[k] = min(best[k], time.process_time() - t0)
            t0 = time.process_time()
            estimate_only(dets)
            best_est = min(best_est, time.process_time() - t0)
        for k in runs:
            totals[k] += best[k]
        est_total += best_est
    n = len(images)
    out = {k: v / n for k, v in totals.items()}
    out["gated joint estimate alone"] = est_total / n
    return out


# --- The run -------------------------------------------------------------------------------


def build_shots(per_cell: int, hover_frames: int, sweep_frames: int, seed: int,
                gate_only: bool = False) -> list[Shot]:
    shots: list[Shot] = []
    k = seed * 1_000_000

    def add(group, h, tilt, noise, blur, n, hover=False, target="pad"):
        nonlocal k
        for _ in range(n):
            shots.append(Shot(group, h, tilt, noise, blur, k, hover, target=target))
            k += 1

    for h in REPORT_HEIGHTS_M:
        add("height", h, 20.0, 3.0, 1.0, per_cell)
    for h in REPORT_HEIGHTS_M:  # a ChArUco board read as the pad
        add("charuco", h, 20.0, 3.0, 1.0, max(per_cell // 2, 1), target="charuco")
    if gate_only:
        return shots
    add("hover", 1.0, 5.0, 3.0, 1.0, hover_frames, hover=True)
    for tilt in (0.0, 10.0, 25.0):
        add("tilt", 2.0, tilt, 3.0, 1.0, sweep_frames)
    for noise in (0.0, 6.0, 10.0):
        add("noise", 2.0, 20.0, noise, 1.0, sweep_frames)
    for blur in (0.0, 2.0):
        add("blur", 2.0, 20.0, 3.0, blur, sweep_frames)
    for lens in ("centred", "pinhole"):
        for h in (1.0, 2.0, 3.0):
            for _ in range(sweep_frames):
                shots.append(Shot("uncalibrated", h, 40.0, 3.0, 1.0, k, tilt_min_deg=20.0,
                                  lens=lens))
                k += 1
    return shots


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="a smoke run (few frames)")
    size.add_argument("--full", action="store_true", help="the whole sweep")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="processes rendering frames (timing always runs single-threaded)")
    parser.add_argument("--oversample", type=int, default=3, help="renderer rays per pixel side")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats per frame")
    parser.add_argument("--world", choices=("real", "ideal"), default="real",
                        help="real: the pad as built, a calibrated camera, rolling shutter, "
                        "auto-exposure, shadow, glare, low light (bench/locate_world.py); "
                        "ideal: the pad and camera exactly as their files say")
    parser.add_argument("--rolling-shutter-ms", type=float, default=25.0,
                        help="the imperfect world's sensor readout (0: a global shutter)")
    parser.add_argument("--motion", choices=("known", "unknown"), default="known",
                        help="the imperfect world: whether the pipeline is told the camera's "
                        "motion (vl land: the autopilot's velocity and rates), which undoes "
                        "the rolling shutter; unknown: the gate allows for it (a single photo)")
    parser.add_argument("--page", default="a4",
                        help="the pad file's tolerance as make-pad writes it for this page")
    parser.add_argument("--gate-only", action="store_true",
                        help="only the validity gate's figures (height sweep, wrong pads)")
    parser.add_argument("--camera-rms-px", type=float, nargs="+", default=[None],
                        help="the calibration RMS the camera file states, px (one gate "
                             "report per value; default: none stated)")
    parser.add_argument("--frames-per-height", "--per-height", type=int, default=None,
                        help="frames per height of the height sweep (default 40; quick 4)")
    args = parser.parse_args(argv)
    per_cell, hover, sweep = (4, 6, 3) if args.quick else (100, 100, 30) if args.full \
        else (40, 30, 10)
    per_cell = args.frames_per_height or per_cell
    if args.world == "real":
        import locate_world

        groups = ("height", "charuco") if args.gate_only else ("height", "hover")
        return locate_world.main(
            args, lambda: [s for s in build_shots(per_cell, hover, 0, args.seed, args.gate_only)
                           if s.group in groups], ESTIMATORS)

    import cv2

    _setup(args.oversample)
    camera = _CONTEXT["camera"]
    pad = as_printed_on(_CONTEXT["pad"], args.page)  # what the estimators are told
    shots = build_shots(per_cell, hover, sweep, args.seed, args.gate_only)
    t0 = time.perf_counter()
    images = render_all(shots, args.workers, args.oversample)
    t_render = time.perf_counter() - t0
    cv2.setNumThreads(1)
    detector, detector_name = make_detector(pad, camera)
    if args.gate_only:
        print(f"# vl locate benchmark, the validity gate: pad {pad.name}, camera {camera.name}"
              f"; {len(shots)} frames rendered in {t_render:.0f} s (oversample "
              f"{args.oversample}, {args.workers} workers); seed {args.seed}\n")
        for rms in args.camera_rms_px:
            print("\n".join(report_gate(shots, images, pad, camera, detector, args.page, rms)))
            print()
        return 0
    estimators = make_estimators(pad, camera)
    main_shots = [(s, im) for s, im in zip(shots, images)
                  if s.group not in ("uncalibrated", "charuco")]
    records = evaluate([s for s, _ in main_shots], [im for _, im in main_shots], pad, camera,
                       detector, estimators)
    uncalibrated = ["| lens | height m | frames | focal error % (RMS) | uncalibrated mm | "
                    "with the camera file mm |", "|---|---|---|---|---|---|"]
    for lens in ("centred", "pinhole"):
        blind = [(s, im) for s, im in zip(shots, images)
                 if s.group == "uncalibrated" and s.lens == lens]
        cam = _CONTEXT["lenses"][lens]
        uncalibrated += evaluate_uncalibrated([s for s, _ in blind], [im for _, im in blind],
                                              pad, cam, make_detector(pad, cam)[0])

    print(f"# vl locate benchmark: pad {pad.name}, camera {camera.name} "
          f"({camera.width_px}x{camera.height_px}), detector: {detector_name}")
    print(f"# {len(shots)} frames rendered in {t_render:.0f} s (oversample {args.oversample}, "
          f"{args.workers} workers); seed {args.seed}; estimators: {', '.join(estimators)}")
    print(f"# attitude handed to the estimators: truth + N(0, {ATTITUDE_SIGMA_DEG} deg) "
          "roll and pitch\n")
    by_group = {g: [r for r in records if r.shot.group == g] for g in
                ("height", "hover", "tilt", "noise", "blur")}
    print("## Against height (tilt up to 20 deg, any yaw, noise sigma 3, blur 1 px)\n")
    print("\n".join(report_heights(by_group["height"], estimators)))
    target = [r for r in by_group["height"] + by_group["hover"]
              if r.shot.height_m <= max(TARGET_HEIGHTS_M)]
    det, seen = detection_rate(target)
    print(f"\ndetection rate 0.3-8 m (whole marker in view): {det}/{seen} = "
          f"{100 * det / max(seen, 1):.2f} % (target >= 99.5 %)")
    located, seen = located_rate(target)
    print(f"located rate 0.3-8 m (the validity gate passed joint's pose): {located}/{seen} = "
          f"{100 * located / max(seen, 1):.2f} %")
    everything = [r for g in by_group.values() for r in g]
    for name in estimators:
        refused = [r for r in everything if name in r.refused]
        rejected = [r for r in everything if name in r.rejected]
        print(f"validity gate, {name}: {len(refused)} of {len(everything)} frames refused, "
              f"{len(rejected)} with markers rejected"
              + "".join(f"\n  refused: {r.shot.group} {r.shot.height_m:g} m seed {r.shot.seed}: "
                        f"{r.refused[name]}" for r in refused[:5])
              + "".join(f"\n  rejected {r.rejected[name]}: {r.shot.group} {r.shot.height_m:g} m "
                        f"seed {r.shot.seed}" for r in rejected[:5]))
    ratios = []
    for h in TARGET_HEIGHTS_M:
        rs = [r for r in by_group["height"] if r.shot.height_m == h]
        bound = crb_mm(rs, corner_sigma_px(rs))
        ratios.append(rmse_mm(rs, "joint")[0] / bound if bound else float("nan"))
    print(f"joint RMSE / CRB, worst over 0.3-8 m: {_fmt(max(ratios), 2)} (target <= 1.25)")

    print("\n## Corner error against marker size (height sweep; noise 3, blur 1 px)\n")
    print("\n".join(report_corner_noise(by_group["height"])))

    print("\n## Hovering at 1 m (within 0.1 m of the centre, tilt up to 5 deg)\n")
    print("\n".join(report_groups(by_group["hover"], estimators, lambda r: r.shot.height_m,
                                  "height m")))
    joint_hover, n_hover = rmse_mm(by_group["hover"], "joint")
    print(f"\njoint RMSE hovering at 1 m: {_fmt(joint_hover, 2)} mm over {n_hover} frames "
          "(target <= 3 mm; seed 002: 22.2 mm fused, 54.4 mm single marker)")
    print("\n## Tilt at 2 m (noise 3, blur 1 px)\n")
    print("\n".join(report_groups(by_group["tilt"] + [r for r in by_group["height"]
                                                      if r.shot.height_m == 2.0],
                                  estimators, lambda r: r.shot.tilt_deg, "tilt max deg")))
    print("\n## Noise at 2 m (tilt up to 20 deg, blur 1 px)\n")
    print("\n".join(report_groups(by_group["noise"] + [r for r in by_group["height"]
                                                       if r.shot.height_m == 2.0],
                                  estimators, lambda r: r.shot.noise_sigma, "noise sigma")))
    print("\n## Blur at 2 m (tilt up to 20 deg, noise 3)\n")
    print("\n".join(report_groups(by_group["blur"] + [r for r in by_group["height"]
                                                      if r.shot.height_m == 2.0],
                                  estimators, lambda r: r.shot.blur_px, "blur px")))
    print("\n## planar without a camera file (distortion-free lenses, tilt 20-40 deg, noise 3, "
          "blur 1 px)\n")
    print("\n".join(uncalibrated))
    print("\n## joint frames reporting an unresolved planar ambiguity, by height\n")
    counts = {}
    for r in records:
        if any("unresolved" in n for n in r.notes.get("joint", ())):
            counts[r.shot.height_m] = counts.get(r.shot.height_m, 0) + 1
    print(", ".join(f"{h:g} m: {n}" for h, n in sorted(counts.items())) or "none")
    print()
    for rms in args.camera_rms_px:
        print("\n".join(report_gate(shots, images, pad, camera, detector, args.page, rms)))
        print()

    if "joint" in estimators:
        timed = [im for s, im in zip(shots, images)
                 if s.group in ("height", "hover") and s.height_m <= max(TARGET_HEIGHTS_M)]
        times = time_pipeline(timed, pad, camera, detector, estimators["joint"], args.repeats)
        base = times["bare (OpenCV defaults)"]
        print(f"\n## Time per 1280x720 frame ({len(timed)} frames, 0.3-8 m, single thread, best "
              f"of {args.repeats})\n")
        print("| run | ms/frame | ratio to bare (defaults) |")
        print("|---|---|---|")
        for k, v in times.items():
            print(f"| {k} | {1000 * v:.2f} | {v / base:.3f} |")
        print(f"\npipeline / OpenCV's bare detectMarkers: "
              f"{times['pipeline (detect + gated joint)'] / base:.3f} (target <= 1.15)")
        gated, ungated = (times["pipeline (detect + gated joint)"],
                          times["detect + joint without the gate"])
        print(f"the validity gate's cost: pipeline / the same without the gate: "
              f"{gated / ungated:.3f}")
        same = times.get("bare (vl's detector parameters)")
        if same:
            print(f"pipeline / detectMarkers run with vl's detector parameters (the part of the "
                  f"detector inside OpenCV): {times['pipeline (detect + gated joint)'] / same:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
