"""The locate bench in the imperfect world (issue 17; ``python bench/locate.py``, its default):
false refusals of the validity gate and position RMSE against the Cramer-Rao bound computed
with the gate's own noise model, at every height.

Every frame is one of ``WORLDS`` seeded worlds: the pad as built (aruco-8 printed on A4 and
taped, each joint 0.5 mm / 0.05 deg off, 0.2 % print scale, 2 mm mean curl;
vlcli/synth/as_built.py) told to the pipeline as the pad file ``vl make-pad`` writes (its
tolerance_mm from the tiling), and the estimator's camera a seeded calibration of the true one
(vlcli/synth/calibration_error.py: 0.3 px principal point, 0.1 % focal, 0.3 px radial at the
corners). Each frame adds a 25 ms rolling shutter under a random hover motion (0.5 m/s, 0.2
rad/s per axis), an auto-exposure one third of a stop either side of right, and either sun (the
vehicle's shadow 0.6 deep, glare on the pad) or dusk (light 3-30 % of daylight, the gain making
up for it). Docs: docs/synth.md, figures: docs/performance.md.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

WORLDS = 10
READOUT_S = 0.025
MOTION_KNOWN = True  # the pipeline is told the camera's motion (as vl land is)
# A vehicle hovering and descending over the pad (per axis, 1 sigma): ArduPilot's LAND_SPEED
# is 0.5 m/s down; position-hold corrections a few tenths of a m/s; body rates in calm air.
SPEED_SIGMA_MPS = (0.2, 0.2, 0.3)
RATE_SIGMA_RADPS = 0.05
AE_TARGET, AE_STEP_EV = 110.0, 1 / 3

_CONTEXT: dict = {}


def _world(w: int):
    """(synthetic camera of the pad as built, pad file, calibrated camera) of world ``w``."""
    c = _CONTEXT
    if w not in c["worlds"]:
        from vlcli.synth import SyntheticCamera
        from vlcli.synth.as_built import build, printed_pad_file
        from vlcli.synth.calibration_error import calibration_of

        built = build(c["pad"], seed=w)
        synth = SyntheticCamera(c["camera"], built.pad, surface=built.height_m,
                                oversample=c["oversample"])
        calibrated = calibration_of(c["camera"], w)
        if READOUT_S > 0:  # the camera file states its sensor's readout, as a user's would
            calibrated = dataclasses.replace(calibrated, metadata={
                **calibrated.metadata, "rolling_shutter_ms": 1000 * READOUT_S})
        c["worlds"][w] = (synth, printed_pad_file(c["pad"]), calibrated)
    return c["worlds"][w]


def setup(oversample: int) -> None:
    from vlcli.camera.file import load_camera
    from vlcli.pad.resolve import resolve_pad
    from vlcli.synth import SyntheticCamera
    from vlcli.synth.wrong_pads import wrong_pad

    pad, camera = resolve_pad("aruco-8"), load_camera("seed-002")
    board = wrong_pad(pad, "charuco").printed  # the ChArUco board read as the pad
    _CONTEXT.update(pad=pad, camera=camera, oversample=oversample, worlds={}, board=board,
                    board_synth=SyntheticCamera(camera, board, oversample=oversample))


@dataclass(frozen=True)
class Conditions:
    """What one frame suffers beyond the pad and the calibration."""

    v_pad_mps: tuple
    omega_cam_radps: tuple
    ae_lag_steps: int  # the auto-exposure this many steps off the right exposure
    sunny: bool
    light_level: float
    sun_elevation_deg: float
    sun_azimuth_deg: float
    glare_level: float


def conditions(seed: int) -> Conditions:
    rng = np.random.default_rng([seed, 17])
    v = rng.normal(0.0, SPEED_SIGMA_MPS)
    omega = rng.normal(0.0, RATE_SIGMA_RADPS, 3)
    sunny = bool(rng.uniform() < 2 / 3)
    return Conditions(tuple(v), tuple(omega), int(rng.integers(-1, 2)), sunny,
                      1.0 if sunny else float(rng.uniform(0.03, 0.3)),
                      float(rng.uniform(35, 80)), float(rng.uniform(0, 360)),
                      float(rng.uniform(30, 90)) if sunny else 0.0)


def camera_motion(shot, cond: Conditions, printed=None):
    """The camera's motion over the frame as the pipeline is told it (``--motion known``: the
    truth, in the camera frame), or None (``unknown``)."""
    if not MOTION_KNOWN:
        return None
    from vlcli.estimation.rolling_shutter import CameraMotion

    R = shot.pose(printed or _CONTEXT["pad"]).R_pad_cam
    return CameraMotion(tuple(R.T @ np.asarray(cond.v_pad_mps)), cond.omega_cam_radps)


def effects_of(shot, cond: Conditions):
    from vlcli.synth import Effects

    return Effects.none().with_(
        background=96.0, blur_sigma_px=shot.blur_px, noise_sigma=shot.noise_sigma,
        shot_noise=0.02, vignetting=0.15, rolling_shutter_s=READOUT_S,
        light_level=cond.light_level, shadow_depth=0.6 if cond.sunny else 0.0,
        glare_level=cond.glare_level, sun_elevation_deg=cond.sun_elevation_deg,
        sun_azimuth_deg=cond.sun_azimuth_deg)


def render(shot):
    """(uint8 image, {marker id: true corners (4, 2)}) of one shot in its world."""
    import cv2

    cv2.setNumThreads(1)
    from vlcli.synth.world import Motion

    if shot.target == "charuco":  # the board lies flat, in the same light and motion
        synth, pose = _CONTEXT["board_synth"], shot.pose(_CONTEXT["board"])
    else:
        synth, pose = _world(shot.seed % WORLDS)[0], shot.pose(_CONTEXT["pad"])
    cond = conditions(shot.seed)
    fx = effects_of(shot, cond)
    motion = Motion(cond.v_pad_mps, cond.omega_cam_radps)
    scene = synth.scene(pose, fx, motion)
    # Auto-exposure: the right exposure for this scene, give or take the steps it lags.
    k = round(math.log2(AE_TARGET / max(float(scene.mean()), 1.0)) / AE_STEP_EV)
    fx = fx.with_(exposure=2 ** ((k + cond.ae_lag_steps) * AE_STEP_EV))
    cam = synth.camera
    image = fx.apply(scene, np.random.default_rng(shot.seed + 7919), [],
                     center_px=(cam.cx, cam.cy))
    truth = synth.truth(pose, motion=motion, readout_s=READOUT_S)
    return image, {m.marker.id: m.corners_px for m in truth.markers}


def render_all(shots, workers: int, oversample: int):
    from locate import pool_map

    return pool_map(render, shots, workers, setup, (oversample,), chunksize=2)


@dataclass
class Record:
    shot: object
    sunny: bool
    in_view: bool
    detected: bool
    corner_errors_px: np.ndarray
    crb_detector_m2: float | None = None  # trace, for sigma = 1 px
    crb_model_m2: float | None = None  # trace, with the gate's noise model's sigmas
    errors_m: dict = field(default_factory=dict)
    nees: dict = field(default_factory=dict)
    refused: dict = field(default_factory=dict)
    rejected: dict = field(default_factory=dict)


def evaluate(shots, rendered, estimator_names) -> list[Record]:
    from locate import ATTITUDE_SIGMA_DEG, whole_marker_in_view

    from vlcli import plugins
    from vlcli.estimation.attitude import Attitude, attitude_of
    from vlcli.estimation.gate import PoseGate
    from vlcli.estimation.jacobian import cramer_rao_position
    from vlcli.estimation.noise import NoiseModel

    c = _CONTEXT
    registry = plugins.registry()
    pipelines = {}
    records = []
    size = (c["camera"].width_px, c["camera"].height_px)
    for shot, (image, true_corners) in zip(shots, rendered):
        w = shot.seed % WORLDS
        synth, pad_file, cam_file = _world(w)
        if w not in pipelines:
            detector = registry.get("detectors", "aruco").factory(pad_file, cam_file)
            gates = {n: PoseGate.from_registry(n, pad_file, cam_file, registry)
                     for n in estimator_names if n in registry.names("estimators")}
            pipelines[w] = (detector, gates, NoiseModel(cam_file, pad_file))
        detector, gates, noise = pipelines[w]
        motion = camera_motion(shot, conditions(shot.seed))
        noise.motion_known = motion is not None and noise.readout_s > 0
        pose = shot.pose(c["pad"])
        detections = detector.detect(image)
        errors = [np.asarray(d.corners_px) - true_corners[d.marker_id]
                  for d in detections if d.marker_id in true_corners]
        rec = Record(shot, conditions(shot.seed).sunny,
                     whole_marker_in_view(synth.target, c["camera"], pose), bool(detections),
                     np.concatenate(errors) if errors else np.zeros((0, 2)))
        if detections:
            points = np.concatenate([d.points_pad_m for d in detections])
            sigmas = np.repeat(noise.sigmas_px(detections, size),
                               [len(d.points_pad_m) for d in detections])
            rec.crb_detector_m2 = float(np.trace(cramer_rao_position(cam_file, pose, points,
                                                                     1.0)))
            rec.crb_model_m2 = float(np.trace(cramer_rao_position(cam_file, pose, points,
                                                                  sigmas)))
        true_att = attitude_of(pose.R_pad_cam)
        rng = np.random.default_rng(shot.seed + 104729)
        att = Attitude(true_att.roll_rad + math.radians(rng.normal(0, ATTITUDE_SIGMA_DEG)),
                       true_att.pitch_rad + math.radians(rng.normal(0, ATTITUDE_SIGMA_DEG)),
                       sigma_rad=math.radians(ATTITUDE_SIGMA_DEG))
        for name, gate in gates.items():
            if not detections:
                continue
            result = gate.estimate(detections, attitude=att, image_size_px=size, motion=motion)
            if result.rejected_ids:
                rec.rejected[name] = result.rejected_ids
            if result.pose is None:
                rec.refused[name] = result.reason
                continue
            err = result.pose.t_pad_cam_m - pose.t_pad_cam_m
            rec.errors_m[name] = err
            try:
                rec.nees[name] = float(err @ np.linalg.solve(result.pose.covariance[:3, :3],
                                                             err)) / 3
            except np.linalg.LinAlgError:
                pass
        records.append(rec)
    return records


def _fmt(x, digits=1):
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def _rms_mm(records, name):
    e = [r.errors_m[name] for r in records if name in r.errors_m]
    return 1000 * math.sqrt(np.mean(np.sum(np.square(e), axis=1))) if e else math.nan


def _crb_mm(records, name, key, sigma=1.0):
    t = [getattr(r, key) for r in records if name in r.errors_m and getattr(r, key)]
    return 1000 * sigma * math.sqrt(np.mean(t)) if t else math.nan


def report(records, estimator_names) -> list[str]:
    lines = []
    head = ["height m", "frames", "detected", "joint refused", "refused %", "markers dropped",
            "corner sigma px", "CRB detector mm", "CRB noise model mm", "joint mm",
            "joint / CRB model", "joint NEES"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    worst = 0.0
    for h in sorted({r.shot.height_m for r in records}):
        rs = [r for r in records if r.shot.height_m == h]
        det = [r for r in rs if r.detected]
        refused = sum("joint" in r.refused for r in det)
        dropped = sum("joint" in r.rejected for r in det)
        e = np.concatenate([r.corner_errors_px for r in rs])
        sigma = float(np.sqrt(np.mean(e ** 2))) if len(e) else math.nan
        model = _crb_mm(rs, "joint", "crb_model_m2")
        joint = _rms_mm(rs, "joint")
        nees = [r.nees["joint"] for r in rs if "joint" in r.nees]
        pct = 100 * refused / len(det) if det else math.nan
        if h <= 8.0:
            worst = max(worst, pct if np.isfinite(pct) else 0.0)
        lines.append("| " + " | ".join([
            f"{h:g}", str(len(rs)), str(len(det)), str(refused), _fmt(pct, 2), str(dropped),
            _fmt(sigma, 3), _fmt(_crb_mm(rs, "joint", "crb_detector_m2", sigma), 2),
            _fmt(model, 2), _fmt(joint, 2), _fmt(joint / model if model else None, 2),
            _fmt(np.mean(nees) if nees else None, 2)]) + " |")
    lines.append(f"\nworst false-refusal rate of joint's gate over 0.3-8 m: {worst:.2f} % "
                 "(target <= 0.5 %)")
    names = [n for n in estimator_names if any(n in r.errors_m or n in r.refused
                                                for r in records)]
    lines += ["\nRefused frames by estimator (of frames with a marker detected):\n",
              "| height m | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for h in sorted({r.shot.height_m for r in records}):
        det = [r for r in records if r.shot.height_m == h and r.detected]
        lines.append(f"| {h:g} | " + " | ".join(
            f"{sum(n in r.refused for r in det)} ({_fmt(100 * sum(n in r.refused for r in det) / max(len(det), 1), 2)} %)"
            for n in names) + " |")
    for light, label in ((True, "sun (shadow, glare)"), (False, "dusk (low light)")):
        rs = [r for r in records if r.sunny == light and r.detected]
        refused = sum("joint" in r.refused for r in rs)
        lines.append(f"\n{label}: {len(rs)} frames with a marker, joint refused {refused}, "
                     f"joint RMSE {_fmt(_rms_mm(rs, 'joint'), 2)} mm")
    shown = 0
    for r in records:
        if "joint" in r.refused and shown < 40:
            lines.append(f"  refused: {r.shot.height_m:g} m seed {r.shot.seed}: "
                         f"{r.refused['joint']}")
            shown += 1
    return lines


def gate_report(shots, rendered, page: str) -> list[str]:
    """The validity gate alone (joint), in this world: on the good frames, how often it
    refuses, per height, in sun and at dusk; and on the wrong pad files
    (vlcli/synth/wrong_pads.py: the height sweep's frames read with a wrong layout, wrong
    sizes or swapped ids, and a ChArUco board rendered in the same world read as the pad),
    how often it catches them (refused, or a pose on right markers only), per height, in
    sun and at dusk. Each file as make-pad writes it for ``page``, with the world's
    calibrated camera; the camera's motion as ``--motion`` says."""
    from locate import REPORT_HEIGHTS_M, _attitude, as_printed_on, make_detector, make_estimators

    from vlcli.synth.wrong_pads import KINDS, wrong_pad

    c = _CONTEXT
    size = (c["camera"].width_px, c["camera"].height_px)
    built: dict = {}

    def gate_of(kind, w):
        if (kind, w) not in built:
            _, pad_file, cam_file = _world(w)
            if kind is None:
                wrong, file_pad = None, pad_file
            else:
                wrong = wrong_pad(c["pad"], kind)
                file_pad = as_printed_on(wrong.pad_file, page)
            (gate,) = make_estimators(file_pad, cam_file, ("joint",)).values()
            built[(kind, w)] = (wrong, make_detector(file_pad, cam_file)[0], gate)
        return built[(kind, w)]

    def run(kind, shot, image):
        wrong, detector, gate = gate_of(kind, shot.seed % WORLDS)
        dets = detector.detect(image)
        printed = c["board"] if shot.target == "charuco" else c["pad"]
        if not dets or (wrong is not None and not wrong.testable(d.marker_id for d in dets)):
            return None
        result = gate.estimate(dets, attitude=_attitude(shot, shot.pose(printed)),
                               image_size_px=size,
                               motion=camera_motion(shot, conditions(shot.seed), printed))
        return result.found if wrong is None else wrong.caught(result)

    cells: dict = {}  # (kind, sunny, height) -> (frames, refused or caught)
    for kind in (None,) + KINDS:
        group = "charuco" if kind == "charuco" else "height"
        for shot, (image, _) in zip(shots, rendered):
            if shot.group != group:
                continue
            got = run(kind, shot, image)
            if got is None:
                continue
            key = (kind, conditions(shot.seed).sunny, shot.height_m)
            n, k = cells.get(key, (0, 0))
            cells[key] = (n + 1, k + (not got if kind is None else got))
    lines = ["| frames | light | " + " | ".join(f"{h:g} m" for h in REPORT_HEIGHTS_M) + " |",
             "|---|---|" + "---|" * len(REPORT_HEIGHTS_M)]
    for kind in (None,) + KINDS:
        for sunny, light in ((True, "sun"), (False, "dusk")):
            row = [f"{cells[key][1]}/{cells[key][0]}" if key in cells else "-"
                   for key in ((kind, sunny, h) for h in REPORT_HEIGHTS_M)]
            what = "good: refused" if kind is None else f"{kind}: caught"
            lines.append(f"| {what} | {light} | " + " | ".join(row) + " |")
    worst = 0.0
    for h in REPORT_HEIGHTS_M:
        n = sum(cells.get((None, sunny, h), (0, 0))[0] for sunny in (True, False))
        k = sum(cells.get((None, sunny, h), (0, 0))[1] for sunny in (True, False))
        if n and h <= 8.0:
            worst = max(worst, 100 * k / n)
    missed = sum(n - k for (kind, _, _), (n, k) in cells.items() if kind is not None)
    lines.append(f"\nfalse refusals, worst height over 0.3-8 m (sun and dusk together): "
                 f"{worst:.2f} % (target <= 0.5 %); wrong pad frames not caught: {missed}")
    return lines


