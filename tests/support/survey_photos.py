"""A pad as built (its sheets displaced by a seeded error), photos of it from a survey camera,
and where ``vl survey-pad`` should find each marker in either gauge: exact, for the tests and
bench/survey.py."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from vlcli.camera import CameraModel
from vlcli.geometry import CameraPose, look_down_pose
from vlcli.pad import Pad
from vlcli.survey.adjust import bodies_of
from vlcli.survey.sheets import tiling

# A 2 MP camera with a little barrel distortion: from 1.3-1.5 m it sees all of aruco-8.
SURVEY_CAMERA = CameraModel(1600, 1200, 1000.0, 1000.0, 799.5, 599.5, (0.02, -0.01, 0.0, 0.0, 0.0),
                            name="survey-camera")
# Six photos from around the pad, tilted 0-16 deg toward different sides.
SURVEY_POSES = tuple(look_down_pose(x, y, h, yaw, tx, ty) for x, y, h, yaw, tx, ty in (
    (0.0, 0.0, 1.35, 0, 0, 0), (0.25, 0.15, 1.4, 35, 12, -6), (-0.25, 0.15, 1.45, -60, -8, 12),
    (0.2, -0.25, 1.4, 120, 14, 4), (-0.2, -0.2, 1.5, 200, 3, -15), (0.05, 0.1, 1.3, 90, -12, 8)))


@dataclasses.dataclass(frozen=True)
class SheetMove:
    shift_m: np.ndarray  # (2,)
    turn_rad: float  # about the sheet's centre


def displaced_by_sheets(pad: Pad, seed: int, shift_mm=(1.0, 5.0), turn_deg: float = 0.3,
                        page: str = "a4") -> tuple[Pad, dict[int, SheetMove]]:
    """``pad`` with each sheet holding markers moved by a seeded shift (uniform in
    ``shift_mm``, any direction) and turn (up to ``turn_deg``) about its centre. A marker and
    those nested in it move with the sheet holding most of the outer one."""
    rng = np.random.default_rng(seed)
    layout = tiling(pad, page)
    moves: dict[int, SheetMove] = {}
    placed = {}
    for body in bodies_of(pad.markers):
        sheet = layout.shares(body.markers[0])[0][0]
        if sheet.number not in moves:
            size, angle = rng.uniform(*shift_mm) / 1000, rng.uniform(0, 2 * math.pi)
            moves[sheet.number] = SheetMove(np.array([size * math.cos(angle),
                                                      size * math.sin(angle)]),
                                            math.radians(rng.uniform(-turn_deg, turn_deg)))
        move = moves[sheet.number]
        centre = np.array(sheet.center_m)
        c, s = math.cos(move.turn_rad), math.sin(move.turn_rad)
        R = np.array([[c, -s], [s, c]])
        for m in body.markers:
            moved = R @ (np.asarray(m.center_m) - centre) + centre + move.shift_m
            placed[(m.dictionary, m.id)] = dataclasses.replace(
                m, center_m=(float(moved[0]), float(moved[1])),
                rotation_rad=m.rotation_rad + move.turn_rad)
    return dataclasses.replace(pad, markers=tuple(placed[(m.dictionary, m.id)]
                                                  for m in pad.markers)), moves


def expected(nominal: Pad, built: Pad, reference: int | None = None,
             scale: float = 1.0) -> dict[int, tuple]:
    """Marker id -> (displacement (2,) m, turn rad) that a survey of ``built`` against
    ``nominal`` finds, in its gauge: ``reference`` (a marker id) held, or the centroid one
    (the outer markers' mean shift and mean turn zero). ``built`` printed ``scale`` times too
    large is found at the file's scale."""
    roots = [b.markers[0] for b in bodies_of(nominal.markers)]

    def turn(m):
        return built.marker(m.id, m.dictionary).rotation_rad - m.rotation_rad

    def at(m):
        return np.asarray(built.marker(m.id, m.dictionary).center_m, dtype=float) / scale

    if reference is not None:
        ref = nominal.marker(reference)
        phi = -turn(ref)
        R = _rot(phi)
        t = np.asarray(ref.center_m) - R @ at(ref)
    else:
        phi = -float(np.mean([turn(m) for m in roots]))
        R = _rot(phi)
        t = np.mean([m.center_m for m in roots], axis=0) - R @ np.mean([at(m) for m in roots],
                                                                        axis=0)
    return {m.id: (R @ at(m) + t - np.asarray(m.center_m), turn(m) + phi)
            for m in nominal.markers}


def _rot(phi: float) -> np.ndarray:
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


def render_photos(built: Pad, directory: Path, poses: tuple[CameraPose, ...] = SURVEY_POSES,
                  camera: CameraModel = SURVEY_CAMERA, seed: int = 0, surface=None):
    """PNG photos of ``built`` (default effects: noise, blur, vignetting, an asphalt floor;
    ``surface``: its curl, vlcli.synth.as_built.AsBuilt.height_m), their paths and truths."""
    import cv2

    from vlcli.synth import Effects, SyntheticCamera

    synthetic = SyntheticCamera(camera, built, surface=surface)
    paths, truths = [], []
    for j, pose in enumerate(poses):
        image, truth = synthetic.capture(pose, Effects(), np.random.default_rng(seed + j))
        path = Path(directory) / f"photo{j}.png"
        cv2.imwrite(str(path), image)
        paths.append(path)
        truths.append(truth)
    return paths, truths