def main(args, build_shots_fn, estimator_names) -> int:
    global READOUT_S, MOTION_KNOWN
    READOUT_S = args.rolling_shutter_ms / 1000
    MOTION_KNOWN = args.motion == "known"
    setup(args.oversample)
    shots = build_shots_fn()
    t0 = time.perf_counter()
    rendered = render_all(shots, args.workers, args.oversample)
    t_render = time.perf_counter() - t0
    import cv2

    cv2.setNumThreads(1)
    if args.gate_only:
        print(f"# vl locate benchmark, the validity gate in the imperfect world: pad aruco-8 "
              f"as built on A4 ({WORLDS} seeded pads and calibrations), camera seed-002; "
              f"{len(shots)} frames rendered in {t_render:.0f} s; seed {args.seed}; rolling "
              f"shutter {1000 * READOUT_S:g} ms, the camera's motion {args.motion}\n")
        print("Good frames refused, and wrong pad files caught, of the frames with markers "
              "(wrong files: of those that can show it)\n")
        print("\n".join(gate_report(shots, rendered, args.page)))
        return 0
    records = evaluate(shots, rendered, estimator_names)
    print(f"# vl locate benchmark, the imperfect world: pad aruco-8 as built on A4 "
          f"({WORLDS} seeded pads and calibrations), camera seed-002 (1280x720)")
    print(f"# {len(shots)} frames rendered in {t_render:.0f} s (oversample {args.oversample}, "
          f"{args.workers} workers); seed {args.seed}; tilt up to 20 deg, noise 3, blur 1 px; "
          f"rolling shutter {1000 * READOUT_S:g} ms (the camera file states it; the camera's "
          f"motion {args.motion} to the pipeline)\n")
    print("\n".join(report(records, estimator_names)))
    return 0
